"""The documentation's examples, run and compared: the convention every page (README.md, docs/*.md) follows.

A page is read top to bottom and its fenced blocks are its steps, told apart by their info string (the words
after the opening fence):

- ``console``: a shell session. A line starting with ``$ `` is a command (a line ending in ``\\`` goes on on the
  next one); the lines under it, up to the next ``$ `` line or the end of the block, are what it prints, stdout
  and stderr together, as a terminal shows them. A command with no line under it prints nothing. In a printed
  line ``...`` stands for any text (a timing, a path, the digits left out of a number), and a line ``...`` alone
  for any lines. A command exits 0, or 2 when what it prints has a ``pgr: error:`` line (the CLI's one-line
  error); a traceback is never shown.
- ``python``: run in a namespace of its own (a reader may copy any one block); what it prints is the next block
  when that one is an ``output`` block, and nothing otherwise.
- ``toml NAME``: saved as NAME in the page's folder, for its later steps; ``toml`` without a name must parse.
- ``sh`` and ``text``: shown, not run: installing, ROS 2 and the whole reproduction (about 17 minutes), which a
  test cannot do. The test command is checked against ``.ci/run`` (``test_readme.py``).

Any other language is an error, so that nothing is shown unchecked by accident. Words after the language (and
the file name) qualify a block:

- ``slow``: run only in the slow tier (``-m slow``), with the page's other slow blocks, in a folder of their own;
- ``needs=MOD[,MOD]``: run only when each module imports (an extra: rosbags, gtsam, mcap, ompl);
- ``data``: run only when the real datasets are found (``$PGR_DATA_DIR``, else ``../shared/data`` beside the
  repository); the page's folder then has them as ``./data``;
- ``without=MOD``: run as if MOD were not installed (what a missing extra looks like);
- ``setup=NAME``: a ``python`` block run with one of :data:`SETUPS` (the README's robot loop drives a
  simulated car on a virtual clock).

Every page runs in an empty temporary folder, its steps in order, with ``pgr`` on ``PATH`` the CLI of this
checkout run by this interpreter (``COLUMNS=80``, ``MPLBACKEND=Agg``, unbuffered output). A block that is not
run (a missing extra or the data) is reported: the page's test skips with the list once the rest has passed.
"""

from __future__ import annotations

import contextlib
import doctest
import io
import math
import os
import re
import subprocess
import sys
import time
import tomllib
from dataclasses import dataclass, field
from importlib.util import find_spec
from pathlib import Path

import pytest

from support import ROOT, SHARED_DATA

__all__ = ["Block", "DocError", "blocks", "commands", "matches", "run_page", "SETUPS"]

LANGUAGES = ("console", "python", "output", "toml", "sh", "text")
FLAGS = ("slow", "data")
OPTIONS = ("needs", "without", "setup")
_FENCE = re.compile(r"^```([^\n`]*)\n(.*?)^```[ \t]*$", re.S | re.M)
#: seconds a command may take
TIMEOUT = 900


class DocError(AssertionError):
    """A page that does not do what it shows (or breaks the convention), with its file and line."""


@dataclass(frozen=True)
class Block:
    """One fenced block: where it starts (``page:line`` of the opening fence), its language, its file name
    (``toml NAME``), its flags and options, and its text."""

    where: str
    lang: str
    name: str
    flags: frozenset[str]
    options: tuple[tuple[str, str], ...]
    body: str

    def option(self, key: str) -> str:
        return dict(self.options).get(key, "")

    @property
    def slow(self) -> bool:
        return "slow" in self.flags


def blocks(text: str, page: str = "page") -> list[Block]:
    """Every fenced block of ``text``, in order; a language or a word this convention does not know is a
    :class:`DocError` naming the line."""
    out = []
    for m in _FENCE.finditer(text):
        where = f"{page}:{text.count(chr(10), 0, m.start()) + 1}"
        words = m.group(1).split()
        lang = words[0] if words else ""
        if lang not in LANGUAGES:
            raise DocError(f"{where}: a block in {lang or 'no language'!r}; the docs use {', '.join(LANGUAGES)}")
        name, flags, options = "", set(), {}
        for w in words[1:]:
            key, eq, value = w.partition("=")
            if eq and key in OPTIONS:
                options[key] = value
            elif w in FLAGS:
                flags.add(w)
            elif not eq and "." in w and not name and lang == "toml":
                name = w
            else:
                raise DocError(f"{where}: unknown word {w!r} after ```{lang}")
        out.append(Block(where, lang, name, frozenset(flags), tuple(sorted(options.items())), m.group(2)))
    for before, b in zip([None, *out], out, strict=False):
        if b.lang == "output" and (before is None or before.lang != "python"):
            raise DocError(f"{b.where}: an output block follows a python block")
    return out


