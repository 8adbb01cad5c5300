import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from pgr import Car, Unicycle
from pgr.library.errors import ParameterError
from pgr.library.geometry.routes import Arc, Line, Route, s_shaped_passage
from pgr.library.laws.pgr_arc import PassageTracker, arc_frame, to_local
from pgr.library.laws.pgr_straight import PGRSParams, pgr_straight, target_heading, target_heading_slope
from pgr.library.simulation.passage import Disturbance, passage_metrics, simulate_passage
from support import CAR

P = PGRSParams(lambda_=0.5)


def printed_u2(y, phi, p, u1):
    """(2-26), (2-27) as printed."""
    a, W1, W2, lambda_ = p.a, p.W1, p.W2, p.lambda_
    if y > 0:
        return -lambda_ * (phi + math.atan(a * math.sqrt((W1 - y) * y))) - a * (W1 - 2 * y) * math.sqrt(
            (W1 - y) * y
        ) / (2 * y * (1 + a * a * (W1 - y) * y) * (W1 - y)) * u1 * math.sin(phi)
    return -lambda_ * (phi - math.atan(a * math.sqrt(-(W2 + y) * y))) + a * (W2 + 2 * y) * math.sqrt(-(W2 + y) * y) / (
        2 * y * (1 - a * a * (W2 + y) * y) * (W2 + y)
    ) * u1 * math.sin(phi)


def printed_u1(y, phi, p):
    """(2-28) as printed (with c = c_m)."""
    w = p.K_m * math.exp(-p.c_m * y * y)
    z = p.c_m * y * math.sin(phi)
    return -(1 - w) * (1 - math.exp(-z)) / (1 + math.exp(-z)) * p.V_m + w * p.V_m


@given(st.floats(0.01, 2.49).filter(lambda v: True), st.floats(-3, 3), st.booleans())
def test_pgr_s_matches_the_printed_laws(yabs, phi, neg):
    y = -yabs if neg else yabs
    u1, u2 = pgr_straight(y, phi, P)
    assert u1 == pytest.approx(printed_u1(y, phi, P), rel=1e-9, abs=1e-12)
    assert u2 == pytest.approx(printed_u2(y, phi, P, u1), rel=1e-9, abs=1e-12)


@given(st.floats(0.01, 2.49), st.booleans())
def test_slope_matches_finite_differences(yabs, neg):
    y = -yabs if neg else yabs
    h = 1e-7
    num = (target_heading(y + h, P) - target_heading(y - h, P)) / (2 * h)
    assert target_heading_slope(y, P) == pytest.approx(num, rel=1e-5, abs=1e-6)


@given(st.floats(-1e6, 1e6), st.floats(-1e3, 1e3), st.floats(0.05, 5), st.floats(0.05, 5), st.floats(0, 1))
def test_pgr_s_is_finite_everywhere(y, phi, W1, W2, K_m):
    p = PGRSParams(W1=W1, W2=W2, K_m=K_m, epsilon=0.01 * min(W1, W2))
    for yy in (y, 0.0, -0.0, W1, -W2, W1 - 1e-12, -W2 + 1e-12, 1e-300):
        u1, u2 = pgr_straight(yy, phi, p)
        assert math.isfinite(u1) and math.isfinite(u2)


def test_on_the_axis_the_robot_advances_straight():
    u1, u2 = pgr_straight(0.0, 0.0, P)
    assert u1 == pytest.approx(P.V_m) and u2 == pytest.approx(0.0)


@pytest.mark.parametrize("kw", [dict(W1=0), dict(W2=-1), dict(a=0), dict(K_m=1.5), dict(epsilon=2.0), dict(lambda_=0)])
def test_pgr_s_params_are_validated(kw):
    with pytest.raises(ParameterError):
        PGRSParams(**kw)


def test_arc_geometry_follows_3_1_3_2():
    arc = Arc((1.0, 2.0), 4.0, "cw", math.pi / 4, math.pi)
    s = 3.0
    assert arc.point(s) == pytest.approx(
        (1 + 4 * math.cos(-s / 4 + math.pi / 4), 2 + 4 * math.sin(-s / 4 + math.pi / 4))
    )
    x, y = arc.point(s)
    ps, off = arc.project(x, y)
    assert ps == pytest.approx(s) and off == pytest.approx(0.0, abs=1e-12)
    # 1 m outside a cw arc is to the left of travel
    xo, yo = 1 + 5 * math.cos(-s / 4 + math.pi / 4), 2 + 5 * math.sin(-s / 4 + math.pi / 4)
    assert arc.project(xo, yo)[1] == pytest.approx(1.0)


def test_route_pieces_must_join():
    with pytest.raises(ParameterError, match="pieces must join"):
        Route((Line((0, 0), (1, 0)), Line((1.5, 0), (2, 0))))
    Route((Line((0, 0), (1, 0)), Line((1.0005, 0), (2, 0))))  # within the 1 mm tolerance


def test_s_shape_switches_at_the_midpoint_of_the_centres():
    r = s_shaped_passage((0, 4), (0, 12), -math.pi / 2)
    a1, a2 = r.pieces
    assert a1.end == pytest.approx((0.0, 8.0), abs=1e-12) and a2.start == pytest.approx((0.0, 8.0), abs=1e-12)
    assert (a1.direction, a2.direction) == ("ccw", "cw")
    assert math.remainder(a1.tangent(a1.length) - a2.tangent(0.0), 2 * math.pi) == pytest.approx(0.0, abs=1e-12)


