"""The scenario and mission files shipped inside the package, found by name.

``pgr run fig5-5``, ``pgr mission landfill_survey`` and ``pgr scenarios path NAME`` take a file path
or the name of a shipped file; :func:`resolve` is the one rule for both kinds: an existing file wins,
then a shipped file of that name (``-`` and ``_`` are the same letter in a name, and ``.toml`` may be
given), and anything else is one line naming the nearest shipped names. :func:`describe` gives the
one-line description ``pgr scenarios list`` prints.
"""

from __future__ import annotations

import difflib
import re
import tomllib
from importlib import resources
from pathlib import Path

from pgr.library.errors import PgrError, ScenarioError

__all__ = ["KINDS", "names", "path_of", "find", "resolve", "describe", "summary_line"]

#: the kinds of shipped files and their folder beside this module (``pgr/app/config``)
KINDS = {"scenario": "scenarios", "mission": "missions"}


def _root(kind: str):
    return resources.files("pgr.app.config") / KINDS[kind]


def names(kind: str = "scenario") -> list[str]:
    """The names of the shipped files of ``kind`` (``"scenario"`` or ``"mission"``), sorted."""
    return sorted(p.name[:-5] for p in _root(kind).iterdir() if p.name.endswith(".toml"))


def _key(name: str) -> str:
    return name.lower().replace("_", "-")


def find(name: str, kind: str = "scenario") -> Path | None:
    """The shipped file of ``kind`` called ``name`` (``fig5_5`` finds ``fig5-5``), or ``None``."""
    stem = name[:-5] if name.endswith(".toml") else name
    if not stem or "/" in stem or "\\" in stem:
        return None
    want = _key(stem)
    for n in names(kind):
        if _key(n) == want:
            return Path(str(_root(kind) / f"{n}.toml"))
    return None


def _suggest(name: str, kinds: tuple[str, ...]) -> str:
    """``; did you mean a or b? (pgr scenarios list)``: the nearest shipped names of ``kinds``."""
    stem = Path(name).name
    stem = stem[:-5] if stem.endswith(".toml") else stem
    pool = {_key(n): n for kind in kinds for n in names(kind)}
    close = difflib.get_close_matches(_key(stem), list(pool), n=2, cutoff=0.5)
    hint = "; did you mean " + " or ".join(f"'{pool[c]}'" for c in close) + "?" if close else ""
    return f"{hint} (pgr scenarios list)"


def path_of(name: str, kinds: tuple[str, ...] = ("scenario",)) -> Path:
    """The shipped file called ``name``, searched in ``kinds`` in order, or :class:`ScenarioError`
    naming the nearest shipped names."""
    for kind in kinds:
        p = find(name, kind)
        if p is not None:
            return p
    what = " or ".join(f"shipped {k}" for k in kinds)
    raise ScenarioError(name, f"no {what} of that name{_suggest(name, kinds)}")


def resolve(arg: str | Path, kind: str = "scenario") -> Path:
    """A file argument: ``arg`` itself when it exists, else the shipped file of that name, else
    :class:`PgrError`: ``no scenario 'fig5-5x': not a file and not a shipped scenario; did you
    mean 'fig5-5'? (pgr scenarios list)``."""
    p = Path(arg)
    if p.exists():
        return p
    found = find(str(arg), kind)
    if found is not None:
        return found
    raise PgrError(f"no {kind} '{arg}': not a file and not a shipped {kind}{_suggest(str(arg), (kind,))}")


def describe(path: str | Path) -> str:
    """The description of a scenario or mission file: its ``description`` key, else its first comment
    line, else empty."""
    text = Path(path).read_text(encoding="utf-8")
    try:
        desc = tomllib.loads(text).get("description")
    except tomllib.TOMLDecodeError:
        desc = None
    if isinstance(desc, str) and desc.strip():
        return " ".join(desc.split())
    for line in text.splitlines():
        s = line.strip()
        if s.startswith("#") and s.lstrip("#").strip():
            return s.lstrip("#").strip()
    return ""


#: the end of a sentence: a full stop, then a space and a capital, not after an abbreviation
_SENTENCE_END = re.compile(r"(?<!\bFig)(?<!\bFigs)(?<!\bSec)(?<!\bEq)(?<!\bal)(?<!\bvs)\.\s+(?=[A-Z])")


def summary_line(description: str, width: int = 100) -> str:
    """The first sentence of ``description``, or where it is longer than ``width`` characters its start,
    cut after a clause (``,``, ``;``) or else a word, with ``...``."""
    m = _SENTENCE_END.search(description)
    first = description[: m.start() + 1] if m else description
    if len(first) <= width:
        return first
    head = first[: width - 3]
    clause = max(head.rfind(", "), head.rfind("; "))
    cut = head[:clause] if clause >= width // 2 else head.rsplit(" ", 1)[0]
    return cut.rstrip(",;: (.") + "..."
