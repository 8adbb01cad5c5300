import math

import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st

from pgr import PGROrigin, PGROriginGains, Termination, Unicycle, simulate
from pgr.app.config.scenario import builtin_scenario_path, load_scenario, run_scenario
from pgr.library.errors import ParameterError
from pgr.library.geometry.pose import wrap as wrap_angle
from pgr.library.simulation.reference import reference_simulate
from pgr.library.simulation.settings import RunSpec
from support import CAR

FIG24 = PGROriginGains(2, 0.1, 0.1, 0.1)


def test_fig_2_4_backs_up_turns_near_x_minus_half_then_converges():
    r = run_scenario(load_scenario(builtin_scenario_path("fig2-4")))
    assert r.u1[0] < 0  # backs up first
    rev = r.events_of("reversal")
    assert len(rev) == 1
    assert abs(rev[0].pose[0] - (-0.5)) < 0.05
    assert r.outcome == "converged"
    assert math.hypot(*r.final_pose[:2]) <= 0.01
    assert np.all(r.u1[r.t > rev[0].t + 0.5][:-1] > 0)  # forward after the turn
    assert r.u1[-1] == 0.0 and r.u2[-1] == 0.0  # and at the goal the robot is told to stand


def test_fig_5_5_stops_on_s1_within_50_mm_of_the_paper():
    sc = load_scenario(builtin_scenario_path("fig5-5"))
    r = run_scenario(sc)
    assert r.outcome == "stopped"
    (stop,) = r.events_of("singular_stop")
    x, y, th = stop.pose
    assert math.hypot(x + 3.8345, y - 2.3999) < 0.05
    # on S1 (5-1): lambda1 x cos + lambda2 y sin ~ 0, i.e. u1 below the stop speed
    assert abs(sc.gains.lambda1 * x * math.cos(th) + sc.gains.lambda2 * y * math.sin(th)) < 1e-3
    assert x < 0  # S1 is the surface on the x < 0 side (D1)


def test_fig_2_2_states_all_converge():
    for i in range(1, 7):
        r = run_scenario(load_scenario(builtin_scenario_path(f"fig2-2-state{i}")))
        assert r.outcome == "converged", i


@pytest.mark.parametrize("name", ["fig2-4", "fig5-5"])
def test_simulator_matches_solve_ivp_reference(name):
    sc = load_scenario(builtin_scenario_path(name))
    dur = 10.0
    r = simulate(
        RunSpec(
            sc.model,
            sc.controller().gains,
            duration=dur,
            control_period=sc.control_period,
            termination=sc.termination,
            law=sc.controller(),
        ),
        sc.start,
    )
    ref = reference_simulate(sc.model, sc.controller(), sc.start, duration=r.time, control_period=sc.control_period)
    assert np.allclose(np.column_stack([r.x, r.y, r.theta]), ref[: len(r.x)], atol=1e-9)


def test_result_depends_on_control_period_not_on_integration():
    # the same run with a halved period differs (sampling), but by a small amount
    law = PGROrigin(Unicycle(), FIG24)
    a = simulate(RunSpec(Unicycle(), law.gains, duration=20, control_period=0.02), (-0.7, 0.3, math.pi))
    b = simulate(RunSpec(Unicycle(), law.gains, duration=20, control_period=0.01), (-0.7, 0.3, math.pi))
    da = np.hypot(a.x[-1] - b.x[-1], a.y[-1] - b.y[-1])
    assert 0 < da < 1e-3


def lyapunov_excess(r, h):
    """Largest one-step rise of V beyond the bound 0.1 h^3 (1 + V0), off the y-axis crossings.

    The bound is the local discretisation error of a 10 ms zero-order hold with a 30x margin over
    the largest rise measured on 900 random runs (0.0034 h^3 (1 + V0)); the steps that cross x = 0,
    where theta_r jumps by pi, are excluded (V is a Lyapunov function on each side of the axis).
    """
    dv = np.diff(r.lyapunov)
    ok = (r.x[:-1] * r.x[1:]) > 0
    if not ok.any():
        return -np.inf
    return float(dv[ok].max() - 0.1 * h**3 * (1.0 + r.lyapunov[0]))


@given(
    st.floats(-2, 2),
    st.floats(-2, 2),
    st.floats(-math.pi, math.pi),
    st.sampled_from([(2, 0.1, 0.1, 0.1), (2, 4, 2, 1), (3, 1, 0.5, 2)]),
)
def test_lyapunov_does_not_increase_beyond_discretisation_error(x, y, th, gains):
    """(2-11) along two-wheeled runs: dV/dt = -lambda e^2 - u1^2 <= 0."""
    g = PGROriginGains(*gains)
    r = simulate(RunSpec(Unicycle(), g, duration=8.0, control_period=0.01), (x, y, th))
    assert lyapunov_excess(r, 0.01) <= 0.0


