"""``python -m biped`` runs the command line."""

import sys

from biped.apps.cli import main

sys.exit(main())
