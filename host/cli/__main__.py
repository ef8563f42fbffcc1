"""`python -m spinrig.host.cli`: the `rig` command."""

import sys

from spinrig.host.cli.main import main

sys.exit(main())
