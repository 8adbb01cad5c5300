"""Passage tracking: PGR-S on lines, PGR-A (3-3)-(3-9) and the adjustable look-ahead (3-10)-(3-14)
on arcs, chained over a route, with input disturbance and tracking metrics (Chapter 3).

**Frames.** PGR-S runs in a local frame whose x-axis is the passage direction. For an arc the frame
is re-established every ``frame_interval`` (d_t) and frozen in between (Fig. 3.3), so at d_t = 1 s
the path becomes a chain of straight pieces, as Section 3.3.2 observes; the motion itself is
integrated every control period.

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

**Hand-over.** The robot is handed to the next piece when its progress along the current piece
(arc length of its projection, followed continuously) reaches the piece's length; the new frame is
set at once. The S-shape (Section 3.3.4) switches at the midpoint p of the centres (3-15), (3-16).

**Car-like robots** (beyond the dissertation): the law's turn rate omega is turned into the steering
angle atan(L omega / u1) (written atan2(L omega sign(u1), |u1|)), which the car's saturation then
clips. A car follows an arc only if its minimum turning radius is below the arc's radius, with
margin for the corrections.

**Disturbance** (Table 3.4): e1 ~ U[u1 range] is added to u1 and e2 ~ U[u2 range] to u2 (the turn
rate of the two-wheeled robot, the steering angle of the car) at every control period, from a
seeded ``numpy.random.Generator``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._validate import positive, real
from .errors import ParameterError
from .models import Car, Unicycle
from .passages import Arc, Line, Route
from .simulation import Event, SimulationResult
from .straight import PGRSParams, pgr_straight

__all__ = [
    "Frame",
    "Disturbance",
    "PassageTracker",
    "arc_frame",
    "line_frame",
    "to_local",
    "simulate_passage",
    "passage_metrics",
    "METHODS",
]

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
    pl = math.remainder(phi - f.mu, 2.0 * math.pi)
    if f.mirrored:
        return xl, -yl, -pl
    return xl, yl, pl


@dataclass(frozen=True)
class Disturbance:
    """Bounded uniform noise added to the inputs (Table 3.4)."""

    u1: tuple[float, float] = (0.0, 0.0)
    u2: tuple[float, float] = (0.0, 0.0)
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("u1", "u2"):
            lo, hi = (real(f"{name} low", getattr(self, name)[0]), real(f"{name} high", getattr(self, name)[1]))
            if lo > hi:
                raise ParameterError(name, getattr(self, name), "[low, high] with low <= high")
            object.__setattr__(self, name, (lo, hi))
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ParameterError("seed", self.seed, "an integer >= 0")


@dataclass(frozen=True)
class PassageTracker:
    """A route and how to follow it: ``method`` is ``straight`` (PGR-S), ``arc`` (PGR-A) or
    ``lookahead`` (improved PGR-A); ``frame_interval`` is d_t; ``width_convention`` is ``inside``
    (single arc: W1 inside) or ``left`` (routes: W1 left of travel)."""

    route: Route
    params: PGRSParams
    method: str = "lookahead"
    frame_interval: float = 0.1
    width_convention: str = "left"

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ParameterError("method", self.method, " / ".join(METHODS))
        object.__setattr__(self, "frame_interval", positive("frame_interval", self.frame_interval, 1e4))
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


def _steering(model, u1: float, omega: float) -> float:
    if isinstance(model, Car):
        n = model.wheelbase * omega
        return math.atan2(n if u1 >= 0 else -n, abs(u1))
    return omega


def simulate_passage(
    model: Unicycle | Car,
    tracker: PassageTracker,
    start,
    *,
    duration: float,
    control_period: float,
    disturbance: Disturbance | None = None,
) -> SimulationResult:
    """Follow ``tracker.route`` from ``start`` for ``duration`` s (then u1 = u2 = 0, as in Section 3.3).

    Outcome ``converged`` when an open route is completed (event ``route_completed``), else
    ``timeout`` at the end of the duration. Extra columns: ``cross_track`` (offset from the current
    piece, positive to the left of travel), ``outward`` (d - r on arcs, NaN on lines), ``piece``
    (index), ``inside_walls`` (1/0).
    """
    x, y, th = (float(v) for v in start)
    if not all(math.isfinite(v) for v in (x, y, th)):
        raise ParameterError("start", start, "[x, y, theta] of finite numbers")
    duration = positive("duration", duration, 1e7)
    h = positive("control_period", control_period, 1e3)
    if h > duration:
        raise ParameterError("control_period", control_period, f"0 < control_period <= duration ({duration:g})")
    if tracker.frame_interval < h - 1e-12:
        raise ParameterError("frame_interval", tracker.frame_interval, f"frame_interval >= control_period ({h:g} s)")
    rng = np.random.default_rng(disturbance.seed) if disturbance else None
    route = tracker.route
    pieces = route.pieces
    k_piece = 0
    piece = pieces[0]
    s0, _ = piece.project(x, y)
    progress = math.remainder(s0, 2 * math.pi * piece.radius) if isinstance(piece, Arc) else s0
    last_s = s0
    frame = tracker.frame(piece, x, y)
    lp = tracker.local_params(piece)
    n_steps = int(math.ceil(duration / h - 1e-9))
    every = max(1, int(round(tracker.frame_interval / h)))
    cols = {
        k: []
        for k in ("t", "x", "y", "theta", "u1", "u2", "u2_command", "cross_track", "outward", "piece", "inside_walls")
    }
    events: list[Event] = []
    counts: dict[str, int] = {}
    outcome = "timeout"
    message = ""
    was_inside = True
    k_since_frame = 0
    for k in range(n_steps + 1):
        t = k * h
        if k_since_frame >= every:
            frame = tracker.frame(piece, x, y)
            k_since_frame = 0
        _, yl, pl = to_local(frame, x, y, th)
        u1, w = pgr_straight(yl, pl, lp)
        if frame.mirrored:
            w = -w
        u2c = _steering(model, u1, w)
        if rng is not None:
            u1 += rng.uniform(*disturbance.u1)
            u2c += rng.uniform(*disturbance.u2)
        u2 = model.apply_limits(u2c)
        if k == n_steps:  # the run ends: the robot is commanded u1 = u2 = 0
            u1, u2 = 0.0, 0.0
        s, off = piece.project(x, y)
        left, right = tracker.widths(piece)
        inside = -right <= off <= left
        for name, v in (
            ("t", t),
            ("x", x),
            ("y", y),
            ("theta", th),
            ("u1", u1),
            ("u2", u2),
            ("u2_command", u2c),
            ("cross_track", off),
            ("outward", -piece.sigma * off if isinstance(piece, Arc) else math.nan),
            ("piece", k_piece),
            ("inside_walls", 1.0 if inside else 0.0),
        ):
            cols[name].append(v)
        if was_inside and not inside:
            events.append(Event(t, "left_passage", (x, y, th), {"piece": k_piece, "offset": off}))
            counts["left_passage"] = counts.get("left_passage", 0) + 1
        was_inside = inside
        if k == n_steps:
            events.append(Event(t, "timeout", (x, y, th)))
            counts["timeout"] = 1
            message = f"ran the full {t:.2f} s"
            break
        x, y, th = model.step(x, y, th, u1, u2, h)
        k_since_frame += 1
        # progress along the current piece, followed continuously
        s, _ = piece.project(x, y)
        if isinstance(piece, Arc):
            progress += math.remainder(s - last_s, 2 * math.pi * piece.radius)
        else:
            progress = s
        last_s = s
        if progress >= piece.length and not (isinstance(piece, Arc) and piece.closed):
            if k_piece + 1 < len(pieces):
                k_piece += 1
                piece = pieces[k_piece]
                s, _ = piece.project(x, y)
                progress = math.remainder(s, 2 * math.pi * piece.radius) if isinstance(piece, Arc) else s
                last_s = s
                frame = tracker.frame(piece, x, y)
                lp = tracker.local_params(piece)
                k_since_frame = 0
                events.append(Event(t + h, "piece_switch", (x, y, th), {"piece": k_piece}))
                counts["piece_switch"] = counts.get("piece_switch", 0) + 1
            else:
                for name, v in (
                    ("t", t + h),
                    ("x", x),
                    ("y", y),
                    ("theta", th),
                    ("u1", 0.0),
                    ("u2", 0.0),
                    ("u2_command", 0.0),
                    ("cross_track", piece.project(x, y)[1]),
                    ("outward", math.nan),
                    ("piece", k_piece),
                    ("inside_walls", 1.0),
                ):
                    cols[name].append(v)
                outcome = "converged"
                events.append(Event(t + h, "route_completed", (x, y, th)))
                counts["route_completed"] = 1
                message = f"completed the route at t = {t + h:.2f} s"
                break
    arr = {k: np.asarray(v, dtype=float) for k, v in cols.items()}
    return SimulationResult(
        t=arr["t"],
        x=arr["x"],
        y=arr["y"],
        theta=arr["theta"],
        u1=arr["u1"],
        u2=arr["u2"],
        u2_command=arr["u2_command"],
        lyapunov=np.full_like(arr["t"], np.nan),
        outcome=outcome,
        events=events,
        message=message,
        event_counts=counts,
        extra={k: arr[k] for k in ("cross_track", "outward", "piece", "inside_walls")},
    )


def passage_metrics(r: SimulationResult, settle_time: float = 5.0, band: float = 0.1) -> dict:
    """Tracking metrics after ``settle_time`` s (the dissertation reads its fluctuations after 5 s).

    ``cross_track_*``: |offset from the path| after the settling time (mean, RMS, max);
    ``cross_track_mean_signed_m``: mean offset (left positive); ``outward_mean_m``: mean d - r on
    arcs (positive: outside the arc); ``outside_fraction``: share of samples outside the arc;
    ``inside_walls``: the robot stayed between the walls for the whole run; ``u1_fluctuation``,
    ``u2_fluctuation``: peak-to-peak range of u1 and u2 after the settling time; ``band_entry_s``:
    first time |offset| <= band; ``band_settle_s``: time after which it stays within the band
    (None if never); ``sign_changes``: crossings of the path after the settling time (oscillation).
    """
    settle_time = real("settle_time", settle_time)
    band = positive("band", band)
    e = r.extra["cross_track"]
    t = r.t
    m = t >= settle_time
    if r.t[-1] > 0 and m.sum() < 2:
        m = t >= 0.0
    # the final sample carries u1 = u2 = 0 (the stop at the end of the run): leave it out
    mu = m.copy()
    if len(mu) > 1:
        mu[-1] = False
    ae = np.abs(e[m])
    inband = np.abs(e) <= band
    entry = float(t[np.argmax(inband)]) if inband.any() else None
    settle = None
    if inband[-1]:
        out_idx = np.flatnonzero(~inband)
        settle = float(t[out_idx[-1] + 1]) if len(out_idx) else 0.0
    outward = r.extra["outward"][m]
    ow = outward[np.isfinite(outward)]
    sgn = np.sign(e[m])
    sgn = sgn[sgn != 0]
    return {
        "settle_time_s": settle_time,
        "band_m": band,
        "cross_track_mean_m": float(ae.mean()) if len(ae) else None,
        "cross_track_rmse_m": float(np.sqrt(np.mean(e[m] ** 2))) if len(ae) else None,
        "cross_track_max_m": float(ae.max()) if len(ae) else None,
        "cross_track_mean_signed_m": float(e[m].mean()) if len(ae) else None,
        "outward_mean_m": float(ow.mean()) if len(ow) else None,
        "outside_fraction": float((ow > 0).mean()) if len(ow) else None,
        "inside_walls": bool(r.extra["inside_walls"].min() > 0.5),
        "u1_fluctuation": float(np.ptp(r.u1[mu])) if mu.any() else None,
        "u2_fluctuation": float(np.ptp(r.u2[mu])) if mu.any() else None,
        "band_entry_s": entry,
        "band_settle_s": settle,
        "sign_changes": int(np.count_nonzero(np.diff(sgn))) if len(sgn) > 1 else 0,
    }
