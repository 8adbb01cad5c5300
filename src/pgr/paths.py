"""Path function families of the Path-generating Regulator.

PGR to the origin (Sections 2.1, 4.3) uses the family ``y = a x^n`` (2-15), (4-11), written
``y = a |x|^n`` for real n, whose members all pass through the origin with zero slope. The target
heading at a point is the tangent direction of the member through it (2-17), (4-13)::

    theta_r(x, y) = atan(n y / x)

Symbols: ``n`` (n > 1) is the exponent of the family, ``a`` the member's coefficient.

Treatment of x = 0 (the text leaves it open): ``atan(n y / x)`` is undefined there and jumps by pi
when a path crosses the y-axis away from the origin. We keep the paper's law (no unwrapping: the
jump is real, it is what makes the Chapter 6 condition 4 robot stop on S2 after crossing) and define
the value on the axis itself as the limit from the right, ``theta_r(0, y) = (pi/2) sign(y)``, and
``theta_r(0, 0) = 0`` (2-4). The simulator records every crossing of the y-axis as an event.
"""

from __future__ import annotations

import math

__all__ = [
    "target_angle",
    "target_angle_gradient",
    "path_coefficient",
    "path_family_curve",
]

_HALF_PI = math.pi / 2


def target_angle(x: float, y: float, n: float) -> float:
    """theta_r = atan(n y / x) (2-17), with the x = 0 convention of the module docstring."""
    if x == 0.0:
        if y == 0.0:
            return 0.0
        return _HALF_PI if y > 0.0 else -_HALF_PI
    return math.atan(n * y / x)


def _scaled(x: float, y: float, n: float):
    """(s, x/s, y/s, den) with s = max(|x|, n|y|) and den = (x/s)^2 + (n y/s)^2 in [1, 2].

    Scaling keeps the gradient of theta_r finite and accurate for tiny and huge positions alike.
    """
    s = max(abs(x), n * abs(y))
    xs = x / s
    ys = y / s
    return s, xs, ys, xs * xs + (n * ys) * (n * ys)


def target_angle_gradient(x: float, y: float, n: float) -> tuple[float, float]:
    """(d theta_r / dx, d theta_r / dy) = (-n y, n x) / (x^2 + n^2 y^2); (0, 0) at the origin."""
    if x == 0.0 and y == 0.0:
        return 0.0, 0.0
    s, xs, ys, den = _scaled(x, y, n)
    return -n * ys / (den * s), n * xs / (den * s)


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
