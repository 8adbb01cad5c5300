"""The test files' names are unique across the tree: pytest imports them by name (no __init__.py), and two
files of one name in different folders stop the run with an import mismatch."""

from collections import Counter

from support import ROOT


def test_every_test_file_has_its_own_name():
    names = Counter(p.name for p in (ROOT / "tests").rglob("*.py") if p.name != "__init__.py")
    assert not [n for n, k in names.items() if k > 1]
