"""The complete strategy: a Reeds-Shepp manoeuvre into PGR-O's funnel at every stall.

One semantics in every engine (the single run through the Regulator, the C kernel and the NumPy
engine), the manoeuvres checked against OMPL (the Reeds-Shepp solver itself:
tests/test_baselines.py), the starts the paper's strategies
cannot handle, and the configuration rules of the strategy.
"""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from pgr import PGROriginGains, Regulator, Unicycle, simulate
from pgr.app.config.scenario import parse_scenario
from pgr.library.errors import PgrError
from pgr.library.geometry.reeds_shepp import ompl_available, path_poses, reeds_shepp_length
from pgr.library.hybrid.manoeuvre import plan_manoeuvre
from pgr.library.hybrid.switching import SwitchingConfig
from pgr.library.simulation.batch import kernel_available, simulate_batch
from pgr.library.simulation.settings import RunSpec
from support import CAR, random_starts

R = CAR.min_turning_radius
G = PGROriginGains(2, 0.5, 0.1, 0.1)
COMPLETE = SwitchingConfig("complete")


def _starts(n, seed, span=5.0):
    return random_starts(n, seed, span)


# -- the manoeuvre ---------------------------------------------------------------------------------


def test_manoeuvres_end_at_the_staging_pose_by_the_shortest_path():
    S = _starts(120, 4)
    for i, s in enumerate(S):
        m = plan_manoeuvre(tuple(s), CAR, 1.0, 0.2)
        x, y, th = path_poses(m.start, m.letters, m.lengths, R, [m.length])
        assert math.hypot(x[0] - m.staging[0], y[0] - m.staging[1]) < 1e-7
        assert abs(math.remainder(th[0] - m.staging[2], 2 * math.pi)) < 1e-7
        # the shorter of the two staging poses, as long as OMPL's (independent) Reeds-Shepp path
        if i < 40 and ompl_available():
            other = (-m.staging[0], 0.0, 0.0)
            shifted = [(s[0] - g[0], s[1], s[2]) for g in (m.staging, other)]
            mine, theirs = reeds_shepp_length(np.array(shifted), R, backend="ompl")
            assert m.length == pytest.approx(mine, abs=1e-7) and m.length <= theirs + 1e-9


def test_a_robot_s_plan_does_not_depend_on_the_robots_planned_with_it():
    """Both staging poses of every robot are solved in one call of the Reeds-Shepp solver, in chunks of its
    own: a robot's plan is the same to the bit alone and among 1,500 (3,000 rows, past a chunk's 2,048)."""
    from pgr.library.hybrid.manoeuvre import plan_manoeuvres

    S = _starts(1500, 9)
    many = plan_manoeuvres(S, CAR, 1.0)
    for i in (0, 1, 523, 1024, 1499):
        alone = plan_manoeuvres(S[i : i + 1], CAR, 1.0)
        for m, a in zip(many[:3], alone[:3], strict=True):
            assert np.array_equal(m[i], a[0]), i
    assert set(np.unique(many[0])) == {-1.0, 1.0}  # both staging poses are chosen


def test_manoeuvre_goes_to_the_nearer_staging_pose():
    behind = plan_manoeuvre((-3.0, 0.5, 0.2), CAR, 1.0, 0.2)
    ahead = plan_manoeuvre((3.0, 0.5, 0.2), CAR, 1.0, 0.2)
    assert behind.staging == (-1.0, 0.0, 0.0) and ahead.staging == (1.0, 0.0, 0.0)
    assert behind.duration == pytest.approx(behind.length / 0.2)


# -- one semantics in every engine ------------------------------------------------------------------


