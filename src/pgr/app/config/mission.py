"""Mission files: the site, the robot, the laser, the estimator, the plan and the pipes to visit.

The keys are the declarations of the objects they set (:mod:`pgr.library.params`), as for scenarios
(:mod:`pgr.app.config.scenario`, whose [laser] and [estimator] tables a mission shares); a mission's
defaults are the Chapter 6 robot car (:data:`pgr.library.models.CHAPTER6_CAR`), its gains
(:data:`pgr.library.laws.pgr_origin.CHAPTER6_GAINS`), the complete strategy (a stall is resolved by a
Reeds-Shepp manoeuvre, so every goal is reached to the controller's tolerances) and tighter
controller tolerances (:data:`MISSION_TOLERANCES`). Every goal is checked
before driving (:func:`pgr.studies.mission.check_mission`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from pgr.app.config.scenario import SCHEMA, estimator_from_table, laser_from_table, site_pipes
from pgr.app.config.schema import Key, build, coerce, key, key_table, keys_of, nearest, read_toml, validate_tables
from pgr.library.errors import PgrError, ScenarioError
from pgr.library.estimation.laser import SITE_PARAMS, Site
from pgr.library.hybrid.rules import STOP_KEYS, Termination
from pgr.library.hybrid.switching import SwitchingConfig, check_restart_speed, check_strategy_keys
from pgr.library.laws.pgr_origin import CHAPTER6_GAINS, PGROriginGains
from pgr.library.models import CHAPTER6_CAR, MODEL_PARAM, Car, Unicycle
from pgr.library.simulation.estimators import EstimationSpec, MapWatch
from pgr.library.simulation.goals import Body
from pgr.library.simulation.settings import START, RunSettings
from pgr.studies.mission import Mission, PipeTarget, check_mission, plan_order

__all__ = ["MISSION_SCHEMA", "PIPE_KEYS", "parse_mission", "load_mission", "mission_schema_table"]

_CAR_ONLY = ("robot", "model", ("car",))
_MISSION_DEFAULTS = {"control_period": 0.05, "duration": 1e4}
#: a mission's controller tolerances: tighter than a scenario's, inside the acceptance tolerances
#: (accept_position 0.02 m, accept_heading 0.035 rad) with room for the estimate's error
MISSION_TOLERANCES = Termination(position_tolerance=0.005, heading_tolerance=0.015)

MISSION_SCHEMA: dict[str, dict[str, Key]] = {
    "": SCHEMA[""],
    "robot": {
        "model": key(MODEL_PARAM, default="car"),
        **keys_of(Car, defaults=CHAPTER6_CAR, only_for=_CAR_ONLY),
        **keys_of(Body),
        **keys_of(Mission, only=("arm_offset",)),
    },
    "controller": keys_of(PGROriginGains, defaults=CHAPTER6_GAINS),
    "switching": {
        **keys_of(SwitchingConfig, defaults=SwitchingConfig("complete")),
        **keys_of(Termination, only=STOP_KEYS),
    },
    "laser": SCHEMA["laser"],
    "estimator": SCHEMA["estimator"],
    "site": {
        **{k: key(SITE_PARAMS[k]) for k in ("pipe_diameter", "walls", "clutter")},
        **keys_of(Mission, only=("bounds",)),
    },
    "mission": {
        "start": key(START, required=True),
        **keys_of(Mission, only=("order",)),
        **{k: Key(k_.param, False, _MISSION_DEFAULTS[k]) for k, k_ in keys_of(RunSettings).items()},
        **keys_of(Mission, only=("goal_timeout",)),
        **keys_of(Termination, only=("position_tolerance", "heading_tolerance"), defaults=MISSION_TOLERANCES),
        **keys_of(Mission, only=("accept_position", "accept_heading", "on_failure")),
        **keys_of(Mission, only=("goal_anchor", "search_radius")),
        **keys_of(MapWatch),
    },
}
# the table order of docs/missions.md: start, order, control_period, goal_timeout, duration, ...
_m = MISSION_SCHEMA["mission"]
MISSION_SCHEMA["mission"] = {
    k: _m[k]
    for k in (
        "start",
        "order",
        "control_period",
        "goal_timeout",
        "duration",
        "position_tolerance",
        "heading_tolerance",
        "accept_position",
        "accept_heading",
        "on_failure",
        "goal_anchor",
        "search_radius",
        "max_blind_time",
        "max_pose_std",
    )
}

#: the keys of one [[pipes]] table; ``diameter`` defaults to [site] pipe_diameter
PIPE_KEYS = {
    **keys_of(PipeTarget, required=("position",), exclude=("diameter",)),
    **keys_of(PipeTarget, only=("diameter",), no_defaults=True),
}
PIPE_KEYS = {
    k: PIPE_KEYS[k] for k in ("name", "position", "surveyed", "present", "diameter", "standoff", "approach", "side")
}


def mission_schema_table() -> str:
    """The mission keys as a Markdown table (docs/missions.md's)."""
    return key_table({**MISSION_SCHEMA, "[pipes]": PIPE_KEYS}, with_required=False)


def _targets(path: str, pipes_raw, pipe_diameter: float) -> list[PipeTarget]:
    if not isinstance(pipes_raw, list) or not pipes_raw or not all(isinstance(p, dict) for p in pipes_raw):
        raise ScenarioError(path, "missing [[pipes]]: a mission needs at least one pipe to visit ([[pipes]] tables)")
    targets = []
    for i, p in enumerate(pipes_raw):
        vals: dict[str, Any] = {}
        for name, value in p.items():
            if name not in PIPE_KEYS:
                raise ScenarioError(
                    path,
                    f"unknown key '{name}' in [[pipes]] {i + 1}{nearest(name, PIPE_KEYS)}; valid keys: "
                    + ", ".join(PIPE_KEYS),
                )
            vals[name] = coerce(path, f"pipes[{i + 1}]", name, PIPE_KEYS[name], value)
        if "position" not in vals:
            raise ScenarioError(path, f"missing key [[pipes]] {i + 1} position")
        vals.setdefault("name", f"P{i + 1}")
        vals.setdefault("diameter", pipe_diameter)
        vals["position"] = tuple(vals["position"])
        if vals.get("surveyed") is not None:
            vals["surveyed"] = tuple(vals["surveyed"])
        targets.append(build(PipeTarget, vals))
    names = [tg.name for tg in targets]
    if len(set(names)) != len(names):
        raise ScenarioError(path, "[[pipes]] names must be unique")
    return targets


def _model(robot: dict) -> Car | Unicycle:
    return build(Car, robot) if robot["model"] == "car" else Unicycle()


def parse_mission(data: dict[str, Any], path: str = "<mission>") -> Mission:
    """Validate a parsed mission document and check every goal before driving."""
    t = validate_tables(path, {k: v for k, v in data.items() if k != "pipes"}, MISSION_SCHEMA, ("mission",))
    rb, ctl, sw, ms, si = t["robot"], t["controller"], t["switching"], t["mission"], t["site"]
    targets = _targets(path, data.get("pipes"), si["pipe_diameter"])
    try:
        model = _model(rb)
        gains = build(PGROriginGains, ctl)
        switching = build(SwitchingConfig, sw)
        check_strategy_keys(switching.strategy, (data.get("switching") or {}).keys())
        term = build(Termination, {**ms, **sw})
        check_restart_speed(switching, term)
        laser = laser_from_table(t["laser"])
        seen = [[tg.position[0], tg.position[1], 0.5 * tg.diameter] for tg in targets if tg.present]
        seen += site_pipes(si, "clutter")
        site = Site(pipes=seen, walls=si.get("walls") or [])
        est = estimator_from_table(t["estimator"])
        run = build(RunSettings, ms)
    except ScenarioError:
        raise
    except PgrError as exc:
        raise ScenarioError(path, str(exc)) from None
    try:
        laser.check_period(ms["control_period"])
    except PgrError as exc:
        raise ScenarioError(path, f"[laser] {exc} ([mission] control_period)") from None
    order = plan_order(ms["start"][:2], [tg.surveyed for tg in targets], ms["order"], [tg.approach for tg in targets])
    mission = build(
        Mission,
        {**rb, **ms, **si},
        name=t[""].get("name") or Path(path).stem,
        model=model,
        body=build(Body, rb),
        gains=gains,
        switching=switching,
        termination=term,
        spec=EstimationSpec(laser, site, est),
        targets=tuple(targets),
        order=tuple(order),
        start=tuple(ms["start"]),
        control_period=ms["control_period"],
        duration=run.duration,
        bounds=tuple(si["bounds"]) if "bounds" in si else None,
        watch=build(MapWatch, ms),
        description=t[""].get("description", ""),
        source=path,
        raw=dict(data),
    )
    check_mission(mission)
    return mission


def load_mission(path) -> Mission:
    """Read, validate and check a mission file (see :func:`parse_mission`)."""
    p = Path(path)
    return parse_mission(read_toml(p, "mission"), str(p))
