"""The docs harness can fail: a page whose shown output is edited by one digit is reported, with its file, its
line and both texts; so are a wrong exit code, a block it does not know and a misplaced output block."""

from __future__ import annotations

import pytest
from docrun import DocError, blocks, commands, matches, run_page

from support import ROOT

README = ROOT / "README.md"


def _edited(old: str, new: str) -> str:
    text = README.read_text()
    assert text.count(old) == 1, f"README.md no longer shows {old!r}: pick another number for this test"
    return text.replace(old, new)


def test_an_edited_number_in_a_console_output_is_reported(tmp_path):
    """The README's first run prints t = 74.13 s; a copy of the page that says 74.12 fails, naming the line."""
    text = _edited("converged at t = 74.13 s", "converged at t = 74.12 s")
    with pytest.raises(DocError) as e:
        run_page(README, tmp_path, text=text)
    msg = str(e.value)
    line = text[: text.index("$ pgr run fig2-4 --out first")].count("\n")
    assert msg.startswith(f"README.md:{line}: $ pgr run fig2-4 --out first"), msg
    assert "t = 74.12 s" in msg.split("--- it printed:")[0] and "t = 74.13 s" in msg.split("--- it printed:")[1]


def test_an_edited_number_in_a_python_output_is_reported(tmp_path):
    """The README's robot loop prints its events; a copy that shows another time for the stop fails."""
    text = _edited("  6.05 s  singular_stop", "  6.06 s  singular_stop")
    with pytest.raises(DocError, match=r"README\.md:\d+: the python block") as e:
        run_page(README, tmp_path, text=text)
    assert "6.05 s  singular_stop" in str(e.value).split("--- it printed:")[1]


def test_the_unedited_readme_runs(tmp_path):
    """The control of the two tests above: the same page as it is passes."""
    assert run_page(README, tmp_path) == []


def test_an_ellipsis_stands_for_any_text_and_nothing_else():
    assert matches("took ... s, wrote first/", "took 0.23 s, wrote first/")
    assert matches("a\n...\nz", "a\nb\nc\nz") and matches('{"x": 0.52...}', '{"x": 0.520527}')
    assert not matches("took ... s, wrote first/", "took 0.23 s, wrote second/")
    assert not matches("0.5205...", "0.5206")  # the digits before the ellipsis still count
    assert matches("", "\n") and not matches("", "something")  # a command shown without output prints nothing


def test_a_console_block_pairs_each_command_with_what_it_prints():
    assert commands("$ ls\na\nb\n$ touch x\n$ echo a \\\n  b\na b\n") == [
        ("ls", "a\nb"),
        ("touch x", ""),
        ("echo a \\\n  b", "a b"),
    ]
    with pytest.raises(DocError, match="starts with a"):
        commands("output before any command\n")


def test_the_exit_code_is_part_of_what_a_page_shows(tmp_path):
    """An error line means exit 2; a command that fails without one is reported."""
    ok = "```console\n$ pgr run no-such-scenario --out o\npgr: error: no scenario ...\n```\n"
    assert run_page(README, tmp_path / "a", text=ok) == []
    bad = "```console\n$ pgr run no-such-scenario --out o\n...\n```\n"
    with pytest.raises(DocError, match=r"exit 2, not 0"):
        run_page(README, tmp_path / "b", text=bad)


def test_blocks_it_does_not_know_are_errors():
    with pytest.raises(DocError, match="page:1: a block in 'bash'"):
        blocks("```bash\nls\n```\n", "page")
    with pytest.raises(DocError, match="unknown word 'fast'"):
        blocks("```console fast\n$ ls\n```\n", "page")
    with pytest.raises(DocError, match="an output block follows a python block"):
        blocks("```console\n$ ls\n```\n\n```output\nx\n```\n", "page")
    (b,) = blocks("```console slow needs=rosbags,mcap data\n$ ls\n```\n", "page")
    assert b.slow and "data" in b.flags and b.option("needs") == "rosbags,mcap"


def test_a_missing_module_is_reported_not_run_and_without_hides_one(tmp_path):
    text = (
        "```console needs=no_such_module_for_pgr\n$ false\n```\n\n"
        "```console without=json\n$ python -c 'import json'\n...\nImportError: json hidden by the docs test\n```\n"
    )
    with pytest.raises(DocError):  # the traceback of the hidden module is never a page's output
        run_page(README, tmp_path, text=text)
    (not_run,) = run_page(README, tmp_path / "b", text=text.split("\n\n")[0] + "\n")
    assert not_run == "README.md:1 (needs no_such_module_for_pgr)"