def _twin(model, gains, starts, duration, engine):
    b = simulate_batch(
        RunSpec(model, gains, duration=duration, control_period=0.01, switching=COMPLETE), starts, engine=engine
    )
    names = b.outcome_names()
    for i, s in enumerate(starts):
        r = simulate(RunSpec(model, gains, duration=duration, control_period=0.01, switching=COMPLETE), s)
        assert r.outcome == names[i], (i, s)
        assert r.event_counts.get("manoeuvre", 0) == b.manoeuvres[i]
        assert r.event_counts.get("reversal", 0) == b.reversals[i]
        assert r.event_counts.get("y_axis_crossing", 0) == b.crossings[i]
        assert math.hypot(r.final_pose[0] - b.final_pose[i, 0], r.final_pose[1] - b.final_pose[i, 1]) < 1e-9
        assert abs(r.final_pose[2] - b.final_pose[i, 2]) < 1e-9
        assert abs(r.time - b.time[i]) < 1e-9
        path = float(np.sum(np.abs(r.u1[:-1])) * 0.01)
        assert b.path_length[i] == pytest.approx(path, rel=1e-9, abs=1e-12)
    return b


# the NumPy engine (slow on few robots: a NumPy call per sample) over a shorter horizon, in which the
# stalls and manoeuvres happen already
@pytest.mark.parametrize("engine, duration", [("c", 300.0), ("numpy", 40.0)])
def test_engines_match_the_single_run_car(engine, duration):
    if engine == "c" and not kernel_available()[0]:
        pytest.skip("no C compiler here")
    S = np.vstack([_starts(14, 11), [[0.0, 0.0, 2.0], [0.003, -0.002, -1.0], [-4.0, 3.0, 5 * math.pi / 6]]])
    b = _twin(CAR, G, S, duration, engine)
    if duration >= 300.0:
        assert (b.outcome_names() == "converged").all()
    assert b.manoeuvres.max() >= 1  # the sample has stalls


@pytest.mark.parametrize("engine, duration", [("c", 300.0), ("numpy", 60.0)])
def test_engines_match_the_single_run_unicycle(engine, duration):
    if engine == "c" and not kernel_available()[0]:
        pytest.skip("no C compiler here")
    # Fig. 2.4 gains: these starts slide along the y-axis with the paper's law
    S = np.array([[0.548, 1.909, 0.65], [-0.921, -1.76, 0.077], [0.174, -0.614, -0.95], [1.0, 1.0, 0.0]])
    b = _twin(Unicycle(), PGROriginGains(2, 0.1, 0.1, 0.1), S, duration, engine)
    if duration >= 300.0:
        assert (b.outcome_names() == "converged").all()
    assert b.manoeuvres[:3].min() >= 1


# -- what the paper's strategies cannot do ----------------------------------------------------------


def test_car_at_the_goal_position_with_the_wrong_heading_arrives():
    start = (0.0, 0.0, 2.0)
    paper = simulate(RunSpec(CAR, G, duration=100, control_period=0.01, switching=SwitchingConfig("lambda2")), start)
    assert paper.outcome == "timeout"  # u1 = 0 for any gains
    r = simulate(RunSpec(CAR, G, duration=300, control_period=0.01, switching=COMPLETE), start)
    assert r.outcome == "converged"
    assert math.hypot(*r.final_pose[:2]) <= 0.01 and abs(math.remainder(r.final_pose[2], 2 * math.pi)) <= 0.05
    ev = [e.to_dict() for e in r.events if e.type == "manoeuvre"]
    assert len(ev) == 1 and ev[0]["staging"] in ([-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]) and ev[0]["length_m"] > 0


def test_starts_the_paper_loses_are_reached():
    S = _starts(300, 21)
    spec = RunSpec(CAR, G, 300.0, 0.01, switching=SwitchingConfig("lambda2"))
    paper = simulate_batch(spec, S)
    done = simulate_batch(spec.replace(switching=COMPLETE), S)
    assert paper.fraction("converged") < 0.8
    assert done.fraction("converged") == 1.0
    ok = done.outcome_names() == "converged"
    assert np.all(np.hypot(done.final_pose[ok, 0], done.final_pose[ok, 1]) <= 0.01)
    assert np.all(np.abs(np.remainder(done.final_pose[ok, 2] + np.pi, 2 * np.pi) - np.pi) <= 0.05)
    assert np.all(done.peak_steer <= CAR.max_steer + 1e-12)


