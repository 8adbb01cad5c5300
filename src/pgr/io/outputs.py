"""Writers for run outputs: ``summary.json`` and ``trajectory.csv`` (no plotting here)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from .. import __version__
from ..engines.result import SimulationResult
from ..errors import PgrError
from ..geometry.pose import wrap as wrap_angle

__all__ = ["run_summary", "write_summary", "write_trajectory_csv", "ensure_out_dir", "json_ready"]


def json_ready(obj: Any) -> Any:
    """Convert numpy scalars/arrays and non-finite floats into JSON-safe values (None for NaN)."""
    import numpy as np

    if isinstance(obj, dict):
        return {str(k): json_ready(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [json_ready(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return json_ready(obj.tolist())
    if isinstance(obj, np.generic):
        return json_ready(obj.item())
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def ensure_out_dir(path: str | Path) -> Path:
    """Create the output folder (and parents); a clear error if that is impossible."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise PgrError(f"{p}: exists and is not a folder")
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise PgrError(f"{p}: cannot create the output folder ({exc.strerror or exc})") from None
    return p


def run_summary(result: SimulationResult, scenario=None, wall_seconds: float | None = None) -> dict:
    """The content of ``summary.json`` for one run."""
    x, y, th = result.final_pose
    d: dict[str, Any] = {
        "outcome": result.outcome,
        "final_pose": [x, y, th],
        "time": result.time,
        "events": [e.to_dict() for e in result.events],
        "message": result.message,
        "event_counts": dict(result.event_counts),
        "final_position_error_m": math.hypot(x, y),
        "final_heading_error_rad": abs(wrap_angle(th)),
        "steps": int(len(result.t) - 1),
        "pgr_version": __version__,
    }
    if scenario is not None:
        m = scenario.model
        robot = {"model": m.kind, **({"wheelbase": m.wheelbase, "max_steer": m.max_steer} if m.kind == "car" else {})}
        head = {"name": scenario.name, "scenario": scenario.source}
        common = {
            "robot": robot,
            "start": list(scenario.start),
            "duration": scenario.duration,
            "control_period": scenario.control_period,
        }
        if scenario.passage is None:
            d = {
                **head,
                **d,
                **common,
                "controller": {
                    "law": scenario.law,
                    "n": scenario.gains.n,
                    "lambda": scenario.gains.lam,
                    "lambda1": scenario.gains.lam1,
                    "lambda2": scenario.gains.lam2,
                },
                "switching": {
                    "strategy": scenario.switching.strategy,
                    "restart_speed": scenario.switching.restart_speed,
                    "max_switches": scenario.switching.max_switches,
                    "stop_speed": scenario.termination.stop_speed,
                },
                "switches": result.event_counts.get("gain_switch", 0),
                "final_gains": result.final_gains,
            }
        else:
            from dataclasses import asdict

            from ..engines.passage import passage_metrics

            ps = scenario.passage
            met = passage_metrics(result, ps.settle_time, ps.band)
            e = np.abs(result.extra["cross_track"])
            last = result.t >= result.t[-1] - 10.0
            met["converged_to_path"] = bool(e[last].max() <= ps.convergence_tolerance)
            met["convergence_tolerance_m"] = ps.convergence_tolerance
            params = asdict(ps.tracker.params)
            params["lambda"] = params.pop("lam")
            d = {
                **head,
                **d,
                **met,
                **common,
                "controller": {"law": scenario.law, **params, "frame_interval": ps.tracker.frame_interval},
                "path": _route_dict(ps.tracker.route, ps.tracker.width_convention),
                "disturbance": asdict(ps.disturbance) if ps.disturbance else None,
            }
            d.pop("final_position_error_m", None)
            d.pop("final_heading_error_rad", None)
    est = getattr(result, "estimate", None)
    if est is not None:
        d.update(est.metrics)
        d["estimation"] = {
            "counts": est.counts,
            "map": [list(map(float, m)) for m in est.landmarks],
            "pipes": [list(map(float, p)) for p in est.pipes],
        }
        if scenario is not None and scenario.estimation is not None:
            from dataclasses import asdict

            d["estimation"]["laser"] = asdict(scenario.estimation.laser)
            d["estimation"]["estimator"] = asdict(scenario.estimation.estimator)
    if wall_seconds is not None:
        d["wall_seconds"] = wall_seconds
    return d


def _route_dict(route, convention: str) -> dict:
    pieces = []
    for p in route.pieces:
        if p.kind == "line":
            pieces.append({"type": "line", "start": list(p.start), "end": list(p.end), "length": p.length})
        else:
            pieces.append(
                {
                    "type": "arc",
                    "center": list(p.center),
                    "radius": p.radius,
                    "direction": p.direction,
                    "gamma": p.gamma,
                    "central_angle": p.central_angle,
                    "length": p.length,
                }
            )
    return {"pieces": pieces, "length": route.length, "width_convention": convention}


def write_summary(path: str | Path, summary: dict) -> None:
    Path(path).write_text(json.dumps(json_ready(summary), indent=2) + "\n", encoding="utf-8")


def write_trajectory_csv(path: str | Path, result: SimulationResult) -> None:
    """``t,x,y,theta,u1,u2,u2_command,lyapunov``: one row per control sample, 17 significant digits."""
    import numpy as np

    cols = result.columns()
    data = np.column_stack([np.asarray(c, dtype=float) for c in cols.values()])
    with open(path, "w", encoding="utf-8", newline="") as fh:
        np.savetxt(fh, data, fmt="%.17g", delimiter=",", header=",".join(cols), comments="")


def write_scans(path: str | Path, estimate, laser) -> None:
    """The recorded laser scans of a closed-loop or mission run (``scans.npz``), with the laser's
    geometry in LaserScan terms (angle_min, angle_max, angle_increment, scan_time, range limits)."""
    from ..estimation.laser import beam_angles

    ang = beam_angles(laser)
    np.savez_compressed(
        path,
        t=np.asarray(estimate.scan_t),
        ranges=np.asarray(estimate.scans, dtype=np.float32),
        angle_min=ang[0],
        angle_max=ang[-1],
        angle_increment=laser.step,
        scan_time=laser.scan_period,
        range_min=laser.range_min,
        range_max=laser.range_max,
        mount=np.asarray(laser.mount),
    )
