"""Batch engine: PGR-O to the origin for many starts at once, with the full hybrid behaviour.

One semantics with the single-run simulator: the NumPy engine evaluates, on arrays of robots, the
same functions the :class:`pgr.Regulator` evaluates for one robot: the law
(:func:`pgr.laws.pgr_origin.origin_evaluate`), the model's saturation and exact arc
(:mod:`pgr.models`), the rules and their order (:mod:`pgr.hybrid.rules`) and the switching formulas
(:func:`pgr.hybrid.switching.switch_stopped`). The C kernel (:mod:`pgr.batch.kernel`) is their one
hand copy, vectorised across robots. Per run it returns the outcome, the number of stops and
switches, the time at the end and the final pose; it never stores trajectories, so memory is a few
tens of bytes a run.

Engines:

``c``       the C kernel, vectorised across robots by gcc with glibc's vector math (libmvec) and
            threaded with OpenMP, compiled on first use and cached (:mod:`pgr.batch.kernel`).
``numpy``   the shared formulas on NumPy arrays (portable, no compiler, one core).
``auto``    ``c`` if it can be built here, else ``numpy``.

The C kernel evaluates the car's turn rate without atan/tan: with u2 = atan2(L w sign(u1), |u1|)
(4-15), tan(u2) = L w / u1, so theta' = u1 tan(sat(u2)) / L = clamp(w, -|u1| tan(u2max) / L, ...),
the same number up to rounding. Gain switches happen between chunks of samples: a stopped robot
waits, its own clock (``steps``) does not advance, and it restarts from the stop pose at its own
time, as the Regulator does.
"""

from __future__ import annotations

import ctypes
import math
import time
from dataclasses import dataclass

import numpy as np

from ..engines.single import check_run
from ..errors import PgrError
from ..hybrid.events import Outcome, StatusCode
from ..hybrid.rules import Termination, evaluate, reversal, start_heading, steps_until_timeout, y_axis_crossing
from ..hybrid.switching import SwitchingConfig, check_restart_speed, switch_stopped
from ..laws.pgr_origin import PGROriginGains, origin_evaluate, speed_and_turn_demand
from ..limits import check_threads
from ..models import Car, Unicycle, arc_step
from ..params import POSE_RANGE, pose_problem
from .kernel import Params, kernel_available, kernel_error, load_kernel

__all__ = ["BatchResult", "simulate_batch", "kernel_available", "OUTCOME_CODES", "ENGINES"]

ENGINES = ("auto", "c", "numpy")
#: outcome codes in :attr:`BatchResult.outcome`
OUTCOME_CODES = {int(StatusCode[o.name]): str(o) for o in Outcome}
#: a stopped robot that will not restart (no strategy, no switch left, or the switch failed)
_FINAL_STOP = 4.0
#: the working set is compacted when fewer than this share of its robots is still running
_COMPACT_BELOW = 0.85


@dataclass
class BatchResult:
    """Per-run results of a batch (arrays of length ``len(starts)``)."""

    outcome: np.ndarray  # uint8 codes, OUTCOME_CODES
    time: np.ndarray  # s at the end of each run
    stops: np.ndarray  # singular stops
    switches: np.ndarray  # gain switches
    crossings: np.ndarray  # y-axis crossings
    final_pose: np.ndarray  # (N, 3)
    final_lambda1: np.ndarray
    final_lambda2: np.ndarray
    first_stop: np.ndarray  # (N, 3): pose of the first singular stop (NaN where none)
    steps: int  # robot-steps simulated in all
    seconds: float
    engine: str

    def outcome_names(self) -> np.ndarray:
        return np.array([OUTCOME_CODES[int(c)] for c in self.outcome])

    def fraction(self, name: str) -> float:
        code = {v: k for k, v in OUTCOME_CODES.items()}[name]
        return float(np.mean(self.outcome == code)) if len(self.outcome) else 0.0


