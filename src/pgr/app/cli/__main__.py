"""``python -m pgr.app.cli``: the ``pgr`` command."""

import sys

from pgr.app.cli import main

sys.exit(main())
