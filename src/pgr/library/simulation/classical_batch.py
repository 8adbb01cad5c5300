"""A batch simulator for the classical laws: many starts at once, on pgr's models and rules.

:func:`simulate_baseline_batch` runs one of :data:`CONTROLLERS` from every start with the model's
saturation (:meth:`pgr.Car.apply_limits`), turn rate and exact zero-order-hold arc
(:func:`pgr.library.models.arc_step`), so its numbers compare with PGR-O's batch engine on the same starts.
The robots are arrays (no Python loop over robots); the loop is over control samples, on a working
set compacted as robots finish (as :mod:`pgr.library.simulation.batch`).

At each sample (time k h), in this order, as :func:`pgr.library.hybrid.rules.evaluate`:

1. ``converged``: |(x, y)| <= ``position_tolerance`` and |wrap(theta)| <= ``heading_tolerance``
   (:class:`pgr.library.hybrid.rules.Termination`);
2. ``stopped``: the robot stalls outside them, |u1| < ``stop_speed`` and |theta'| <
   ``stop_turn_rate`` (the classical laws have no singular index; a stall anywhere is final, their
   commands depend on the pose only), or plan-then-track has used its ``max_replans``;
3. ``timeout``: the time allowed has passed (:func:`pgr.library.hybrid.rules.timed_out`);
4. else the held command moves the robot for h seconds.

Per start it returns the outcome (pgr's codes, :data:`OUTCOME_CODES`), the time at the end (the time to
the goal for a converged run), the path length (sum of |u1| h), the reversals (sign changes of u1,
:func:`pgr.library.hybrid.rules.reversal`), the peak |u2| applied (steering angle for the car, turn rate for
the two-wheeled robot), the final position and heading errors and pose, and the new plans of
plan-then-track. Plan-then-track keeps each robot's Reeds-Shepp path as padded arrays
(:class:`pgr.library.laws.classical.PathSet`).
"""

from __future__ import annotations

import math
import time as _time

import numpy as np

from pgr.library.errors import PgrError
from pgr.library.geometry.pose import wrap
from pgr.library.hybrid.events import Outcome, StatusCode
from pgr.library.hybrid.rules import Termination, reversal, steps_until_timeout, timed_out
from pgr.library.laws.classical import (
    GracefulGains,
    PathSet,
    PolarGains,
    PursuitParams,
    graceful_law,
    plan_paths,
    polar_law,
    pursuit_law,
)
from pgr.library.models import Car, Unicycle, arc_step
from pgr.library.simulation.settings import check_run

__all__ = ["CONTROLLERS", "PARAMS", "OUTCOME_CODES", "simulate_baseline_batch", "summary"]

#: the controllers by the names ``pgr compare`` reports them under
CONTROLLERS = ("polar", "graceful", "reeds-shepp-pursuit")
#: the parameter dataclass of each controller
PARAMS = {"polar": PolarGains, "graceful": GracefulGains, "reeds-shepp-pursuit": PursuitParams}
#: outcome codes (as :data:`pgr.library.simulation.batch.OUTCOME_CODES`)
OUTCOME_CODES = {int(StatusCode[o.name]): str(o) for o in Outcome}
#: the working set is compacted when fewer than this share of its robots is still running
_COMPACT_BELOW = 0.85

_LANE = ("ids", "x", "y", "th", "length", "reversals", "sign", "peak", "steps", "piece", "s", "replans")
_OUT = ("x", "y", "th", "length", "reversals", "peak", "steps", "replans", "code")


def _check(name, model, starts, params):
    if name not in CONTROLLERS:
        raise PgrError(f"controller = {name!r}: unknown (allowed: {', '.join(CONTROLLERS)})")
    if not isinstance(model, Unicycle | Car):
        raise PgrError(f"model must be a pgr.Unicycle or pgr.Car, not {type(model).__name__}")
    cls = PARAMS[name]
    params = cls() if params is None else params
    if not isinstance(params, cls):
        raise PgrError(f"params for {name!r} must be a {cls.__name__}, not {type(params).__name__}")
    a = np.asarray(starts, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] != 3:
        raise PgrError(f"starts must have shape (N, 3), not {a.shape}")
    if not np.isfinite(a).all():
        raise PgrError("starts must be finite numbers")
    return params, a


