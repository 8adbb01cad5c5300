"""Singular surfaces S1, S2 of PGR-O and the regions D1, D2 (Section 5.1).

Symbols (dissertation -> code):

==============  ======================  ========================================================
symbol          name                    meaning
==============  ======================  ========================================================
S1, S2          ``singular_surfaces``   the surfaces u1 = 0 (5-1) in x-y-theta space
D1, D2          ``classify_pose``       x < 0 with u1 > 0 (forward to the goal); x > 0, u1 < 0
==============  ======================  ========================================================

**S1 and S2.** (5-1), lambda1 x cos(theta) + lambda2 y sin(theta) = 0, has two solutions in heading
for every (x, y) != 0, pi apart. We name them by the two sheets of the helicoid of Fig. 5.1:
``S1: theta = atan2(-lambda1 x, lambda2 y)`` and ``S2: theta = atan2(lambda1 x, -lambda2 y)`` (mod
2 pi). With these names Fig. 5.5's P1 lies on S1 and condition 4's second stop (after crossing the
y-axis) on S2, as the text says.
"""

from __future__ import annotations

import math

from pgr.library.geometry.pose import wrap
from pgr.library.laws.pgr_origin import PGROriginGains

__all__ = ["singular_surfaces", "classify_pose"]


def singular_surfaces(x: float, y: float, gains: PGROriginGains) -> tuple[float, float]:
    """Headings (theta on S1, theta on S2) in (-pi, pi] at which u1 = 0 at (x, y) (5-1), (5-2)."""
    if x == 0.0 and y == 0.0:
        return math.nan, math.nan
    s1 = math.atan2(-gains.lambda1 * x, gains.lambda2 * y)
    return s1, wrap(s1 + math.pi)


def classify_pose(x: float, y: float, theta: float, gains: PGROriginGains, tol: float = 1e-9) -> str:
    """One of ``D1``, ``D2``, ``outside D1``, ``outside D2``, ``S1``, ``S2``, ``y-axis``, ``origin``.

    D1 (x < 0): u1 > 0, the robot drives forward to the goal; D2 (x > 0): u1 < 0, backward (Section
    5.1). A pose whose normalised u1 is within ``tol`` of 0 is on S1 or S2.
    """
    if x == 0.0 and y == 0.0:
        return "origin"
    a, b = gains.lambda1 * x, gains.lambda2 * y
    u1n = -(a * math.cos(theta) + b * math.sin(theta)) / math.hypot(a, b)
    if abs(u1n) <= tol:
        s1, s2 = singular_surfaces(x, y, gains)
        return "S1" if abs(wrap(theta - s1)) < abs(wrap(theta - s2)) else "S2"
    if x == 0.0:
        return "y-axis"
    if x < 0.0:
        return "D1" if u1n > 0 else "outside D1"
    return "D2" if u1n < 0 else "outside D2"