@given(st.floats(-8, 8), st.floats(-8, 8), st.floats(-3, 3), st.sampled_from(["ccw", "cw"]))
def test_lookahead_frame_puts_the_robot_on_the_new_x_axis(x, y, phi, direction):
    arc = Arc((0.5, -0.3), 4.0, direction)
    d = math.hypot(x - 0.5, y + 0.3)
    if d < 1e-3:
        return
    f = arc_frame(arc, x, y, lookahead=True)
    # the origin is on the circle
    assert math.hypot(f.ox - 0.5, f.oy + 0.3) == pytest.approx(4.0)
    xl, yl, _ = to_local(f, x, y, phi)
    if d > 4.0:
        assert yl == pytest.approx(0.0, abs=1e-9)  # (3-12)-(3-14): the tangent through the robot
        assert xl == pytest.approx(-math.sqrt(d * d - 16.0), rel=1e-9, abs=1e-9)  # behind, ahead of travel
    else:
        assert xl == pytest.approx(0.0, abs=1e-9)  # PGR-A frame: on the line centre-robot
    # the axis is the tangent in the direction of travel at the origin
    s, _ = arc.project(f.ox, f.oy)
    assert math.remainder(f.mu - arc.tangent(s), 2 * math.pi) == pytest.approx(0.0, abs=1e-9)


def _run(method, direction, start, centre=(0.0, 4.0), duration=30.0, **kw):
    tr = PassageTracker(
        Route((Arc(centre, 4.0, direction, math.pi / 4),)), PGRSParams(lambda_=0.5), method, 0.1, "inside"
    )
    return simulate_passage(Unicycle(), tr, start, duration=duration, control_period=0.01, **kw)


def test_clockwise_is_the_mirror_image_of_counter_clockwise():
    a = _run("lookahead", "ccw", (0.0, -1.0, -0.3), centre=(0.0, 4.0))
    b = _run("lookahead", "cw", (0.0, 1.0, 0.3), centre=(0.0, -4.0))  # mirrored about the x-axis
    assert np.allclose(a.x, b.x, atol=1e-9) and np.allclose(a.y, -b.y, atol=1e-9)
    assert np.allclose(a.u2, -b.u2, atol=1e-9)
    assert np.allclose(a.extra["cross_track"], -b.extra["cross_track"], atol=1e-9)


@pytest.mark.parametrize("direction", ["ccw", "cw"])
def test_section_3_3_5_pgr_a_stays_outside_and_the_lookahead_converges(direction):
    ra = _run("arc", direction, (0.0, -1.0, -math.pi / 4))
    rl = _run("lookahead", direction, (0.0, -1.0, -math.pi / 4))
    ma, ml = passage_metrics(ra), passage_metrics(rl)
    assert ma["outside_fraction"] > 0.9 and ma["outward_mean_m"] > 0.05
    assert ml["cross_track_max_m"] < 0.01 and ml["inside_walls"]


def test_disturbance_is_seeded_and_bounded():
    d = Disturbance((-0.1, 0.1), (-0.25, 0.25), seed=3)
    a = _run("lookahead", "ccw", (0.0, -1.0, 0.0), duration=5.0, disturbance=d)
    b = _run("lookahead", "ccw", (0.0, -1.0, 0.0), duration=5.0, disturbance=d)
    c = _run("lookahead", "ccw", (0.0, -1.0, 0.0), duration=5.0, disturbance=Disturbance((-0.1, 0.1), (-0.25, 0.25), 4))
    clean = _run("lookahead", "ccw", (0.0, -1.0, 0.0), duration=5.0)
    assert np.array_equal(a.x, b.x) and not np.array_equal(a.x, c.x)
    dev = (a.u2_command - clean.u2_command)[:1]
    assert abs(dev[0]) <= 0.25
    with pytest.raises(ParameterError):
        Disturbance((0.1, -0.1))


def test_route_hand_over_and_completion():
    route = Route((Line((0, 0), (5, 0)), Arc((5, 3), 3, "ccw", -math.pi / 2, math.pi / 2), Line((8, 3), (8, 8))))
    tr = PassageTracker(route, PGRSParams(lambda_=0.5), "lookahead", 0.1, "left")
    r = simulate_passage(Unicycle(), tr, (0.0, 0.2, 0.0), duration=60.0, control_period=0.01)
    assert r.outcome == "converged" and r.events[-1].type == "route_completed"
    assert [e.data["piece"] for e in r.events_of("piece_switch")] == [1, 2]
    assert passage_metrics(r)["cross_track_max_m"] < 0.05


def test_car_on_a_tight_arc_saturates_and_fails():
    tr = PassageTracker(Route((Arc((0, 4), 4.0, "ccw"),)), PGRSParams(lambda_=0.5), "lookahead", 0.1, "inside")
    ok = simulate_passage(CAR, tr, (0.0, -1.0, -math.pi / 4), duration=40, control_period=0.01)
    bad = simulate_passage(Car(2.5, math.pi / 6), tr, (0.0, -1.0, -math.pi / 4), duration=40, control_period=0.01)
    assert passage_metrics(ok)["cross_track_max_m"] < 0.01
    assert not passage_metrics(bad)["inside_walls"]
    assert np.all(np.abs(bad.u2) <= math.pi / 6 + 1e-12)


def test_inside_width_must_be_below_the_radius_and_frame_interval_above_the_period():
    with pytest.raises(ParameterError, match="W1"):
        PassageTracker(Route((Arc((0, 0), 2.0),)), PGRSParams(W1=2.5), "arc", 0.1, "inside")
    tr = PassageTracker(Route((Arc((0, 4), 4.0),)), PGRSParams(), "arc", 0.005, "inside")
    with pytest.raises(ParameterError, match="frame_interval"):
        simulate_passage(Unicycle(), tr, (0, -1, 0), duration=1.0, control_period=0.01)
