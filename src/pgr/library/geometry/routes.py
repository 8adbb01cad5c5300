"""Passage geometry: straight pieces, arcs (3-1), (3-2) and routes chained from them.

Symbols: for an arc, ``center`` c = (x0, y0), ``radius`` r, ``direction`` sigma (+1 "ccw", -1
"cw"), ``gamma`` the angle of the start point seen from the centre (the inclination of (3-1)),
``central_angle`` theta (0 < theta <= 2 pi). A point of the arc at arc length s is
``c + r (cos(sigma s / r + gamma), sin(sigma s / r + gamma))`` (3-1), (3-2).

Every piece answers the same questions: its length, the point and tangent heading at arc length
s, and the projection of a position onto it: (s, lateral offset), the offset positive to the left
of the direction of travel. A :class:`Route` chains pieces whose ends meet (within
``JOIN_TOLERANCE``); the S-shaped passage of Section 3.3.4 is a route of two arcs meeting at the
midpoint of their centres (3-15), (3-16).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from pgr.library.errors import ParameterError
from pgr.library.params import Param, param, validate_fields

__all__ = ["Line", "Arc", "Route", "JOIN_TOLERANCE", "S_SHAPE_PARAMS", "s_shaped_passage"]

#: Largest gap (m) between the end of one piece and the start of the next.
JOIN_TOLERANCE = 1e-3

_TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class Line:
    """A straight piece from ``start`` to ``end`` (both (x, y) in m)."""

    start: tuple[float, float] = param("start", "line: first point [x, y]", kind="point", units="m")
    end: tuple[float, float] = param("end", "line: last point [x, y]", kind="point", units="m")
    kind = "line"

    def __post_init__(self) -> None:
        validate_fields(self)
        if self.start == self.end:
            raise ParameterError("line", (self.start, self.end), "start and end must differ")

    @property
    def length(self) -> float:
        return math.hypot(self.end[0] - self.start[0], self.end[1] - self.start[1])

    @property
    def heading(self) -> float:
        return math.atan2(self.end[1] - self.start[1], self.end[0] - self.start[0])

    def point(self, s: float) -> tuple[float, float]:
        h = self.heading
        return self.start[0] + s * math.cos(h), self.start[1] + s * math.sin(h)

    def tangent(self, s: float) -> float:
        return self.heading

    def project(self, x: float, y: float) -> tuple[float, float]:
        h = self.heading
        dx, dy = x - self.start[0], y - self.start[1]
        return dx * math.cos(h) + dy * math.sin(h), -dx * math.sin(h) + dy * math.cos(h)


@dataclass(frozen=True)
class Arc:
    """An arc of a circle (3-1), (3-2); ``direction`` is ``"ccw"`` (sigma = +1) or ``"cw"``."""

    center: tuple[float, float] = param("center", "arc: centre [x0, y0]", kind="point", units="m")
    radius: float = param("radius", "arc: radius r", units="m", lo=0.0, hi=1e6)
    direction: str = param(
        "direction", "arc: sigma, direction of travel", kind="string", default="ccw", choices=("ccw", "cw")
    )
    gamma: float = param("gamma", "arc: angle of the start point seen from the centre (3-1)", units="rad", default=0.0)
    central_angle: float = param(
        "central_angle",
        "arc: theta, angle swept; 2 pi = the whole circle",
        units="rad",
        default=_TWO_PI,
        lo=0.0,
        hi=_TWO_PI,
    )
    kind = "arc"

    def __post_init__(self) -> None:
        validate_fields(self)

    @property
    def sigma(self) -> float:
        return 1.0 if self.direction == "ccw" else -1.0

    @property
    def length(self) -> float:
        return self.radius * self.central_angle

    @property
    def start(self) -> tuple[float, float]:
        return self.point(0.0)

    @property
    def end(self) -> tuple[float, float]:
        return self.point(self.length)

    @property
    def closed(self) -> bool:
        return self.central_angle >= _TWO_PI - 1e-9

    def angle_at(self, s: float) -> float:
        return self.sigma * s / self.radius + self.gamma

    def point(self, s: float) -> tuple[float, float]:
        a = self.angle_at(s)
        return self.center[0] + self.radius * math.cos(a), self.center[1] + self.radius * math.sin(a)

    def tangent(self, s: float) -> float:
        return self.angle_at(s) + self.sigma * math.pi / 2

    def project(self, x: float, y: float) -> tuple[float, float]:
        """(s, offset): s along the arc from its start (in [0, 2 pi r)), offset left of travel.

        Left of travel is the inside for ccw and the outside for cw.
        """
        alpha = math.atan2(y - self.center[1], x - self.center[0])  # (3-3), quadrant-correct
        d = math.hypot(x - self.center[0], y - self.center[1])
        swept = (self.sigma * (alpha - self.gamma)) % _TWO_PI
        return swept * self.radius, self.sigma * (self.radius - d)


@dataclass(frozen=True)
class Route:
    """Pieces chained end to end; the robot is handed from one piece to the next at the join."""

    pieces: tuple[Line | Arc, ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        if not self.pieces:
            raise ParameterError("route", "[]", "at least one piece")
        object.__setattr__(self, "pieces", tuple(self.pieces))
        for i, (a, b) in enumerate(zip(self.pieces[:-1], self.pieces[1:], strict=True)):
            gap = math.hypot(a.end[0] - b.start[0], a.end[1] - b.start[1])
            if gap > JOIN_TOLERANCE:
                raise ParameterError(
                    f"route piece {i + 2}",
                    f"start {b.start}",
                    f"pieces must join: piece {i + 1} ends at ({a.end[0]:.4f}, {a.end[1]:.4f}), "
                    f"{gap:.4f} m away (tolerance {JOIN_TOLERANCE} m)",
                )
            if isinstance(a, Arc) and a.closed:
                raise ParameterError(
                    f"route piece {i + 1}",
                    "central_angle = 2 pi",
                    "only the last piece of a route may be a full circle",
                )

    @property
    def length(self) -> float:
        return sum(p.length for p in self.pieces)

    @property
    def closed(self) -> bool:
        last = self.pieces[-1]
        return len(self.pieces) == 1 and isinstance(last, Arc) and last.closed


#: the keys of the S-shaped passage of Section 3.3.4 (the arguments of :func:`s_shaped_passage`)
S_SHAPE_PARAMS = {
    "center1": Param("center1", "s-shape: centre o1 of the first (ccw) arc", kind="point", units="m"),
    "center2": Param("center2", "s-shape: centre o2 of the second (cw) arc", kind="point", units="m"),
    "gamma1": Param("gamma1", "s-shape: start angle on the first arc", units="rad"),
    "central_angle2": Param(
        "central_angle2",
        "s-shape: angle swept on the second arc; 2 pi: the robot keeps circling o2",
        units="rad",
        default=math.pi,
        lo=0.0,
        hi=_TWO_PI,
    ),
}


def s_shaped_passage(
    center1, center2, gamma1: float, central_angle1: float | None = None, central_angle2: float = math.pi
) -> Route:
    """Section 3.3.4: counter-clockwise on the arc of centre o1, then clockwise on o2, switching at
    the midpoint p of the centres (3-15), (3-16); both radii are |o1 o2| / 2 so that p is on both."""
    r = 0.5 * math.hypot(center2[0] - center1[0], center2[1] - center1[1])
    ap = math.atan2(center2[1] - center1[1], center2[0] - center1[0])  # p seen from o1
    if central_angle1 is None:
        central_angle1 = (ap - gamma1) % _TWO_PI
    a1 = Arc(tuple(center1), r, "ccw", gamma1, central_angle1)
    a2 = Arc(tuple(center2), r, "cw", ap + math.pi, central_angle2)
    return Route((a1, a2))
