import math

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from pgr.library.errors import ParameterError
from pgr.library.laws.pgr_origin import (
    PGROrigin,
    PGROriginGains,
    heading_error,
    lyapunov,
    path_coefficient,
    singular_index,
    speed_and_turn_demand,
    target_angle,
)
from pgr.library.models import Car, Unicycle

G = PGROriginGains(n=2, lambda_=0.7, lambda1=0.3, lambda2=0.2)


def naive_unicycle(x, y, th, n, lambda_, lambda1, lambda2):
    """(2-18), (2-19) typed in as printed."""
    u1 = -(lambda1 * x * math.cos(th) + lambda2 * y * math.sin(th))
    u2 = -lambda_ * (th - math.atan(n * y / x)) + n * (x * math.sin(th) - y * math.cos(th)) / (x**2 + n**2 * y**2) * u1
    return u1, u2


def naive_car(x, y, th, n, lambda_, lambda1, lambda2, L):
    """(4-14), (4-15) typed in as printed."""
    u1 = -(lambda1 * x * math.cos(th) + lambda2 * y * math.sin(th))
    u2 = math.atan(
        -L * lambda_ / u1 * (th - math.atan(n * y / x))
        + L * n * (x * math.sin(th) - y * math.cos(th)) / (x**2 + n**2 * y**2)
    )
    return u1, u2


poses = st.tuples(
    st.floats(-5, 5).filter(lambda v: abs(v) > 1e-3),
    st.floats(-5, 5),
    st.floats(-7, 7),
)


@given(poses, st.sampled_from([2.0, 3.0, 1.5]))
def test_unicycle_law_matches_the_printed_equations(p, n):
    g = PGROriginGains(n, 0.7, 0.3, 0.2)
    assert PGROrigin(Unicycle(), g).command(*p) == pytest.approx(
        naive_unicycle(*p, n, 0.7, 0.3, 0.2), rel=1e-9, abs=1e-12
    )


@given(poses)
def test_car_law_matches_the_printed_equations(p):
    u1_ref, u2_ref = (
        naive_car(*p, 2.0, 0.7, 0.3, 0.2, 0.256)
        if abs(-(0.3 * p[0] * math.cos(p[2]) + 0.2 * p[1] * math.sin(p[2]))) > 1e-9
        else (None, None)
    )
    assume(u1_ref is not None)
    u1, u2 = PGROrigin(Car(0.256), G).command(*p)
    assert u1 == pytest.approx(u1_ref, rel=1e-12, abs=1e-15)
    assert u2 == pytest.approx(u2_ref, rel=1e-9, abs=1e-12)


def test_car_law_at_u1_zero_is_plus_minus_half_pi():
    # on S1: lambda1 x cos + lambda2 y sin = 0 -> u1 = 0, the steering command goes to +-pi/2
    x, y = -1.0, 1.0
    th = math.atan2(-G.lambda1 * x, G.lambda2 * y)
    u1, u2 = PGROrigin(Car(0.256), G).command(x, y, th)
    assert abs(u1) < 1e-15
    assert abs(u2) == pytest.approx(math.pi / 2)


def test_target_angle_on_the_y_axis_and_origin():
    assert target_angle(0.0, 0.0, 2) == 0.0
    assert target_angle(0.0, 1.0, 2) == pytest.approx(math.pi / 2)
    assert target_angle(-0.0, -1.0, 2) == pytest.approx(-math.pi / 2)
    # limit from the right
    assert target_angle(1e-300, 1.0, 2) == pytest.approx(math.pi / 2)


@given(st.floats(-3, 3).filter(lambda v: abs(v) > 1e-2), st.floats(-3, 3), st.floats(-math.pi, math.pi))
def test_feedforward_is_the_rate_of_the_target_angle_along_the_motion(x, y, th):
    """w + lambda e = theta_r' (2-19): the law's feed-forward term is d theta_r / dt along x' = u1 cos,
    y' = u1 sin, checked by a central difference of target_angle (the gradient is nowhere else)."""
    n, eps = 2.0, 1e-6
    u1, w = speed_and_turn_demand(x, y, th, n, 0.7, 0.3, 0.2)
    e = th - target_angle(x, y, n)
    dx, dy = eps * u1 * math.cos(th), eps * u1 * math.sin(th)
    rate = (target_angle(x + dx, y + dy, n) - target_angle(x - dx, y - dy, n)) / (2 * eps)
    assert w + 0.7 * e == pytest.approx(rate, rel=1e-5, abs=1e-7)


