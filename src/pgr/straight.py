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
lambda             ``lam``         heading-error gain, delta' = -lambda delta (2-24)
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

from ._validate import positive, real
from .errors import ParameterError

__all__ = ["PGRSParams", "pgr_straight", "target_heading", "target_heading_slope"]


@dataclass(frozen=True)
class PGRSParams:
    """Parameters of PGR-S (defaults: Table 3.1, lambda = 0.5)."""

    W1: float = 2.5
    W2: float = 2.5
    a: float = 1.0
    b: float = 0.0
    epsilon: float = 0.001
    V_m: float = 1.0
    c: float = 1.0
    c_m: float = 1.0
    K_m: float = 1.0
    lam: float = 0.5

    def __post_init__(self) -> None:
        for name in ("W1", "W2", "a", "V_m", "c", "c_m"):
            object.__setattr__(self, name, positive(name, getattr(self, name)))
        object.__setattr__(self, "lam", positive("lambda", self.lam))
        object.__setattr__(self, "b", real("b", self.b))
        eps = real("epsilon", self.epsilon)
        if not (0.0 < eps < 0.5 * min(self.W1, self.W2)):
            raise ParameterError(
                "epsilon", self.epsilon, f"0 < epsilon < min(W1, W2)/2 = {0.5 * min(self.W1, self.W2):g}"
            )
        object.__setattr__(self, "epsilon", eps)
        km = real("K_m", self.K_m)
        if not (0.0 <= km <= 1.0):
            raise ParameterError("K_m", self.K_m, "0 <= K_m <= 1")
        object.__setattr__(self, "K_m", km)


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
    u2 = -p.lam * delta + target_heading_slope(y, p) * u1 * s_phi
    return u1, u2