def test_a_sign_error_in_the_law_would_break_the_lyapunov_test():
    """The Lyapunov check can fail: flipping the sign of u1 makes V grow at first order in h."""

    class Flipped(PGROrigin):
        def evaluate(self, x, y, theta):
            u1, u2, rho, v = super().evaluate(x, y, theta)
            return -u1, u2, rho, v

    law = Flipped(Unicycle(), FIG24)
    r = simulate(RunSpec(Unicycle(), law.gains, duration=5.0, control_period=0.01, law=law), (-1.0, 0.5, 0.3))
    assert lyapunov_excess(r, 0.01) > 1e-5


def test_events_and_outcomes():
    u = Unicycle()
    r = simulate(RunSpec(u, FIG24, duration=1.0, control_period=0.01), (-0.7, 0.3, math.pi))
    assert r.outcome == "timeout" and r.events[-1].type == "timeout"
    assert r.time == pytest.approx(1.0)
    r = simulate(RunSpec(u, FIG24, duration=1.0, control_period=0.01), (0.001, 0.0, 0.01))
    assert r.outcome == "converged" and r.time == 0.0


def test_y_axis_oscillation_is_reported_not_hidden():
    u = Unicycle()
    r = simulate(RunSpec(u, PGROriginGains(2, 4, 2, 1), duration=5.0, control_period=0.01), (0.0, 1.0, 0.0))
    assert r.outcome == "timeout"
    assert r.event_counts["y_axis_crossing"] > 20
    assert len(r.events_of("y_axis_crossing")) <= 100  # capped list, full count kept


def test_slow_final_approach_is_not_a_singular_stop():
    # lambda1 = 0.1: at 1 cm from the goal u1 ~ 1 mm/s, the stop speed; the singular index tells
    u = Unicycle()
    r = simulate(RunSpec(u, FIG24, duration=300, control_period=0.01), (0.05, 0.25, 2.81))
    assert r.outcome == "converged"


def test_saturated_car_stall_is_a_singular_stop_with_its_pose():
    car = CAR
    r = simulate(RunSpec(car, FIG24, duration=60, control_period=0.01), (-4.0, 3.0, 5 * math.pi / 6))
    assert r.outcome == "stopped"
    ev = r.events[-1]
    assert ev.type == "singular_stop" and ev.pose == r.final_pose
    assert np.all(np.abs(r.u2) <= math.pi / 6 + 1e-15)


def test_deterministic():
    sc = load_scenario(builtin_scenario_path("fig5-5"))
    a, b = run_scenario(sc), run_scenario(sc)
    assert np.array_equal(a.x, b.x) and np.array_equal(a.u2, b.u2)


@pytest.mark.parametrize("start", [(0, 0), (0, 0, float("nan")), (1, 2, float("inf")), "abc", None])
def test_bad_start_is_rejected(start):
    u = Unicycle()
    with pytest.raises(ParameterError):
        simulate(RunSpec(u, FIG24, duration=1, control_period=0.01), start)


def test_bad_periods_are_rejected():
    u = Unicycle()
    law = PGROrigin(u, FIG24)
    with pytest.raises(ParameterError):
        simulate(RunSpec(u, law.gains, duration=1, control_period=0), (1, 1, 0))
    with pytest.raises(ParameterError):
        simulate(RunSpec(u, law.gains, duration=1, control_period=2), (1, 1, 0))
    with pytest.raises(ParameterError):
        Termination(stop_ratio=1.5)


def test_wrap_angle():
    assert wrap_angle(math.pi) == pytest.approx(math.pi)
    assert wrap_angle(-math.pi) == pytest.approx(math.pi)
    assert wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    assert wrap_angle(2 * math.pi + 0.1) == pytest.approx(0.1)


_EDGES = [math.pi, -math.pi, 2 * math.pi, -2 * math.pi, 3 * math.pi, -3 * math.pi, np.nextafter(math.pi, 4.0), -0.0]


@example([-2 * math.pi, 1.0])  # fmod's -0.0
@example([3 * math.pi, -math.pi, -3 * math.pi + 1e-9])
@given(
    st.lists(
        st.one_of(st.floats(-12.0, 12.0), st.sampled_from(_EDGES), st.sampled_from([-1e300, 1e300, 50.0, -50.0])),
        min_size=1,
        max_size=20,
    )
)
def test_wrap_of_an_array_has_the_bits_of_one_fmod(angles):
    # the array paths (inside, one turn out, any) give the bits of fmod's reduction, element by element
    a = np.array(angles)
    r = np.fmod(a, 2 * math.pi)
    ref = np.where(r > math.pi, r - 2 * math.pi, np.where(r <= -math.pi, r + 2 * math.pi, r))
    out = wrap_angle(a)
    assert np.array_equal(out.view(np.uint64), ref.view(np.uint64))  # the bits: -0.0 is not +0.0
    assert np.all((-math.pi < out) & (out <= math.pi))
    assert out is not a and np.array_equal(a, np.array(angles))  # a copy; the input untouched
    assert [wrap_angle(float(v)) for v in a] == out.tolist()
