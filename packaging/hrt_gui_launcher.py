"""Entry script of the PyInstaller bundle: the same ``main`` as the ``hrt-gui`` command."""

import sys

from hrt_gui.gui.app import main

if __name__ == "__main__":
    sys.exit(main())
