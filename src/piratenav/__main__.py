"""``python -m piratenav``: the command line."""

import sys

from piratenav.cli import main

sys.exit(main())