def simulate_baseline_batch(
    name: str,
    model: Unicycle | Car,
    starts,
    *,
    duration: float,
    control_period: float,
    termination: Termination | None = None,
    params: PolarGains | GracefulGains | PursuitParams | None = None,
    seed: int | None = None,
) -> dict[str, np.ndarray]:
    """Run the classical controller ``name`` (:data:`CONTROLLERS`) on ``model`` from every start (N, 3).

    ``params``: the controller's dataclass (:data:`PARAMS`; absent: its defaults). The laws are
    deterministic: ``seed`` is recorded in the result and draws nothing. Returns a dict of arrays of
    length N (``outcome`` uint8 codes, ``time``, ``path_length``, ``reversals``, ``peak_steer``,
    ``final_position_error``, ``final_heading_error``, ``final_pose`` (N, 3), ``replans``) and
    ``controller``, ``seed``, ``robot_steps``, ``seconds``.
    """
    params, starts = _check(name, model, starts, params)
    tol = termination or Termination()
    run = check_run(duration, control_period)
    h, duration = run.control_period, run.duration
    n_steps = steps_until_timeout(duration, h)
    t0 = _time.perf_counter()
    n = len(starts)
    lane = {
        "ids": np.arange(n),
        "x": starts[:, 0].copy(),
        "y": starts[:, 1].copy(),
        "th": starts[:, 2].copy(),
        "length": np.zeros(n),
        "reversals": np.zeros(n, dtype=np.int64),
        "sign": np.zeros(n),
        "peak": np.zeros(n),
        "steps": np.zeros(n, dtype=np.int64),
        "piece": np.zeros(n, dtype=np.int64),
        "s": np.zeros(n),
        "replans": np.zeros(n, dtype=np.int64),
    }
    out = {k: np.zeros(n, dtype=lane[k].dtype) if k in lane else np.zeros(n, dtype=np.uint8) for k in _OUT}
    pursuit = name == "reeds-shepp-pursuit"
    radius = params.radius_for(model) if pursuit else 0.0
    paths: PathSet | None = plan_paths(starts, radius) if pursuit else None
    code = np.zeros(n, dtype=np.uint8)  # 0: still running
    p2 = tol.position_tolerance**2
    robot_steps = 0

    def command():
        x, y, th = lane["x"], lane["y"], lane["th"]
        if name == "polar":
            u1, u2 = polar_law(model, x, y, th, params, lane["sign"])
            return u1, u2, None
        if name == "graceful":
            u1, u2 = graceful_law(model, x, y, th, params, lane["sign"])
            return u1, u2, None
        u1, u2, piece, s, passed = pursuit_law(model, x, y, th, paths, lane["piece"], lane["s"], params)
        return u1, u2, (piece, s, passed)

    with np.errstate(all="ignore"):
        for _k in range(n_steps + 1):
            if len(lane["ids"]) == 0:
                break
            run_mask = code == 0
            x, y, th = lane["x"], lane["y"], lane["th"]
            u1, u2, extra = command()
            conv = (x * x + y * y <= p2) & (np.abs(wrap(th)) <= tol.heading_tolerance)
            final = np.zeros(len(x), dtype=bool)
            if extra is not None:
                piece, s, passed = extra
                lane["piece"], lane["s"] = np.where(run_mask, piece, lane["piece"]), np.where(run_mask, s, lane["s"])
                # the final alignment rule: past the goal outside the tolerances -> a new plan from here
                redo = run_mask & passed & ~conv
                final = redo & (lane["replans"] >= params.max_replans)
                redo &= ~final
                if redo.any():
                    r = np.flatnonzero(redo)
                    paths.put(r, plan_paths(np.column_stack([x[r], y[r], th[r]]), radius))
                    lane["piece"][r], lane["s"][r] = 0, 0.0
                    lane["replans"][r] += 1
                    u1b, u2b, _ = command()
                    u1, u2 = np.where(redo, u1b, u1), np.where(redo, u2b, u2)
            u2 = model.apply_limits(u2)
            omega = model.turn_rate(u1, u2)
            stall = (np.abs(u1) < tol.stop_speed) & (np.abs(omega) < tol.stop_turn_rate)
            stop = ~conv & (stall | final)
            tout = ~conv & ~stop & timed_out(lane["steps"] * h, duration)
            new = run_mask & (conv | stop | tout)
            code = np.where(
                new,
                np.where(conv, StatusCode.CONVERGED, np.where(stop, StatusCode.STOPPED, StatusCode.TIMEOUT)),
                code,
            ).astype(np.uint8)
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
                done = ~go
                ids = lane["ids"][done]
                for k in ("x", "y", "th", "length", "reversals", "peak", "steps", "replans"):
                    out[k][ids] = lane[k][done]
                out["code"][ids] = code[done]
                for k in _LANE:
                    lane[k] = lane[k][go]
                code = code[go]
                if paths is not None:
                    paths = paths.take(go)
    final_pose = np.column_stack([out["x"], out["y"], out["th"]])
    return {
        "outcome": out["code"],
        "time": out["steps"] * h,
        "path_length": out["length"],
        "reversals": out["reversals"],
        "peak_steer": out["peak"],
        "final_position_error": np.hypot(out["x"], out["y"]),
        "final_heading_error": np.abs(wrap(out["th"])),
        "final_pose": final_pose,
        "replans": out["replans"],
        "controller": name,
        "seed": seed,
        "robot_steps": robot_steps,
        "seconds": _time.perf_counter() - t0,
    }


def summary(result: dict, rs_length: np.ndarray | None = None) -> dict[str, float]:
    """The numbers ``pgr compare`` reports for a :func:`simulate_baseline_batch` result: times, path
    ratios and reversals over the converged runs, the peak steering and the final errors over all
    runs; ``rs_length``: the Reeds-Shepp length of each start, for the path ratio (path length /
    Reeds-Shepp length; it can be a little below 1, since a run ends within the tolerances)."""
    ok = result["outcome"] == StatusCode.CONVERGED
    out = {
        "success_fraction": float(ok.mean()) if len(ok) else 0.0,
        "median_time_s": _q(result["time"][ok], 50),
        "p95_time_s": _q(result["time"][ok], 95),
        "median_reversals": _q(result["reversals"][ok], 50),
        "max_steer_rad": float(result["peak_steer"].max()) if len(ok) else math.nan,
        "median_final_position_error_m": _q(result["final_position_error"], 50),
        "median_final_heading_error_rad": _q(result["final_heading_error"], 50),
    }
    if rs_length is not None:
        pos = ok & (rs_length > 0)
        ratio = result["path_length"][pos] / rs_length[pos]
        out["median_path_ratio"] = _q(ratio, 50)
        out["p95_path_ratio"] = _q(ratio, 95)
    return out


def _q(a, q) -> float:
    return float(np.percentile(a, q)) if len(a) else math.nan
