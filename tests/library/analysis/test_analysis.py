import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from pgr import PGROrigin, PGROriginGains, simulate
from pgr.library.analysis import (
    analyze_restart,
    circle_singular_points,
    classify_pose,
    f_theta,
    f_theta_landmarks,
    min_turning_radius,
    position_on_circle,
    region_of_centre,
    singular_surfaces,
    speed_on_circle,
    turning_circles,
)
from pgr.library.simulation.settings import RunSpec
from support import CAR

R = min_turning_radius(CAR)
G = PGROriginGains(2, 0.5, 0.1, 0.1)


def u1(x, y, th, g):
    return -(g.lambda1 * x * math.cos(th) + g.lambda2 * y * math.sin(th))


@given(st.floats(-5, 5), st.floats(-5, 5), st.floats(0.01, 2), st.floats(0.01, 2))
def test_singular_surfaces_are_where_u1_vanishes(x, y, l1, l2):
    if math.hypot(x, y) < 1e-6:
        return
    g = PGROriginGains(2, 0.5, l1, l2)
    s1, s2 = singular_surfaces(x, y, g)
    assert abs(u1(x, y, s1, g)) < 1e-12 * (1 + abs(x) + abs(y))
    assert abs(u1(x, y, s2, g)) < 1e-12 * (1 + abs(x) + abs(y))
    assert math.isclose(abs(math.remainder(s1 - s2, 2 * math.pi)), math.pi, abs_tol=1e-12)


def test_surface_names_follow_the_text():
    # Fig. 5.5: P1 is on S1; condition 4's second stop (after crossing the y-axis) is on S2
    assert classify_pose(-3.8443, 2.3832, singular_surfaces(-3.8443, 2.3832, G)[0], G) == "S1"
    g4 = PGROriginGains(2, 0.5, 0.1, 0.0334)
    s1, s2 = singular_surfaces(0.1474, -1.5042, g4)
    assert abs(s2 - 0.26) < 0.05 and abs(s1 - 0.26) > 2


def test_classify_d1_d2():
    assert classify_pose(-1.0, 0.0, 0.0, G) == "D1"  # x < 0, facing the goal: forward
    assert classify_pose(-1.0, 0.0, math.pi, G) == "outside D1"
    assert classify_pose(1.0, 0.0, 0.0, G) == "D2"  # x > 0, backs up to the goal
    assert classify_pose(1.0, 0.0, math.pi, G) == "outside D2"
    assert classify_pose(0.0, 0.0, 1.0, G) == "origin"


def test_turning_circles_and_radius():
    assert R * 1000 == pytest.approx(443.4, abs=0.05)
    (xl, yl), (xr, yr) = turning_circles(1.0, 2.0, 0.3, R)
    assert (xl, yl) == pytest.approx((1 - R * math.sin(0.3), 2 + R * math.cos(0.3)))
    assert (xr, yr) == pytest.approx((1 + R * math.sin(0.3), 2 - R * math.cos(0.3)))
    # the robot is on both circles, and moving along them keeps it there
    for c, side, steer in (((xl, yl), "left", math.pi / 6), ((xr, yr), "right", -math.pi / 6)):
        px, py = position_on_circle(0.3, c, R, side)
        assert (px, py) == pytest.approx((1.0, 2.0))
        x, y, th = CAR.step(1.0, 2.0, 0.3, 0.2, steer, 1.7)
        assert math.hypot(x - c[0], y - c[1]) == pytest.approx(R)


@pytest.mark.parametrize(
    "centre, label",
    [
        ((-1.0, -1.0), "I3"),
        ((-0.2, -1.0), "II3"),
        ((-1.0, -0.2), "III3"),
        ((-0.2, -0.2), "IV3"),
        ((1.0, 1.0), "I1"),
        ((-0.2, 1.0), "II2"),
        ((1.0, -0.2), "III4"),
        ((0.2, 0.2), "IV1"),
    ],
)
def test_regions(centre, label):
    assert region_of_centre(*centre, R) == label


