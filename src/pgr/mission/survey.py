"""The survey mission of Section 1.1: visit every monitoring pipe, localised by EKF-SLAM.

A mission file (TOML) names the site (the pipes to visit, optional walls and clutter that the
laser also sees, the site's bounds), the robot (the Chapter 6 robot car by default), the laser, the
estimator, the visiting order (``given``, ``nearest`` neighbour, or ``shortest``: nearest neighbour
improved by 2-opt) and, per pipe, the stand-off distance and the approach heading.

**Goal pose of a pipe.** The arm sits ``arm_offset`` ahead of the rear axle; at the goal the pipe is
``standoff`` to the robot's ``side``, abeam of the arm, and the robot heads along ``approach``:
``goal = pipe - R(approach) (arm_offset, +-standoff)`` (+ for a pipe on the left). PGR-O runs in the
goal's frame (the origin of the law moved to the goal) with saturation, singular stops and gain
switching, fed with the EKF-SLAM estimate; one filter and one map serve the whole mission.

Before driving, every goal is checked: inside the site's bounds, and the body at the goal pose
clear of every pipe, clutter object and wall (the footprint of :class:`pgr.closed_loop.Body`). A
mission that fails a check is refused with the goal and the reason (:class:`MissionError`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..config.scenario import SCHEMA, Key, estimator_from_table, laser_from_table, read_toml, validate_tables
from ..engines.closed_loop import run_goals
from ..engines.estimators import EstimationSpec
from ..engines.goals import Body, Goal
from ..errors import PgrError, ScenarioError
from ..estimation.laser import Site
from ..hybrid.rules import Termination
from ..hybrid.switching import SwitchingConfig
from ..laws.pgr_origin import PGROriginGains
from ..models import Car, Unicycle

__all__ = ["Mission", "MissionError", "PipeTarget", "load_mission", "parse_mission", "plan_order", "run_mission"]


class MissionError(PgrError):
    """A mission that cannot be driven (refused before driving), with the goal and the reason."""


@dataclass(frozen=True)
class PipeTarget:
    name: str
    position: tuple[float, float]
    diameter: float
    standoff: float
    approach: float
    side: str

    def goal(self, arm_offset: float) -> tuple[float, float, float]:
        c, s = math.cos(self.approach), math.sin(self.approach)
        lat = self.standoff if self.side == "left" else -self.standoff
        gx = self.position[0] - (c * arm_offset - s * lat)
        gy = self.position[1] - (s * arm_offset + c * lat)
        return gx, gy, self.approach


@dataclass(frozen=True)
class Mission:
    name: str
    model: Car | Unicycle
    body: Body
    arm_offset: float
    gains: PGROriginGains
    switching: SwitchingConfig
    termination: Termination
    spec: EstimationSpec
    targets: tuple[PipeTarget, ...]
    order: tuple[int, ...]  # indices into targets, in visiting order
    order_rule: str
    start: tuple[float, float, float]
    control_period: float
    goal_timeout: float
    accept_position: float
    accept_heading: float
    on_failure: str
    bounds: tuple[float, float, float, float] | None
    description: str = ""
    source: str = ""
    raw: dict = field(default_factory=dict, compare=False, repr=False)

    @property
    def capture_radius(self) -> float:
        """A stall this close to the goal (estimate) ends the approach: 5 x the controller's tolerance."""
        return min(self.accept_position, 5.0 * self.termination.position_tolerance)

    def goals(self) -> list[Goal]:
        return [
            Goal(self.targets[i].goal(self.arm_offset), self.targets[i].name, self.goal_timeout) for i in self.order
        ]


def _k(kind, doc, default=None, check=None, allowed="", choices=(), required=False) -> Key:
    return Key(kind, doc, required=required, default=default, check=check, allowed=allowed, choices=choices)


