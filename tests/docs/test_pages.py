"""Every page of the documentation runs as shown: README.md and docs/*.md, by the convention of ``docrun``
(console blocks are ``$ `` commands and what they print, ``...`` standing for any text; python blocks run, and
print what the ``output`` block under them shows; ``toml NAME`` blocks are saved for the later steps; ``slow``
blocks run in the slow tier only). A page that shows what the program does not do fails here with its file
and line."""

from __future__ import annotations

import pytest
from docrun import DocError, blocks, run_page

from support import ROOT

PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def _id(page):
    return page.relative_to(ROOT).as_posix()


def _has_slow(page) -> bool:
    try:
        return any(b.slow for b in blocks(page.read_text(), _id(page)))
    except DocError:  # the page's fast test reports it
        return False


def _tutorial_outputs(folder):
    """What the tutorial tells the reader to open exists, and the refused file wrote nothing."""
    for png in ("first/trajectory.png", "my-car/trajectory.png", "to-goal/trajectory.png", "my-atlas/outcome_maps.png"):
        assert (folder / png).stat().st_size > 20000, png
    assert not (folder / "typo").exists()


#: checks of a page's folder after its fast steps ran
AFTER = {"docs/tutorial.md": _tutorial_outputs}


@pytest.mark.parametrize("page", PAGES, ids=_id)
def test_the_page_runs_as_shown(page, tmp_path):
    not_run = run_page(page, tmp_path)
    if _id(page) in AFTER:
        AFTER[_id(page)](tmp_path / "page")
    if not_run:
        pytest.skip(f"{_id(page)}: every other step ran as shown; not run here: {'; '.join(not_run)}")


@pytest.mark.slow
@pytest.mark.parametrize("page", [p for p in PAGES if _has_slow(p)], ids=_id)
def test_the_page_s_slow_steps_run_as_shown(page, tmp_path):
    not_run = run_page(page, tmp_path, slow=True)
    if not_run:
        pytest.skip(f"{_id(page)}: every other slow step ran as shown; not run here: {'; '.join(not_run)}")


def test_every_page_is_linked_from_the_readme_or_the_docs():
    """No orphan page: each docs/*.md is reachable from README.md."""
    readme = (ROOT / "README.md").read_text()
    for page in PAGES[1:]:
        assert f"(docs/{page.name})" in readme, f"README.md: link docs/{page.name}"
