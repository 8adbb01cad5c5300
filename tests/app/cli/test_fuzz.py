"""Fuzzers (Hypothesis, small and fast): scenario and mission files with any key set to any value,
the CLI with any options, data files with any lines, and SIGTERM at a random moment. Every case ends
in a result or one clear error line: never a traceback, and an interrupted command leaves the folder
with the old result or the new one, never a mix. The soak version is ``benchmarks/fuzz.py``."""

from __future__ import annotations

import copy
import io
import json
import math
import os
import signal
import subprocess
import sys
import time
import tomllib
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pgr.app.cli import main
from pgr.app.config.mission import MISSION_SCHEMA, parse_mission
from pgr.app.config.scenario import SCHEMA, builtin_scenario_path, builtin_scenarios, parse_scenario
from pgr.library.errors import PgrError
from support import ROOT

SRC = ROOT / "src"


def fast(n: int) -> settings:
    """``n`` examples, no deadline (the first call of a case imports and may build the kernel)."""
    return settings(
        max_examples=n, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow]
    )


SCENARIOS = {n: tomllib.loads(builtin_scenario_path(n).read_text()) for n in builtin_scenarios()}
MISSION = tomllib.loads((ROOT / "examples" / "landfill_survey.toml").read_text())

floats = st.floats(allow_nan=True, allow_infinity=True)
scalars = st.one_of(
    st.integers(min_value=-(2**70), max_value=2**70),
    floats,
    st.sampled_from([0, -1, 1e-300, 5e-324, 1e308, 1e17, -0.0]),
    st.text(max_size=6),
    st.booleans(),
)
values = st.one_of(scalars, st.lists(scalars, max_size=5), st.dictionaries(st.text(max_size=3), scalars, max_size=2))


def _key_of(schema: dict) -> st.SearchStrategy[tuple[str, str]]:
    return st.sampled_from([(t, k) for t, keys in schema.items() for k in keys] + [("run", "nonsense")])


def _set(doc: dict, table: str, key: str, value) -> None:
    if table == "":
        doc[key] = value
    elif table == "pipes" and isinstance(doc.get("pipes"), list):
        doc["pipes"][0][key] = value
    else:
        t = doc.get(table)
        if not isinstance(t, dict):
            doc[table] = t = {}
        t[key] = value


@fast(400)
@given(
    name=st.sampled_from(sorted(SCENARIOS)), edits=st.lists(st.tuples(_key_of(SCHEMA), values), min_size=1, max_size=3)
)
def test_any_scenario_value_parses_or_is_a_clear_error(name, edits):
    doc = copy.deepcopy(SCENARIOS[name])
    for (table, key), value in edits:
        _set(doc, table, key, value)
    try:
        sc = parse_scenario(doc, "f.toml")
    except PgrError as exc:
        assert "\n" not in str(exc) and str(exc).startswith("f.toml")
        return
    assert all(math.isfinite(v) for v in sc.start) and sc.duration / sc.control_period <= 2**31


@fast(200)
@given(edits=st.lists(st.tuples(_key_of(MISSION_SCHEMA), values), min_size=1, max_size=3))
def test_any_mission_value_parses_or_is_a_clear_error(edits):
    doc = copy.deepcopy(MISSION)
    for (table, key), value in edits:
        _set(doc, table, key, value)
    try:
        parse_mission(doc, "m.toml")
    except PgrError as exc:
        assert "\n" not in str(exc)


def _run_main(argv: list[str]) -> tuple[int, str]:
    err = io.StringIO()
    with redirect_stderr(err), redirect_stdout(io.StringIO()):
        try:
            code = main(argv)
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else 2
    return code, err.getvalue()


TOKENS = ["-1", "0", "1", "3", "1e999", "nan", "-inf", "-8.12e-2", "x", "", "--", "--json", "--no-figure"]
OPTIONS = [
    "--out",
    "--at",
    "--centre",
    "--mark",
    "--threads",
    "--chunk-starts",
    "--starts",
    "--frames",
    "--connect-timeout",
    "--horizon",
    "--robot",
    "--extent",
    "--seed",
]


@fast(150)
@given(
    command=st.sampled_from(
        [
            ["analyze", "restart"],
            ["analyze", "regions"],
            ["analyze", "ftheta"],
            ["atlas"],
            ["bench"],
            ["mission"],
            ["slam", "mrclam"],
            ["scenarios", "show"],
            ["export"],
            [],
        ]
    ),
    rest=st.lists(st.one_of(st.sampled_from(TOKENS), st.sampled_from(OPTIONS)), max_size=8),
)
def test_any_options_end_in_a_result_or_one_line(tmp_path_factory, command, rest):
    work = tmp_path_factory.mktemp("cli")
    sc = str(builtin_scenario_path("fig5-5"))
    argv = [*command, *([sc] if command and command[0] in ("analyze", "atlas", "mission") else []), *rest]
    if "bench" in argv and "--starts" not in argv:
        argv += ["--starts", "0"]  # a valid bench takes seconds: keep it refused
    cwd = os.getcwd()
    os.chdir(work)  # relative --out values land here
    try:
        code, err = _run_main(argv)
    finally:
        os.chdir(cwd)
    assert "Traceback" not in err
    lines = [ln for ln in err.strip().splitlines() if not ln.startswith("pgr: warning:")]
    if code == 2:
        assert len(lines) == 1 and lines[0].startswith("pgr: error:"), err
    else:
        assert code in (0, 1), (code, err)