MISSION_SCHEMA: dict[str, dict[str, Key]] = {
    "": SCHEMA[""],
    "robot": {
        **SCHEMA["robot"],
        "model": _k("string", "kinematic model (default: the Chapter 6 robot car)", "car", choices=("unicycle", "car")),
        "wheelbase": Key(
            "number",
            "L (m)",
            default=0.256,
            check=lambda v: v > 0,
            allowed="wheelbase > 0",
            only_for=("robot", "model", ("car",)),
        ),
        "max_steer": Key(
            "number",
            "u2max (rad)",
            default=math.pi / 6,
            check=lambda v: 0 < v < math.pi / 2,
            allowed="0 < max_steer < pi/2",
            only_for=("robot", "model", ("car",)),
        ),
        "body_length": _k("number", "body length (m)", 0.429, lambda v: 0 < v <= 100, "0 < body_length <= 100"),
        "body_width": _k("number", "body width (m)", 0.195, lambda v: 0 < v <= 100, "0 < body_width <= 100"),
        "rear_overhang": _k(
            "number",
            "rear axle to the back of the body (m)",
            0.0865,
            lambda v: 0 <= v <= 100,
            "0 <= rear_overhang <= 100",
        ),
        "arm_offset": _k(
            "number",
            "the arm, ahead of the rear axle (m); the pipe ends abeam of it",
            0.128,
            lambda v: -100 <= v <= 100,
            "-100 <= arm_offset <= 100",
        ),
    },
    "controller": {
        "n": _k("number", "PGR-O exponent n", 2.0, lambda v: 1.0 < v <= 100.0, "1 < n <= 100"),
        "lambda": _k("number", "lambda (1/s)", 0.5, lambda v: 0 < v <= 1e6, "0 < lambda <= 1e6"),
        "lambda1": _k("number", "lambda1", 0.1, lambda v: 0 < v <= 1e6, "0 < lambda1 <= 1e6"),
        "lambda2": _k("number", "lambda2", 0.1, lambda v: 0 < v <= 1e6, "0 < lambda2 <= 1e6"),
    },
    "switching": {
        **SCHEMA["switching"],
        "strategy": _k("string", "at a singular stop", "extended", choices=("none", "lambda2", "lambda1", "extended")),
    },
    "laser": SCHEMA["laser"],
    "estimator": SCHEMA["estimator"],
    "site": {
        "pipe_diameter": SCHEMA["site"]["pipe_diameter"],
        "walls": SCHEMA["site"]["walls"],
        "clutter": _k("points", "other round objects the laser sees [[x, y] or [x, y, diameter], ...] (not visited)"),
        "bounds": _k("bounds", "the site's extent [xmin, xmax, ymin, ymax] (m): goals outside are refused"),
    },
    "mission": {
        "start": _k("pose", "start pose [x m, y m, theta rad]", required=True),
        "order": _k("string", "visiting order", "shortest", choices=("given", "nearest", "shortest")),
        "control_period": _k("number", "control period (s)", 0.05, lambda v: 0 < v <= 10, "0 < control_period <= 10"),
        "goal_timeout": _k(
            "number", "time allowed per goal (s)", 400.0, lambda v: 0 < v <= 1e6, "0 < goal_timeout <= 1e6"
        ),
        "duration": _k(
            "number", "time allowed for the whole mission (s)", 1e4, lambda v: 0 < v <= 1e7, "0 < duration <= 1e7"
        ),
        "position_tolerance": _k(
            "number",
            "the controller stops when the estimate is this close (m)",
            0.01,
            lambda v: 0 < v <= 100,
            "0 < position_tolerance <= 100",
        ),
        "heading_tolerance": _k(
            "number",
            "... and this close in heading (rad)",
            0.05,
            lambda v: 0 < v <= math.pi,
            "0 < heading_tolerance <= pi",
        ),
        "accept_position": _k(
            "number",
            "a goal counts as reached when the true pose is this close (m)",
            0.05,
            lambda v: 0 < v <= 100,
            "0 < accept_position <= 100",
        ),
        "accept_heading": _k(
            "number", "... and this close in heading (rad)", 0.1, lambda v: 0 < v <= math.pi, "0 < accept_heading <= pi"
        ),
        "on_failure": _k(
            "string", "after a failed goal: end the mission or go on", "stop", choices=("stop", "continue")
        ),
    },
}

