"""Scenario files: one TOML file describes one run completely.

The keys are an interface that users' scripts rely on; they are documented in docs/scenarios.md and
printed by ``pgr scenarios keys``. Each key is the declaration of the parameter it sets
(:mod:`pgr.library.params`), placed in a table (:data:`SCHEMA`), and the objects are built from the tables by
those declarations (:func:`pgr.app.config.schema.build`), so no key can be forgotten on the way. Every key
is checked: an unknown key (with the nearest valid one suggested), a missing key, a wrong type or a
value out of range raises :class:`ScenarioError` naming the file, the key, the value and the allowed
range. Units are SI (m, rad, s).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pgr.app.config import shipped
from pgr.app.config.schema import Key, build, key, key_table, keys_of, read_toml, validate_tables
from pgr.app.config.schema import json_schema as _json_schema
from pgr.library.errors import PgrError, ScenarioError
from pgr.library.estimation.laser import SITE_PARAMS, LaserParams, Site
from pgr.library.geometry.routes import S_SHAPE_PARAMS, Arc, Line, Route, s_shaped_passage
from pgr.library.hybrid.regulator import Regulator
from pgr.library.hybrid.rules import STOP_KEYS, Termination
from pgr.library.hybrid.switching import SwitchingConfig, check_restart_speed, check_strategy_keys
from pgr.library.laws.pgr_arc import PassageTracker
from pgr.library.laws.pgr_origin import PGROrigin, PGROriginGains
from pgr.library.laws.pgr_straight import PGRSParams
from pgr.library.models import MODEL_PARAM, Car, Unicycle
from pgr.library.params import Param
from pgr.library.simulation.closed_loop import simulate_closed_loop
from pgr.library.simulation.estimators import EstimationSpec, EstimatorConfig
from pgr.library.simulation.passage import Disturbance, PassageMetricsSpec, simulate_passage
from pgr.library.simulation.result import SimulationResult
from pgr.library.simulation.settings import GOAL, START, RunSettings, RunSpec
from pgr.library.simulation.single import simulate
from pgr.studies.atlas import ATLAS_PARAMS

__all__ = [
    "Scenario",
    "PassageSpec",
    "SCHEMA",
    "LAWS",
    "load_scenario",
    "load_scenario_or_builtin",
    "parse_scenario",
    "run_scenario",
    "builtin_scenarios",
    "builtin_scenario_path",
    "schema_table",
    "json_schema",
    "laser_from_table",
    "estimator_from_table",
]

#: the control laws a scenario can name, and the tracker method of the passage laws
LAWS = ("pgr-origin", "pgr-straight", "pgr-arc", "pgr-arc-lookahead")
_METHOD = {"pgr-straight": "straight", "pgr-arc": "arc", "pgr-arc-lookahead": "lookahead"}

NAME = Param("name", "name of the run (default: the file name without .toml)", kind="string")
DESCRIPTION = Param("description", "free text", kind="string")
LAW = Param(
    "law",
    "control law: PGR-O to the origin, PGR-S along a straight passage, PGR-A along arcs and routes, or PGR-A "
    "with the adjustable look-ahead",
    kind="string",
    choices=LAWS,
)
PATH_TYPE = Param(
    "type",
    "the passage: a straight line, one arc, an S-shape (Section 3.3.4) or a route of pieces",
    kind="string",
    choices=("line", "arc", "s-shape", "route"),
)
PIECES = Param(
    "pieces",
    "route: an array of tables [[path.pieces]], each a line (type, start, end) or an arc (type, center, radius, "
    "direction, gamma, central_angle); they must join",
    kind="pieces",
)

_CAR_ONLY = ("robot", "model", ("car",))
_ORIGIN = ("controller", "law", ("pgr-origin",))
_PASSAGE = ("controller", "law", ("pgr-straight", "pgr-arc", "pgr-arc-lookahead"))
_ARC_LAWS = ("controller", "law", ("pgr-arc", "pgr-arc-lookahead"))
_ORIGIN_GAINS = ("n", "lambda1", "lambda2")
_LINE, _ARC = keys_of(Line, no_defaults=True), keys_of(Arc, no_defaults=True)
_S_SHAPE = {k: key(p, default=None) for k, p in S_SHAPE_PARAMS.items()}
#: the [path] keys of each passage type
_PATH_KEYS = {"line": _LINE, "arc": _ARC, "s-shape": _S_SHAPE, "route": {"pieces": key(PIECES)}}

SCHEMA: dict[str, dict[str, Key]] = {
    "": {"name": key(NAME), "description": key(DESCRIPTION)},
    "robot": {"model": key(MODEL_PARAM, required=True), **keys_of(Car, only_for=_CAR_ONLY)},
    "controller": {
        "law": key(LAW, required=True),
        **keys_of(PGROriginGains, only=("lambda",), required=("lambda",)),
        **keys_of(
            PGROriginGains, only=("n", "lambda1", "lambda2"), required=("n", "lambda1", "lambda2"), only_for=_ORIGIN
        ),
        **keys_of(PGRSParams, exclude=("lambda",), only_for=_PASSAGE),
        **keys_of(PassageTracker, only=("frame_interval",), only_for=_ARC_LAWS),
    },
    "path": {"type": key(PATH_TYPE), **_LINE, **_ARC, **_S_SHAPE, "pieces": key(PIECES)},
    "disturbance": keys_of(Disturbance),
    "atlas": {k: key(p) for k, p in ATLAS_PARAMS.items()},
    "laser": keys_of(LaserParams),
    "site": {k: key(SITE_PARAMS[k]) for k in ("pipes", "pipe_diameter", "walls")},
    "estimator": {
        **keys_of(EstimatorConfig, exclude=("feature_max_range",)),
        **keys_of(EstimatorConfig, only=("feature_max_range",), no_defaults=True),
    },
    "metrics": keys_of(PassageMetricsSpec),
    "run": {
        "start": key(START, required=True),
        "goal": key(GOAL, default=list(GOAL.default), only_for=_ORIGIN),
        **keys_of(RunSettings, required=("duration", "control_period")),
        **keys_of(Termination, only=("position_tolerance", "heading_tolerance")),
    },
    "switching": {
        **keys_of(SwitchingConfig),
        **keys_of(Termination, only=STOP_KEYS),
    },
}

_REQUIRED_TABLES = ("robot", "controller", "run")


def schema_table() -> str:
    """The scenario keys as a Markdown table (docs/scenarios.md's and ``pgr scenarios keys``)."""
    return key_table(SCHEMA)


def json_schema() -> dict:
    """The JSON Schema (draft 2020-12) of a scenario file (``pgr scenarios schema``), from :data:`SCHEMA`."""
    return _json_schema(
        SCHEMA,
        _REQUIRED_TABLES,
        "pgr scenario file",
        "One run of pgr (pgr run FILE): the robot, the controller, the run and optional tables. Units are SI "
        "(m, rad, s). Generated from the key declarations (pgr scenarios keys); the parser checks the same "
        "ranges and also the rules between keys stated in the descriptions.",
    )


@dataclass(frozen=True)
class PassageSpec:
    """What a passage-tracking run needs beyond the robot: the tracker, the noise, the metrics."""

    tracker: PassageTracker
    disturbance: Disturbance | None = None
    metrics: PassageMetricsSpec = field(default_factory=PassageMetricsSpec)


@dataclass(frozen=True)
class Scenario:
    """A validated scenario: everything one run needs."""

    name: str
    model: Unicycle | Car
    gains: PGROriginGains | None
    start: tuple[float, float, float]
    duration: float
    control_period: float
    termination: Termination
    law: str = "pgr-origin"
    switching: SwitchingConfig = field(default_factory=SwitchingConfig)
    passage: PassageSpec | None = None
    atlas: dict | None = None
    estimation: EstimationSpec | None = None  # EKF-SLAM in the loop (Fig. 6.11)
    description: str = ""
    source: str = ""
    goal: tuple[float, float, float] = (0.0, 0.0, 0.0)  # [run] goal, map frame (pgr-origin)
    raw: dict = field(default_factory=dict, compare=False, repr=False)

    def controller(self) -> PGROrigin:
        if self.gains is None:
            raise PgrError(f"{self.source}: law {self.law!r} is not PGR-O to the origin")
        return PGROrigin(self.model, self.gains)

    @property
    def spec(self) -> RunSpec:
        """The PGR-O run this scenario describes (a :class:`pgr.RunSpec`): what ``pgr run`` simulates, what
        the batch engine and ``pgr atlas`` take."""
        if self.gains is None:
            raise PgrError(f"{self.source}: law {self.law!r} is not PGR-O; a RunSpec is a PGR-O run")
        return RunSpec(
            self.model,
            self.gains,
            self.duration,
            self.control_period,
            self.termination,
            self.switching,
            self.goal,
        )

    def regulator(self, goal=None, *, timeout: float | None = None) -> Regulator:
        """The controller this scenario describes, for a robot loop: its robot, gains, ``[switching]`` and
        tolerances. ``goal`` defaults to the scenario's ``[run] goal`` (the origin where it has none),
        ``timeout`` to its ``[run] duration``."""
        if self.gains is None:
            raise PgrError(f"{self.source}: law {self.law!r} is not PGR-O; the Regulator drives PGR-O")
        return self.spec.regulator(goal, timeout=timeout)


def _build_route(path: str, law: str, p: dict) -> tuple[Route, str]:
    """The route of the [path] table and its width convention ("inside" for one arc)."""
    kind = p.get("type")
    if law == "pgr-straight":
        if kind is None:
            return Route((Line((-1e4, 0.0), (1e4, 0.0)),)), "left"
        if kind != "line":
            raise ScenarioError(
                path,
                f'[path] type = "{kind}": law "pgr-straight" follows a line '
                '(use "pgr-arc" or "pgr-arc-lookahead" for arcs and routes)',
            )
    elif kind is None:
        raise ScenarioError(path, f'missing table [path] (law "{law}" needs an arc, an s-shape or a route)')
    allowed = {"type", *_PATH_KEYS[kind]}
    for name in p:
        if name not in allowed:
            raise ScenarioError(
                path, f'[path] {name} is not a key of type = "{kind}" (keys: ' + ", ".join(sorted(allowed)) + ")"
            )
    try:
        if kind == "line":
            for name in ("start", "end"):
                if name not in p:
                    raise ScenarioError(path, f'missing key [path] {name} (type = "line")')
            return Route((build(Line, p),)), "left"
        if kind == "arc":
            for name in ("center", "radius"):
                if name not in p:
                    raise ScenarioError(path, f'missing key [path] {name} (type = "arc")')
            return Route((build(Arc, p),)), "inside"
        if kind == "s-shape":
            for name in ("center1", "center2", "gamma1"):
                if name not in p:
                    raise ScenarioError(path, f'missing key [path] {name} (type = "s-shape")')
            ca2 = p.get("central_angle2", S_SHAPE_PARAMS["central_angle2"].default)
            return s_shaped_passage(p["center1"], p["center2"], p["gamma1"], central_angle2=ca2), "left"
        if "pieces" not in p:
            raise ScenarioError(path, 'missing key [path] pieces (type = "route": [[path.pieces]] tables)')
        pieces = [build(Line if q["type"] == "line" else Arc, q) for q in p["pieces"]]
        return Route(tuple(pieces)), "left"
    except ScenarioError:
        raise
    except PgrError as exc:
        raise ScenarioError(path, f"[path] {exc}") from None


def _check_tables(path: str, law: str, given: set[str]) -> None:
    """Tables that belong to other laws, or that need another table."""
    if law != "pgr-origin" and "atlas" in given:
        raise ScenarioError(path, '[atlas] is only for law = "pgr-origin"')
    if law == "pgr-origin":
        for table in ("path", "disturbance", "metrics"):
            if table in given:
                raise ScenarioError(
                    path,
                    f"[{table}] is only for the passage laws (pgr-straight, pgr-arc, "
                    'pgr-arc-lookahead), not for law = "pgr-origin"',
                )
    elif "switching" in given:
        raise ScenarioError(path, f'[switching] is only for law = "pgr-origin", not for "{law}"')
    for table in ("laser", "site"):
        if table in given and "estimator" not in given:
            raise ScenarioError(path, f"[{table}] is only used with an [estimator] table (EKF-SLAM in the loop)")
    if "estimator" in given and law != "pgr-origin":
        raise ScenarioError(path, f'[estimator] is only for law = "pgr-origin" (Fig. 6.11), not for "{law}"')


def _model(path: str, robot: dict) -> Unicycle | Car:
    if robot["model"] != "car":
        return Unicycle()
    if "wheelbase" not in robot:
        raise ScenarioError(path, 'missing key [robot] wheelbase (required for model = "car")')
    return build(Car, robot)


def _passage(path: str, t: dict, law: str, run: RunSettings, given: set[str]) -> PassageSpec:
    """The tracker, the disturbance and the metrics of a passage law."""
    ctl = t["controller"]
    params = build(PGRSParams, ctl)
    dt = ctl.get("frame_interval", run.control_period)
    route, convention = _build_route(path, law, t["path"])
    try:
        tracker = PassageTracker(route, params, _METHOD[law], dt, convention)
        tracker.check_period(run.control_period)
    except PgrError as exc:
        raise ScenarioError(path, f"[controller] {exc}") from None
    dist = build(Disturbance, t["disturbance"]) if "disturbance" in given else None
    return PassageSpec(tracker, dist, build(PassageMetricsSpec, t["metrics"]))


def parse_scenario(data: Mapping[str, Any], path: str = "<scenario>") -> Scenario:
    """Build a :class:`Scenario` from a parsed TOML document (a dict)."""
    t = validate_tables(path, data, SCHEMA, _REQUIRED_TABLES)
    robot, ctl, run_t, sw = t["robot"], t["controller"], t["run"], t["switching"]
    law = ctl["law"]
    given = {k for k in data if isinstance(data.get(k), dict)}
    try:
        model = _model(path, robot)
        try:
            run = build(RunSettings, run_t)
        except PgrError as exc:  # the pair: control_period <= duration, not too many samples
            raise ScenarioError(path, f"[run] {exc}") from None
        _check_tables(path, law, given)
        term = build(Termination, {**run_t, **sw})
        switching = build(SwitchingConfig, sw)
        check_strategy_keys(switching.strategy, (data.get("switching") or {}).keys())
        check_restart_speed(switching, term)
        gains = build(PGROriginGains, ctl) if law == "pgr-origin" else None
        passage = _passage(path, t, law, run, given) if law != "pgr-origin" else None
    except ScenarioError:
        raise
    except PgrError as exc:
        raise ScenarioError(path, str(exc)) from None
    estimation = _build_estimation(path, t, run_t) if "estimator" in given else None
    return Scenario(
        name=t[""].get("name") or Path(path).stem,
        model=model,
        gains=gains,
        start=tuple(run_t["start"]),
        duration=run.duration,
        control_period=run.control_period,
        termination=term,
        law=law,
        switching=switching,
        passage=passage,
        atlas=dict(t["atlas"]) if "atlas" in given else None,
        estimation=estimation,
        description=t[""].get("description", ""),
        source=path,
        goal=tuple(run_t.get("goal", GOAL.default)),
        raw=dict(data),
    )


def laser_from_table(la: dict) -> LaserParams:
    """:class:`pgr.library.estimation.laser.LaserParams` from a validated [laser] table."""
    return build(LaserParams, la)


def estimator_from_table(es: dict) -> EstimatorConfig:
    """:class:`pgr.library.simulation.estimators.EstimatorConfig` from a validated [estimator] table."""
    return build(EstimatorConfig, es)


def site_pipes(si: dict, key_name: str = "pipes") -> list[list[float]]:
    """[x, y, radius] of the pipes of a [site] table (``[x, y]`` takes ``pipe_diameter``)."""
    return [[p[0], p[1], 0.5 * (p[2] if len(p) == 3 else si["pipe_diameter"])] for p in si.get(key_name) or []]


def _build_estimation(path: str, t: dict, run: dict) -> EstimationSpec:
    """The [laser], [site] and [estimator] tables as a :class:`pgr.library.simulation.estimators.EstimationSpec`."""
    la, si, es = t["laser"], t["site"], t["estimator"]
    if not si.get("pipes"):
        raise ScenarioError(path, "missing key [site] pipes (the EKF-SLAM needs at least one pipe to see)")
    pipes = site_pipes(si)
    try:
        laser = laser_from_table(la)
        site = Site(pipes=pipes, walls=si.get("walls") or [])
        est = estimator_from_table(es)
    except PgrError as exc:
        raise ScenarioError(path, f"[laser]/[site]/[estimator] {exc}") from None
    try:
        laser.check_period(run["control_period"])
    except PgrError as exc:
        raise ScenarioError(path, f"[laser] {exc}") from None
    for name in ("start", "goal"):
        x0, y0 = run[name][0], run[name][1]
        for i, (px, py, pr) in enumerate(pipes):
            if math.hypot(x0 - px, y0 - py) <= pr:
                raise ScenarioError(path, f"[run] {name} = {run[name]!r} is inside pipe {i + 1} of [site] pipes")
    return EstimationSpec(laser, site, est)


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file; raise :class:`ScenarioError` on any problem."""
    p = Path(path)
    return parse_scenario(read_toml(p), str(p))


def load_scenario_or_builtin(path: str | Path) -> Scenario:
    """A scenario file, or where no file of that name exists, the shipped scenario of that name
    (:func:`pgr.app.config.shipped.resolve`: a name that is neither is one line with the nearest names)."""
    if not isinstance(path, str | os.PathLike):
        raise PgrError(f"scenario = {path!r}: expected a scenario file or the name of a shipped scenario")
    return load_scenario(shipped.resolve(path, "scenario"))


def run_scenario(scenario: Scenario) -> SimulationResult:
    """Simulate a scenario: passage tracking, the closed loop with EKF-SLAM, or PGR-O (its :attr:`Scenario.spec`)."""
    if scenario.passage is not None:
        return simulate_passage(
            scenario.model,
            scenario.passage.tracker,
            scenario.start,
            duration=scenario.duration,
            control_period=scenario.control_period,
            disturbance=scenario.passage.disturbance,
        )
    if scenario.estimation is not None:
        return simulate_closed_loop(scenario.spec, scenario.start, scenario.estimation)
    return simulate(scenario.spec, scenario.start)


def builtin_scenarios() -> list[str]:
    """Names of the scenarios shipped with pgr (``pgr scenarios list``)."""
    return shipped.names("scenario")


def builtin_scenario_path(name: str) -> Path:
    """Path of a shipped scenario by name (``fig2-4``), or raise :class:`ScenarioError`."""
    return shipped.path_of(name, ("scenario",))
