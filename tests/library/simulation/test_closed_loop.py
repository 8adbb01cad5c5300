"""The closed loop of Fig. 6.11: PGR-O fed with the EKF-SLAM estimate."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from pgr import PGROriginGains, SwitchingConfig, simulate
from pgr.app.cli import main
from pgr.app.config.scenario import builtin_scenario_path, load_scenario, parse_scenario, run_scenario
from pgr.library.errors import ScenarioError
from pgr.library.simulation.closed_loop import run_goals
from pgr.library.simulation.goals import Goal
from pgr.library.simulation.settings import RunSpec
from support import CAR


def test_closed_loop_reaches_the_goal_after_a_switch():
    sc = load_scenario(builtin_scenario_path("fig6-11-closed-loop"))
    r = run_scenario(sc)
    m = r.estimate.metrics
    assert r.outcome == "converged"
    assert r.event_counts.get("gain_switch", 0) >= 1  # the Fig. 5.5 start needs the switch
    assert m["final_true_position_error_m"] < 0.05 and m["final_true_heading_error_rad"] < 0.1
    assert 0.0 < m["estimate_rmse_m"] < 0.05  # the estimate, not the truth, is in the loop
    assert m["map_matched"] == 10 and m["map_spurious"] == 0 and m["map_rmse_m"] < 0.05


def test_the_estimate_is_what_the_controller_sees():
    """A large initial estimation error moves the final true pose by about that error."""
    import copy

    sc = load_scenario(builtin_scenario_path("fig6-11-closed-loop"))
    raw = copy.deepcopy(sc.raw)
    raw["estimator"]["initial_pose_std"] = [0.2, 0.2, 0.0]
    raw["estimator"]["seed"] = 3
    r = run_scenario(parse_scenario(raw, "x.toml"))
    assert r.estimate.metrics["final_estimate_error_m"] > 0.05
    assert r.estimate.metrics["final_true_position_error_m"] > 0.05


def test_cli_run_writes_the_closed_loop_outputs(tmp_path):
    assert main(["run", str(builtin_scenario_path("fig6-11-closed-loop")), "--out", str(tmp_path)]) == 0
    s = json.loads((tmp_path / "summary.json").read_text())
    for key in ("estimate_rmse_m", "map_rmse_m", "final_true_position_error_m"):
        assert key in s
    assert len(s["estimation"]["map"]) == 10
    assert (tmp_path / "closed_loop.png").stat().st_size > 10_000
    assert "est_x" in (tmp_path / "trajectory.csv").read_text().splitlines()[0]


BASE = {
    "robot": {"model": "car", "wheelbase": 0.256, "max_steer": 0.5},
    "controller": {"law": "pgr-origin", "n": 2, "lambda": 0.5, "lambda1": 0.1, "lambda2": 0.1},
    "run": {"start": [-1.0, 1.0, 0.0], "duration": 10.0, "control_period": 0.05},
}


@pytest.mark.parametrize(
    "extra, match",
    [
        ({"laser": {"fov": 1.0}}, r"\[laser\] is only used with an \[estimator\]"),
        ({"estimator": {}}, r"missing key \[site\] pipes"),
        ({"estimator": {}, "site": {"pipes": [[-1.0, 1.0]]}}, "inside pipe 1"),
        ({"estimator": {}, "site": {"pipes": [[1.0]]}}, r"\[site\] pipes\[1\]"),
        ({"estimator": {"asociation": "nn"}, "site": {"pipes": [[1, 1]]}}, "did you mean 'association'"),
        ({"estimator": {}, "site": {"pipes": [[1, 1]]}, "laser": {"scan_period": 0.01}}, "scan_period"),
        ({"estimator": {}, "site": {"pipes": [[1, 1]], "walls": [[0, 0, 0, 0]]}}, "zero length"),
        ({"estimator": {"initial_pose_std": [0.1, -1, 0]}, "site": {"pipes": [[1, 1]]}}, "initial_pose_std"),
    ],
)
def test_bad_closed_loop_scenarios(extra, match):
    with pytest.raises(ScenarioError, match=match):
        parse_scenario({**BASE, **extra}, "bad.toml")


HYBRID = ("converged", "singular_stop", "timeout", "reversal", "y_axis_crossing", "gain_switch", "switch_failed")


@pytest.mark.parametrize(
    "start, strategy",
    [
        ((-4.0, 3.0, 5 * math.pi / 6), "lambda2"),  # Fig. 5.5: a stop on S1, a switch, convergence
        ((-1.5753, -0.0812, 1.71), "extended"),  # condition 3 of Chapter 6
        ((1.2, -0.8, 0.4), "none"),
        ((0.0, 1.0, 0.0), "none"),  # on the y-axis: crossings
    ],
)
def test_closed_loop_with_a_perfect_estimator_is_the_single_run(start, strategy):
    """The closed loop and the single-run simulator run one hybrid core: with the true pose as the
    estimate they give the same events (kind, time, pose) and the same final pose."""
    car = CAR
    g = PGROriginGains(2, 0.5, 0.1, 0.1)
    sw = SwitchingConfig(strategy, 0.03)
    ref = simulate(RunSpec(car, g, duration=120.0, control_period=0.01, switching=sw), start)
    res = run_goals(
        RunSpec(car, g, duration=120.0, control_period=0.01, switching=sw),
        start,
        None,
        [Goal((0.0, 0.0, 0.0), "origin")],
        estimator="perfect",
    )
    ev = [(e.type, e.t, e.pose) for e in res.events if e.type in HYBRID]
    ev_ref = [(e.type, e.t, e.pose) for e in ref.events]
    assert [e[0] for e in ev] == [e[0] for e in ev_ref]
    for (_, t, p), (_, t_ref, p_ref) in zip(ev, ev_ref, strict=True):
        assert t == pytest.approx(t_ref, abs=1e-9) and math.dist(p[:2], p_ref[:2]) < 1e-9
    assert math.dist(res.final_pose[:2], ref.final_pose[:2]) < 1e-9
    assert res.goals[0].outcome == {"converged": "reached"}.get(ref.outcome, ref.outcome)
    assert res.event_counts.get("gain_switch", 0) == ref.event_counts.get("gain_switch", 0)
    assert np.array_equal(res.u1, ref.u1) and np.array_equal(res.x, ref.x)


def test_closed_loop_and_single_run_end_at_the_same_sample_for_any_duration():
    """One time-out rule: a duration that is not a multiple of the period ends both at the same sample."""
    car = CAR
    g = PGROriginGains(2, 0.5, 0.1, 0.1)
    start = (-1.0, 1.0, 0.3)
    ref = simulate(RunSpec(car, g, duration=1.000000000005, control_period=0.1), start)
    res = run_goals(
        RunSpec(car, g, duration=1.000000000005, control_period=0.1),
        start,
        None,
        [Goal((0.0, 0.0, 0.0))],
        estimator="perfect",
    )
    assert len(res.t) == len(ref.t) and res.goals[0].outcome == "timeout" and ref.outcome == "timeout"