_PIPE_KEYS = {
    "name": _k("string", "label"),
    "position": _k("point", "pipe centre [x, y] (m)", required=True),
    "diameter": _k("number", "pipe diameter (m)", None, lambda v: 0 < v <= 100, "0 < diameter <= 100"),
    "standoff": _k(
        "number",
        "pipe centre to the robot's centreline at the goal (m)",
        0.35,
        lambda v: 0 < v <= 100,
        "0 < standoff <= 100",
    ),
    "approach": _k("number", "robot heading at the goal (rad)", 0.0),
    "side": _k("string", "side of the robot the pipe is on at the goal", "left", choices=("left", "right")),
}


def mission_schema_table() -> str:
    lines = ["| key | type | default | allowed | meaning |", "|---|---|---|---|---|"]
    for table, keys in list(MISSION_SCHEMA.items()) + [("[pipes]", _PIPE_KEYS)]:
        for name, k in keys.items():
            full = f"{table}.{name}" if table else name
            allowed = k.allowed or (" / ".join(f'"{c}"' for c in k.choices) if k.choices else "")
            default = "" if k.default is None else repr(k.default)
            lines.append(f"| `{full}` | {k.kind} | {default} | {allowed} | {k.doc} |")
    return "\n".join(lines)


def _coerce_bounds(path: str, value) -> tuple[float, float, float, float]:
    if (
        not isinstance(value, list)
        or len(value) != 4
        or not all(isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v) for v in value)
    ):
        raise ScenarioError(path, f"[site] bounds = {value!r}: wrong type (expected [xmin, xmax, ymin, ymax])")
    x0, x1, y0, y1 = (float(v) for v in value)
    if not (x0 < x1 and y0 < y1):
        raise ScenarioError(path, f"[site] bounds = {value!r}: empty or inverted (allowed: xmin < xmax, ymin < ymax)")
    return x0, x1, y0, y1


def plan_order(start_xy, points, rule: str) -> list[int]:
    """Visiting order: ``given``, greedy ``nearest`` neighbour, or ``shortest`` (nearest + 2-opt)."""
    n = len(points)
    if rule == "given" or n <= 1:
        return list(range(n))
    P = np.asarray(points, dtype=float)
    cur = np.asarray(start_xy, dtype=float)
    left = list(range(n))
    order: list[int] = []
    while left:
        j = min(left, key=lambda i: float(np.hypot(*(P[i] - cur))))
        order.append(j)
        left.remove(j)
        cur = P[j]
    if rule == "nearest":
        return order

    def length(o):
        pts = np.vstack([np.asarray(start_xy, dtype=float)[None, :], P[o]])
        return float(np.sum(np.hypot(*np.diff(pts, axis=0).T)))

    best = length(order)
    improved = True
    while improved:  # 2-opt on the open path from the fixed start
        improved = False
        for i in range(n - 1):
            for k in range(i + 1, n):
                cand = order[:i] + order[i : k + 1][::-1] + order[k + 1 :]
                L = length(cand)
                if L < best - 1e-12:
                    order, best, improved = cand, L, True
    return order


