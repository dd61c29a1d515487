"""Entry script of the PyInstaller bundle: the same ``main`` as the ``hrt-gui`` command.

Started under the name ``hrt`` it runs the command line instead, the same ``main`` as the
installed ``hrt``, and never imports Qt: in a bundle with the kernels compiled ahead of
time, ``hrt`` is a symbolic link to ``hrt-gui`` (``hrt-gui.spec``, ``ONE_EXECUTABLE``).

``HRT_GUI_QUIT_AFTER_SHOW=1`` makes the application quit as soon as the event loop has shown
the main window once, so ``packaging/smoke.sh`` can time a start to the first window.
"""

import os
import sys
from pathlib import Path

#: Names under which the launcher runs the command line.
CLI_NAMES = ("hrt", "hrt.exe")


def _quit_after_first_show() -> None:
    from PySide6.QtCore import QTimer
    from PySide6.QtWidgets import QApplication

    from hrt_gui.gui.main_window import MainWindow

    show = MainWindow.show

    def show_then_quit(self: MainWindow) -> None:
        show(self)
        self.ask_before_close = False
        QTimer.singleShot(0, QApplication.instance().quit)

    MainWindow.show = show_then_quit


def run(argv0: str) -> int:
    """Run the command line when started as ``hrt``, else the desktop application."""
    if Path(argv0).name in CLI_NAMES:
        from hrt_gui.cli import main as cli_main

        return cli_main()
    from hrt_gui.gui.app import main

    if os.environ.get("HRT_GUI_QUIT_AFTER_SHOW"):
        _quit_after_first_show()
    return main()


if __name__ == "__main__":
    sys.exit(run(sys.argv[0]))