def kernel_params(model, gains: PGROriginGains, h: float, n_steps: int, term: Termination) -> Params:
    """The C kernel's parameter block for a run."""
    is_car = isinstance(model, Car)
    return Params(
        gains.n,
        gains.lam,
        model.wheelbase if is_car else 1.0,
        math.tan(model.steer_limit) if is_car else 0.0,
        1 if is_car else 0,
        h,
        float(n_steps),
        term.position_tolerance**2,
        term.heading_tolerance,
        term.stop_speed,
        term.stop_turn_rate,
        term.stop_ratio**2,
        term.capture_radius**2,
    )


class _Lanes:
    """The state of the robots still running (a working set, compacted as robots finish)."""

    ARRAYS = ("x", "y", "th", "lam1", "lam2", "status", "steps", "crossings", "u1_at_stop", "u1_sign")

    def __init__(self, starts: np.ndarray, gains: PGROriginGains) -> None:
        N = len(starts)
        self.ids = np.arange(N)
        self.x = np.ascontiguousarray(starts[:, 0]).copy()
        self.y = np.ascontiguousarray(starts[:, 1]).copy()
        self.th = np.ascontiguousarray(starts[:, 2]).copy()
        self.lam1 = np.full(N, gains.lam1)
        self.lam2 = np.full(N, gains.lam2)
        # every per-robot array is float64 (the kernel vectorises only then; counts are exact to 2^53)
        for name in ("status", "steps", "crossings", "u1_at_stop", "u1_sign"):
            setattr(self, name, np.zeros(N))
        self.out = {k: np.zeros(N) for k in self.ARRAYS[:8]}

    def write_back(self, sel) -> None:
        for k in self.out:
            self.out[k][self.ids[sel]] = getattr(self, k)[sel]

    def compact(self, keep) -> None:
        self.write_back(~keep)
        self.ids = self.ids[keep]
        for k in self.ARRAYS:
            setattr(self, k, np.ascontiguousarray(getattr(self, k)[keep]))


def numpy_chunk(model, gains: PGROriginGains, term: Termination, h: float, duration: float, chunk: int, s: _Lanes):
    """Up to ``chunk`` samples of every running robot, with the shared formulas on arrays."""
    n, lam = gains.n, gains.lam
    L = model.wheelbase if isinstance(model, Car) else None
    idx = np.flatnonzero(s.status == 0)
    with np.errstate(all="ignore"):
        for _ in range(chunk):
            if len(idx) == 0:
                break
            x, y, th, l1, l2 = s.x[idx], s.y[idx], s.th[idx], s.lam1[idx], s.lam2[idx]
            u1, u2c, rho, _ = origin_evaluate(x, y, th, n, lam, l1, l2, L)
            u2 = model.apply_limits(u2c)
            omega = model.turn_rate(u1, u2)
            code, _ = evaluate(x, y, th, u1, omega, rho, s.steps[idx] * h, duration, term)
            go = code == StatusCode.DRIVING
            xn, yn, tn = arc_step(x, y, th, u1, omega, h)
            s.status[idx] = code
            s.u1_at_stop[idx] = np.where(code == StatusCode.STOPPED, u1, s.u1_at_stop[idx])
            _, sign = reversal(s.u1_sign[idx], u1)  # the sign memory of the reversal rule
            s.u1_sign[idx] = np.where(go, sign, s.u1_sign[idx])
            gi = idx[go]
            s.x[gi], s.y[gi], s.th[gi] = xn[go], yn[go], tn[go]
            s.steps[gi] += 1.0
            s.crossings[gi] += y_axis_crossing(x[go], xn[go], yn[go], term)
            idx = gi


