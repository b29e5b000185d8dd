"""``python -m biped`` runs the command line."""

import sys

from biped.cli import main

sys.exit(main())
