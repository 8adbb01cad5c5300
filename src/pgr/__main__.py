"""``python -m pgr``: the ``pgr`` command."""

import sys

from pgr.app.cli import main

if __name__ == "__main__":
    sys.exit(main())
