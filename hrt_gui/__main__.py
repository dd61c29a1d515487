"""``python -m hrt_gui`` runs the ``hrt`` command."""

import sys

from hrt_gui.cli import main

# Guarded: process-pool workers (spawn) import the main module again.
if __name__ == "__main__":
    sys.exit(main())
