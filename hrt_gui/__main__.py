"""``python -m hrt_gui`` runs the ``hrt`` command."""

import sys

from hrt_gui.cli import main

sys.exit(main())