def _mrclam(root: Path, odometry: list[str], measurements: list[str], groundtruth: list[str]) -> Path:
    head = "# a\n# b\n# c\n# d\n"
    root.mkdir()
    (root / "Barcodes.dat").write_text(head + "".join(f"{s} {s * 10}\n" for s in range(1, 21)))
    (root / "Landmark_Groundtruth.dat").write_text(
        head + "".join(f"{s} {s * 0.5} 1.0 0.01 0.01\n" for s in range(6, 21))
    )
    (root / "Robot1_Odometry.dat").write_text(head + "".join(odometry))
    (root / "Robot1_Measurement.dat").write_text(head + "".join(measurements))
    (root / "Robot1_Groundtruth.dat").write_text(head + "".join(groundtruth))
    return root


cell = st.one_of(
    st.floats(min_value=-1e3, max_value=1e3, allow_nan=False).map(repr),
    st.sampled_from(["nan", "inf", "1e6", "-1e308", "x", "", "1e999"]),
)


@fast(60)
@given(
    noise=st.lists(st.tuples(st.integers(0, 199), st.lists(cell, min_size=0, max_size=5)), max_size=6),
    cut=st.one_of(st.none(), st.integers(1, 4000)),
)
def test_any_data_lines_load_or_are_a_clear_error(tmp_path_factory, noise, cut):
    from pgr.library.datasets.loaders import load_mrclam

    odo = [f"{100 + 0.1 * k:.3f} 0.05 0.01\n" for k in range(200)]
    for i, cells in noise:
        odo.insert(i, " ".join(cells) + "\n")
    meas = [f"{100 + 0.5 * k:.3f} {60 + 10 * (k % 15)} 1.5 0.2\n" for k in range(40)]
    gt = [f"{100 + 0.1 * k:.3f} {0.005 * k} 0.0 0.0\n" for k in range(200)]
    root = _mrclam(tmp_path_factory.mktemp("d") / "mr", odo, meas, gt)
    if cut is not None:
        p = root / "Robot1_Odometry.dat"
        p.write_text(p.read_text()[:cut])
    try:
        d = load_mrclam(root, 1)
    except PgrError as exc:
        assert "\n" not in str(exc) and "Robot1_" in str(exc) or "Barcodes" in str(exc)
        return
    t = d.odometry[:, 0]
    assert (t[1:] > t[:-1]).all() and abs(d.odometry[:, 1]).max() <= 2.0


@pytest.mark.skipif(not hasattr(signal, "SIGTERM") or sys.platform == "win32", reason="POSIX signals")
@fast(3)
@given(delay=st.floats(0.3, 2.5))
def test_sigterm_at_a_random_moment_leaves_the_old_or_the_new_result(tmp_path_factory, delay):
    work = tmp_path_factory.mktemp("sig")
    out = work / "o"
    text = builtin_scenario_path("fig2-4").read_text().replace("control_period = 0.01 ", "control_period = 0.002")
    sc = work / "s.toml"
    sc.write_text(text)
    assert _run_main(["run", str(sc), "--out", str(out), "--no-figure"])[0] == 0
    (out / "old-only.txt").write_text("old")
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    env = {**os.environ, "PYTHONPATH": str(SRC)}
    proc = subprocess.Popen(
        [sys.executable, "-m", "pgr.app.cli", "run", str(sc), "--out", str(out)],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    time.sleep(delay)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    now = {p.name: p.read_bytes() for p in out.iterdir()}
    assert proc.returncode in (0, 143, -signal.SIGTERM), err
    new = "old-only.txt" not in now and {"summary.json", "trajectory.csv", ".pgr-output"} <= set(now)
    if proc.returncode == 0:
        assert new
    else:
        # stopped before the new result was moved in: the old one, untouched; a signal held back by the renames
        # (or arriving after them) ends the command once the new one is complete in place
        assert now == before or (new and json.loads(now["summary.json"])["name"] == "fig2-4")
        assert proc.returncode == -signal.SIGTERM or err.strip() == "pgr: terminated"
    assert [p.name for p in work.iterdir() if p.name.startswith(".o.")] == []
