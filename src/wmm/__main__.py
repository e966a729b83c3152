"""``python -m wmm``: the same command line as ``wmm``."""

import sys

from wmm.cli import main

sys.exit(main())
