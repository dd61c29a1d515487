"""Entry script of the bundle's ``hrt`` command: the same ``main`` as the installed ``hrt``."""

import sys

from hrt_gui.cli import main

if __name__ == "__main__":
    sys.exit(main())
