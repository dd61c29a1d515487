"""Entry point of the ``hrt-gui`` desktop application."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence


def main(argv: Sequence[str] | None = None) -> int:
    """Start the application (``hrt-gui [--demo]``)."""
    parser = argparse.ArgumentParser(prog="hrt-gui", description="hrt_gui desktop application")
    parser.add_argument(
        "--demo", action="store_true", help="open the demo project on the virtual machine"
    )
    args = parser.parse_args(argv)
    from PySide6.QtWidgets import QApplication, QLabel

    app = QApplication.instance() or QApplication(sys.argv[:1])
    app.setApplicationName("hrt-gui")
    label = QLabel(
        "hrt_gui: the panels arrive with the desktop-application issue."
        + (" (demo)" if args.demo else "")
    )
    label.resize(640, 120)
    label.show()
    return app.exec()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