def commands(body: str, where: str = "block") -> list[tuple[str, str]]:
    """The ``(command, what it prints)`` pairs of a console block."""
    lines = body.rstrip("\n").split("\n")
    out: list[tuple[str, list[str]]] = []
    i = 0
    while i < len(lines):
        if not lines[i].startswith("$ "):
            if not out:
                raise DocError(f"{where}: a console block starts with a '$ ' line, not {lines[i]!r}")
            out[-1][1].append(lines[i])
            i += 1
            continue
        cmd = lines[i][2:]
        while cmd.endswith("\\") and i + 1 < len(lines):
            i += 1
            cmd += "\n" + lines[i]
        out.append((cmd, []))
        i += 1
    return [(cmd, "\n".join(printed)) for cmd, printed in out]


def _normal(text: str) -> str:
    return "\n".join(line.rstrip() for line in text.strip("\n").split("\n")) if text.strip() else ""


def matches(shown: str, printed: str) -> bool:
    """Whether ``printed`` is what ``shown`` says, ``...`` standing for any text; trailing blanks and blank
    lines at either end do not count."""
    want, got = _normal(shown), _normal(printed)
    if "..." not in want:
        return want == got
    return doctest.OutputChecker().check_output(want + "\n", got + "\n", doctest.ELLIPSIS)


def _mismatch(where: str, what: str, shown: str, printed: str, extra: str = "") -> DocError:
    return DocError(
        f"{where}: {what}{extra}\n--- the page shows:\n{_normal(shown) or '(nothing)'}\n"
        f"--- it printed:\n{_normal(printed) or '(nothing)'}"
    )


# -- the setups of python blocks --------------------------------------------------------------------------------


class SimulatedCar:
    """A robot for the README's loop: the exact motion of the Chapter 6 car under the commands it was sent,
    on a virtual clock."""

    def __init__(self, start, clock):
        from pgr.library.models import CHAPTER6_CAR

        self.car, self.pose, self.clock = CHAPTER6_CAR, start, clock
        self.last = (0.0, 0.0, clock[0])

    def read_pose(self):
        u1, u2, since = self.last
        self.pose = self.car.step(*self.pose, u1, u2, self.clock[0] - since)
        self.last = (u1, u2, self.clock[0])
        return self.pose

    def send(self, u1, u2):
        self.last = (u1, u2, self.clock[0])


def simulated_car(ns: dict, mp: pytest.MonkeyPatch):
    """``robot``: the car of Fig. 5.5 (its start seen from the README's goal (1, 2, 0.5)); ``time.monotonic`` and
    ``time.sleep`` on a virtual clock. Afterwards the car is at the goal and the loop's last line reset it."""
    from pgr.library.geometry.pose import from_frame, to_frame, wrap

    goal = (1.0, 2.0, 0.5)
    clock = [0.0]
    mp.setattr(time, "monotonic", lambda: clock[0])
    mp.setattr(time, "sleep", lambda s: clock.__setitem__(0, clock[0] + s))
    robot = ns["robot"] = SimulatedCar(from_frame((-4.0, 3.0, 5 * math.pi / 6), goal), clock)

    def check() -> None:
        x, y, th = to_frame(robot.pose, goal)
        assert math.hypot(x, y) < 0.02 and abs(wrap(th)) < 0.06, f"the loop left the car at {robot.pose}, not {goal}"
        assert ns["reg"].goal == (0.0, 0.0, 0.0), "the loop's last line resets the goal"

    return check


SETUPS = {"simulated-car": simulated_car}


# -- running a page ---------------------------------------------------------------------------------------------


def data_folder() -> Path | None:
    """The real datasets, when they are here."""
    d = Path(os.environ.get("PGR_DATA_DIR") or SHARED_DATA)
    return d if d.is_dir() else None


@dataclass
class _Session:
    folder: Path
    env: dict
    bin: Path
    not_run: list[str] = field(default_factory=list)


