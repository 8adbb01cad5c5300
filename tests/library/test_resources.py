"""Bounded resources (:mod:`pgr.library.resources`): runs whose series would not fit, step counts past 32 bits,
threads, chunks, starts, frames and time-outs are refused before any work, with one line."""

from __future__ import annotations

import time

import numpy as np
import pytest

from pgr.app.cli import main
from pgr.app.config.scenario import builtin_scenario_path, load_scenario
from pgr.library import resources as limits
from pgr.library.errors import ParameterError, PgrError
from pgr.library.laws.pgr_origin import PGROrigin, PGROriginGains
from pgr.library.models import Car
from pgr.library.simulation.settings import RunSettings, RunSpec
from pgr.library.simulation.single import simulate
from support import CAR

ATLAS = """name = "small"
[robot]
model = "car"
wheelbase = 0.256
max_steer = 0.5236
[controller]
law = "pgr-origin"
n = 2
lambda = 0.5
lambda1 = 0.1
lambda2 = 0.1
[run]
start = [-4.0, 3.0, 2.6]
duration = 20.0
control_period = 0.01
[atlas]
x = [-3.0, 3.0, 2]
y = [-3.0, 3.0, 2]
theta = [-3.0, 3.0, 2]
"""


def _one_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert "Traceback" not in err[0]
    return err[0]


def test_a_run_has_at_most_2_31_samples():
    RunSettings(300.0, 300.0 / (limits.MAX_SAMPLES_PER_RUN - 1))
    for h in (1e-9, 1e-300, 5e-324):
        with pytest.raises(ParameterError, match="more than the 2,147,483,647 a run may have"):
            RunSettings(300.0, h)


def test_an_atlas_with_a_tiny_control_period_is_refused_not_wrong(tmp_path, capsys):
    sc = tmp_path / "a.toml"
    sc.write_text(ATLAS.replace("control_period = 0.01", "control_period = 1e-9"))
    t0 = time.perf_counter()
    assert main(["atlas", str(sc), "--out", str(tmp_path / "o"), "--no-figures"]) == 2
    assert time.perf_counter() - t0 < 5
    line = _one_line(capsys)
    assert "control_period = 1e-09" in line and "samples" in line
    assert not (tmp_path / "o").exists()


def test_a_run_whose_series_would_not_fit_is_refused_with_the_size(tmp_path, capsys):
    text = builtin_scenario_path("fig2-4").read_text().replace("duration = 300.0", "duration = 1e6")
    sc = tmp_path / "big.toml"
    sc.write_text(text)
    t0 = time.perf_counter()
    assert main(["run", str(sc), "--out", str(tmp_path / "o"), "--no-figure"]) == 2
    assert time.perf_counter() - t0 < 5
    line = _one_line(capsys)
    assert "100,000,001 samples of 8 values" in line and "GiB" in line
    assert not (tmp_path / "o").exists() and list(tmp_path.iterdir()) == [sc]


def test_the_memory_bound_is_half_of_what_is_available(monkeypatch):
    monkeypatch.setattr(limits, "available_memory", lambda: 2 * 2**30)
    n = 2**30 // (8 * limits.BYTES_PER_RECORDED_VALUE)  # exactly 1 GiB
    limits.check_recording(n, 8)
    with pytest.raises(PgrError, match=r"1\.0 GiB, more than half of the 2\.0 GiB available"):
        limits.check_recording(n + 1, 8)
    car = Car(0.256)
    law = PGROrigin(car, PGROriginGains(2, 0.5, 0.1, 0.1))
    with pytest.raises(PgrError, match="samples of 8 values"):  # the engine refuses before it runs
        simulate(RunSpec(car, law.gains, duration=1e6, control_period=0.001), (-1.0, 0.5, 0.0))
    monkeypatch.setattr(limits, "available_memory", lambda: None)  # unknown: no refusal
    limits.check_recording(10**12, 8)


