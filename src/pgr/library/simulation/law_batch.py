"""Any posture law of the registry from many starts at once, on pgr's models and through pgr's rules.

:func:`simulate_law_batch` runs a law of :data:`pgr.library.laws.registry.LAWS` (the polar law, the
graceful law, plan-then-track, or PGR-O without switching) from every start with the model's saturation
(:meth:`pgr.Car.apply_limits`), turn rate and exact zero-order-hold arc (:func:`pgr.library.models.arc_step`),
and ends each run by **the rules every engine of pgr runs**, :func:`pgr.library.hybrid.rules.evaluate`, in
their order: converged (within the tolerances, or a stall within ``capture_radius``), stopped (a stall:
for a law without a singular index every stall outside the tolerances is a stop, since its command depends
on the pose only; or the law gives up: plan-then-track after its last new plan), timed out, else the held
command moves the robot for h seconds. So its numbers compare with PGR-O's batch engine
(:mod:`pgr.library.simulation.batch`) on the same starts; a test runs PGR-O through both.

The robots are arrays (no Python loop over robots); the loop is over control samples, on a working set
compacted as robots finish (as the batch engine). Per start it returns the outcome (pgr's codes,
:data:`OUTCOME_CODES`), the time at the end (the time to the goal for a converged run), the path length
(the sum of |u1| h), the reversals (sign changes of u1, :func:`pgr.library.hybrid.rules.reversal`), the peak
|u2| applied (steering angle for the car, turn rate for the two-wheeled robot), the final position and
heading errors and pose, and the new plans of plan-then-track.
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field

import numpy as np

from pgr.library.errors import PgrError
from pgr.library.geometry.pose import wrap
from pgr.library.hybrid.events import Outcome, StatusCode
from pgr.library.hybrid.rules import Termination, evaluate, reversal, steps_until_timeout
from pgr.library.laws.registry import Law, law
from pgr.library.models import Car, Unicycle, arc_step
from pgr.library.results import Result
from pgr.library.simulation.settings import check_run, check_starts

__all__ = ["OUTCOME_CODES", "LawBatchResult", "simulate_law_batch", "summary"]

#: outcome codes (as :data:`pgr.library.simulation.batch.OUTCOME_CODES`)
OUTCOME_CODES = {int(StatusCode[o.name]): str(o) for o in Outcome}
#: the working set is compacted when fewer than this share of its robots is still running
_COMPACT_BELOW = 0.85
#: what a running robot carries, and what is written back when it ends
_LANE = ("ids", "x", "y", "th", "length", "reversals", "sign", "peak", "steps")
_OUT = ("x", "y", "th", "length", "reversals", "peak", "steps")


@dataclass(kw_only=True)
class LawBatchResult(Result):
    """Per-start results of :func:`simulate_law_batch` (arrays over the starts), a
    :class:`pgr.library.results.Result`: ``success`` is True where a start converged."""

    law: str
    outcome: np.ndarray  # uint8 codes, OUTCOME_CODES
    time: np.ndarray
    path_length: np.ndarray
    reversals: np.ndarray
    peak_steer: np.ndarray
    final_position_error: np.ndarray
    final_heading_error: np.ndarray
    final_pose: np.ndarray
    replans: np.ndarray
    starts: np.ndarray | None = None  # (N, 3), in the goal's frame
    seed: int | None = None
    robot_steps: int = 0
    seconds: float = 0.0
    model: object = field(default=None, repr=False)

    def __post_init__(self) -> None:
        if not self.message:
            counts = ", ".join(f"{int(np.sum(self.outcome == c)):,} {name}" for c, name in OUTCOME_CODES.items())
            self.message = f"{self.law}: {len(self.outcome):,} starts: {counts}"

    @property
    def success(self) -> np.ndarray:
        return self.outcome == StatusCode.CONVERGED

    def outcome_names(self) -> np.ndarray:
        return np.array([OUTCOME_CODES[int(c)] for c in self.outcome])


def simulate_law_batch(
    name: str,
    model: Unicycle | Car,
    starts,
    *,
    duration: float,
    control_period: float,
    termination: Termination | None = None,
    params=None,
    seed: int | None = None,
) -> LawBatchResult:
    """Run the law ``name`` (:data:`pgr.library.laws.registry.LAWS`) on ``model`` from every start (N, 3), in
    the goal's frame (the goal at the origin), for at most ``duration`` seconds (module docstring).

    ``params``: the law's parameter record (absent: its defaults). The laws are deterministic: ``seed`` is
    recorded in the result and draws nothing.
    """
    lw = law(name)
    if not isinstance(model, Unicycle | Car):
        raise PgrError(f"model must be a pgr.Unicycle or pgr.Car, not {type(model).__name__}")
    params = lw.check_params(params)
    starts = check_starts(starts)
    tol = termination or Termination()
    run = check_run(duration, control_period)
    t0 = _time.perf_counter()
    n = len(starts)
    lane = {k: np.zeros(n, dtype=np.int64 if k in ("ids", "reversals", "steps") else float) for k in _LANE}
    lane["ids"] = np.arange(n)
    lane["x"], lane["y"], lane["th"] = (starts[:, k].copy() for k in range(3))
    out = {k: np.zeros(n, dtype=lane[k].dtype) for k in _OUT}
    out["code"], out["replans"] = np.zeros(n, dtype=np.uint8), np.zeros(n, dtype=np.int64)
    memory = lw.start(model, params, starts)
    robot_steps = _run(lw, model, params, run, tol, lane, out, memory)
    final_pose = np.column_stack([out["x"], out["y"], out["th"]])
    return LawBatchResult(
        law=name,
        outcome=out["code"],
        time=out["steps"] * run.control_period,
        path_length=out["length"],
        reversals=out["reversals"],
        peak_steer=out["peak"],
        final_position_error=np.hypot(out["x"], out["y"]),
        final_heading_error=np.abs(wrap(out["th"])),
        final_pose=final_pose,
        replans=out["replans"],
        starts=starts,
        seed=seed,
        robot_steps=robot_steps,
        seconds=_time.perf_counter() - t0,
        model=model,
    )


def _command(lw: Law, model, params, lane: dict, memory):
    return lw.step(model, params, lane["x"], lane["y"], lane["th"], lane["sign"], memory)


def _run(lw: Law, model, params, run, tol: Termination, lane: dict, out: dict, memory) -> int:
    """The samples, until every robot has ended; the results written into ``out``. Returns the robot-steps."""
    h, duration = run.control_period, run.duration
    stall_at_goal = not lw.singular  # a law without singular points: every stall is a stop
    code = np.zeros(len(lane["ids"]), dtype=np.uint8)  # 0: still running
    robot_steps = 0
    with np.errstate(all="ignore"):
        for _k in range(steps_until_timeout(duration, h) + 1):
            if len(lane["ids"]) == 0:
                break
            running = code == 0
            x, y, th = lane["x"], lane["y"], lane["th"]
            u1, u2, rho, restart, memory = _command(lw, model, params, lane, memory)
            give_up = np.zeros(len(x), dtype=bool)
            if lw.restart is not None and np.any(restart):
                # a law that asks to start over from here (past the goal outside the tolerances) does so, or
                # gives up (a stop) when it cannot
                at_goal = evaluate(x, y, th, u1, 0.0, rho, 0.0, math.inf, tol)[1]  # the rules' "within the tolerances"
                rows = np.flatnonzero(running & restart & ~at_goal)
                if len(rows):
                    memory, can = lw.restart(model, params, memory, rows, np.column_stack([x, y, th])[rows])
                    give_up[rows[~can]] = True
                    # the new command on the new path (its memory is the restarted one until the next sample)
                    again = _command(lw, model, params, lane, memory)
                    redo = np.zeros(len(x), dtype=bool)
                    redo[rows[can]] = True
                    u1, u2 = np.where(redo, again.u1, u1), np.where(redo, again.u2, u2)
            u2 = model.apply_limits(u2)
            omega = model.turn_rate(u1, u2)
            status = evaluate(x, y, th, u1, omega, rho, lane["steps"] * h, duration, tol, stall_at_goal, give_up)[0]
            code = np.where(running, status, code).astype(np.uint8)
            go = code == 0
            robot_steps += int(go.sum())
            xn, yn, tn = arc_step(x, y, th, u1, omega, h)
            lane["x"], lane["y"], lane["th"] = np.where(go, xn, x), np.where(go, yn, y), np.where(go, tn, th)
            lane["length"] = lane["length"] + go * np.abs(u1) * h
            rev, sign = reversal(lane["sign"], u1)
            lane["reversals"] = lane["reversals"] + (go & rev)
            lane["sign"] = np.where(go, sign, lane["sign"])
            lane["peak"] = np.where(go, np.maximum(lane["peak"], np.abs(u2)), lane["peak"])
            lane["steps"] = lane["steps"] + go
            if go.mean() < _COMPACT_BELOW or not go.any():
                code, memory = _write_back(lane, out, code, go, memory)
    return robot_steps


def _write_back(lane: dict, out: dict, code: np.ndarray, go: np.ndarray, memory):
    """The robots that ended into ``out``; the working set keeps the running ones."""
    done = ~go
    ids = lane["ids"][done]
    for k in _OUT:
        out[k][ids] = lane[k][done]
    out["code"][ids] = code[done]
    if memory is not None:
        out["replans"][ids] = memory.replans[done]
        memory = memory.take(go)
    for k in _LANE:
        lane[k] = lane[k][go]
    return code[go], memory


def summary(result: LawBatchResult, rs_length: np.ndarray | None = None) -> dict[str, float]:
    """The numbers of a :func:`simulate_law_batch` result: times, path ratios and reversals over the converged
    runs, the peak steering and the final errors over all runs; ``rs_length``: the Reeds-Shepp length of each
    start, for the path ratio (path length / Reeds-Shepp length; it can be a little below 1, since a run ends
    within the tolerances)."""
    ok = result.success
    out = {
        "success_fraction": float(ok.mean()) if len(ok) else 0.0,
        "median_time_s": _q(result.time[ok], 50),
        "p95_time_s": _q(result.time[ok], 95),
        "median_reversals": _q(result.reversals[ok], 50),
        "max_steer_rad": float(result.peak_steer.max()) if len(ok) else math.nan,
        "median_final_position_error_m": _q(result.final_position_error, 50),
        "median_final_heading_error_rad": _q(result.final_heading_error, 50),
    }
    if rs_length is not None:
        pos = ok & (rs_length > 0)
        ratio = result.path_length[pos] / rs_length[pos]
        out["median_path_ratio"] = _q(ratio, 50)
        out["p95_path_ratio"] = _q(ratio, 95)
    return out


def _q(a, q) -> float:
    return float(np.percentile(a, q)) if len(a) else math.nan
