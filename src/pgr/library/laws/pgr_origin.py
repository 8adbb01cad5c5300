"""PGR-O: the Path-generating Regulator to the origin (Sections 2.1, 4.3).

Symbols (dissertation -> code):

==============  ===============  ===========================================================
symbol          name             meaning
==============  ===============  ===========================================================
y = a x^n       ``path_family``  the path family (2-15), (4-11): every member ends at the origin
                                 with zero slope, written ``y = a |x|^n`` for real n
n               ``n``            exponent of the path family (n > 1)
a               ``a``            coefficient of the member through a point
theta_r         ``target_angle`` target heading atan(n y / x) (2-17), (4-13)
e               ``heading_error`` theta - theta_r (2-5), (4-4)
lambda          ``lambda_``      gain of the heading-error dynamics e' = -lambda e (2-6), (4-6)
lambda1         ``lambda1``      weight of x^2 in the Lyapunov function (2-11), (4-7)
lambda2         ``lambda2``      weight of y^2 in the Lyapunov function
w               -                the demanded turn rate theta' = -lambda e + theta_r' (2-19)
L               ``wheelbase``    car wheelbase (m)
rho             ``singular_index`` |u1| / |(lambda1 x, lambda2 y)|: 0 on S1, S2 (5-1)
==============  ===============  ===========================================================

Two-wheeled robot, (2-18), (2-19)::

    u1 = -(lambda1 x cos(theta) + lambda2 y sin(theta))
    u2 = -lambda (theta - atan(n y / x)) + n (x sin(theta) - y cos(theta)) / (x^2 + n^2 y^2) u1

Car-like robot, (4-14), (4-15)::

    u1 = -(lambda1 x cos(theta) + lambda2 y sin(theta))
    u2 = atan[ -(L lambda / u1) (theta - atan(n y / x))
               + L n (x sin(theta) - y cos(theta)) / (x^2 + n^2 y^2) ]

Both are one formula: the demanded turn rate ``w`` (the unicycle's u2) and, for the car, the
steering angle whose turn rate u1 tan(u2) / L is w: u2 = atan(L w / u1).

**x = 0** (the text leaves it open): atan(n y / x) is undefined there and jumps by pi when a path
crosses the y-axis away from the origin. The paper's law is kept (no unwrapping: the jump is real,
it is what makes the Chapter 6 condition 4 robot stop on S2 after crossing) and the value on the
axis is the limit from the right, ``theta_r(0, y) = (pi/2) sign(y)``, and ``theta_r(0, 0) = 0``.

Numerical treatment (no NaN or inf for any finite state):

* the gradient term is evaluated on positions scaled by ``max(|x|, n|y|)``, so it is exact for tiny
  and huge positions alike, and its product with u1 never overflows;
* the car's ``atan(L w / u1)`` is evaluated as ``atan2(L w sign(u1), |u1|)``, the same value for
  u1 != 0 and its limit +-pi/2 (the sign of w) at u1 = 0, where (4-15) divides by zero; this is the
  singular point of Section 5.1, and the steering saturation of Chapter 6 takes over from there;
* at the origin theta_r = 0 and the gradient term is 0 (its limit along the paths).

Every function takes floats (one robot) or arrays (a batch, gains possibly per robot): the batch
engine, the single-run simulator, the Regulator and the restart analysis evaluate these lines and no
other copy (:mod:`pgr.library._backend`). The laws return the *commanded* inputs; the model saturates.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from pgr.library._backend import ops
from pgr.library.errors import PgrError
from pgr.library.models import Car, Unicycle
from pgr.library.params import Param, param, param_of, validate_fields

__all__ = [
    "PGROriginGains",
    "PGROrigin",
    "HEADING_GAIN",
    "CHAPTER6_GAINS",
    "target_angle",
    "path_coefficient",
    "path_family_curve",
    "heading_error",
    "origin_evaluate",
    "speed_and_turn_demand",
    "car_steering",
    "lyapunov",
    "singular_index",
]

_HALF_PI = math.pi / 2

#: lambda, the gain of the heading-error dynamics e' = -lambda e (2-6), (2-24): PGR-O's and PGR-S's
HEADING_GAIN = Param("lambda", "lambda, heading-error gain", units="1/s", lo=0.0, hi=1e6)


@dataclass(frozen=True)
class PGROriginGains:
    """Parameters of PGR-O: ``n`` > 1 and ``lambda_``, ``lambda1``, ``lambda2`` > 0 (lambda, lambda1, lambda2)."""

    n: float = param("n", "exponent of the path family y = a x^n (pgr-origin)", default=2.0, lo=1.0, hi=100.0)
    lambda_: float = param_of(HEADING_GAIN, default=0.1)
    lambda1: float = param("lambda1", "lambda1, weight of x^2 in V (2-11) (pgr-origin)", default=0.1, lo=0.0, hi=1e6)
    lambda2: float = param("lambda2", "lambda2, weight of y^2 in V (2-11) (pgr-origin)", default=0.1, lo=0.0, hi=1e6)

    def __post_init__(self) -> None:
        validate_fields(self)

    def with_gains(self, **changes: float) -> PGROriginGains:
        """A copy with some gains changed (validated), e.g. ``with_gains(lambda2=0.07)``."""
        return replace(self, **changes)

    def to_dict(self) -> dict:
        """``{"n", "lambda", "lambda1", "lambda2"}``: the gains as ``summary.json`` writes them."""
        return {"n": self.n, "lambda": self.lambda_, "lambda1": self.lambda1, "lambda2": self.lambda2}


# -- the path family -----------------------------------------------------------------------------


def target_angle(x, y, n: float, xp=None):
    """theta_r = atan(n y / x) (2-17), with the x = 0 convention of the module docstring."""
    xp = xp or ops(x)
    x0 = x == 0.0
    axis = _HALF_PI * (y > 0.0) - _HALF_PI * (y < 0.0)
    return xp.arctan(n * y / (x + x0)) * (x != 0.0) + axis * x0


def path_coefficient(x: float, y: float, n: float) -> float:
    """The coefficient ``a`` of the family member through (x, y).

    For any real n > 1 the family is written ``y = a |x|^n`` on each side of the y-axis: its slope
    ``n y / x`` is the target heading (2-17), and for even integer n it is the paper's ``a x^n``.
    On the y-axis away from the origin no member passes: the value is +-inf.
    """
    if x == 0.0:
        return 0.0 if y == 0.0 else math.copysign(math.inf, y)
    return y / abs(x) ** n


def path_family_curve(a: float, n: float, x0: float, x1: float, num: int = 200):
    """Points (xs, ys) of the member ``y = a |x|^n`` for x between x0 and x1."""
    import numpy as np

    xs = np.linspace(x0, x1, num)
    return xs, a * np.abs(xs) ** n


# -- the law ---------------------------------------------------------------------------------------


def heading_error(x, y, theta, n: float):
    """e = theta - theta_r (2-5); theta is used unwrapped, as in the dissertation."""
    return theta - target_angle(x, y, n)


def speed_and_turn_demand(x, y, theta, n: float, lambda_, lambda1, lambda2):
    """(u1, w): the speed (2-18) and the demanded turn rate w = -lambda e + theta_r' (2-19)."""
    u1, w, _, _ = origin_evaluate(x, y, theta, n, lambda_, lambda1, lambda2, None, diagnostics=False)
    return u1, w


