"""`python -m bt_probe`: the `bt-probe` command line."""

import sys

from bt_probe.cli.main import main

sys.exit(main())