def parse_mission(data: dict[str, Any], path: str = "<mission>") -> Mission:
    """Validate a parsed mission document and check every goal before driving."""
    pipes_raw = data.get("pipes")
    rest = {k: v for k, v in data.items() if k != "pipes"}
    site_raw = dict(rest.get("site", {}) or {})
    bounds = _coerce_bounds(path, site_raw.pop("bounds")) if "bounds" in site_raw else None
    rest["site"] = site_raw
    schema = dict(MISSION_SCHEMA)
    schema["site"] = {k: v for k, v in MISSION_SCHEMA["site"].items() if k != "bounds"}
    t = validate_tables(path, rest, schema, required=("mission",))
    if not isinstance(pipes_raw, list) or not pipes_raw or not all(isinstance(p, dict) for p in pipes_raw):
        raise ScenarioError(path, "missing [[pipes]]: a mission needs at least one pipe to visit ([[pipes]] tables)")
    from ..config.scenario import _coerce, _nearest

    targets = []
    dia0 = t["site"]["pipe_diameter"]
    for i, p in enumerate(pipes_raw):
        vals = {}
        for name, value in p.items():
            if name not in _PIPE_KEYS:
                raise ScenarioError(
                    path,
                    f"unknown key '{name}' in [[pipes]] {i + 1}{_nearest(name, _PIPE_KEYS)}; valid keys: "
                    + ", ".join(_PIPE_KEYS),
                )
            vals[name] = _coerce(path, f"pipes[{i + 1}]", name, _PIPE_KEYS[name], value)
        if "position" not in vals:
            raise ScenarioError(path, f"missing key [[pipes]] {i + 1} position")
        targets.append(
            PipeTarget(
                vals.get("name", f"P{i + 1}"),
                tuple(vals["position"]),
                vals.get("diameter", dia0),
                vals.get("standoff", 0.35),
                vals.get("approach", 0.0),
                vals.get("side", "left"),
            )
        )
    names = [tg.name for tg in targets]
    if len(set(names)) != len(names):
        raise ScenarioError(path, "[[pipes]] names must be unique")
    rb, ctl, sw, ms = t["robot"], t["controller"], t["switching"], t["mission"]
    model_kind = rb.get("model", "car")
    try:
        if model_kind == "car":
            model: Car | Unicycle = Car(rb.get("wheelbase", 0.256), rb.get("max_steer", math.pi / 6))
        else:
            model = Unicycle()
        gains = PGROriginGains(ctl["n"], ctl["lambda"], ctl["lambda1"], ctl["lambda2"])
        switching = SwitchingConfig(
            sw["strategy"], sw["restart_speed"], sw["max_switches"], sw["extended_max_factor"], sw["max_gain_ratio"]
        )
        term = Termination(
            ms["position_tolerance"], ms["heading_tolerance"], sw["stop_speed"], sw["stop_turn_rate"], sw["stop_ratio"]
        )
        la, es = t["laser"], t["estimator"]
        laser = laser_from_table(la)
        clutter = [[c[0], c[1], 0.5 * (c[2] if len(c) == 3 else dia0)] for c in (t["site"].get("clutter") or [])]
        seen = [[tg.position[0], tg.position[1], 0.5 * tg.diameter] for tg in targets] + clutter
        site = Site(pipes=seen, walls=t["site"].get("walls") or [])
        est = estimator_from_table(es)
    except ScenarioError:
        raise
    except PgrError as exc:
        raise ScenarioError(path, str(exc)) from None
    if laser.scan_period < ms["control_period"] - 1e-12:
        raise ScenarioError(
            path,
            f"[laser] scan_period = {laser.scan_period!r}: out of range "
            f"(allowed: scan_period >= [mission] control_period = {ms['control_period']!r})",
        )
    body = Body(rb["body_length"], rb["body_width"], rb["rear_overhang"])
    order = plan_order(ms["start"][:2], [tg.position for tg in targets], ms["order"])
    mission = Mission(
        name=t[""].get("name") or Path(path).stem,
        model=model,
        body=body,
        arm_offset=rb["arm_offset"],
        gains=gains,
        switching=switching,
        termination=term,
        spec=EstimationSpec(laser, site, est),
        targets=tuple(targets),
        order=tuple(order),
        order_rule=ms["order"],
        start=tuple(ms["start"]),
        control_period=ms["control_period"],
        goal_timeout=ms["goal_timeout"],
        accept_position=ms["accept_position"],
        accept_heading=ms["accept_heading"],
        on_failure=ms["on_failure"],
        bounds=bounds,
        description=t[""].get("description", ""),
        source=path,
        raw=dict(data),
    )
    check_mission(mission, ms["duration"])
    return mission


