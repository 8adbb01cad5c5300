"""What the tests share that is not a fixture: the repository's folders."""

from pathlib import Path

#: the repository (tests/ is one of its folders)
ROOT = Path(__file__).resolve().parents[1]
#: the real datasets beside the repository (``$PGR_DATA_DIR`` overrides)
SHARED_DATA = ROOT.parent / "shared" / "data"
