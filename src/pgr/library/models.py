"""Kinematic models of the dissertation and their exact zero-order-hold motion.

Symbols (dissertation -> code):

=====================  ==========================  ==========================================
symbol                 name                        meaning
=====================  ==========================  ==========================================
x, y                   ``x``, ``y``                position of the reference point (m); for the
                                                   car the midpoint of the rear axle
theta (phi in Ch. 2)   ``theta``                   heading (rad), not wrapped: the PGR laws use
                                                   its continuous value
u1                     ``u1``                      translational velocity (m/s)
u2                     ``u2``                      unicycle: turn rate theta-dot (rad/s) (2-3);
                                                   car: front-wheel steering angle (rad) (4-3)
L                      ``wheelbase``               distance rear axle - front axle (m)
u2max                  ``max_steer``               steering limit, |u2| <= u2max (Ch. 6)
=====================  ==========================  ==========================================

Two-wheeled (unicycle) robot, (2-1)-(2-3)::

    x' = u1 cos(theta),  y' = u1 sin(theta),  theta' = u2

Car-like robot, (4-1)-(4-3)::

    x' = u1 cos(theta),  y' = u1 sin(theta),  theta' = u1 tan(u2) / L

Commands are held constant over each control period ``h`` (zero-order hold). For constant inputs
both models move on an exact circular arc (or a straight line), so :func:`arc_step` integrates one
period in closed form: the result depends on ``h`` only, never on integrator error.

Every function here takes floats (one robot) or NumPy arrays (a batch of robots): the batch engine
and the single-run simulator move their robots with the same code (:mod:`pgr.library._backend`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pgr.library._backend import ops
from pgr.library.params import Param, param, validate_fields

__all__ = ["Unicycle", "Car", "arc_step", "THEORETICAL_MAX_STEER", "MODEL_PARAM", "CHAPTER6_CAR"]

#: the kinematic model a scenario or mission names
MODEL_PARAM = Param("model", "kinematic model", kind="string", choices=("unicycle", "car"))

#: Steering limit of PGR-O without a mechanical limit (Section 4.1): pi/2.
THEORETICAL_MAX_STEER = math.pi / 2


def arc_step(x, y, theta, v, omega, h: float):
    """Exact motion over ``h`` seconds at constant speed ``v`` and turn rate ``omega``.

    Uses ``x += v h cos(theta + dtheta/2) sinc(dtheta/2)`` (and likewise for y), which is exact for
    a circular arc and well conditioned as ``omega -> 0`` (a Taylor series is used there).
    """
    xp = ops(theta)
    dth = omega * h
    half = 0.5 * dth
    small = abs(half) < 1e-4
    h2 = half * half
    sinc = (1.0 - h2 / 6.0 + h2 * h2 / 120.0) * small + xp.sin(half) / (half + small) * (abs(half) >= 1e-4)
    ds = v * h * sinc
    mid = theta + half
    return x + ds * xp.cos(mid), y + ds * xp.sin(mid), theta + dth


@dataclass(frozen=True)
class Unicycle:
    """Two-wheeled robot (2-1)-(2-3); ``u2`` is the turn rate."""

    kind = "unicycle"

    @property
    def min_turning_radius(self) -> float:
        """0: the two-wheeled robot turns on the spot."""
        return 0.0

    def turn_rate(self, u1, u2):
        """theta-dot for the applied inputs (2-3)."""
        return u2

    def apply_limits(self, u2):
        """The unicycle has no steering limit: ``u2`` is applied as commanded."""
        return u2

    def step(self, x, y, theta, u1, u2, h: float):
        """The pose after ``h`` seconds of the held inputs (exact arc)."""
        return arc_step(x, y, theta, u1, u2, h)

    def to_dict(self) -> dict:
        return {"model": self.kind}


@dataclass(frozen=True)
class Car:
    """Front-steer, rear-drive car-like robot (4-1)-(4-3).

    Parameters
    ----------
    wheelbase:
        L in metres, > 0.
    max_steer:
        u2max in radians, in (0, pi/2), or ``None`` for no mechanical limit, in which case the
        theoretical pi/2 of Section 4.1 applies (the PGR-O steering command never exceeds it).
    """

    wheelbase: float = param(
        "wheelbase", "L, rear axle to front axle, car only", units="m", lo=1e-3, lo_inclusive=True, hi=1e3
    )  # 1 mm at least: a shorter car turns so fast that one control period overflows the heading
    max_steer: float | None = param(
        "max_steer",
        "u2max, steering limit, car only; absent = no saturation (pi/2)",
        units="rad",
        default=None,
        lo=0.0,
        hi=math.pi / 2,
        hi_inclusive=False,
        optional=True,
    )
    kind = "car"

    def __post_init__(self) -> None:
        validate_fields(self)

    @property
    def steer_limit(self) -> float:
        """The steering limit in force: ``max_steer``, or pi/2 without one."""
        return THEORETICAL_MAX_STEER if self.max_steer is None else self.max_steer

    @property
    def min_turning_radius(self) -> float:
        """R = L / tan(u2max) (6-1); 0 without a steering limit (the car can steer to pi/2)."""
        if self.max_steer is None:
            return 0.0
        return self.wheelbase / math.tan(self.max_steer)

    def apply_limits(self, u2):
        """Steering saturation: clip the commanded angle to [-u2max, u2max]."""
        lim = self.steer_limit
        return ops(u2).clip(u2, -lim, lim)

    def turn_rate(self, u1, u2):
        """theta-dot = u1 tan(u2) / L (4-3); zero when u1 = 0 whatever the steering (4-6)."""
        return u1 * ops(u2).tan(u2) / self.wheelbase  # |u2| <= pi/2: tan is finite, and 0 at u1 = 0

    def step(self, x, y, theta, u1, u2, h: float):
        """The pose after ``h`` seconds of the held inputs (exact arc)."""
        return arc_step(x, y, theta, u1, self.turn_rate(u1, u2), h)

    def to_dict(self) -> dict:
        return {"model": self.kind, "wheelbase": self.wheelbase, "max_steer": self.max_steer}


#: the robot car of Chapters 5-6: L = 256 mm, u2max = pi/6 (R = 443.4 mm (6-1))
CHAPTER6_CAR = Car(0.256, math.pi / 6)