def test_path_family_slope_is_the_target_angle():
    x, y, n = -0.7, 0.3, 2.0
    a = path_coefficient(x, y, n)
    slope = a * n * abs(x) ** (n - 1) * math.copysign(1, x)
    assert math.atan(slope) == pytest.approx(target_angle(x, y, n))


# --- no NaN or inf for a finite state -----------------------------------------------------------
finite = st.floats(-1e100, 1e100, allow_nan=False, allow_infinity=False)
special = st.sampled_from([0.0, -0.0, 5e-324, -5e-324, 1e-300, 1e100, -1e100])
coord = st.one_of(finite, special)
gains = st.builds(
    PGROriginGains,
    n=st.floats(1.0001, 100),
    lambda_=st.floats(1e-6, 1e6),
    lambda1=st.floats(1e-6, 1e6),
    lambda2=st.floats(1e-6, 1e6),
)


@given(coord, coord, st.floats(-1e6, 1e6), gains)
def test_controllers_are_finite_for_every_finite_state(x, y, th, g):
    for u in (PGROrigin(Unicycle(), g).command(x, y, th), PGROrigin(Car(0.256), g).command(x, y, th)):
        assert all(math.isfinite(v) for v in u), (x, y, th, g, u)
    u1, u2 = PGROrigin(Car(0.256), g).command(x, y, th)
    assert -math.pi / 2 <= u2 <= math.pi / 2
    rho = singular_index(x, y, th, g.lambda1, g.lambda2)
    assert 0.0 <= rho <= 1.0


@given(st.floats(-1e6, 1e6), gains)
def test_controllers_are_finite_at_the_origin_and_on_the_axes(th, g):
    for x, y in ((0.0, 0.0), (0.0, 1.0), (0.0, -2.0), (3.0, 0.0), (-3.0, 0.0)):
        for u in (PGROrigin(Unicycle(), g).command(x, y, th), PGROrigin(Car(0.3), g).command(x, y, th)):
            assert all(math.isfinite(v) for v in u)


def test_at_the_origin_the_unicycle_turns_in_place_to_zero_heading():
    u1, u2 = PGROrigin(Unicycle(), G).command(0.0, 0.0, 0.4)
    assert u1 == 0.0 and u2 == pytest.approx(-G.lambda_ * 0.4)


def test_lyapunov_and_heading_error():
    x, y, th = -0.7, 0.3, math.pi
    e = heading_error(x, y, th, 2)
    assert e == pytest.approx(math.pi - math.atan(2 * 0.3 / -0.7))
    assert lyapunov(x, y, th, G) == pytest.approx(0.5 * (e * e + 0.3 * 0.49 + 0.2 * 0.09))


def test_singular_index_is_zero_on_s1_and_one_along_the_gradient():
    x, y = -3.0, 2.0
    th = math.atan2(-G.lambda1 * x, G.lambda2 * y)
    assert singular_index(x, y, th, G.lambda1, G.lambda2) < 1e-12
    th_grad = math.atan2(G.lambda2 * y, G.lambda1 * x)
    assert singular_index(x, y, th_grad, G.lambda1, G.lambda2) == pytest.approx(1.0)


@pytest.mark.parametrize(
    "kw, name",
    [
        (dict(n=1.0), "n"),
        (dict(n=0.5), "n"),
        (dict(lambda_=0.0), "lambda"),
        (dict(lambda1=-1), "lambda1"),
        (dict(lambda2=0), "lambda2"),
        (dict(lambda_=float("inf")), "lambda"),
        (dict(n="2"), "n"),
    ],
)
def test_gains_are_validated(kw, name):
    with pytest.raises(ParameterError) as exc:
        PGROriginGains(**kw)
    assert exc.value.name == name


def test_gains_with_gains_revalidates():
    g = G.with_gains(lambda2=0.0701)
    assert g.lambda2 == 0.0701 and g.lambda1 == G.lambda1
    with pytest.raises(ParameterError):
        G.with_gains(lambda2=-1.0)


def test_u1_is_exact_for_huge_positions():
    u1, _ = PGROrigin(Unicycle(), G).command(1e100, 0.0, 0.0)
    assert u1 == pytest.approx(-G.lambda1 * 1e100)
    assert np.isfinite(PGROrigin(Car(0.256), G).command(1e100, -1e100, 1.0)).all()
