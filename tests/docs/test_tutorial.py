"""docs/tutorial.md runs as written: every ``$ `` line of its ``console``/``bash`` blocks through a shell
(``pgr`` is this checkout's CLI), every ``python`` block in the same folder, every ``toml NAME`` block
saved as NAME, in the order of the document, in an empty temporary folder. ``text`` blocks are shown,
not run (the install, ``ros2 bag``)."""

from __future__ import annotations

import os
import re
import subprocess
import sys

import pytest

from support import ROOT

TUTORIAL = ROOT / "docs" / "tutorial.md"
_FENCE = re.compile(r"^```([^\n`]*)\n(.*?)^```\s*$", re.S | re.M)


def blocks(text: str) -> list[tuple[str, str, str]]:
    """``(language, argument, body)`` of every fenced block, in order."""
    out = []
    for m in _FENCE.finditer(text):
        info = m.group(1).strip().split()
        lang = info[0] if info else ""
        out.append((lang, info[1] if len(info) > 1 else "", m.group(2)))
    return out


def steps(text: str) -> list[tuple[str, str]]:
    """What the test does: ``("shell", line)``, ``("python", code)``, ``("file", name + NUL + body)``."""
    out = []
    for lang, arg, body in blocks(text):
        if lang in ("console", "bash"):
            out += [("shell", line[2:]) for line in body.splitlines() if line.startswith("$ ")]
        elif lang == "python":
            out.append(("python", body))
        elif lang == "toml" and arg:
            out.append(("file", f"{arg}\0{body}"))
    return out


def test_the_tutorial_has_every_step_the_issue_asks_for():
    text = TUTORIAL.read_text()
    s = steps(text)
    shell = [c for k, c in s if k == "shell"]
    assert any(c.startswith("pgr run fig2-4") for c in shell)  # a shipped scenario by name
    assert any(c.startswith("pgr atlas") for c in shell) and any(c.startswith("pgr export") for c in shell)
    assert any("goal = [" in c for k, c in s if k == "file")
    assert any("regulator(" in c and "while True" in c for k, c in s if k == "python")
    assert any("make_reader" in c for k, c in s if k == "python")  # the bag opened by an independent reader
    assert "ros2 bag info" in text and "pip install" in text
    readme = (ROOT / "README.md").read_text()
    assert "(docs/tutorial.md)" in readme.split("## Quick start")[0], "README: link the tutorial near the top"


@pytest.fixture()
def shell_env(tmp_path):
    """PATH with a ``pgr`` that runs this checkout's CLI with this interpreter."""
    bindir = tmp_path / "bin"
    bindir.mkdir()
    pgr = bindir / "pgr"
    pgr.write_text(f'#!/bin/sh\nexec "{sys.executable}" -m pgr.app.cli "$@"\n')
    pgr.chmod(0o755)
    env = dict(os.environ)
    env["PATH"] = f"{bindir}{os.pathsep}{env.get('PATH', '')}"
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(ROOT / "src"), env.get("PYTHONPATH")) if p)
    env["MPLBACKEND"] = "Agg"
    return env


def test_the_tutorial_runs(tmp_path, shell_env, monkeypatch):
    pytest.importorskip("mcap")
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    for i, (kind, what) in enumerate(steps(TUTORIAL.read_text())):
        if kind == "file":
            name, body = what.split("\0", 1)
            (work / name).write_text(body)
        elif kind == "shell":
            r = subprocess.run(
                ["bash", "-c", f"set -o pipefail; {what}"],
                cwd=work,
                env=shell_env,
                capture_output=True,
                text=True,
                timeout=300,
            )
            assert r.returncode == 0, f"step {i}: $ {what}\n{r.stdout}\n{r.stderr}"
            assert "Traceback" not in r.stderr, f"step {i}: $ {what}\n{r.stderr}"
        else:
            exec(compile(what, f"docs/tutorial.md (python block, step {i})", "exec"), {"__name__": "__tutorial__"})
    # what the reader is told to look at exists
    for png in ("first/trajectory.png", "my-car/trajectory.png", "to-goal/trajectory.png", "my-atlas/outcome_maps.png"):
        assert (work / png).stat().st_size > 20000, png
    assert not (work / "typo").exists()  # the file with the typo was refused before anything was written
