"""PGR along a straight passage (PGR-S), Section 2.2, in the passage's own frame.

The robot drives towards +x; the walls are y = W1 (left) and y = -W2 (right). Symbols:

=================  ==============  ==============================================================
symbol             name            meaning
=================  ==============  ==============================================================
W1, W2             ``W1``, ``W2``  half-widths of the passage left and right of the x-axis (m)
a                  ``a``           slope parameter of the path family (2-20) (1/m)
b                  ``b``           translation of the family along x (2-20); phi_r does not depend
                                   on it (2-21), so it changes nothing in the law
epsilon            ``epsilon``     width (m) of the bands at y = 0, W1, -W2 kept away from (2-25)
V_m                ``V_m``         speed scale of (2-28) (m/s)
c                  ``c``           gain of the stabilising part of (2-28), see below
c_m, K_m           ``c_m``, ``K_m`` width and weight of the "advance near the axis" part of (2-28)
lambda             ``lambda_``     heading-error gain, delta' = -lambda delta (2-24)
phi_r              -               target heading (2-21); delta = phi - phi_r (2-23)
=================  ==============  ==============================================================

Laws::

    phi_r = atan(-a sqrt((W1 - y) y))            y >= 0            (2-21)
          = atan( a sqrt(-(W2 + y) y))           y < 0
    u2    = -lambda (phi - phi_r) + (d phi_r / dy) u1 sin(phi)      (2-25)-(2-27)
    u1    = -(1 - K_m e^(-c_m y^2)) tanh(c y sin(phi) / 2) V_m + K_m e^(-c_m y^2) V_m    (2-28)

(1 - e^-z)/(1 + e^-z) of (2-28) is tanh(z/2). Table 3.1 lists both c and c_m while (2-28) shows
only c_m, twice; we read the exponent of the stabilising (tanh) part as c and that of the weight as
c_m. With c = c_m (both 1 in Table 3.1) this is exactly the printed formula.

Behaviour at the singular values (the text only says that epsilon keeps the formulas away from
them): phi_r (2-21) is continuous on [-W2, W1] and is evaluated exactly there (phi_r(0) = 0,
phi_r(W1) = phi_r(-W2) = 0). Its slope (2-22) divides by y, W1 - y and W2 + y; it is evaluated at y
clamped into [epsilon, W1 - epsilon] (or [-W2 + epsilon, -epsilon]), the y >= 0 branch at y = 0.
Beyond a wall (outside the passage, where (2-21) is undefined) the target is the steepest heading of
the family pointing back in, atan(-a W1/2) above y = W1 and atan(a W2/2) below y = -W2, with zero
slope. Every output is finite for every finite input.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pgr.library.errors import ParameterError
from pgr.library.laws.pgr_origin import HEADING_GAIN
from pgr.library.params import param, param_of, validate_fields

__all__ = ["PGRSParams", "pgr_straight", "target_heading", "target_heading_slope"]


@dataclass(frozen=True)
class PGRSParams:
    """Parameters of PGR-S (defaults: Table 3.1, lambda = 0.5)."""

    W1: float = param(
        "W1",
        "half-width: inside of a single arc; left of travel on lines and routes",
        units="m",
        default=2.5,
        lo=0.0,
        hi=1e6,
        note="W1 < r on arcs",
    )
    W2: float = param(
        "W2",
        "half-width: outside of a single arc; right of travel on lines and routes",
        units="m",
        default=2.5,
        lo=0.0,
        hi=1e6,
    )
    a: float = param("a", "slope of the path family (2-20)", units="1/m", default=1.0, lo=0.0, hi=1e6)
    b: float = param("b", "translation of the path family (2-20); does not enter the law", units="m", default=0.0)
    epsilon: float = param(
        "epsilon",
        "band kept away from y = 0, W1, -W2 in (2-25)",
        units="m",
        default=0.001,
        lo=0.0,
        note="epsilon < min(W1, W2)/2",
    )
    V_m: float = param("V_m", "speed scale of (2-28)", units="m/s", default=1.0, lo=0.0, hi=1e6)
    c: float = param("c", "gain of the stabilising tanh part of (2-28)", default=1.0, lo=0.0, hi=1e6)
    c_m: float = param("c_m", "width of the weight e^(-c_m y^2) in (2-28)", units="1/m^2", default=1.0, lo=0.0, hi=1e6)
    K_m: float = param(
        "K_m", "weight of the advance-near-the-axis part of (2-28)", default=1.0, lo=0.0, lo_inclusive=True, hi=1.0
    )
    lambda_: float = param_of(HEADING_GAIN, default=0.5)

    def __post_init__(self) -> None:
        validate_fields(self)
        if not (self.epsilon < 0.5 * min(self.W1, self.W2)):
            raise ParameterError(
                "epsilon", self.epsilon, f"0 < epsilon < min(W1, W2)/2 = {0.5 * min(self.W1, self.W2):g}"
            )


def _clamp_y(y: float, p: PGRSParams) -> float:
    e = p.epsilon
    if y >= 0.0:
        return min(max(y, e), p.W1 - e)
    return max(min(y, -e), -p.W2 + e)


def target_heading(y: float, p: PGRSParams) -> float:
    """phi_r (2-21); beyond a wall, the steepest heading of the family back into the passage."""
    if y >= 0.0:
        if y >= p.W1:
            return math.atan(-0.5 * p.a * p.W1)
        return math.atan(-p.a * math.sqrt((p.W1 - y) * y))
    if y <= -p.W2:
        return math.atan(0.5 * p.a * p.W2)
    return math.atan(p.a * math.sqrt(-(p.W2 + y) * y))


def target_heading_slope(y: float, p: PGRSParams) -> float:
    """d phi_r / dy (2-22) at the clamped y (0 beyond the walls)."""
    if y > p.W1 or y < -p.W2:
        return 0.0
    yc = _clamp_y(y, p)
    a = p.a
    if y >= 0.0:
        s = math.sqrt((p.W1 - yc) * yc)
        return -a * (p.W1 - 2.0 * yc) / (2.0 * s * (1.0 + a * a * (p.W1 - yc) * yc))
    s = math.sqrt(-(p.W2 + yc) * yc)
    return -a * (p.W2 + 2.0 * yc) / (2.0 * s * (1.0 - a * a * (p.W2 + yc) * yc))


def pgr_straight(y: float, phi: float, p: PGRSParams) -> tuple[float, float]:
    """(u1, u2) of PGR-S (2-25)-(2-28) for the pose (y, phi) in the passage frame."""
    s_phi = math.sin(phi)
    w = p.K_m * math.exp(-p.c_m * y * y)
    u1 = -(1.0 - w) * math.tanh(0.5 * p.c * y * s_phi) * p.V_m + w * p.V_m
    delta = phi - target_heading(y, p)
    u2 = -p.lambda_ * delta + target_heading_slope(y, p) * u1 * s_phi
    return u1, u2
