"""The content of ``summary.json``: of a run (:func:`run_summary`) and of a mission (:func:`mission_summary`)."""

from __future__ import annotations

import math
from typing import Any

from pgr.library import __version__
from pgr.library.geometry.pose import to_frame, wrap
from pgr.library.hybrid.rules import STOP_KEYS
from pgr.library.params import as_table

__all__ = ["run_summary", "mission_summary", "switching_block"]


def switching_block(switching, termination) -> dict:
    """The [switching] block in force, every key of it (summary.json, atlas params)."""
    return {**as_table(switching), **as_table(termination, STOP_KEYS)}


def run_summary(result, scenario=None, wall_seconds: float | None = None) -> dict:
    """The content of ``summary.json`` for one run. The final errors are against the scenario's goal
    (``[run] goal``, the origin without one), taken in the goal's frame."""
    x, y, th = result.final_pose
    goal = tuple(getattr(scenario, "goal", (0.0, 0.0, 0.0))) if scenario is not None else (0.0, 0.0, 0.0)
    xl, yl, thl = to_frame((x, y, th), goal)
    d: dict[str, Any] = {
        "outcome": result.outcome,
        "final_pose": [x, y, th],
        "time": result.time,
        "events": [e.to_dict() for e in result.events],
        "message": result.message,
        "event_counts": dict(result.event_counts),
        "final_position_error_m": math.hypot(xl, yl),
        "final_heading_error_rad": abs(wrap(thl)),
        "steps": int(len(result.t) - 1),
        "pgr_version": __version__,
    }
    if scenario is not None:
        m = scenario.model
        robot = m.to_dict()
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
                "goal": list(goal),
                "controller": {"law": scenario.law, **scenario.gains.to_dict()},
                "switching": switching_block(scenario.switching, scenario.termination),
                "switches": result.event_counts.get("gain_switch", 0),
                "final_gains": result.final_gains,
            }
        else:
            from dataclasses import asdict

            from pgr.library.simulation.passage import passage_metrics

            ps = scenario.passage
            m = ps.metrics
            met = passage_metrics(result, m.settle_time, m.band, m.convergence_tolerance)
            params = asdict(ps.tracker.params)
            params["lambda"] = params.pop("lambda_")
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


def mission_summary(m, res, wall_seconds: float | None = None) -> dict:
    """``summary.json`` of a mission run."""
    goals = []
    for g in res.goals:
        d = g.to_dict()
        d["within_tolerance"] = bool(
            g.outcome == "reached"
            and g.position_error_m <= m.accept_position
            and g.heading_error_rad <= m.accept_heading
        )
        goals.append(d)
    failed = [g for g in goals if not g["within_tolerance"]]
    est = res.estimate
    summary = {
        "name": m.name,
        "mission": m.source,
        "success": not failed,
        "total_time_s": float(res.t[-1]),
        "goals": goals,
        "failed_goal": (
            {"name": failed[0]["name"], "outcome": failed[0]["outcome"], "reason": failed[0]["reason"]}
            if failed
            else None
        ),
        "order": [m.targets[i].name for i in m.order],
        "order_rule": m.order_rule,
        "tolerances": {
            "accept_position_m": m.accept_position,
            "accept_heading_rad": m.accept_heading,
            "controller_position_m": m.termination.position_tolerance,
            "controller_heading_rad": m.termination.heading_tolerance,
        },
        "distance_m": float(sum(g["distance_m"] for g in goals)),
        "switches": int(sum(g["switches"] for g in goals)),
        "stops": int(sum(g["stops"] for g in goals)),
        "max_position_error_m": float(max(g["position_error_m"] for g in goals)),
        "max_heading_error_rad": float(max(g["heading_error_rad"] for g in goals)),
        "estimate_rmse_m": est.metrics["estimate_rmse_m"],
        "map_rmse_m": est.metrics["map_rmse_m"],
        "map_landmarks": est.metrics["map_landmarks"],
        "map_matched": est.metrics["map_matched"],
        "map_spurious": est.metrics["map_spurious"],
        "laser": {
            "range_max": m.spec.laser.range_max,
            "range_noise": m.spec.laser.range_noise,
            "range_noise_fraction": m.spec.laser.range_noise_fraction,
            "fov": m.spec.laser.fov,
        },
        "counts": est.counts,
        "estimation": {
            "map": [list(map(float, q)) for q in est.landmarks],
            "pipes": [list(map(float, q)) for q in est.pipes],
            "laser": {"mount": list(m.spec.laser.mount)},
        },
        "robot": m.model.to_dict(),
        "event_counts": res.event_counts,
        "events": [e.to_dict() for e in res.events if e.type not in ("reversal",)],
        "pgr_version": __version__,
    }
    if wall_seconds is not None:
        summary["wall_seconds"] = wall_seconds
    return summary