def _wall_points(walls: np.ndarray, step: float = 0.01) -> np.ndarray:
    pts = []
    for x1, y1, x2, y2 in walls:
        n = max(2, int(math.hypot(x2 - x1, y2 - y1) / step) + 1)
        s = np.linspace(0.0, 1.0, n)
        pts.append(np.column_stack([x1 + s * (x2 - x1), y1 + s * (y2 - y1), np.zeros(n)]))
    return np.vstack(pts) if pts else np.empty((0, 3))


def check_mission(m: Mission, duration: float | None = None) -> None:
    """Refuse, before driving, a mission with an impossible goal (see the module docstring)."""
    obstacles = m.spec.site.pipes
    walls = _wall_points(m.spec.site.walls)
    where = m.source
    j = m.body.hits(*m.start, obstacles)
    if j >= 0:
        raise MissionError(
            f"{where}: the start pose {list(m.start)} overlaps the object at "
            f"({obstacles[j, 0]:g}, {obstacles[j, 1]:g}): refused before driving"
        )
    for tg in m.targets:
        gx, gy, gp = tg.goal(m.arm_offset)
        px, py = tg.position
        if m.bounds is not None:
            x0, x1, y0, y1 = m.bounds
            for what, (qx, qy) in (("pipe", (px, py)), ("goal", (gx, gy))):
                if not (x0 <= qx <= x1 and y0 <= qy <= y1):
                    raise MissionError(
                        f"{where}: pipe {tg.name}: its {what} ({qx:.3f}, {qy:.3f}) is beyond the site "
                        f"{list(m.bounds)}: refused before driving"
                    )
        for ox, oy, orad in obstacles:
            if math.hypot(gx - ox, gy - oy) <= orad:
                raise MissionError(
                    f"{where}: pipe {tg.name}: the goal ({gx:.3f}, {gy:.3f}) is inside the object at "
                    f"({ox:g}, {oy:g}) (radius {orad:g} m): refused before driving"
                )
        j = m.body.hits(gx, gy, gp, obstacles)
        if j >= 0:
            o = obstacles[j]
            own = math.hypot(o[0] - px, o[1] - py) < 1e-9
            why = (
                f"the stand-off {tg.standoff:g} m is too small for a body {m.body.width:g} m wide and a pipe "
                f"{2 * o[2]:g} m across"
                if own
                else f"the body at the goal overlaps the object at ({o[0]:g}, {o[1]:g})"
            )
            raise MissionError(f"{where}: pipe {tg.name}: unreachable goal: {why}: refused before driving")
        if walls.size and m.body.hits(gx, gy, gp, walls) >= 0:
            raise MissionError(f"{where}: pipe {tg.name}: the body at the goal crosses a wall: refused before driving")
    if duration is not None and duration < m.control_period:
        raise MissionError(f"{where}: [mission] duration {duration:g} s is shorter than one control period")


def load_mission(path) -> Mission:
    """Read, validate and check a mission file (see :func:`parse_mission`)."""
    p = Path(path)
    data = read_toml(p, "mission")
    return parse_mission(data, str(p))


def run_mission(m: Mission, scan_record_every: int = 1):
    """Drive the mission; returns the :class:`pgr.simulation.SimulationResult` with ``goals``."""
    duration = float(m.raw.get("mission", {}).get("duration", 1e4))
    res = run_goals(
        m.model,
        m.gains,
        m.start,
        m.spec,
        m.goals(),
        duration=duration,
        control_period=m.control_period,
        termination=replace(m.termination, capture_radius=m.capture_radius),
        switching=m.switching,
        body=m.body,
        on_failure=m.on_failure,
        scan_record_every=scan_record_every,
    )
    return res


def mission_summary(m: Mission, res, wall_seconds: float | None = None) -> dict:
    """``summary.json`` of a mission run."""
    from .. import __version__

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
        "robot": {
            "model": m.model.kind,
            **({"wheelbase": m.model.wheelbase, "max_steer": m.model.max_steer} if m.model.kind == "car" else {}),
        },
        "event_counts": res.event_counts,
        "events": [e.to_dict() for e in res.events if e.type not in ("reversal",)],
        "pgr_version": __version__,
    }
    if wall_seconds is not None:
        summary["wall_seconds"] = wall_seconds
    return summary
