"""PGR-O control laws: Path-generating Regulator to the origin.

Symbols (dissertation -> code):

==============  ===========  ===============================================================
symbol          name         meaning
==============  ===========  ===============================================================
n               ``n``        exponent of the path family y = a x^n (n > 1)
lambda          ``lam``      gain of the heading-error dynamics e' = -lambda e (2-6), (4-6)
lambda1         ``lam1``     weight of x^2 in the Lyapunov function (2-11), (4-7)
lambda2         ``lam2``     weight of y^2 in the Lyapunov function
theta_r         -            target heading atan(n y / x) (2-17), see :mod:`pgr.paths`
e               -            heading error theta - theta_r (2-5), (4-4)
L               ``wheelbase`` car wheelbase (m)
==============  ===========  ===============================================================

Two-wheeled robot, (2-18), (2-19)::

    u1 = -(lambda1 x cos(theta) + lambda2 y sin(theta))
    u2 = -lambda (theta - atan(n y / x)) + n (x sin(theta) - y cos(theta)) / (x^2 + n^2 y^2) u1

Car-like robot, (4-14), (4-15)::

    u1 = -(lambda1 x cos(theta) + lambda2 y sin(theta))
    u2 = atan[ -(L lambda / u1) (theta - atan(n y / x))
               + L n (x sin(theta) - y cos(theta)) / (x^2 + n^2 y^2) ]

Numerical treatment (no NaN or inf for any finite state):

* the gradient term is evaluated on positions scaled by ``max(|x|, n|y|)``, so it is exact for tiny
  and huge positions alike, and its product with u1 never overflows;
* the car's ``atan(N / u1)`` is evaluated as ``atan2(N sign(u1), |u1|)``, which is the same value for
  u1 != 0 and its limit +-pi/2 (the sign of N) at u1 = 0, where (4-15) divides by zero; this is the
  singular point of Section 5.1 and the steering saturation of Chapter 6 takes over from there;
* at the origin theta_r = 0 and the gradient term is 0 (its limit along the paths).

The controllers return the *commanded* inputs; the model applies the steering limit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from ._validate import positive, real
from .errors import ParameterError
from .paths import _scaled, target_angle

__all__ = [
    "PGROriginGains",
    "pgr_origin_unicycle",
    "pgr_origin_car",
    "heading_error",
    "lyapunov",
    "singular_index",
]


@dataclass(frozen=True)
class PGROriginGains:
    """Parameters of PGR-O: ``n`` > 1 and ``lam``, ``lam1``, ``lam2`` > 0 (lambda, lambda1, lambda2)."""

    n: float = 2.0
    lam: float = 0.1
    lam1: float = 0.1
    lam2: float = 0.1

    def __post_init__(self) -> None:
        n = real("n", self.n)
        if not (1.0 < n <= 100.0):
            raise ParameterError("n", self.n, "1 < n <= 100")
        object.__setattr__(self, "n", n)
        object.__setattr__(self, "lam", positive("lambda", self.lam))
        object.__setattr__(self, "lam1", positive("lambda1", self.lam1))
        object.__setattr__(self, "lam2", positive("lambda2", self.lam2))

    def with_gains(self, **changes: float) -> PGROriginGains:
        """A copy with some gains changed (validated), e.g. ``with_gains(lam2=0.07)``."""
        return replace(self, **changes)


def heading_error(x: float, y: float, theta: float, n: float) -> float:
    """e = theta - theta_r (2-5); theta is used unwrapped, as in the dissertation."""
    return theta - target_angle(x, y, n)


def _speed_and_feedforward(x: float, y: float, theta: float, g: PGROriginGains):
    """u1 (2-18) and the product (d theta_r/dx cos + d theta_r/dy sin) * u1, both overflow-safe."""
    c = math.cos(theta)
    s_ = math.sin(theta)
    u1 = -(g.lam1 * x * c + g.lam2 * y * s_)
    if x == 0.0 and y == 0.0:
        return u1, 0.0
    s, xs, ys, den = _scaled(x, y, g.n)
    u1_over_s = -(g.lam1 * xs * c + g.lam2 * ys * s_)
    ff = g.n * (xs * s_ - ys * c) * u1_over_s / den
    return u1, ff


def pgr_origin_unicycle(x: float, y: float, theta: float, g: PGROriginGains):
    """(u1, u2) of the two-wheeled PGR-O (2-18), (2-19); u2 is the turn rate (rad/s)."""
    u1, ff = _speed_and_feedforward(x, y, theta, g)
    e = heading_error(x, y, theta, g.n)
    return u1, -g.lam * e + ff


def pgr_origin_car(x: float, y: float, theta: float, g: PGROriginGains, wheelbase: float):
    """(u1, u2) of the car-like PGR-O (4-14), (4-15); u2 is the commanded steering angle (rad).

    The command lies in [-pi/2, pi/2]; at u1 = 0 it is +-pi/2 (or 0 if the bracket vanishes too).
    """
    u1, ff = _speed_and_feedforward(x, y, theta, g)
    e = heading_error(x, y, theta, g.n)
    num = wheelbase * (-g.lam * e + ff)
    sign = -1.0 if u1 < 0.0 else 1.0
    return u1, math.atan2(num * sign, abs(u1))


def lyapunov(x: float, y: float, theta: float, g: PGROriginGains) -> float:
    """V = (e^2 + lambda1 x^2 + lambda2 y^2) / 2 (2-11), (4-7)."""
    e = heading_error(x, y, theta, g.n)
    return 0.5 * (e * e + g.lam1 * x * x + g.lam2 * y * y)


def singular_index(x: float, y: float, theta: float, g: PGROriginGains) -> float:
    """rho = |u1| / sqrt(lambda1^2 x^2 + lambda2^2 y^2), in [0, 1]; 0 on S1/S2 (5-1).

    |u1| is the magnitude of the dot product of (lambda1 x, lambda2 y) with the heading (cos, sin),
    so rho is |cos| of the angle between them: about 1 when the robot drives along a path to the
    goal (where u1 ~ lambda1 r is small only because r is), 0 on a singular surface. The simulator
    uses it to tell a singular stop from a slow final approach. 1 at the origin.
    """
    a = g.lam1 * x
    b = g.lam2 * y
    m = max(abs(a), abs(b))
    if m == 0.0:
        return 1.0
    a /= m
    b /= m
    return min(1.0, abs(a * math.cos(theta) + b * math.sin(theta)) / math.sqrt(a * a + b * b))
