"""Every finite input gives a finite result or one clear line: poses given as input lie within
``pgr.library.params.POSE_RANGE`` (|x|, |y| <= 1e6 m, |theta| <= 1e4 rad; a heading of 1e17 rad would never
change, its float spacing being 16), and the extremes of that range run to finite summaries."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from pgr.app.cli import main
from pgr.app.config.scenario import builtin_scenario_path, load_scenario
from pgr.library.errors import ParameterError, PgrError
from pgr.library.laws.pgr_origin import PGROrigin, PGROriginGains
from pgr.library.models import Car
from pgr.library.params import HEADING_LIMIT, POSITION_LIMIT
from pgr.library.simulation.batch import simulate_batch
from pgr.library.simulation.settings import RunSpec
from pgr.library.simulation.single import simulate
from support import CAR, ROOT


def _with_start(tmp_path, name: str, start: str, duration: str | None = None):
    text = builtin_scenario_path(name).read_text()
    lines = [f"start = {start}" if ln.startswith("start = ") else ln for ln in text.splitlines()]
    if duration is not None:
        lines = [f"duration = {duration}" if ln.startswith("duration = ") else ln for ln in lines]
    p = tmp_path / f"{name}.toml"
    p.write_text("\n".join(lines) + "\n")
    return p


@pytest.mark.parametrize(
    "start", ["[1e308, 1e308, 1.0]", "[-0.7, 0.3, 1e17]", "[1000001.0, 0.0, 0.0]", "[0.0, 0.0, -10000.5]"]
)
def test_a_start_outside_the_range_is_one_line(tmp_path, capsys, start):
    sc = _with_start(tmp_path, "fig5-5", start)
    assert main(["run", str(sc), "--out", str(tmp_path / "o"), "--no-figure"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "[run] start" in err[0] and "-1e6 <= x, y <= 1e6 m" in err[0]


def test_the_api_refuses_the_same_starts():
    car = CAR
    law = PGROrigin(car, PGROriginGains(2, 0.5, 0.1, 0.1))
    with pytest.raises(ParameterError, match="start"):
        simulate(RunSpec(car, law.gains, duration=1.0, control_period=0.01), (1e308, 1e308, 1.0))
    with pytest.raises(PgrError, match="starts must be within"):
        simulate_batch(RunSpec(car, law.gains, duration=1.0, control_period=0.01), np.array([[0.0, 0.0, 1e17]]))


@pytest.mark.parametrize("name", ["fig2-4", "fig5-5-switching", "car-arc"])
def test_the_extremes_of_the_range_give_finite_results(tmp_path, name):
    start = f"[{POSITION_LIMIT}, {-POSITION_LIMIT}, {-HEADING_LIMIT}]"
    sc = _with_start(tmp_path, name, start, duration="30.0")
    out = tmp_path / "o"
    assert main(["run", str(sc), "--out", str(out), "--no-figure"]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert all(math.isfinite(v) for v in s["final_pose"]) and math.isfinite(s["time"])
    for key in ("final_position_error_m", "cross_track_rmse_m", "cross_track_max_m"):
        if key in s:
            assert s[key] is not None and math.isfinite(s[key]), key
    assert s["final_pose"][2] != -HEADING_LIMIT or s["outcome"] != "timeout"  # the heading still changes


def test_a_large_heading_still_turns(tmp_path):
    sc = _with_start(tmp_path, "fig2-4", f"[-0.7, 0.3, {HEADING_LIMIT}]")
    r = load_scenario(sc)
    assert r.start[2] == HEADING_LIMIT
    out = tmp_path / "o"
    assert main(["run", str(sc), "--out", str(out), "--no-figure"]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["outcome"] == "converged" and s["final_pose"][2] != HEADING_LIMIT


@pytest.mark.parametrize(
    "argv, expected",
    [
        (["restart", "--at", "1e308", "1e308", "1"], "--at = [1e+308, 1e+308, 1.0] is not allowed"),
        (["regions", "--out", "o", "--mark", "1", "2"], "--mark takes poses of three numbers"),
        (["regions", "--out", "o", "--mark", "1", "2", "1e17"], "--mark = [1.0, 2.0, 1e+17] is not allowed"),
        (["ftheta", "--out", "o", "--centre", "1e9", "0"], "--centre"),
    ],
)
def test_analysis_poses_are_checked(capsys, argv, expected):
    sc = str(builtin_scenario_path("fig5-5"))
    assert main(["analyze", argv[0], sc, *argv[1:]]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and expected in err[0], err


def test_a_car_too_short_to_simulate_is_refused():
    """Found by benchmarks/fuzz.py: wheelbase = 1e-300 turned the heading to inf in one step (a
    ValueError in the EKF's motion model)."""
    import tomllib

    from pgr.app.config.mission import parse_mission

    root = ROOT
    doc = tomllib.loads((root / "examples" / "landfill_survey.toml").read_text())
    doc["robot"]["wheelbase"] = 1e-300
    with pytest.raises(PgrError, match="wheelbase = 1e-300.*0.001 <= wheelbase"):
        parse_mission(doc, "m.toml")
    with pytest.raises(ParameterError):
        Car(5e-4)