@given(st.floats(-1e3, 1e3), st.floats(-1e3, 1e3), st.floats(-10.0, 10.0), st.floats(0.0, 1e3, allow_subnormal=False))
def test_regulator_complete_commands_are_finite(x, y, th, t):
    reg = Regulator(CAR, G, switching=COMPLETE)
    for k in range(3):
        cmd = reg.step(t + k, (x, y, th))
        assert math.isfinite(cmd.u1) and math.isfinite(cmd.u2) and abs(cmd.u2) <= CAR.max_steer + 1e-15


def test_max_manoeuvres_zero_stops_at_the_first_stall():
    r = simulate(
        RunSpec(CAR, G, duration=50, control_period=0.01, switching=SwitchingConfig("complete", max_manoeuvres=0)),
        (0.0, 0.0, 2.0),
    )
    assert r.outcome == "stopped" and "manoeuvres" in r.message


# -- configuration ----------------------------------------------------------------------------------

_BASE = {
    "robot": {"model": "car", "wheelbase": 0.256, "max_steer": math.pi / 6},
    "controller": {"law": "pgr-origin", "n": 2, "lambda": 0.5, "lambda1": 0.1, "lambda2": 0.1},
    "run": {"start": [1.0, 1.0, 0.0], "duration": 10.0, "control_period": 0.01},
}


def _scenario(sw):
    return parse_scenario({**_BASE, "switching": sw}, "s.toml")


def test_scenario_keys_of_the_complete_strategy():
    s = _scenario({"strategy": "complete", "staging_distance": 2.0, "manoeuvre_speed": 0.1, "max_crossings": 6})
    assert s.switching.staging_distance == 2.0 and s.switching.max_crossings == 6
    with pytest.raises(PgrError, match="restart_speed: only for strategy"):
        _scenario({"strategy": "complete", "restart_speed": 0.02})
    with pytest.raises(PgrError, match="staging_distance: only for strategy = 'complete'"):
        _scenario({"strategy": "lambda2", "staging_distance": 2.0})
    with pytest.raises(PgrError, match="complete"):
        _scenario({"strategy": "completely"})
    with pytest.raises(PgrError, match="staging_distance"):
        _scenario({"strategy": "complete", "staging_distance": -1.0})


def test_pgr_compare_writes_the_contract(tmp_path):
    import json

    from pgr.app.cli import main

    text = (
        '[robot]\nmodel = "car"\nwheelbase = 0.256\nmax_steer = 0.5235987755982988\n'
        '[controller]\nlaw = "pgr-origin"\nn = 2\nlambda = 0.5\nlambda1 = 0.1\nlambda2 = 0.1\n'
        "[run]\nstart = [1.0, 1.0, 0.0]\nduration = 20.0\ncontrol_period = 0.02\n"
        '[switching]\nstrategy = "lambda2"\n'
        "[atlas]\nx = [-3.0, 3.0, 3]\ny = [-3.0, 3.0, 3]\ntheta = [-1.0, 1.0, 2]\n"
    )
    sc = tmp_path / "c.toml"
    sc.write_text(text)
    assert main(["compare", str(sc), "--out", str(tmp_path / "o")]) == 0
    d = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert set(d["controllers"]) == {"pgr-paper", "pgr-complete", "polar", "graceful", "reeds-shepp-pursuit"}
    for m in d["controllers"].values():
        for k in (
            "success_fraction",
            "median_time_s",
            "p95_time_s",
            "median_path_ratio",
            "p95_path_ratio",
            "median_reversals",
            "max_steer_rad",
            "median_final_position_error_m",
            "median_final_heading_error_rad",
        ):
            assert k in m
        assert 0.0 <= m["success_fraction"] <= 1.0 and m["max_steer_rad"] <= math.pi / 6 + 1e-12
    assert (tmp_path / "o" / "compare-success.png").stat().st_size > 10_000
    assert main(["compare", str(sc), "--out", str(tmp_path / "p"), "--controllers", "pgr-paper,nope"]) == 2
