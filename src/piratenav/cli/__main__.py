"""``python -m piratenav.cli``."""

import sys

from piratenav.cli.main import main

sys.exit(main())
