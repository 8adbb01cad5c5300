"""The README is a landing page: at most 150 lines, the first run and the tutorial on its first screen,
the two set-up commands (the main job; the test suite, exactly what ``.ci/run`` runs), and links that
resolve, in it and in every page of docs/. (Its examples run in ``test_pages.py``.)"""

from __future__ import annotations

import re

from support import ROOT

README = ROOT / "README.md"
PAGES = [README, ROOT / "CHANGELOG.md", *sorted((ROOT / "docs").glob("*.md"))]
MAIN_JOB = "pip install . && pgr reproduce report/"
TEST_COMMAND = 'pip install -e ".[test]" && python -m pytest -n 2'
_LINK = re.compile(r"\]\(([^)\s]+)\)")


def test_the_readme_is_a_landing_page_of_at_most_150_lines():
    lines = README.read_text().splitlines()
    assert len(lines) <= 150, f"README.md has {len(lines)} lines: move the manual into docs/"
    first_screen = "\n".join(lines[:60])
    assert "pgr run fig2-4 --out first" in first_screen and "(docs/tutorial.md)" in first_screen


def test_the_readme_has_the_two_set_up_commands_and_ci_runs_its_test_command():
    blocks = re.findall(r"```sh\n(.*?)```", README.read_text(), re.S)
    assert MAIN_JOB + "\n" in blocks and TEST_COMMAND + "\n" in blocks
    ci = (ROOT / ".ci" / "run").read_text()
    assert ci.rstrip().splitlines()[-1] == TEST_COMMAND, ".ci/run runs exactly the README's test command"


def _slug(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation but '-' and '_' dropped, spaces as '-'."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


def _anchors(page) -> set[str]:
    text = re.sub(r"^```.*?^```", "", page.read_text(), flags=re.S | re.M)
    return {_slug(h) for h in re.findall(r"^#+ (.+)$", text, re.M)}


def test_every_relative_link_of_the_docs_resolves():
    """Each link to a file of the repository names one that exists, and each #anchor a heading of it."""
    bad = []
    for page in PAGES:
        text = re.sub(r"^```.*?^```", "", page.read_text(), flags=re.S | re.M)
        for target in _LINK.findall(text):
            if re.match(r"[a-z]+:", target):
                continue
            path, _, anchor = target.partition("#")
            dest = (page.parent / path).resolve() if path else page
            if not dest.exists():
                bad.append(f"{page.name}: {target} (no such file)")
            elif anchor and dest.suffix == ".md" and anchor not in _anchors(dest):
                bad.append(f"{page.name}: {target} (no such heading)")
    assert not bad, "\n".join(bad)
