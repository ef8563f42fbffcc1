"""`python -m spinrig.protocol.gen`: regenerate or check the protocol's derived files."""

import sys

from .generate import main

sys.exit(main())
