"""Entry script of the PyInstaller bundle: the same ``main`` as the ``hrt-gui`` command.

``HRT_GUI_QUIT_AFTER_SHOW=1`` makes the application quit as soon as the event loop has shown
the main window once, so ``packaging/smoke.sh`` can time a start to the first window.
"""

import os
import sys

from hrt_gui.gui.app import main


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


if __name__ == "__main__":
    if os.environ.get("HRT_GUI_QUIT_AFTER_SHOW"):
        _quit_after_first_show()
    sys.exit(main())
