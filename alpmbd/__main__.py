"""``python -m alpmbd``: the same command line as ``alpmbd``."""

import sys

from alpmbd.cli import main

sys.exit(main())