def _session(tmp: Path) -> _Session:
    folder, bindir = tmp / "page", tmp / "bin"
    folder.mkdir(parents=True)
    bindir.mkdir()
    pgr = bindir / "pgr"
    pgr.write_text(f'#!/bin/sh\nexec "{sys.executable}" -m pgr.app.cli "$@"\n')
    pgr.chmod(0o755)
    env = dict(os.environ)
    env.update(
        PATH=f"{bindir}{os.pathsep}{env.get('PATH', '')}",
        PYTHONPATH=os.pathsep.join(p for p in (str(ROOT / "src"), env.get("PYTHONPATH")) if p),
        MPLBACKEND="Agg",
        PYTHONUNBUFFERED="1",
        COLUMNS="80",
    )
    env.pop("FORCE_COLOR", None)
    return _Session(folder, env, bindir)


def _missing(block: Block, session: _Session) -> str:
    """Why ``block`` cannot run here, or ''."""
    for mod in filter(None, block.option("needs").split(",")):
        if find_spec(mod) is None:
            return f"needs {mod}"
    if "data" in block.flags:
        d = data_folder()
        if d is None:
            return "needs the datasets ($PGR_DATA_DIR)"
        link = session.folder / "data"
        if not link.exists():
            link.symlink_to(d)
    return ""


def _hidden(module: str, session: _Session) -> str:
    """A folder whose ``module`` fails to import, to put first on PYTHONPATH."""
    d = session.bin.parent / f"without-{module}"
    if not d.exists():
        (d / module).mkdir(parents=True)
        (d / module / "__init__.py").write_text(f'raise ImportError("{module} hidden by the docs test")\n')
    return str(d)


def _run_console(block: Block, session: _Session) -> None:
    env = session.env
    if block.option("without"):
        env = dict(env, PYTHONPATH=_hidden(block.option("without"), session) + os.pathsep + env["PYTHONPATH"])
    for cmd, shown in commands(block.body, block.where):
        r = subprocess.run(
            ["bash", "-c", "set -o pipefail\n" + cmd],
            cwd=session.folder,
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            timeout=TIMEOUT,
        )
        expected = 2 if any(line.startswith("pgr: error:") for line in shown.splitlines()) else 0
        if r.returncode != expected or "Traceback" in r.stdout:
            raise _mismatch(block.where, f"$ {cmd}", shown, r.stdout, f" (exit {r.returncode}, not {expected})")
        if not matches(shown, r.stdout):
            raise _mismatch(block.where, f"$ {cmd}", shown, r.stdout)


def _run_python(block: Block, output: Block | None, session: _Session) -> None:
    ns: dict = {"__name__": "__docs__"}
    out = io.StringIO()
    with pytest.MonkeyPatch.context() as mp, contextlib.chdir(session.folder), contextlib.redirect_stdout(out):
        check = SETUPS[block.option("setup")](ns, mp) if block.option("setup") else None
        exec(compile(block.body, block.where, "exec"), ns)
        if check:
            check()
    shown = output.body if output is not None else ""
    if not matches(shown, out.getvalue()):
        raise _mismatch(block.where, "the python block", shown, out.getvalue())


def run_page(page: Path, tmp: Path, slow: bool = False, text: str | None = None) -> list[str]:
    """Run the steps of ``page`` (its fast ones, or with ``slow`` its slow ones) in a new folder under ``tmp``.
    Returns the blocks not run here, with the reason; raises :class:`DocError` where the page and the program
    disagree. ``text`` replaces the page's own (a test of this harness)."""
    name = page.relative_to(ROOT).as_posix() if page.is_relative_to(ROOT) else page.name
    steps = blocks(page.read_text() if text is None else text, name)
    session = _session(tmp)
    for i, b in enumerate(steps):
        if b.lang in ("sh", "text", "output") or b.slow != slow:
            continue
        if b.option("setup") and b.option("setup") not in SETUPS:
            raise DocError(f"{b.where}: no setup {b.option('setup')!r} (SETUPS: {', '.join(SETUPS)})")
        why = _missing(b, session)
        if why:
            session.not_run.append(f"{b.where} ({why})")
            continue
        if b.lang == "console":
            _run_console(b, session)
        elif b.lang == "python":
            nxt = steps[i + 1] if i + 1 < len(steps) and steps[i + 1].lang == "output" else None
            _run_python(b, nxt, session)
        elif b.name:
            (session.folder / b.name).write_text(b.body)
        else:
            try:
                tomllib.loads(b.body)
            except tomllib.TOMLDecodeError as e:
                raise DocError(f"{b.where}: the TOML does not parse: {e}") from None
    return session.not_run
