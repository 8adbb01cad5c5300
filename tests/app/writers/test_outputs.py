"""Atomic outputs (:mod:`pgr.app.writers.atomic`): a command's folder appears complete and alone, or the
previous one stays; a second writer is refused; SIGINT/SIGTERM end with 130/143 and one line."""

from __future__ import annotations

import errno
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from pgr.app.cli import main
from pgr.app.config.scenario import builtin_scenario_path
from pgr.app.writers.atomic import LOCK_SUFFIX, MARKER, output_file, output_folder
from pgr.library.errors import OutputError
from support import ROOT

SRC = ROOT / "src"


def _siblings(path: Path) -> list[str]:
    return sorted(p.name for p in path.parent.iterdir() if p.name != path.name)


def _write(out: Path, **files: str) -> None:
    with output_folder(out) as d:
        for name, text in files.items():
            (d / name).write_text(text)


def test_a_new_folder_replaces_the_old_one_whole(tmp_path):
    out = tmp_path / "o"
    _write(out, a="1", scans="old")
    assert (out / MARKER).is_file() and (out / "a").read_text() == "1"
    _write(out, a="2")
    assert sorted(p.name for p in out.iterdir()) == [MARKER, "a"]  # no file of the older run
    assert (out / "a").read_text() == "2"
    assert _siblings(out) == []  # no lock, staging or old folder left


def test_a_failure_keeps_the_previous_result_and_leaves_nothing(tmp_path):
    out = tmp_path / "o"
    _write(out, a="1")
    with pytest.raises(RuntimeError):
        with output_folder(out) as d:
            (d / "a").write_text("half")
            raise RuntimeError("boom")
    assert (out / "a").read_text() == "1" and _siblings(out) == []
    with pytest.raises(KeyboardInterrupt):
        with output_folder(out) as d:
            (d / "a").write_text("half")
            raise KeyboardInterrupt
    assert (out / "a").read_text() == "1" and _siblings(out) == []


def test_a_full_disk_is_one_clear_error_and_the_old_result_stays(tmp_path):
    out = tmp_path / "o"
    _write(out, a="1")
    with pytest.raises(OutputError, match="No space left.*previous result is kept"):
        with output_folder(out):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
    assert (out / "a").read_text() == "1"
    with pytest.raises(FileNotFoundError):  # an OSError that is not about writing the output stays itself
        with output_folder(out):
            open(tmp_path / "missing-input.txt")


def test_outputs_pgr_must_not_replace_are_refused_before_the_work(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(OutputError, match="not a folder"):
        with output_folder(f):
            pytest.fail("the block must not run")
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "thesis.tex").write_text("years of work")
    with pytest.raises(OutputError, match="not written by pgr"):
        with output_folder(mine):
            pytest.fail("the block must not run")
    assert (mine / "thesis.tex").read_text() == "years of work"
    with pytest.raises(OutputError, match="cannot create"):
        with output_folder(f / "sub"):
            pytest.fail("the block must not run")
    empty = tmp_path / "empty"
    empty.mkdir()
    _write(empty, a="1")  # an empty folder may be used
    assert (empty / "a").is_file()


def test_a_second_writer_is_refused_while_the_first_writes(tmp_path):
    out = tmp_path / "o"
    with output_folder(out) as d:
        assert (tmp_path / f".o{LOCK_SUFFIX}").exists()
        with pytest.raises(OutputError, match="another pgr command is writing"):
            with output_folder(out):
                pytest.fail("the block must not run")
        (d / "a").write_text("first")
    assert (out / "a").read_text() == "first"
    _write(out, a="second")  # the lock is released
    assert (out / "a").read_text() == "second"


def test_leftovers_of_a_killed_writer_are_tidied(tmp_path):
    out = tmp_path / "o"
    _write(out, a="1")
    # a writer killed between its two renames: the old result aside, the new one not moved in
    aside = tmp_path / ".o.pgr-old-dead"
    aside.mkdir()
    os.rename(out, aside / "o")
    (tmp_path / ".o.pgr-tmp-dead").mkdir()
    with pytest.raises(RuntimeError):
        with output_folder(out):
            raise RuntimeError("fails after the tidy")
    assert (out / "a").read_text() == "1"  # put back
    assert _siblings(out) == []


def test_a_writer_that_creates_its_own_folder_and_must_not_replace(tmp_path):
    bag = tmp_path / "bag"
    with output_folder(bag, replace=False, create=False) as d:
        assert not d.exists()
        d.mkdir()
        (d / "x.mcap").write_text("m")
    assert (bag / "x.mcap").is_file() and not (bag / MARKER).exists()
    with pytest.raises(OutputError, match="exists"):
        with output_folder(bag, replace=False, create=False):
            pytest.fail("the block must not run")
    with pytest.raises(OutputError, match="wrote nothing"):
        with output_folder(tmp_path / "bag2", replace=False, create=False):
            pass
    assert not (tmp_path / "bag2").exists()


