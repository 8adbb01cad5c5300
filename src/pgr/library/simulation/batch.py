"""Batch engine: PGR-O to the origin for many starts at once, with the full hybrid behaviour.

One semantics with the single-run simulator: the NumPy engine evaluates, on arrays of robots, the
same functions the :class:`pgr.Regulator` evaluates for one robot: the law
(:func:`pgr.library.laws.pgr_origin.origin_evaluate`), the model's saturation and exact arc
(:mod:`pgr.library.models`), the rules and their order (:mod:`pgr.library.hybrid.rules`) and the switching formulas
(:func:`pgr.library.hybrid.switching.switch_stopped`). The C kernel (:mod:`pgr.library.simulation.kernel`) is their one
hand copy, vectorised across robots. Per run it returns the outcome, the number of stops and
switches, the time at the end and the final pose; it never stores trajectories, so memory is a few
tens of bytes a run.

Engines:

``c``       the C kernel, vectorised across robots by gcc with glibc's vector math (libmvec),
            compiled on first use and cached (:mod:`pgr.library.simulation.kernel`).
``numpy``   the shared formulas on NumPy arrays (portable, no compiler, one core).
``auto``    ``c`` if it can be built here, else ``numpy``.

The C kernel evaluates the car's turn rate without atan/tan: with u2 = atan2(L w sign(u1), |u1|)
(4-15), tan(u2) = L w / u1, so theta' = u1 tan(sat(u2)) / L = clamp(w, -|u1| tan(u2max) / L, ...),
the same number up to rounding. Gain switches happen between chunks of samples: a stopped robot
waits, its own clock (``steps``) does not advance, and it restarts from the stop pose at its own
time, as the Regulator does.

Threads: ``threads`` workers (Python threads; the kernel releases the GIL), each driving its own
lanes (:data:`LANES` robots) with the one-threaded kernel and taking the next starts of a shared
queue into the lanes of its finished robots. Each worker also holds a reserve (:data:`RESERVE` of
its lanes) of robots ready to run: inside a chunk, a lane whose robot ends, stops or starts a
manoeuvre takes the next of them at the kernel's next segment (16 samples), and the robot that left
waits in the reserve for the driver, so a stop no longer leaves its lane idle until the chunk ends
and chunks can be long (512 samples: the driver's work between chunks is an eighth of what it was
at 64; on pgr bench's workload 2.4-2.9 % of the process's CPU against 3.3-4.1 % at 256, the same results).
Where the reserve has no ready robot, the kernel moves the running robots of a block to its first lanes
(explicit vector builds), so that no vector runs with idle lanes; the driver finds its robots by their id row.
No barrier joins the workers between chunks: the
driver's work between chunks (switches, manoeuvre plans) runs in parallel, a worker that the
machine deschedules does not hold the others up, and the lanes stay full until the queue is empty.
The last worker still driving robots once the queue is empty runs its kernel on every thread (its
blocks of lanes shared out by OpenMP), so that the CPUs of the workers that ended do not idle.
A batch of fewer than :data:`MIN_STARTS_PER_THREAD` starts a thread runs on fewer threads. A robot's
result does not depend on the lanes it runs in or on the robots beside it.
"""

from __future__ import annotations

import ctypes
import math
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np

from pgr.library.errors import PgrError
from pgr.library.geometry.pose import TWO_PI, from_frame, to_frame
from pgr.library.hybrid.events import Outcome, StatusCode
from pgr.library.hybrid.manoeuvre import piece_commands, plan_manoeuvres
from pgr.library.hybrid.rules import (
    Termination,
    chattering,
    evaluate,
    heading_turns,
    reversal,
    start_heading,
    steps_until_timeout,
    timed_out,
    y_axis_crossing,
)
from pgr.library.hybrid.state import KERNEL_ARGS, RESULT_ROWS, ROWS
from pgr.library.hybrid.switching import SwitchingConfig, switch_stopped
from pgr.library.laws.pgr_origin import PGROrigin, PGROriginGains, origin_evaluate, speed_and_turn_demand
from pgr.library.models import Car, Unicycle, arc_step
from pgr.library.resources import BATCH_CHUNK, BATCH_LANES, check_threads
from pgr.library.results import Result
from pgr.library.simulation.kernel import Params, kernel_available, kernel_error, load_kernel, state_stride
from pgr.library.simulation.settings import RunSpec, check_starts, require_spec