def simulate_batch(
    model: Unicycle | Car,
    gains: PGROriginGains,
    starts,
    *,
    duration: float,
    control_period: float,
    termination: Termination | None = None,
    switching: SwitchingConfig | None = None,
    engine: str = "auto",
    threads: int | None = None,
    chunk: int = 64,
) -> BatchResult:
    """Run PGR-O from every start in ``starts`` (shape (N, 3)); see the module docstring."""
    if engine not in ENGINES:
        raise PgrError(f"engine = {engine!r}: unknown (allowed: {', '.join(ENGINES)})")
    starts = np.asarray(starts, dtype=np.float64)
    if starts.ndim != 2 or starts.shape[1] != 3:
        raise PgrError(f"starts must have shape (N, 3), not {starts.shape}")
    if not np.isfinite(starts).all():
        raise PgrError("starts must be finite numbers")
    if len(starts) and pose_problem(*np.abs(starts).max(axis=0).tolist()) is not None:
        raise PgrError(f"starts must be within {POSE_RANGE}")
    term = termination or Termination()
    sw = switching or SwitchingConfig()
    check_restart_speed(sw, term)
    run = check_run(duration, control_period)
    h, duration = run.control_period, run.duration
    n_steps = steps_until_timeout(duration, h)
    lib = None
    if engine in ("auto", "c"):
        lib = load_kernel()
        if lib is None and engine == "c":
            raise PgrError(f"the C engine is not available here: {kernel_error()}")
    used = "c" if lib is not None else "numpy"
    threads = check_threads(threads)  # 1 .. limits.MAX_THREADS
    N = len(starts)
    # the Regulator's rule for the first heading; the final heading is reported on the start's branch
    turns = starts[:, 2] - start_heading(starts[:, 2])
    starts = starts.copy()
    starts[:, 2] -= turns
    s = _Lanes(starts, gains)
    stops = np.zeros(N, dtype=np.int32)
    switches = np.zeros(N, dtype=np.int32)
    first_stop = np.full((N, 3), np.nan)
    p = kernel_params(model, gains, h, n_steps, term)
    t0 = time.perf_counter()
    while True:
        if lib is not None:
            lib.pgr_batch_chunk(
                len(s.ids),
                ctypes.byref(p),
                chunk,
                threads,
                s.x,
                s.y,
                s.th,
                s.lam1,
                s.lam2,
                s.status,
                s.steps,
                s.crossings,
                s.u1_at_stop,
                s.u1_sign,
            )
        else:
            numpy_chunk(model, gains, term, h, duration, chunk, s)
        st = np.flatnonzero(s.status == StatusCode.STOPPED)
        if len(st):
            rid = s.ids[st]
            new = st[stops[rid] == 0]
            first_stop[s.ids[new]] = np.column_stack([s.x[new], s.y[new], s.th[new]])
            stops[rid] += 1
            count = switches[rid]
            restart = switch_stopped(
                st, s.x, s.y, s.th, s.lam1, s.lam2, count, s.u1_at_stop, s.u1_sign, gains, sw, model, term.stop_speed
            )
            switches[rid] = count
            s.status[st] = np.where(restart, 0.0, _FINAL_STOP)
        running = s.status == 0
        if not running.any():
            s.write_back(np.ones(len(s.ids), dtype=bool))
            break
        if running.mean() < _COMPACT_BELOW:  # compacting costs a copy: only when enough lanes are idle
            s.compact(running)
    seconds = time.perf_counter() - t0
    out = s.out
    status = out["status"]
    steps = out["steps"]
    return BatchResult(
        outcome=np.where(status == _FINAL_STOP, StatusCode.STOPPED, status).astype(np.uint8),
        time=steps * h,
        stops=stops,
        switches=switches,
        crossings=out["crossings"].astype(np.int64),
        final_pose=np.column_stack([out["x"], out["y"], out["th"] + turns]),
        final_lambda1=out["lam1"],
        final_lambda2=out["lam2"],
        first_stop=first_stop,
        steps=int(steps.sum()),
        seconds=seconds,
        engine=used,
    )


def bare_numpy_steps(model: Car, gains: PGROriginGains, x, y, th, h: float, n_steps: int):
    """The NumPy contender of the benchmark: the car step with saturation and no rules. The law and
    the exact arc are the shared formulas; the saturated turn rate is the C kernel's identity
    theta' = clamp(w, +-|u1| tan(u2max) / L), which saves NumPy an arctan2 and a tan."""
    n, lam, l1, l2 = gains.n, gains.lam, gains.lam1, gains.lam2
    k = math.tan(model.steer_limit) / model.wheelbase
    with np.errstate(all="ignore"):
        for _ in range(n_steps):
            u1, w = speed_and_turn_demand(x, y, th, n, lam, l1, l2)
            lim = np.abs(u1) * k
            x, y, th = arc_step(x, y, th, u1, np.clip(w, -lim, lim), h)
    return x, y, th
