"""``python -m pgr.cli``: the ``pgr`` command."""

import sys

from . import main

sys.exit(main())
