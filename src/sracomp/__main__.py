"""``python -m sracomp`` runs the command line."""

import sys

from sracomp.cli.main import main

sys.exit(main())
