"""``python -m rl.transfer``: the functions run from :mod:`rl.transfer.cli` (Ray workers import cells by name)."""

import sys

from rl.transfer.cli import main

sys.exit(main())