def car_steering(u1, w, wheelbase: float, xp=None):
    """The steering angle of (4-15) whose turn rate u1 tan(u2) / L is ``w``: atan2(L w sign(u1), |u1|).

    In [-pi/2, pi/2]; at u1 = 0 it is +-pi/2 (or 0 if w vanishes too).
    """
    num = wheelbase * w
    return (xp or ops(u1)).arctan2(num * (1.0 - 2.0 * (u1 < 0.0)), abs(u1))


def origin_evaluate(
    x, y, theta, n: float, lambda_, lambda1, lambda2, wheelbase: float | None = None, diagnostics: bool = True
):
    """(u1, u2 commanded, rho, V) of PGR-O in one pass: the law for the unicycle (``wheelbase`` None:
    u2 is the turn rate w) or the car (u2 the steering angle of w), the singular index and V (2-11).

    Floats or arrays, the gains possibly per robot; the only evaluation of the law in pgr.
    ``diagnostics=False`` skips rho and V (returned as None) where only the command is needed.
    """
    xp = ops(x)
    c = xp.cos(theta)
    s = xp.sin(theta)
    u1 = -(lambda1 * x * c + lambda2 * y * s)  # (2-18)
    # theta_r' = (d theta_r/dx cos + d theta_r/dy sin) u1 with (d theta_r/dx, d theta_r/dy) =
    # (-n y, n x) / (x^2 + n^2 y^2), on positions scaled by max(|x|, n|y|): finite and accurate for tiny
    # and huge positions alike; at the origin the scale is 1 and x/s = y/s = 0, the term's limit
    sc = xp.maximum(abs(x), n * abs(y))
    sc = sc + (sc == 0.0)
    xs = x / sc
    ys = y / sc
    den = xs * xs + (n * ys) * (n * ys)
    ff = n * (xs * s - ys * c) * (-(lambda1 * xs * c + lambda2 * ys * s)) / (den + (den == 0.0))
    e = theta - target_angle(x, y, n, xp)  # (2-5)
    w = -lambda_ * e + ff  # (2-19): the unicycle's u2, the car's theta'
    u2 = w if wheelbase is None else car_steering(u1, w, wheelbase, xp)  # (4-15)
    if not diagnostics:
        return u1, u2, None, None
    # singular index |u1| / |(lambda1 x, lambda2 y)| on (a, b) scaled by max(|a|, |b|); 1 at the origin
    a = lambda1 * x
    b = lambda2 * y
    m = xp.maximum(abs(a), abs(b))
    zero = m == 0.0
    m = m + zero
    a = a / m
    b = b / m
    rho = xp.minimum(1.0, abs(a * c + b * s) / (xp.sqrt(a * a + b * b) + zero)) + zero
    return u1, u2, rho, 0.5 * (e * e + lambda1 * x * x + lambda2 * y * y)