def test_output_file_is_all_or_nothing(tmp_path):
    f = tmp_path / "x.txt"
    with output_file(f) as t:
        t.write_text("new")
    assert f.read_text() == "new"
    with pytest.raises(RuntimeError):
        with output_file(f) as t:
            t.write_text("half")
            raise RuntimeError
    assert f.read_text() == "new" and [p.name for p in tmp_path.iterdir()] == ["x.txt"]


# -- through the CLI -------------------------------------------------------------------------------


def test_cli_run_replaces_a_run_with_extra_files(tmp_path):
    sc = str(builtin_scenario_path("fig2-4"))
    out = tmp_path / "o"
    assert main(["run", sc, "--out", str(out), "--no-figure"]) == 0
    (out / "scans.npz").write_text("from a closed-loop run")  # an older run's file
    assert main(["run", sc, "--out", str(out), "--no-figure"]) == 0
    assert not (out / "scans.npz").exists() and (out / "summary.json").is_file()


def test_cli_refuses_an_unusable_out_before_the_work(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("x")
    t0 = time.perf_counter()
    assert main(["run", str(builtin_scenario_path("fig2-4")), "--out", str(f / "o"), "--no-figure"]) == 2
    assert time.perf_counter() - t0 < 1.0  # refused, not simulated
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "cannot create the folder" in err[0]


@pytest.mark.skipif(os.geteuid() == 0 if hasattr(os, "geteuid") else True, reason="root writes anywhere")
def test_cli_refuses_a_read_only_parent(tmp_path, capsys):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        assert main(["run", str(builtin_scenario_path("fig2-4")), "--out", str(ro / "o"), "--no-figure"]) == 2
        assert "Permission denied" in capsys.readouterr().err
    finally:
        ro.chmod(0o700)


def _long_scenario(tmp_path: Path) -> Path:
    """A run of about 20 s (3,000,000 samples): long enough to be interrupted."""
    text = builtin_scenario_path("fig2-4").read_text()
    text = text.replace("duration = 300.0", "duration = 3000.0").replace(
        "control_period = 0.01 ", "control_period = 0.001"
    )
    text = text.replace("[run]", "[run]\nposition_tolerance = 1e-9")
    p = tmp_path / "long.toml"
    p.write_text(text)
    return p


@pytest.mark.parametrize(
    ("sig", "code", "word"), [(signal.SIGTERM, 143, "terminated"), (signal.SIGINT, 130, "interrupted")]
)
def test_a_signal_keeps_the_previous_result(tmp_path, sig, code, word):
    out = tmp_path / "o"
    assert main(["run", str(builtin_scenario_path("fig2-4")), "--out", str(out), "--no-figure"]) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    env = {**os.environ, "PYTHONPATH": str(SRC)}
    cmd = [sys.executable, "-m", "pgr.app.cli", "run", str(_long_scenario(tmp_path)), "--out", str(out)]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 30
    while not any(p.name.startswith(".o.pgr-tmp-") for p in tmp_path.iterdir()):  # it is writing
        assert time.monotonic() < deadline and proc.poll() is None
        time.sleep(0.05)
    time.sleep(1.0)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == code
    assert err.strip() == f"pgr: {word}"
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert _siblings(out) == ["long.toml"]


def test_csv_cells_are_quoted_and_formulas_escaped(tmp_path):
    import csv

    from pgr.app.writers.outputs import csv_cell, write_csv

    assert csv_cell("=1+1") == "'=1+1" and csv_cell("@SUM(A1)") == "'@SUM(A1)" and csv_cell("+x") == "'+x"
    assert csv_cell("-0.5") == "-0.5" and csv_cell(-0.5) == "-0.5" and csv_cell("-1e-3") == "-1e-3"
    assert csv_cell("pipe 3") == "pipe 3" and csv_cell("\tx") == "'\tx"
    p = tmp_path / "t.csv"
    write_csv(p, ("name", "v"), [("a, b", 1), ('say "hi"', -2.5), ("=cmd|' /C calc'!A0", 3)])
    with open(p, newline="") as fh:
        rows = list(csv.reader(fh))
    assert rows == [["name", "v"], ["a, b", "1"], ['say "hi"', "-2.5"], ["'=cmd|' /C calc'!A0", "3"]]
