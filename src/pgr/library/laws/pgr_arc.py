"""PGR-A: the passage frames of Chapter 3, in which PGR-S follows lines, arcs and routes.

**Frames.** PGR-S (:mod:`pgr.library.laws.pgr_straight`) runs in a local frame whose x-axis is the passage
direction. For an arc the frame is re-established every ``frame_interval`` (d_t) and frozen in
between (Fig. 3.3), so at d_t = 1 s the path becomes a chain of straight pieces, as Section 3.3.2
observes.

* PGR-A (Section 3.1): the origin is the point of the arc on the line from the centre through the
  robot, ``alpha = atan2(y_r - y0, x_r - x0)`` (3-3) (atan2: the quadrant matters), origin
  ``c + r (cos alpha, sin alpha)`` (3-4), (3-5), axis angle ``mu = alpha + pi/2`` (3-6).
* Improved PGR-A (Section 3.2): outside the arc (d > r, (3-10)) the origin is the tangent point ahead
  of the robot, beta = acos(r / d) (3-11), ``T = c + r (cos(alpha + beta), sin(alpha + beta))``,
  ``mu' = alpha + beta + pi/2`` (3-14). (3-12) agrees with this point; the printed (3-13) has a sign
  slip (its sine term gives the mirror image of T); we use the point on the circle whose tangent
  passes through the robot and lies ahead, consistent with (3-14). The robot then lies on the new
  x-axis, d sin(beta) behind the origin. Inside the arc (d <= r) the frame is PGR-A's.
* Clockwise travel (sigma = -1): the mirrored frame. Angles go the other way (alpha - pi/2,
  alpha - beta, alpha - beta - pi/2) and the local y-axis points to the right of travel, so that
  y > 0 stays the inside of the arc and W1 the inside half-width, as in the counter-clockwise case;
  the law's turn rate changes sign back in the world frame.

**Widths.** For a single arc, W1 is the half-width inside the arc and W2 outside (the dissertation's
convention, W1 < r). On a route of several pieces the walls are continuous, so W1 is the half-width
to the left of travel and W2 to the right on every piece (on a clockwise arc the left is the
outside).

**Car-like robots** (beyond the dissertation): the law's turn rate omega is turned into the steering
angle atan(L omega / u1) (:func:`pgr.library.laws.pgr_origin.car_steering`), which the car's saturation then
clips. A car follows an arc only if its minimum turning radius is below the arc's radius, with
margin for the corrections.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pgr.library.errors import ParameterError
from pgr.library.geometry.pose import wrap
from pgr.library.geometry.routes import Arc, Line, Route
from pgr.library.laws.pgr_origin import car_steering
from pgr.library.laws.pgr_straight import PGRSParams, pgr_straight
from pgr.library.models import Car
from pgr.library.params import param, validate_fields

__all__ = ["Frame", "PassageTracker", "arc_frame", "line_frame", "to_local", "passage_command", "METHODS"]

METHODS = ("straight", "arc", "lookahead")


@dataclass(frozen=True)
class Frame:
    """Local passage frame: origin, axis angle mu, and whether it is mirrored (clockwise)."""

    ox: float
    oy: float
    mu: float
    mirrored: bool = False


def line_frame(line: Line) -> Frame:
    return Frame(line.start[0], line.start[1], line.heading, False)


def arc_frame(arc: Arc, x: float, y: float, lookahead: bool) -> Frame:
    """The PGR-A frame (3-3)-(3-6), or the look-ahead frame (3-10)-(3-14) when outside the arc."""
    x0, y0 = arc.center
    r = arc.radius
    sg = arc.sigma
    alpha = math.atan2(y - y0, x - x0)
    d = math.hypot(x - x0, y - y0)
    beta = math.acos(r / d) if (lookahead and d > r) else 0.0
    a = alpha + sg * beta
    return Frame(x0 + r * math.cos(a), y0 + r * math.sin(a), a + sg * math.pi / 2, sg < 0)


def to_local(f: Frame, x: float, y: float, phi: float) -> tuple[float, float, float]:
    """Pose in the local frame (3-7)-(3-9); mirrored frames flip y and phi. phi' is wrapped."""
    c, s = math.cos(f.mu), math.sin(f.mu)
    dx, dy = x - f.ox, y - f.oy
    xl = dx * c + dy * s
    yl = -dx * s + dy * c
    pl = wrap(phi - f.mu)
    if f.mirrored:
        return xl, -yl, -pl
    return xl, yl, pl


@dataclass(frozen=True)
class PassageTracker:
    """A route and how to follow it: ``method`` is ``straight`` (PGR-S), ``arc`` (PGR-A) or
    ``lookahead`` (improved PGR-A); ``frame_interval`` is d_t; ``width_convention`` is ``inside``
    (single arc: W1 inside) or ``left`` (routes: W1 left of travel)."""

    route: Route
    params: PGRSParams
    method: str = "lookahead"
    frame_interval: float = param(
        "frame_interval",
        "d_t: the local frame is re-established this often (arc laws)",
        units="s",
        default=0.1,
        lo=0.0,
        hi=1e4,
        note="control_period <= frame_interval",
    )
    width_convention: str = "left"

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ParameterError("method", self.method, " / ".join(METHODS))
        validate_fields(self)
        if self.width_convention not in ("inside", "left"):
            raise ParameterError("width_convention", self.width_convention, '"inside" or "left"')
        for i, p in enumerate(self.route.pieces):
            if isinstance(p, Arc):
                inner = self.params.W1 if (self.width_convention == "inside" or p.sigma > 0) else self.params.W2
                if inner >= p.radius:
                    raise ParameterError(
                        f"W1 (inside half-width) of piece {i + 1}",
                        inner,
                        f"below the arc radius {p.radius:g} m (W1 < r)",
                    )

    def check_period(self, control_period: float) -> None:
        """The frame is re-established at most every control period."""
        if self.frame_interval < control_period - 1e-12:
            raise ParameterError(
                "frame_interval", self.frame_interval, f"frame_interval >= control_period = {control_period!r}"
            )

    def widths(self, piece) -> tuple[float, float]:
        """(left, right) half-widths of the passage along ``piece``."""
        p = self.params
        if self.width_convention == "inside" and isinstance(piece, Arc) and piece.sigma < 0:
            return p.W2, p.W1
        return p.W1, p.W2

    def local_params(self, piece) -> PGRSParams:
        """PGR-S parameters in the piece's local frame (local y > 0: left, or inside when mirrored)."""
        left, right = self.widths(piece)
        if isinstance(piece, Arc) and piece.sigma < 0:  # mirrored: local +y is the right
            left, right = right, left
        if (left, right) == (self.params.W1, self.params.W2):
            return self.params
        from dataclasses import replace

        return replace(self.params, W1=left, W2=right)

    def frame(self, piece, x: float, y: float) -> Frame:
        if isinstance(piece, Line):
            return line_frame(piece)
        return arc_frame(piece, x, y, self.method == "lookahead")


def passage_command(tracker: PassageTracker, piece, frame: Frame, lp: PGRSParams, model, pose):
    """(u1, u2 commanded) of PGR-S in ``frame`` for the world pose; u2 a turn rate or a car's steering."""
    x, y, th = pose
    _, yl, pl = to_local(frame, x, y, th)
    u1, w = pgr_straight(yl, pl, lp)
    if frame.mirrored:
        w = -w
    if isinstance(model, Car):
        return u1, car_steering(u1, w, model.wheelbase)
    return u1, w