@pytest.mark.parametrize(
    "argv, expected",
    [
        (["--threads", "100000"], "threads = 100000: out of range"),
        (["--threads", "-1"], "threads = -1: out of range"),
        (["--threads", "0"], "threads = 0: out of range"),
        (["--threads", "two"], "expected an integer"),
        (["--chunk-starts", "-5"], "chunk_starts = -5: out of range"),
        (["--chunk-starts", "0"], "chunk_starts = 0"),
        (["--chunk-starts", "1e999"], "expected an integer"),
        (["--connect-timeout", "-3"], "connect_timeout = -3.0: out of range"),
        (["--connect-timeout", "nan"], "must be finite"),
        (["--connect-timeout", "inf"], "must be finite"),
    ],
)
def test_atlas_options_are_checked(tmp_path, capsys, argv, expected):
    sc = tmp_path / "a.toml"
    sc.write_text(ATLAS)
    with pytest.raises(SystemExit) as ex:
        main(["atlas", str(sc), "--out", str(tmp_path / "o"), *argv])
    assert ex.value.code == 2
    assert expected in _one_line(capsys)
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(
    "argv, expected",
    [
        (["bench", "--starts", "0"], "starts = 0: out of range"),
        (["bench", "--starts", "-4"], "starts = -4"),
        (["bench", "--horizon", "0"], "horizon = 0.0: out of range"),
        (["bench", "--threads", "100000"], "threads = 100000"),
        (["bench", "--repeats", "0"], "repeats = 0: out of range"),
        (["mission", "m.toml", "--out", "o", "--frames", "0"], "frames = 0: out of range"),
        (["mission", "m.toml", "--out", "o", "--frames", "-3"], "frames = -3"),
        (["analyze", "surfaces", "s.toml", "--out", "o", "--starts", "0"], "starts = 0"),
        (["analyze", "surfaces", "s.toml", "--out", "o", "--seed", "-1"], "seed = -1"),
        (["analyze", "surfaces", "s.toml", "--out", "o", "--extent", "-1"], "extent = -1.0"),
        (["analyze", "restart", "s.toml", "--at", "nan", "0", "1"], "'nan' is not a finite number"),
        (["analyze", "regions", "s.toml", "--out", "o", "--mark", "1", "inf", "0"], "'inf' is not a finite number"),
    ],
)
def test_sizes_and_numbers_of_other_commands_are_checked(capsys, argv, expected):
    with pytest.raises(SystemExit) as ex:
        main(argv)
    assert ex.value.code == 2
    assert expected in _one_line(capsys)


def test_the_functions_check_the_same_declarations():
    from pgr.library.simulation.batch import simulate_batch
    from pgr.studies.atlas import Grid, run_atlas
    from pgr.studies.bench import run_bench

    car = CAR
    g = PGROriginGains(2, 0.5, 0.1, 0.1)
    for bad in (0, -1, 100_000, limits.MAX_THREADS + 1):
        with pytest.raises(ParameterError, match="threads"):
            simulate_batch(RunSpec(car, g, duration=1.0, control_period=0.1), np.zeros((2, 3)) + 1.0, threads=bad)
    grid = Grid((-1.0, 1.0, 2), (-1.0, 1.0, 2), (0.0, 1.0, 2))
    with pytest.raises(ParameterError, match="chunk_starts"):
        run_atlas(RunSpec(car, g, duration=1.0, control_period=0.1), grid, chunk_starts=-5)
    with pytest.raises(ParameterError, match="starts"):
        run_bench(starts=0)
    r = simulate_batch(RunSpec(car, g, duration=1.0, control_period=0.1), np.zeros((2, 3)) + 1.0, threads=1)
    assert len(r.outcome) == 2


def test_negative_numbers_in_exponent_form_are_values(capsys):
    sc = str(builtin_scenario_path("fig5-5"))
    assert main(["analyze", "restart", sc, "--at", "-1.5753", "-8.12e-2", "1.71", "--json"]) == 0
    assert '"pose": [-1.5753, -0.0812, 1.71]' in capsys.readouterr().out
    assert load_scenario(sc).name == "fig5-5"
