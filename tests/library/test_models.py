import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from pgr.library.errors import ParameterError
from pgr.library.models import Car, Unicycle, arc_step
from support import CAR


def _ivp(pose, v, w, h):
    sol = solve_ivp(
        lambda t, q: [v * math.cos(q[2]), v * math.sin(q[2]), w],
        (0, h),
        pose,
        method="DOP853",
        rtol=1e-12,
        atol=1e-14,
    )
    return sol.y[:, -1]


@given(
    th=st.floats(-10, 10),
    v=st.floats(-3, 3),
    w=st.one_of(st.just(0.0), st.floats(-1e-7, 1e-7), st.floats(-20, 20)),
    h=st.floats(1e-4, 0.5),
)
def test_arc_step_is_exact_for_constant_inputs(th, v, w, h):
    got = arc_step(0.3, -0.2, th, v, w, h)
    ref = _ivp([0.3, -0.2, th], v, w, h)
    assert np.allclose(got, ref, atol=1e-10, rtol=0)


def test_arc_step_closes_a_full_circle():
    # one full turn at radius 2 m returns to the start
    v, r = 1.0, 2.0
    h = 2 * math.pi * r / v
    x, y, th = arc_step(1.0, 1.0, 0.3, v, v / r, h)
    assert math.isclose(x, 1.0, abs_tol=1e-12) and math.isclose(y, 1.0, abs_tol=1e-12)
    assert math.isclose(th, 0.3 + 2 * math.pi, abs_tol=1e-12)


def test_car_turn_rate_and_saturation():
    car = CAR
    assert car.apply_limits(1.0) == pytest.approx(math.pi / 6)
    assert car.apply_limits(-1.0) == pytest.approx(-math.pi / 6)
    assert car.apply_limits(0.1) == 0.1
    assert car.turn_rate(0.5, 0.2) == pytest.approx(0.5 * math.tan(0.2) / 0.256)
    assert car.turn_rate(0.0, math.pi / 2) == 0.0  # (4-6): no turning when u1 = 0


def test_min_turning_radius_of_the_robot_car():
    # (6-1): R = L / tan(u2max) = 443.4 mm for L = 256 mm, u2max = pi/6 (Section 6.2)
    assert CAR.min_turning_radius * 1000 == pytest.approx(443.4, abs=0.05)


def test_car_without_limit_uses_theoretical_half_pi():
    car = Car(0.256)
    assert car.steer_limit == pytest.approx(math.pi / 2)
    assert car.apply_limits(math.pi / 2) == pytest.approx(math.pi / 2)


@pytest.mark.parametrize(
    "kw",
    [
        dict(wheelbase=0.0),
        dict(wheelbase=-1),
        dict(wheelbase=float("nan")),
        dict(wheelbase=0.2, max_steer=0.0),
        dict(wheelbase=0.2, max_steer=math.pi / 2),
        dict(wheelbase=0.2, max_steer=2.0),
        dict(wheelbase="a"),
    ],
)
def test_car_rejects_bad_parameters(kw):
    with pytest.raises(ParameterError):
        Car(**kw)


def test_unicycle_step_uses_turn_rate():
    assert Unicycle().step(0, 0, 0, 1.0, 0.0, 1.0) == pytest.approx((1.0, 0.0, 0.0))
