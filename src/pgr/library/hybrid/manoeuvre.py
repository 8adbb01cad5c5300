"""The complete strategy's manoeuvre: from a stall, the shortest path into PGR-O's funnel.

PGR-O stays the regulator. When it stalls (a singular stop on S1/S2 (5-1) under steering
saturation, or at the goal position with a heading error, where u1 = 0 for any gains), the
complete strategy drives a **Reeds-Shepp path** (:mod:`pgr.library.geometry.reeds_shepp`) of the car's
minimum turning radius R (6-1) to a **staging pose** on the goal's x-axis, ``(-d, 0, 0)`` (to
approach forward) or ``(d, 0, 0)`` (to approach backward), whichever is nearer along such a path,
and hands back to PGR-O there.

Why PGR-O converges from the staging pose (the funnel): at (-+d, 0, 0) theta_r = 0, e = 0 and
y = 0, so u2 = 0 and the robot drives straight to the goal, x' = -lambda1 x. Near it (a few
centimetres, a few tenths of a radian) the family member through the pose has curvature
2 |y| / x^2, far below 1/R, and the demanded turn rate -lambda e + theta_r' stays below the
saturation bound |u1| / R while u1 ~ lambda1 d; then V' = -lambda e^2 - u1^2 < 0 (2-11) as without
saturation, and towards the goal e decays at the rate lambda while u1 decays at about lambda1, so
the steering never saturates when lambda > lambda1 (the Chapter 6 gains: 0.5 > 0.1). A Reeds-Shepp
path exists between any two poses (the car with reversing is controllable), so from every stall one
manoeuvre reaches the funnel; sampling (the pieces switch at control samples) leaves millimetres,
which the funnel absorbs, and a later stall plans again (at most ``max_manoeuvres``).

The manoeuvre is open loop: at time tau after its start the command is the piece that contains
arc length ``speed * tau`` (full lock, or straight, forward or backward). The Regulator plays it
sample by sample; the batch engine plays the same function on arrays.

Symbols: d (``staging_distance``), v_m (``manoeuvre_speed``), R (``radius``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pgr.library.geometry.pose import Pose, wrap
from pgr.library.geometry.reeds_shepp import reeds_shepp_words
from pgr.library.models import Car, Unicycle

__all__ = [
    "Manoeuvre",
    "plan_manoeuvre",
    "plan_manoeuvres",
    "manoeuvre_radius",
    "staging_poses",
    "piece_commands",
    "command_at",
]


def manoeuvre_radius(model: Car | Unicycle, staging_distance: float) -> float:
    """The turning radius of the manoeuvre: the car's R = L / tan(u2max) (6-1); a robot that can turn
    tighter (the two-wheeled robot, a car without a steering limit) uses d / 4."""
    r = model.min_turning_radius
    return r if r > 0.0 else 0.25 * staging_distance


def staging_poses(staging_distance: float) -> tuple[Pose, Pose]:
    """The two staging poses in the goal's frame: behind the goal (forward approach), in front (backward)."""
    return (-staging_distance, 0.0, 0.0), (staging_distance, 0.0, 0.0)


def plan_manoeuvres(local, model: Car | Unicycle, staging_distance: float):
    """The manoeuvres from the poses ``local`` ((N, 3), goal frame) to the nearer staging pose.

    Returns ``(staging_x, letters, lengths, radius)``: the staging pose's x (+-d) per robot, the
    pieces' letters (N, 5: +1 left, 0 straight, -1 right; :mod:`pgr.library.geometry.reeds_shepp`) and signed
    lengths (N, 5, m: + forward, - backward, unused 0), and the turning radius. The Reeds-Shepp paths
    to both staging poses are solved at once (vectorised) and the shorter is kept.
    """
    local = np.atleast_2d(np.asarray(local, dtype=float))
    r = manoeuvre_radius(model, staging_distance)
    n, d = len(local), staging_distance
    # the path to (sx, 0, 0) is the path to the origin from the pose shifted by -sx along x; both staging poses in
    # one call of the solver: for a few robots its cost is mostly per call (docs/performance.md, "Both staging
    # poses in one call of the Reeds-Shepp solver")
    th = wrap(local[:, 2])
    shifted = np.concatenate([np.column_stack([local[:, 0] + d, local[:, 1], th]),
                              np.column_stack([local[:, 0] - d, local[:, 1], th])])  # fmt: skip
    letters, lengths = reeds_shepp_words(shifted, r)
    total = np.abs(lengths).sum(axis=1)
    take = total[n:] < total[:n]  # the one in front only where strictly shorter
    return (
        np.where(take, d, -d),
        np.where(take[:, None], letters[n:], letters[:n]),
        np.where(take[:, None], lengths[n:], lengths[:n]),
        r,
    )


@dataclass(frozen=True)
class Manoeuvre:
    """A planned manoeuvre in the goal's frame: the pieces, driven at ``speed`` from ``start``."""

    start: Pose
    staging: Pose
    letters: tuple[int, ...]  # +1 left, 0 straight, -1 right
    lengths: tuple[float, ...]  # signed (m): + forward, - backward
    speed: float
    radius: float

    @property
    def length(self) -> float:
        return float(sum(abs(v) for v in self.lengths))

    @property
    def duration(self) -> float:
        return self.length / self.speed

    def ends(self) -> np.ndarray:
        """Arc length at the end of each piece (m)."""
        return np.cumsum(np.abs(np.asarray(self.lengths, dtype=float)))

    def to_dict(self) -> dict:
        return {
            "staging": list(self.staging),
            "length_m": self.length,
            "duration_s": self.duration,
            "word": " ".join(
                f"{'RSL'[t + 1]}{'+' if ln > 0 else '-'}" for t, ln in zip(self.letters, self.lengths, strict=True)
            ),
            "pieces_m": list(self.lengths),
        }


def _pieces(letters, lengths):
    """The used pieces of one planned row: (letters, signed lengths) without the zero-length ones."""
    keep = [k for k in range(len(lengths)) if lengths[k] != 0.0]
    return tuple(int(letters[k]) for k in keep), tuple(float(lengths[k]) for k in keep)


def plan_manoeuvre(local: Pose, model: Car | Unicycle, staging_distance: float, speed: float) -> Manoeuvre:
    """The manoeuvre from ``local`` (goal frame) to the nearer staging pose (see the module docstring)."""
    sx, letters, lengths, r = plan_manoeuvres([local], model, staging_distance)
    lt, ln = _pieces(letters[0], lengths[0])
    start = (float(local[0]), float(local[1]), float(wrap(local[2])))
    return Manoeuvre(start, (float(sx[0]), 0.0, 0.0), lt, ln, speed, r)


def piece_commands(model: Car | Unicycle, radius: float, speed: float, direction, turn):
    """(u1, u2) of a piece (floats or arrays): u1 = direction * v_m; the car steers atan(L turn / r)
    (full lock when r = R), the two-wheeled robot turns at u1 turn / r."""
    u1 = direction * speed
    if isinstance(model, Car):
        return u1, turn * math.atan(model.wheelbase / radius)
    return u1, u1 * turn / radius


def command_at(plan: Manoeuvre, model: Car | Unicycle, tau: float):
    """(u1, u2) at time ``tau`` after the start of ``plan``; ``None`` when the manoeuvre is over."""
    s = tau * plan.speed
    k = int(np.searchsorted(plan.ends(), s, side="right"))
    if k >= len(plan.lengths):
        return None
    ln = plan.lengths[k]
    return piece_commands(model, plan.radius, plan.speed, 1.0 if ln > 0 else -1.0, float(plan.letters[k]))