__all__ = ["BatchResult", "simulate_batch", "kernel_available", "OUTCOME_CODES", "ENGINES"]

ENGINES = ("auto", "c", "numpy")
#: outcome codes in :attr:`BatchResult.outcome`
OUTCOME_CODES = {int(StatusCode[o.name]): str(o) for o in Outcome}
#: a stopped robot that will not restart (no strategy, no switch left, or the switch failed)
_FINAL_STOP = 4.0
#: StatusCode.STOPPED as a float (an IntEnum in a NumPy comparison costs twice a float's time)
_STOPPED = float(StatusCode.STOPPED)
#: a robot in a manoeuvre of the complete strategy (played by :class:`_Manoeuvres`, not the kernel)
_MANOEUVRE = 5.0
#: a column of a worker's state without a robot (its robot's result is written back)
_EMPTY = 6.0
#: the working set is compacted when fewer than this share of its robots is still running
_COMPACT_BELOW = 0.85
#: robots a worker drives at once (its lanes): the kernel runs them in blocks that stay in cache, and the
#: driver's work between chunks is spread over this many robots
LANES = 16384
#: a worker's reserve (robots ready to take a lane inside the kernel), as a share of its lanes: the robots that
#: started together tend to end together (most of pgr bench's time out at the same clock), so the reserve must
#: cover many lanes at once (docs/performance.md, "A reserve of ready robots")
RESERVE = 0.5
#: starts a worker needs at least: a smaller batch runs on fewer threads, since below it a second worker costs
#: more than it brings (benchmarks/bench_scaling.py; docs/performance.md, "A second worker from 1,024 starts")
MIN_STARTS_PER_THREAD = 512


@dataclass(kw_only=True)
class BatchResult(Result):
    """Per-start results of a batch (arrays of length ``len(starts)``), a :class:`pgr.library.results.Result`:
    ``outcome`` holds the codes of :data:`OUTCOME_CODES` (``outcome_names()`` the words), ``success`` is True
    where a start converged, ``message`` counts them. ``spec`` is the run the batch made."""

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
    reversals: np.ndarray | None = None  # sign changes of u1
    path_length: np.ndarray | None = None  # m driven (sum of |u1| h)
    peak_steer: np.ndarray | None = None  # rad: the car's largest |u2| applied; two-wheeled: largest |theta'|/|u1|
    manoeuvres: np.ndarray | None = None  # manoeuvres of the complete strategy
    starts: np.ndarray | None = None  # (N, 3): the starts, in the map frame as given
    spec: RunSpec | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        if not self.message:
            n = len(self.outcome)
            counts = ", ".join(f"{int(np.sum(self.outcome == c)):,} {name}" for c, name in OUTCOME_CODES.items())
            self.message = f"{n:,} starts: {counts}"

    @property
    def success(self) -> np.ndarray:
        """True where the start converged."""
        return self.outcome == StatusCode.CONVERGED

    def outcome_names(self) -> np.ndarray:
        return np.array([OUTCOME_CODES[int(c)] for c in self.outcome])

    def fraction(self, name: str) -> float:
        code = {v: k for k, v in OUTCOME_CODES.items()}[name]
        return float(np.mean(self.outcome == code)) if len(self.outcome) else 0.0


def kernel_params(
    model, gains: PGROriginGains, h: float, n_steps: int, term: Termination, config: SwitchingConfig | None = None
) -> Params:
    """The C kernel's parameter block for a run."""
    is_car = isinstance(model, Car)
    return Params(
        gains.n,
        gains.lambda_,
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
        1.0 if config is not None and config.manoeuvres else 0.0,
        float(config.max_crossings) if config is not None and config.manoeuvres else math.inf,
    )