@given(
    st.floats(-3, 3),
    st.floats(-3, 3),
    st.floats(0.02, 1.0),
    st.floats(0.02, 1.0),
    st.sampled_from(["right", "left"]),
)
def test_circle_roots_are_exact_and_complete(xc, yc, l1, l2, side):
    g = PGROriginGains(2, 0.5, l1, l2)
    roots = circle_singular_points((xc, yc), R, g, side)
    for r in roots:
        assert abs(float(speed_on_circle(r, (xc, yc), R, g, side))) < 1e-9
    # every sign change on a fine grid is one of the roots
    th = np.linspace(-math.pi, math.pi, 20001)
    u = speed_on_circle(th, (xc, yc), R, g, side)
    changes = th[:-1][np.sign(u[:-1]) * np.sign(u[1:]) < 0]
    for c in changes:
        assert min(abs(math.remainder(c - r, 2 * math.pi)) for r in roots) < 1e-3


@given(st.floats(-3, 3), st.floats(-3, 3), st.floats(-3.1, 3.1))
def test_speed_on_circle_is_the_law_on_the_circle_and_f_is_its_scaled_form(xc, yc, th):
    g = PGROriginGains(2, 0.5, 0.1, 0.5)
    px, py = position_on_circle(th, (xc, yc), R, "right")
    u = float(speed_on_circle(th, (xc, yc), R, g, "right"))
    assert u == pytest.approx(PGROrigin(CAR, g).command(float(px), float(py), th)[0], abs=1e-12)
    if abs(math.sin(th) * math.cos(th)) > 1e-3:
        assert float(f_theta(th, (xc, yc), R, g)) == pytest.approx(
            -u / (math.sin(th) * math.cos(th)), rel=1e-9, abs=1e-9
        )


def test_region_i3_has_one_root_in_each_half():
    # Section 6.1.3: x_r < -R, y_r < -R -> e > 0, f < 0, one root in (-pi, 0) and one in (0, pi)
    g = PGROriginGains(2, 0.5, 0.1, 0.3)
    c = (-2 * R, -2 * R)
    roots = circle_singular_points(c, R, g)
    lm = f_theta_landmarks(c, R, g)
    assert lm["e"] > 0 and lm["f"] < 0
    assert sum(r < 0 for r in roots) == 1 and sum(r > 0 for r in roots) == 1


def test_condition_3_paper_gains_second_stop_and_extended_fix():
    """Figs. 6.21-6.23: lambda1 = 0.1, lambda2' = 0.5346: extra roots in (0, pi), a second stop;
    lambda1' = 0.2: they vanish (f < 0) and the robot converges. Prediction and simulation agree."""
    p = (-1.6012, -0.0885, 1.69)
    for lambda1, expected, roots_pos, sim_outcome in (
        (0.1, "second_stop", 3, "stopped"),
        (0.2, "converges", 1, "converged"),
    ):
        g = PGROriginGains(2, 0.5, lambda1, 0.5346)
        a = analyze_restart(p, g, CAR, 0.02)
        assert a.region == "III3"
        assert a.prediction == expected
        assert len(a.roots_positive) == roots_pos
        assert (a.landmarks["f"] > 0) == (expected == "second_stop")
        r = simulate(RunSpec(CAR, g, duration=200, control_period=0.01), p)
        assert r.outcome == sim_outcome


def test_restart_prediction_uses_the_stop_threshold():
    # a near-double root: u1 dips below the stop speed without vanishing; the simulator stops there
    p = (-1.5753, -0.0812, 1.71)
    g = PGROriginGains(2, 0.5, 0.165, 0.6972)
    a = analyze_restart(p, g, CAR, 0.02)
    r = simulate(RunSpec(CAR, g, duration=200, control_period=0.01), p)
    assert a.prediction == "second_stop" and r.outcome == "stopped"
    assert "near-double root" in a.reason
