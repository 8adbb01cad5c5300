"""Passage tracking (Chapter 3): PGR-S on lines and PGR-A on arcs, chained over a route, with input
disturbance and tracking metrics. The frames and the law are :mod:`pgr.library.laws.pgr_arc`.

**Hand-over.** The robot is handed to the next piece when its progress along the current piece
(arc length of its projection, followed continuously) reaches the piece's length; the new frame is
set at once. The S-shape (Section 3.3.4) switches at the midpoint p of the centres (3-15), (3-16).

**Disturbance** (Table 3.4): e1 ~ U[u1 range] is added to u1 and e2 ~ U[u2 range] to u2 (the turn
rate of the two-wheeled robot, the steering angle of the car) at every control period, from a
seeded ``numpy.random.Generator``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pgr.library.geometry.pose import as_pose
from pgr.library.geometry.routes import Arc
from pgr.library.hybrid.events import Event, EventKind, EventLog, Outcome
from pgr.library.hybrid.rules import steps_until_timeout
from pgr.library.laws.pgr_arc import PassageTracker, passage_command
from pgr.library.models import Car, Unicycle
from pgr.library.params import param, validate_fields
from pgr.library.resources import check_recording
from pgr.library.simulation.result import Recorder, SimulationResult
from pgr.library.simulation.settings import check_run

__all__ = ["Disturbance", "PassageMetricsSpec", "simulate_passage", "passage_metrics"]


@dataclass(frozen=True)
class Disturbance:
    """Bounded uniform noise added to the inputs (Table 3.4)."""

    u1: tuple[float, float] = param(
        "u1",
        "[low, high]: uniform noise added to u1 every control period",
        kind="range",
        units="m/s",
        default=(0.0, 0.0),
    )
    u2: tuple[float, float] = param(
        "u2",
        "[low, high]: uniform noise added to u2",
        kind="range",
        units="rad/s, or rad for a car",
        default=(0.0, 0.0),
    )
    seed: int = param("seed", "seed of the noise", kind="integer", default=0, lo=0, lo_inclusive=True)

    def __post_init__(self) -> None:
        validate_fields(self)


_COLUMNS = ("t", "x", "y", "theta", "u1", "u2", "u2_command", "cross_track", "outward", "piece", "inside_walls")


def _start_piece(piece, x: float, y: float) -> tuple[float, float]:
    """(progress, last projection) along a piece entered at (x, y)."""
    s, _ = piece.project(x, y)
    return (math.remainder(s, 2 * math.pi * piece.radius) if isinstance(piece, Arc) else s), s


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
    x, y, th = as_pose(start, "start", bounded=True)
    run = check_run(duration, control_period)
    h = run.control_period
    tracker.check_period(h)
    rng = np.random.default_rng(disturbance.seed) if disturbance else None
    pieces = tracker.route.pieces
    k_piece = 0
    piece = pieces[0]
    progress, last_s = _start_piece(piece, x, y)
    frame = tracker.frame(piece, x, y)
    lp = tracker.local_params(piece)
    n_steps = steps_until_timeout(run.duration, h)
    every = max(1, int(round(tracker.frame_interval / h)))
    rec = Recorder(_COLUMNS)
    check_recording(n_steps + 1, len(rec.names))
    log = EventLog()
    outcome = Outcome.TIMEOUT
    message = ""
    was_inside = True
    k_since_frame = 0
    for k in range(n_steps + 1):
        t = k * h
        if k_since_frame >= every:
            frame = tracker.frame(piece, x, y)
            k_since_frame = 0
        u1, u2c = passage_command(tracker, piece, frame, lp, model, (x, y, th))
        if rng is not None:
            u1 += rng.uniform(*disturbance.u1)
            u2c += rng.uniform(*disturbance.u2)
        u2 = model.apply_limits(u2c)
        if k == n_steps:  # the run ends: the robot is commanded u1 = u2 = 0
            u1, u2 = 0.0, 0.0
        _, off = piece.project(x, y)
        left, right = tracker.widths(piece)
        inside = -right <= off <= left
        outward = -piece.sigma * off if isinstance(piece, Arc) else math.nan
        rec.row(t, x, y, th, u1, u2, u2c, off, outward, k_piece, 1.0 if inside else 0.0)
        if was_inside and not inside:
            log.note(Event(t, EventKind.LEFT_PASSAGE, (x, y, th), {"piece": k_piece, "offset": off}))
        was_inside = inside
        if k == n_steps:
            log.note(Event(t, EventKind.TIMEOUT, (x, y, th)))
            message = f"ran the full {t:.2f} s"
            break
        x, y, th = model.step(x, y, th, u1, u2, h)
        k_since_frame += 1
        # progress along the current piece, followed continuously
        s, _ = piece.project(x, y)
        progress = progress + math.remainder(s - last_s, 2 * math.pi * piece.radius) if isinstance(piece, Arc) else s
        last_s = s
        if progress >= piece.length and not (isinstance(piece, Arc) and piece.closed):
            if k_piece + 1 < len(pieces):
                k_piece += 1
                piece = pieces[k_piece]
                progress, last_s = _start_piece(piece, x, y)
                frame = tracker.frame(piece, x, y)
                lp = tracker.local_params(piece)
                k_since_frame = 0
                log.note(Event(t + h, EventKind.PIECE_SWITCH, (x, y, th), {"piece": k_piece}))
            else:
                rec.row(t + h, x, y, th, 0.0, 0.0, 0.0, piece.project(x, y)[1], math.nan, k_piece, 1.0)
                outcome = Outcome.CONVERGED
                log.note(Event(t + h, EventKind.ROUTE_COMPLETED, (x, y, th)))
                message = f"completed the route at t = {t + h:.2f} s"
                break
    return rec.result(outcome, log, message, model=model, route=tracker.route)


@dataclass(frozen=True)
class PassageMetricsSpec:
    """How the tracking metrics of a passage run are taken ([metrics] of a scenario)."""

    settle_time: float = param(
        "settle_time",
        "tracking metrics are taken after this time",
        units="s",
        default=5.0,
        lo=0.0,
        lo_inclusive=True,
    )
    band: float = param(
        "band",
        "half-width of the band around the path for band_entry_s / band_settle_s",
        units="m",
        default=0.1,
        lo=0.0,
    )
    convergence_tolerance: float = param(
        "convergence_tolerance",
        "converged_to_path when |offset| stays below this over the last 10 s",
        units="m",
        default=0.01,
        lo=0.0,
    )

    def __post_init__(self) -> None:
        validate_fields(self)


def passage_metrics(
    r: SimulationResult, settle_time: float = 5.0, band: float = 0.1, convergence_tolerance: float = 0.01
) -> dict:
    """Tracking metrics after ``settle_time`` s (the dissertation reads its fluctuations after 5 s).

    ``cross_track_*``: |offset from the path| after the settling time (mean, RMS, max);
    ``cross_track_mean_signed_m``: mean offset (left positive); ``outward_mean_m``: mean d - r on
    arcs (positive: outside the arc); ``outside_fraction``: share of samples outside the arc;
    ``inside_walls``: the robot stayed between the walls for the whole run; ``u1_fluctuation``,
    ``u2_fluctuation``: peak-to-peak range of u1 and u2 after the settling time; ``band_entry_s``:
    first time |offset| <= band; ``band_settle_s``: time after which it stays within the band
    (None if never); ``sign_changes``: crossings of the path after the settling time (oscillation);
    ``converged_to_path``: |offset| below ``convergence_tolerance`` over the last 10 s.
    """
    spec = PassageMetricsSpec(settle_time, band, convergence_tolerance)  # the declared ranges
    settle_time, band = spec.settle_time, spec.band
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
        "converged_to_path": bool(np.abs(e[t >= t[-1] - 10.0]).max() <= spec.convergence_tolerance),
        "convergence_tolerance_m": spec.convergence_tolerance,
    }