def lyapunov(x, y, theta, g: PGROriginGains):
    """V = (e^2 + lambda1 x^2 + lambda2 y^2) / 2 (2-11), (4-7)."""
    return origin_evaluate(x, y, theta, g.n, g.lambda_, g.lambda1, g.lambda2)[3]


def singular_index(x, y, theta, lambda1, lambda2):
    """rho = |u1| / sqrt(lambda1^2 x^2 + lambda2^2 y^2), in [0, 1]; 0 on S1/S2 (5-1); 1 at the origin.

    |u1| is the magnitude of the dot product of (lambda1 x, lambda2 y) with the heading (cos, sin),
    so rho is |cos| of the angle between them: about 1 when the robot drives along a path to the
    goal (where u1 ~ lambda1 r is small only because r is), 0 on a singular surface. The stop rule
    uses it to tell a singular stop from a slow final approach. (rho does not depend on n and
    lambda: the law is evaluated with n = 2, lambda = 0.)
    """
    return origin_evaluate(x, y, theta, 2.0, 0.0, lambda1, lambda2)[2]


@dataclass(frozen=True)
class PGROrigin:
    """PGR-O for a model: (2-18)-(2-19) for a :class:`Unicycle`, (4-14)-(4-15) for a :class:`Car`.

    ``command`` gives the commanded (u1, u2) for a pose in the frame of the goal (the origin); the
    hybrid controller around it (saturation, stops, switching, any goal pose) is
    :class:`pgr.Regulator`.
    """

    model: Unicycle | Car
    gains: PGROriginGains

    def __post_init__(self) -> None:
        if not isinstance(self.model, Unicycle | Car):
            raise PgrError(f"model = {self.model!r}: expected pgr.Unicycle or pgr.Car")
        if not isinstance(self.gains, PGROriginGains):
            raise PgrError(f"gains = {self.gains!r}: expected pgr.PGROriginGains")

    def evaluate(self, x, y, theta):
        """(u1, u2 commanded, rho, V) in one pass: the command, the singular index and V (2-11)."""
        g, m = self.gains, self.model
        return origin_evaluate(
            x, y, theta, g.n, g.lambda_, g.lambda1, g.lambda2, m.wheelbase if m.kind == "car" else None
        )

    def command(self, x, y, theta):
        """(u1, u2 commanded): u2 is the turn rate (unicycle) or the steering angle before saturation (car)."""
        u1, u2, _, _ = self.evaluate(x, y, theta)
        return u1, u2

    def lyapunov(self, x, y, theta):
        return lyapunov(x, y, theta, self.gains)

    def singular_index(self, x, y, theta):
        return singular_index(x, y, theta, self.gains.lambda1, self.gains.lambda2)


#: the gains of the Chapter 6 studies (Table 6.1 is lost; calibrated, see the report): n = 2,
#: lambda = 0.5, lambda1 = lambda2 = 0.1
CHAPTER6_GAINS = PGROriginGains(2.0, 0.5, 0.1, 0.1)