def lane_rows(rows: int, n: int, stride: int | None = None) -> np.ndarray:
    """Room for ``rows`` per-robot arrays of ``n`` robots, as the kernel reads them best: a row an array,
    each row contiguous and starting on a cache line (a vector load then reads one line, not two), the rows
    5 cache lines apart modulo 4 KiB. Rows a multiple of 4 KiB apart (8 192 robots) put a lane's numbers in
    one L1 set and alias the kernel's loads with its stores. The engine's lanes and the bench's bare step
    (its ``limit``) both use it. ``stride`` (doubles from one row to the next; a multiple of 8): the kernel's
    own (``pgr_state_stride``), used where ``n`` robots fit in it."""
    if stride is None or n > stride:
        stride = -(-n // 512) * 512 + 40  # doubles: 320 bytes more than a multiple of 4 KiB
    buf = np.zeros(rows * stride + 8)
    first = (-buf.ctypes.data % 64) // 8
    return buf[first : first + rows * stride].reshape(rows, stride)[:, :n]


class _Lanes:
    """A worker's working set: the state of its robots, a column a robot. The first ``width`` columns are the
    kernel's lanes; the ``reserve`` columns after them hold robots ready to run (status 0: new starts, or robots
    restarted after a stop) and robots that left a lane and wait for the driver. A lane whose robot ends, stops or
    starts a manoeuvre takes a ready robot inside the kernel (``pgr_batch_chunk_refill``, which swaps the two
    columns of every row, the robot's id with them), so the lanes stay full between the driver's visits; the driver
    writes back the robots that ended, fills their columns with new starts, and moves ready robots into the lanes
    left idle. A column without a robot has status ``_EMPTY``. When the queue is empty the set is compacted as
    robots finish."""

    #: the rows, one a per-robot array, declared by the hybrid state's field list (pgr.library.hybrid.state)
    ARRAYS = ROWS
    #: the rows written back into the results (the first ones; the rest is working state)
    RESULTS = len(RESULT_ROWS)
    #: the kernel's arrays, in the order of pgr_batch_chunk's arguments
    KERNEL = KERNEL_ARGS

    def __init__(
        self, width: int, reserve: int, gains: PGROriginGains, out: np.ndarray, stride: int | None = None
    ) -> None:
        # a new robot's state: its start pose, the first gains and zeros (every per-robot array is float64: the
        # kernel vectorises only then; counts and ids are exact to 2^53)
        self.fresh = np.zeros((len(self.ARRAYS), 1))
        self.fresh[3], self.fresh[4] = gains.lambda1, gains.lambda2
        # the state as the rows of one array: a refill, a write-back or a compaction is one NumPy operation on
        # all of them, not one per array (the driver's cost between chunks is mostly per operation); its rows
        # ``stride`` doubles apart where they fit (the kernel's pgr_state_stride: the C kernel then addresses all its
        # rows from one register)
        self.kernel_stride = stride
        a = self._alloc(width + reserve)
        a[:] = self.fresh
        a[5] = _EMPTY
        self._use(a, width)
        self.out = out  # the results of all robots (shared by the workers; each writes its own robots' rows)

    def _alloc(self, n: int) -> np.ndarray:
        return lane_rows(len(self.ARRAYS), n, self.kernel_stride)

    def _use(self, a: np.ndarray, width: int) -> None:
        """Take ``a`` (contiguous rows, one an array) as the state, its first ``width`` columns the lanes: the
        rows' names and the kernel's addresses."""
        self.a, self.width, self.reserve = a, width, a.shape[1] - width
        for k, name in enumerate(self.ARRAYS):
            setattr(self, name, a[k])
        # the addresses the kernel takes, kept until the state moves (a compaction): NumPy's ctypes checks of
        # 14 arrays cost about 0.1 ms a call (measured)
        self.addresses = tuple(getattr(self, name).ctypes.data for name in self.KERNEL)
        self.stride = a.strides[0] // a.itemsize  # doubles from one row to the next (the reserve's swaps)

    def ids_of(self, sel) -> np.ndarray:
        """The robots (positions in the starts) in the columns ``sel``."""
        return self.id[sel].astype(np.int64)

    def write_back(self, sel) -> None:
        self.out[self.ids_of(sel)] = self.a[: self.RESULTS, sel].T

    def compact(self, keep) -> None:
        """Only the columns ``keep`` (robots still running or in a manoeuvre), all of them lanes, no reserve."""
        a = self._alloc(int(np.count_nonzero(keep)))
        a[:] = self.a[:, keep]
        self._use(a, a.shape[1])

    def fill(self, cols: np.ndarray, ids: np.ndarray, starts: np.ndarray) -> None:
        """Robots ``ids`` (new starts) into the columns ``cols`` (without a robot)."""
        self.a[:, cols] = self.fresh
        self.a[:3, cols] = starts[ids].T
        self.id[cols] = ids

    def lanes_from_reserve(self) -> None:
        """The lanes without a running robot take the reserve's ready robots (the columns swapped)."""
        idle = np.flatnonzero(self.status[: self.width] != 0.0)
        if len(idle) == 0:
            return
        ready = np.flatnonzero(self.status[self.width :] == 0.0)[: len(idle)] + self.width
        idle = idle[: len(ready)]
        self.a[:, idle], self.a[:, ready] = self.a[:, ready], self.a[:, idle]


class _Queue:
    """The starts not yet given to a worker, handed out under a lock in a fixed shuffled order: neighbours
    in a grid of starts end alike (a region of slow robots), so each worker gets a sample of the whole
    batch, not a region of it (docs/performance.md, "The shuffled queue and the fair share")."""

    def __init__(self, n: int, workers: int = 1) -> None:
        self.n, self.next, self.workers = n, 0, workers
        self.order = np.random.default_rng(0).permutation(n)
        self.lock = threading.Lock()

    def take(self, k: int) -> np.ndarray:
        """Up to ``k`` starts, and at most a fair share of what is left: the first worker whose lanes
        empty must not take all the rest while the others' lanes empty too (docs/performance.md, idem)."""
        with self.lock:
            a = self.next
            share = -(-(self.n - a) // self.workers)
            self.next = min(self.n, a + max(0, min(k, share)))
            b = self.next
        return self.order[a:b].copy()

    def empty(self) -> bool:
        return self.next >= self.n

    def left(self) -> int:
        """Starts not yet handed out (read without the lock: a hint, not a promise)."""
        return self.n - self.next


def numpy_chunk(
    model,
    gains: PGROriginGains,
    term: Termination,
    h: float,
    duration: float,
    chunk: int,
    s: _Lanes,
    config: SwitchingConfig | None = None,
):
    """Up to ``chunk`` samples of every running robot, with the shared formulas on arrays."""
    complete = config is not None and config.manoeuvres
    n, lambda_ = gains.n, gains.lambda_
    L = model.wheelbase if isinstance(model, Car) else None
    idx = np.flatnonzero(s.status == 0)
    with np.errstate(all="ignore"):
        for _ in range(chunk):
            if len(idx) == 0:
                break
            x, y, th, l1, l2 = s.x[idx], s.y[idx], s.theta[idx], s.lambda1[idx], s.lambda2[idx]
            u1, u2c, rho, _ = origin_evaluate(x, y, th, n, lambda_, l1, l2, L)
            u2 = model.apply_limits(u2c)
            omega = model.turn_rate(u1, u2)
            chatter = complete & chattering(
                s.crossings[idx] - s.crossings_base[idx], config.max_crossings if complete else 0
            )
            code, _ = evaluate(x, y, th, u1, omega, rho, s.steps[idx] * h, duration, term, complete, chatter)
            go = code == StatusCode.DRIVING
            xn, yn, tn = arc_step(x, y, th, u1, omega, h)
            s.status[idx] = code
            s.u1_at_stop[idx] = np.where(code == StatusCode.STOPPED, u1, s.u1_at_stop[idx])
            rev, sign = reversal(s.sign[idx], u1)
            s.sign[idx] = np.where(go, sign, s.sign[idx])
            gi = idx[go]
            _advance(s, gi, xn[go], yn[go], tn[go], u1[go], omega[go], rev[go], h, term, x[go])
            idx = gi


def _advance(s: _Lanes, gi, xn, yn, tn, u1, omega, rev, h: float, term: Termination, x_before) -> None:
    """Robots ``gi`` drove one sample to (xn, yn, tn) with (u1, omega): their clocks and counters."""
    s.x[gi], s.y[gi], s.theta[gi] = xn, yn, tn
    s.steps[gi] += 1.0
    s.crossings[gi] += y_axis_crossing(x_before, xn, yn, term)
    s.reversals[gi] += rev
    au1 = np.abs(u1)
    s.path[gi] += au1 * h
    s.kappa[gi] = np.maximum(s.kappa[gi], np.abs(omega) / np.where(au1 == 0.0, 1.0, au1) * (au1 != 0.0))


class _Manoeuvres:
    """The robots in a manoeuvre of the complete strategy, each on its own clock: the pieces' commands
    come from the function the Regulator plays (:func:`pgr.library.hybrid.manoeuvre.piece_commands`); the C
    kernel plays them (``pgr_manoeuvre_chunk``), or the NumPy twin below."""

    def __init__(self, model, config: SwitchingConfig, p: Params, duration: float, term: Termination, lib) -> None:
        self.model, self.config, self.p, self.duration, self.term, self.lib = model, config, p, duration, term, lib
        self.h = p.h
        self.ids = np.zeros(0, dtype=np.int64)  # robot ids (positions in the starts)
        self.k0 = np.zeros(0)  # the sample at which each manoeuvre started
        self.ends = np.zeros((0, 5))  # arc length at the end of each piece, padded with inf
        self.u1 = np.zeros((0, 5))  # each piece's u1 and theta'
        self.omega = np.zeros((0, 5))
        self.n = np.zeros(0)  # pieces in each manoeuvre

    def add(self, s: _Lanes, lanes) -> None:
        """Plan a manoeuvre for the robots in ``lanes`` (stalled at their current sample), all at once."""
        cfg, model = self.config, self.model
        local = np.column_stack([s.x[lanes], s.y[lanes], s.theta[lanes]])
        _, letters, lengths, r = plan_manoeuvres(local, model, cfg.staging_distance)
        # the pieces of each row without the unused ones, in order (as Manoeuvre and command_at have them)
        used = lengths != 0.0
        order = np.argsort(~used, axis=1, kind="stable")
        lengths = np.take_along_axis(lengths, order, axis=1)
        letters = np.take_along_axis(letters.astype(float), order, axis=1)
        n = used.sum(axis=1)
        width = lengths.shape[1]
        ends = np.where(np.arange(width) < n[:, None], np.cumsum(np.abs(lengths), axis=1), np.inf)
        u1, u2 = piece_commands(model, r, cfg.manoeuvre_speed, np.where(lengths > 0, 1.0, -1.0), letters)
        omega = model.turn_rate(u1, u2)
        pad = width - self.ends.shape[1]
        if pad > 0:
            self.ends = np.pad(self.ends, ((0, 0), (0, pad)), constant_values=np.inf)
            self.u1 = np.pad(self.u1, ((0, 0), (0, pad)))
            self.omega = np.pad(self.omega, ((0, 0), (0, pad)))
        self.ids = np.concatenate([self.ids, s.ids_of(lanes)])
        self.k0 = np.concatenate([self.k0, s.steps[lanes]])
        self.n = np.concatenate([self.n, n.astype(float)])
        self.ends = np.ascontiguousarray(np.vstack([self.ends, ends]))
        self.u1 = np.ascontiguousarray(np.vstack([self.u1, u1]))
        self.omega = np.ascontiguousarray(np.vstack([self.omega, omega]))
        s.status[lanes] = _MANOEUVRE

    def play(self, s: _Lanes, pos_of_id: np.ndarray, chunk: int, threads: int) -> None:
        """Up to ``chunk`` samples of every manoeuvre; a finished one hands back to PGR-O (status 0) on
        the heading's branch within [-pi, pi], as :meth:`pgr.Regulator.step` does."""
        if len(self.ids) == 0:
            return
        lane = pos_of_id[self.ids]
        state = np.zeros(len(self.ids))  # 0 playing, 1 over, 2 timed out
        if self.lib is not None:
            self.lib.pgr_manoeuvre_chunk(
                len(lane),
                ctypes.byref(self.p),
                chunk,
                self.ends.shape[1],
                self.config.manoeuvre_speed,
                lane.astype(np.float64),
                self.k0,
                self.ends,
                self.u1,
                self.omega,
                self.n,
                state,
                s.x,
                s.y,
                s.theta,
                s.steps,
                s.crossings,
                s.sign,
                s.reversals,
                s.path,
                s.kappa,
                threads,
            )
        else:
            self._play_numpy(s, lane, state, chunk)
        over = lane[state == 1.0]
        th = s.theta[over]
        shift = heading_turns(th)
        s.theta[over] = th - TWO_PI * shift
        s.turns[over] += shift
        s.crossings_base[over] = s.crossings[over]
        s.status[over] = 0.0
        s.status[lane[state == 2.0]] = float(StatusCode.TIMEOUT)
        keep = state == 0.0
        self.ids, self.k0, self.n = self.ids[keep], self.k0[keep], self.n[keep]
        self.ends, self.u1, self.omega = self.ends[keep], self.u1[keep], self.omega[keep]

    def _play_numpy(self, s: _Lanes, lane, state, chunk: int) -> None:
        h, v, term = self.h, self.config.manoeuvre_speed, self.term
        rows = np.arange(len(lane))
        with np.errstate(all="ignore"):
            for _ in range(chunk):
                ln = lane[rows]
                k = (self.ends[rows] <= ((s.steps[ln] * h - self.k0[rows] * h) * v)[:, None]).sum(axis=1)
                over = k >= self.n[rows]
                state[rows[over]] = 1.0
                tout = ~over & timed_out(s.steps[ln] * h, self.duration)
                state[rows[tout]] = 2.0
                go = ~over & ~tout
                rows, ln, k = rows[go], ln[go], k[go]
                if len(rows) == 0:
                    break
                u1, omega = self.u1[rows, k], self.omega[rows, k]
                x = s.x[ln]
                xn, yn, tn = arc_step(x, s.y[ln], s.theta[ln], u1, omega, h)
                rev, sign = reversal(s.sign[ln], u1)
                s.sign[ln] = sign
                _advance(s, ln, xn, yn, tn, u1, omega, rev, h, term, x)


def simulate_batch(
    spec: RunSpec,
    starts,
    *,
    engine: str = "auto",
    threads: int | None = None,
    chunk: int = 512,
    lanes: int = LANES,
    profile: dict | None = None,
) -> BatchResult:
    """Run the PGR-O controller of ``spec`` (a :class:`pgr.RunSpec`) from every start in ``starts`` (shape
    (N, 3)) to ``spec.goal``; see the module docstring.

    The starts and the goal are in the map frame: the starts are taken into the goal's frame
    (:func:`pgr.library.geometry.pose.to_frame`, the Regulator's transform), the engines run there, and the
    poses of the result (``final_pose``, ``first_stop``) come back in the map frame.

    ``threads`` workers (at most one per :data:`MIN_STARTS_PER_THREAD` starts) each drive ``lanes``
    robots with the one-threaded kernel, taking new starts into the lanes of finished robots; the last
    worker left runs its kernel on every thread.
    ``profile`` (a dict, optional) receives, per worker, its wall and CPU seconds (the CPU seconds of its
    thread: the time it actually ran, whatever else the machine does) and its wall and CPU seconds inside
    the kernel (``workers``: a list of dicts; ``kernel_team_cpu_seconds`` adds the CPU of the kernel's other
    threads while the worker ran alone), and the lanes of a worker (``lanes``).
    """
    spec = require_spec(spec, "simulate_batch")
    if engine not in ENGINES:
        raise PgrError(f"engine = {engine!r}: unknown (allowed: {', '.join(ENGINES)})")
    if type(spec.law) is not PGROrigin:
        raise PgrError("the batch engine evaluates PGR-O itself: a spec with another law runs in pgr.simulate")
    given = check_starts(starts)
    starts = to_frame(given, spec.goal)
    lib = None
    if engine in ("auto", "c"):
        lib = load_kernel()
        if lib is None and engine == "c":
            raise PgrError(f"the C engine is not available here: {kernel_error()}")
    threads = check_threads(threads)  # 1 .. limits.MAX_THREADS
    chunk, lanes = int(BATCH_CHUNK.check(chunk)), int(BATCH_LANES.check(lanes))
    N = len(starts)
    # the Regulator's rule for the first heading; the final heading is reported on the start's branch
    turns = starts[:, 2] - start_heading(starts[:, 2])
    starts = starts.copy()
    starts[:, 2] -= turns
    workers = max(1, min(threads, N // MIN_STARTS_PER_THREAD))
    h = spec.control_period
    ctx = _Run(
        model=spec.model,
        gains=spec.gains,
        starts=starts,
        term=spec.termination,
        sw=spec.switching,
        h=h,
        duration=spec.duration,
        chunk=chunk,
        lib=lib,
        p=kernel_params(spec.model, spec.gains, h, steps_until_timeout(spec.duration, h), spec.termination,
                        spec.switching),
        queue=_Queue(N, workers),
        out=np.zeros((N, _Lanes.RESULTS)),
        stops=np.zeros(N, dtype=np.int32),
        switches=np.zeros(N, dtype=np.int32),
        manoeuvres=np.zeros(N, dtype=np.int32),
        first_stop=np.full((N, 3), np.nan),
        pos_of_id=np.zeros(N, dtype=np.int64),
        threads=threads,
        workers=workers,
        running=workers,
    )  # fmt: skip
    width = max(1, min(int(lanes), -(-N // workers)))
    t0 = time.perf_counter()
    if workers == 1:
        records = [_drive(ctx, width)]
    else:
        with ThreadPoolExecutor(workers, thread_name_prefix="pgr-batch") as ex:
            records = list(ex.map(lambda _: _drive(ctx, width), range(workers)))
    seconds = time.perf_counter() - t0
    if profile is not None:
        profile["workers"] = records
        profile["lanes"] = width
    return _result(ctx, spec, turns, seconds, "c" if lib is not None else "numpy", given)


def _result(ctx: _Run, spec: RunSpec, turns: np.ndarray, seconds: float, engine: str, starts) -> BatchResult:
    """The batch's results from the rows the workers wrote back, the poses in the map frame again."""
    out = dict(zip(_Lanes.ARRAYS[: _Lanes.RESULTS], ctx.out.T, strict=True))  # the columns (strided views)
    status, steps, goal, model = out["status"], out["steps"], spec.goal, spec.model
    theta = out["theta"] + TWO_PI * out["turns"] + turns
    return BatchResult(
        outcome=np.where(status == _FINAL_STOP, StatusCode.STOPPED, status).astype(np.uint8),
        time=steps * spec.control_period,
        stops=ctx.stops,
        switches=ctx.switches,
        crossings=out["crossings"].astype(np.int64),
        final_pose=from_frame(np.column_stack([out["x"], out["y"], theta]), goal),
        final_lambda1=out["lambda1"].copy(),
        final_lambda2=out["lambda2"].copy(),
        first_stop=from_frame(ctx.first_stop, goal),
        steps=int(steps.sum()),
        seconds=seconds,
        engine=engine,
        reversals=out["reversals"].astype(np.int64),
        path_length=out["path"].copy(),
        peak_steer=np.arctan(model.wheelbase * out["kappa"]) if isinstance(model, Car) else out["kappa"].copy(),
        manoeuvres=ctx.manoeuvres,
        starts=starts,
        spec=spec,
    )


@dataclass
class _Run:
    """What the workers of one batch share: the run's settings, the queue of starts and the results
    (each worker writes only its own robots)."""

    model: Unicycle | Car
    gains: PGROriginGains
    starts: np.ndarray
    term: Termination
    sw: SwitchingConfig
    h: float
    duration: float
    chunk: int
    lib: object
    p: Params
    queue: _Queue
    out: np.ndarray  # the results: a row a robot (its 12 numbers side by side: one robot's write-back touches two
    # cache lines, not twelve), a column for each of _Lanes.ARRAYS[: _Lanes.RESULTS]
    stops: np.ndarray
    switches: np.ndarray
    manoeuvres: np.ndarray
    first_stop: np.ndarray
    pos_of_id: np.ndarray
    threads: int = 1  # the threads the batch may use
    workers: int = 1  # the workers it started
    running: int = 1  # workers still driving robots
    lock: threading.Lock = field(default_factory=threading.Lock)

    def alone(self) -> bool:
        """Every start handed out and the other workers ended: the last worker's kernel may take every thread. The
        workers end at different times (their last robots started at different times); until then the CPUs of
        the workers that ended idled (docs/performance.md, "The last worker on every thread"). A batch that
        started one worker (too few starts for more) keeps to one thread."""
        return self.workers > 1 and self.running == 1 and self.queue.empty()

    def leave(self) -> None:
        with self.lock:
            self.running -= 1


def _drive(c: _Run, width: int) -> dict:
    try:
        return _drive_lanes(c, width)
    finally:
        c.leave()


def _drive_lanes(c: _Run, width: int) -> dict:
    """One worker: ``width`` lanes and a reserve, filled from the queue, run chunk by chunk until every robot it
    took has ended; the gain switches, manoeuvres and refills between chunks. Returns its timings."""
    t_start, cpu_start = time.perf_counter(), time.thread_time()
    sw, lib, p, chunk = c.sw, c.lib, c.p, c.chunk
    # the NumPy engine runs every running robot of the state: no reserve
    s = _Lanes(width, int(width * RESERVE) if lib is not None else 0, c.gains, c.out, state_stride(lib))

    def take_new() -> None:
        """New starts into the columns without a robot: the lanes first, then the reserve while the queue holds
        more than every worker's reserve (near its end the starts go to lanes, so the workers' shares stay
        even: a reserve's robots are its worker's)."""
        cols = np.flatnonzero(s.status == _EMPTY)
        if c.queue.left() <= c.queue.workers * s.reserve:
            cols = cols[cols < s.width]
        if len(cols):
            ids = c.queue.take(len(cols))
            s.fill(cols[: len(ids)], ids, c.starts)

    take_new()
    complete = sw.manoeuvres
    playing = _Manoeuvres(c.model, sw, p, c.duration, c.term, lib) if complete else None
    busy = np.zeros(3 * c.threads)  # the kernel's own clocks, a row a thread: wall s, CPU s, blocks
    # the reserve's ready columns, and their number, for the kernel; after a compaction (no reserve) the kernel still
    # gets the state with none ready, so that it gathers a block's running robots in its first lanes
    ready = np.zeros(max(s.reserve, 1), dtype=np.int64)
    nready = np.zeros(1, dtype=np.int64)
    if lib is not None:
        refill_at, params, clocks = lib.pgr_batch_chunk_refill_at, ctypes.addressof(p), busy.ctypes.data
        rows = len(_Lanes.ARRAYS)
    kernel_wall = 0.0
    while True:
        nt = c.threads if c.alone() else 1  # the kernel's threads for this chunk
        if lib is not None:
            if s.reserve:
                r = np.flatnonzero(s.status[s.width :] == 0.0)
                ready[: len(r)] = r + s.width
                nready[0] = len(r)
            else:
                nready[0] = 0
            k0 = time.perf_counter()
            refill_at(
                s.width, params, chunk, nt, *s.addresses, clocks, s.a.ctypes.data,
                s.stride, rows, ready.ctypes.data, nready.ctypes.data,
            )  # fmt: skip
            kernel_wall += time.perf_counter() - k0
        else:
            numpy_chunk(c.model, c.gains, c.term, c.h, c.duration, chunk, s, sw)
        st = np.flatnonzero(s.status == _STOPPED)  # in the lanes or, having left them, in the reserve
        if len(st):
            rid = s.ids_of(st)
            new = st[c.stops[rid] == 0]
            c.first_stop[s.ids_of(new)] = s.a[:3, new].T
            c.stops[rid] += 1
        if len(st) and complete:
            can = c.manoeuvres[rid] < sw.max_manoeuvres
            s.status[st[~can]] = _FINAL_STOP
            if can.any():
                c.manoeuvres[rid[can]] += 1
                playing.add(s, st[can])
        elif len(st):
            count = c.switches[rid]
            restart = switch_stopped(st, s, count, c.gains, sw, c.model, c.term.stop_speed)
            c.switches[rid] = count
            s.status[st] = np.where(restart, 0.0, _FINAL_STOP)
        if playing is not None:
            held = np.flatnonzero(s.status != _EMPTY)  # the robots' columns, after the kernel's swaps
            c.pos_of_id[s.ids_of(held)] = held
            playing.play(s, c.pos_of_id, chunk, nt)
        status = s.status
        ended = np.flatnonzero((status != 0.0) & (status != _MANOEUVRE) & (status != _EMPTY))
        if len(ended):
            s.write_back(ended)
            status[ended] = _EMPTY
        if not c.queue.empty():
            take_new()
        if s.reserve:
            s.lanes_from_reserve()
        live = (s.status == 0.0) | (s.status == _MANOEUVRE)
        if not live.any():
            break
        # compacting costs a copy: only when the queue is empty and enough lanes are idle
        if c.queue.empty() and live[: s.width].mean() < _COMPACT_BELOW:
            s.compact(live)
    return {
        "seconds": time.perf_counter() - t_start,
        "cpu_seconds": time.thread_time() - cpu_start,
        "kernel_seconds": kernel_wall,
        "kernel_cpu_seconds": float(busy[1]),  # this worker's thread inside the kernel (a part of cpu_seconds)
        "kernel_team_cpu_seconds": float(busy[1::3].sum()),  # and the kernel's other threads once it was alone
    }


def bare_numpy_steps(model: Car, gains: PGROriginGains, x, y, th, h: float, n_steps: int):
    """The NumPy contender of the benchmark: the car step with saturation and no rules. The law and
    the exact arc are the shared formulas; the saturated turn rate is the C kernel's identity
    theta' = clamp(w, +-|u1| tan(u2max) / L), which saves NumPy an arctan2 and a tan."""
    n, lambda_, l1, l2 = gains.n, gains.lambda_, gains.lambda1, gains.lambda2
    k = math.tan(model.steer_limit) / model.wheelbase
    with np.errstate(all="ignore"):
        for _ in range(n_steps):
            u1, w = speed_and_turn_demand(x, y, th, n, lambda_, l1, l2)
            lim = np.abs(u1) * k
            x, y, th = arc_step(x, y, th, u1, np.clip(w, -lim, lim), h)
    return x, y, th
