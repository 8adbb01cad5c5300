"""docs/tutorial.md has every step the issue asks of it (it runs, as every page does, in test_pages.py)."""

from __future__ import annotations

from docrun import blocks, commands

from support import ROOT

TUTORIAL = ROOT / "docs" / "tutorial.md"


def test_the_tutorial_has_every_step_the_issue_asks_for():
    text = TUTORIAL.read_text()
    bs = blocks(text, "docs/tutorial.md")
    shell = [cmd for b in bs if b.lang == "console" for cmd, _ in commands(b.body, b.where)]
    assert any(c.startswith("pgr run fig2-4") for c in shell)  # a shipped scenario by name
    assert any(c.startswith("pgr atlas") for c in shell) and any(c.startswith("pgr export") for c in shell)
    assert any("goal = [" in b.body for b in bs if b.lang == "toml" and b.name)
    assert any("regulator(" in b.body and "while True" in b.body for b in bs if b.lang == "python")
    assert any("make_reader" in b.body for b in bs if b.lang == "python")  # the bag opened by an independent reader
    assert "ros2 bag info" in text and "pip install" in text
