"""python -m webtension_cosim: the webtension-cosim command."""

import sys

from .cli import main

sys.exit(main())
