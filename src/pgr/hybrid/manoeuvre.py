"""The complete strategy's manoeuvre: from a stall, the shortest path into PGR-O's funnel.

PGR-O stays the regulator. When it stalls (a singular stop on S1/S2 (5-1) under steering
saturation, or at the goal position with a heading error, where u1 = 0 for any gains), the
complete strategy drives a **Reeds-Shepp path** (:mod:`pgr.geometry.reeds_shepp`) of the car's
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

from ..geometry.pose import Pose, wrap
from ..geometry.reeds_shepp import Segment, reeds_shepp_length, reeds_shepp_segments
from ..models import Car, Unicycle

__all__ = ["Manoeuvre", "plan_manoeuvre", "manoeuvre_radius", "staging_poses", "piece_commands"]


def manoeuvre_radius(model: Car | Unicycle, staging_distance: float) -> float:
    """The turning radius of the manoeuvre: the car's R = L / tan(u2max) (6-1); a robot that can turn
    tighter (the two-wheeled robot, a car without a steering limit) uses d / 4."""
    r = model.min_turning_radius
    return r if r > 0.0 else 0.25 * staging_distance


def staging_poses(staging_distance: float) -> tuple[Pose, Pose]:
    """The two staging poses in the goal's frame: behind the goal (forward approach), in front (backward)."""
    return (-staging_distance, 0.0, 0.0), (staging_distance, 0.0, 0.0)


@dataclass(frozen=True)
class Manoeuvre:
    """A planned manoeuvre in the goal's frame: the pieces, driven at ``speed`` from ``start``."""

    start: Pose
    staging: Pose
    segments: tuple[Segment, ...]
    speed: float
    radius: float

    @property
    def length(self) -> float:
        return sum(s.length for s in self.segments)

    @property
    def duration(self) -> float:
        return self.length / self.speed

    def ends(self) -> np.ndarray:
        """Arc length at the end of each piece (m)."""
        return np.cumsum([s.length for s in self.segments])

    def to_dict(self) -> dict:
        return {
            "staging": list(self.staging),
            "length_m": self.length,
            "duration_s": self.duration,
            "word": " ".join(f"{'LSR'[1 - s.turn]}{'+' if s.direction > 0 else '-'}" for s in self.segments),
            "pieces_m": [s.length for s in self.segments],
        }


def plan_manoeuvre(local: Pose, model: Car | Unicycle, staging_distance: float, speed: float) -> Manoeuvre:
    """The manoeuvre from ``local`` (goal frame) to the nearer staging pose (see the module docstring)."""
    r = manoeuvre_radius(model, staging_distance)
    start = (float(local[0]), float(local[1]), float(wrap(local[2])))
    cands = staging_poses(staging_distance)
    lengths = [float(reeds_shepp_length(start, r, c)[0]) for c in cands]
    staging = cands[int(np.argmin(lengths))]
    return Manoeuvre(start, staging, reeds_shepp_segments(start, staging, r), speed, r)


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
    ends = plan.ends()
    k = int(np.searchsorted(ends, s, side="right"))
    if k >= len(plan.segments):
        return None
    seg = plan.segments[k]
    return piece_commands(model, plan.radius, plan.speed, seg.direction, seg.turn)
