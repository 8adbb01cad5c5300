"""The Regulator: the hybrid controller for real robot loops, and the one every simulator runs."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import pgr
from pgr import PGROrigin, PGROriginGains, Regulator, SwitchingConfig, Termination, Unicycle, simulate
from pgr.app.config.scenario import builtin_scenario_path, load_scenario
from pgr.library.errors import ParameterError, PgrError
from pgr.library.geometry.pose import from_frame, to_frame, wrap
from pgr.library.simulation.settings import RunSpec
from support import CAR

G = PGROriginGains(2, 0.5, 0.1, 0.1)
FIG55 = (-4.0, 3.0, 5 * math.pi / 6)


def drive(reg: Regulator, model, start, h=0.01, steps=40_000):
    """A plain robot loop: the pose goes in, the command moves the robot over one period."""
    x, y, th = start
    cmds = []
    for k in range(steps):
        cmd = reg.step(k * h, (x, y, th))
        cmds.append(cmd)
        if cmd.status != "driving":
            break
        x, y, th = model.step(x, y, th, cmd.u1, cmd.u2, h)
    return cmds, (x, y, th)


def test_the_contract_of_the_issue():
    reg = pgr.load_scenario("fig5-5-switching.toml").regulator(goal=(1.0, 2.0, 0.5))
    cmd = reg.step(0.0, (1.0 - 4.0, 2.0 + 3.0, 2.0))
    assert isinstance(cmd.u1, float) and isinstance(cmd.u2, float)
    assert abs(cmd.u2) <= math.pi / 6 + 1e-15
    assert cmd.status == "driving" and cmd.events == ()
    reg.reset(goal=(0.0, 0.0, 0.0))
    assert reg.goal == (0.0, 0.0, 0.0) and reg.gains == reg.initial_gains


def test_a_goal_pose_is_the_origin_run_in_the_goal_frame():
    goal = (1.5, -2.0, 0.7)
    start_local = FIG55
    start = from_frame(start_local, goal)
    sw = SwitchingConfig("lambda2", 0.03)
    cmds, end = drive(Regulator(CAR, G, switching=sw, goal=goal, timeout=300.0), CAR, start)
    ref = simulate(RunSpec(CAR, G, duration=300.0, control_period=0.01, switching=sw), start_local)
    assert cmds[-1].status == ref.outcome == "converged"
    assert [e.type for c in cmds for e in c.events] == [e.type for e in ref.events]
    local = to_frame(end, goal)
    assert math.hypot(local[0] - ref.final_pose[0], local[1] - ref.final_pose[1]) < 1e-6
    assert len(cmds) == len(ref.t)


def test_the_steering_command_is_saturated_and_the_raw_one_kept():
    reg = Regulator(CAR, G)
    cmd = reg.step(0.0, FIG55)
    assert abs(cmd.u2_command) > math.pi / 6  # the law asks for more than the limit ...
    assert abs(cmd.u2) == pytest.approx(math.pi / 6)  # ... the robot is told the limit
    assert cmd.turn_rate == pytest.approx(cmd.u1 * math.tan(cmd.u2) / 0.256)


def test_statuses_and_the_latched_stop():
    reg = Regulator(CAR, G, timeout=300.0)
    cmds, _ = drive(reg, CAR, FIG55)
    last = cmds[-1]
    assert last.status == "stopped" and reg.status == "stopped" and "singular point" in last.message
    kinds = [e.type for e in last.events]
    assert kinds == ["singular_stop"]
    assert last.u1 == 0.0 and last.u2 == 0.0
    again = reg.step(100.0, (0.0, 0.0, 0.0))  # latched until a reset
    assert again.status == "stopped" and again.u1 == 0.0 and again.events == () and again.t == 100.0
    assert last.events[0].data["gains"] == G.to_dict()

    reg = Regulator(Unicycle(), PGROriginGains(2, 0.1, 0.1, 0.1), timeout=1.0)
    cmds, _ = drive(reg, Unicycle(), (-0.7, 0.3, math.pi))
    assert cmds[-1].status == "timeout" and cmds[-1].t == pytest.approx(1.0)

    reg = Regulator(Unicycle(), G)
    assert reg.step(3.0, (0.001, 0.0, 0.01)).status == "converged"


def test_switch_events_carry_the_restart_and_the_prediction():
    sc = load_scenario(builtin_scenario_path("fig6-condition3"))
    reg = Regulator(sc.model, sc.gains, switching=SwitchingConfig("extended", 0.02), termination=sc.termination)
    cmds, _ = drive(reg, sc.model, sc.start)
    switches = [e for c in cmds for e in c.events if e.type == "gain_switch"]
    assert switches, "condition 3 stops and is restarted"
    sw = switches[0].to_dict()
    assert {"lambda1", "lambda2", "u1_restart", "strategy", "reason", "prediction", "t", "pose"} <= set(sw)
    assert abs(sw["u1_restart"]) == pytest.approx(0.02)
    assert reg.switches == len(switches)
    reg.reset()
    assert reg.switches == 0 and reg.gains == sc.gains


def test_wrapped_headings_give_the_same_commands_as_continuous_ones():
    reg_a, reg_b = Regulator(CAR, G), Regulator(CAR, G)
    x, y, th = (-1.0, 1.5, 3.0)
    for k in range(3000):  # the car turns through +-pi several times
        a = reg_a.step(k * 0.01, (x, y, th))
        b = reg_b.step(k * 0.01, (x, y, wrap(th)))
        assert a.u1 == pytest.approx(b.u1, abs=1e-12) and a.u2 == pytest.approx(b.u2, abs=1e-9)
        if a.status != "driving":
            break
        x, y, th = CAR.step(x, y, th, a.u1, a.u2, 0.01)


def test_the_first_heading_is_taken_into_the_goal_frame():
    reg = Regulator(Unicycle(), G)
    cmd = reg.step(0.0, (0.002, 0.0, 2 * math.pi + 0.01))  # at the goal, one turn around
    assert cmd.status == "converged"
    a = Regulator(Unicycle(), G).step(0.0, (1.0, 1.0, 0.3 + 4 * math.pi))
    b = Regulator(Unicycle(), G).step(0.0, (1.0, 1.0, 0.3))
    assert a.u1 == pytest.approx(b.u1) and a.u2 == pytest.approx(b.u2)


finite = st.floats(-1e9, 1e9, allow_nan=False)
special = st.sampled_from([0.0, -0.0, 1e-300, -1e-300, 1e300, -1e300])


@given(
    st.one_of(finite, special),
    st.one_of(finite, special),
    st.floats(-1e6, 1e6),
    st.sampled_from(["car", "unicycle"]),
    st.floats(-10, 10),
    st.floats(-10, 10),
    st.floats(-math.pi, math.pi),
)
def test_never_nan_or_inf_and_always_within_the_limit(x, y, th, model, gx, gy, gth):
    m = CAR if model == "car" else Unicycle()
    reg = Regulator(m, G, switching=SwitchingConfig("lambda2", 0.02), goal=(gx, gy, gth))
    for t, pose in ((0.0, (x, y, th)), (0.01, (x * 0.5, y, th + 0.1))):
        cmd = reg.step(t, pose)
        vals = (cmd.u1, cmd.u2, cmd.u2_command, cmd.turn_rate, *cmd.local_pose)  # V may overflow beyond 1e154 m
        assert all(math.isfinite(v) for v in vals), (pose, cmd)
        if model == "car":
            assert abs(cmd.u2) <= math.pi / 6 + 1e-15


@pytest.mark.parametrize(
    "pose, t",
    [
        ((math.nan, 0.0, 0.0), 0.0),
        ((0.0, math.inf, 0.0), 0.0),
        ((1.0, 2.0), 0.0),
        ("abc", 0.0),
        ((1.0, 2.0, 3.0), math.nan),
    ],
)
def test_bad_poses_are_clear_errors(pose, t):
    with pytest.raises(ParameterError):
        Regulator(CAR, G).step(t, pose)


def test_bad_construction_is_a_clear_error():
    with pytest.raises(ParameterError, match="goal"):
        Regulator(CAR, G, goal=(0.0, math.nan, 0.0))
    with pytest.raises(ParameterError, match="timeout"):
        Regulator(CAR, G, timeout=-1.0)
    with pytest.raises(PgrError, match="not PGR-O"):
        pgr.load_scenario(builtin_scenario_path("table3-2-pgra-ccw")).regulator()
    with pytest.raises(PgrError, match="not a file and not a shipped scenario"):
        pgr.load_scenario("no-such-scenario.toml")


def test_import_pgr_loads_only_numpy():
    import subprocess
    import sys

    heavy = "{'scipy', 'matplotlib', 'dask', 'rosbags', 'threadpoolctl'}"
    code = f"import sys, pgr; print(sorted({{m.split('.')[0] for m in sys.modules}} & {heavy}))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_termination_capture_radius_counts_a_stall_as_arrival():
    term = Termination(capture_radius=0.05)
    reg = Regulator(CAR, G, termination=term)
    # 3 cm from the goal, heading off by 0.3 rad: the car's u1 ~ lambda1 x is below the stop speed
    cmd = reg.step(0.0, (0.003, 0.001, 0.3))
    assert cmd.status == "converged" and cmd.events[0].data.get("stalled") is True and "capture radius" in cmd.message
    # without a capture radius the same pose is neither converged (heading) nor a stop (inside the tolerance)
    assert Regulator(CAR, G).step(0.0, (0.003, 0.001, 0.3)).status == "driving"


@pytest.mark.parametrize(
    "pose",
    [(1 + 2j, 0.0, 0.0), np.zeros((3, 1)), np.zeros((3, 2)), (True, 0.0, 0.0), ("1", 0.0, 0.0), None, 3.0],
    ids=["complex", "shape-3x1", "shape-3x2", "bool", "string", "none", "scalar"],
)
def test_odd_poses_are_clear_errors(pose):
    with pytest.raises(ParameterError, match="pose"):
        Regulator(CAR, G).step(0.0, pose)


def test_numpy_poses_and_times_are_accepted():
    a = Regulator(CAR, G).step(np.float64(0.0), np.array([-1.0, 1.0, 0.3]))
    b = Regulator(CAR, G).step(0, (-1, 1, 0.3))
    assert a.u1 == b.u1 and a.u2 == b.u2
    assert Regulator(CAR, G, timeout=np.int64(3)).timeout == 3.0


def test_time_must_be_finite_and_must_not_run_backwards():
    reg = Regulator(CAR, G)
    with pytest.raises(ParameterError, match=r"^t = nan"):
        reg.step(math.nan, (1.0, 1.0, 0.0))
    reg.step(5.0, (1.0, 1.0, 0.0))
    with pytest.raises(ParameterError, match="previous step"):
        reg.step(4.0, (1.0, 1.0, 0.0))
    reg.reset()
    reg.step(0.0, (1.0, 1.0, 0.0))  # a reset restarts the clock
    with pytest.raises(ParameterError, match="t0"):
        reg.reset(t0="a")


def test_a_pose_too_far_from_the_goal_is_an_error_not_nan():
    with pytest.raises(ParameterError, match="finite distance from the goal"):
        Regulator(CAR, G, goal=(1e308, 0.0, 0.0)).step(0.0, (-1e308, 0.0, 0.0))


def test_wrong_objects_are_clear_errors():
    with pytest.raises(PgrError, match="switching"):
        Regulator(CAR, G, switching="lambda2")
    with pytest.raises(PgrError, match="termination"):
        Regulator(CAR, G, termination={})
    with pytest.raises(PgrError, match="law"):
        Regulator(CAR, law=PGROrigin(Unicycle(), G))
    with pytest.raises(PgrError, match="differ"):
        Regulator(CAR, PGROriginGains(2, 1, 1, 1), law=PGROrigin(CAR, G))
    with pytest.raises(PgrError, match="scenario"):
        pgr.load_scenario(42)
    with pytest.raises(ParameterError, match="heading"):
        Regulator(CAR, G, heading="wrapped")


def test_a_restart_slower_than_the_stop_speed_is_refused():
    """It would stop again at once and spend every switch at the same pose."""
    with pytest.raises(ParameterError, match="restart_speed > stop_speed"):
        Regulator(CAR, G, switching=SwitchingConfig("lambda2", 5e-4))
    Regulator(CAR, G, switching=SwitchingConfig("none", 5e-4))  # no switching: no restart


def test_continuous_headings_keep_real_turns_of_more_than_pi():
    """With lambda h = 1.5 the heading moves more than pi in one period: a simulator's heading is
    continuous, so that is a turn, not a wrap (the single run and the batch engine agree)."""
    import numpy as np

    from pgr.library.simulation.batch import simulate_batch

    u, g = Unicycle(), PGROriginGains(2, 15, 0.1, 0.1)
    for start in ((1.0, 0.01, 2.6), (-1.0, 0.5, -2.9)):
        r = simulate(RunSpec(u, g, duration=100.0, control_period=0.1), start)
        b = simulate_batch(RunSpec(u, g, duration=100.0, control_period=0.1), np.array([start]), engine="numpy")
        assert r.outcome == "converged" and b.outcome_names()[0] == "converged" and r.time == b.time[0]


def test_a_start_heading_beyond_pi_is_taken_into_the_goal_frame_by_every_engine():
    import numpy as np

    from pgr.library.simulation.batch import simulate_batch

    u, g = Unicycle(), PGROriginGains(2, 0.5, 0.1, 0.1)
    r = simulate(RunSpec(u, g, duration=100.0, control_period=0.05), (1.0, 1.0, 4.0))
    r2 = simulate(RunSpec(u, g, duration=100.0, control_period=0.05), (1.0, 1.0, 4.0 - 2 * math.pi))
    b = simulate_batch(RunSpec(u, g, duration=100.0, control_period=0.05), np.array([[1.0, 1.0, 4.0]]))
    assert r.time == r2.time == b.time[0]
    assert r.final_pose[2] == pytest.approx(r2.final_pose[2] + 2 * math.pi)
    assert b.final_pose[0, 2] == pytest.approx(r.final_pose[2])
