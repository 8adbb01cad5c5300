"""Scenario files: one TOML file describes one run completely.

The keys below are an interface that users' scripts rely on; they are documented in the README and
printed by ``pgr scenarios keys``. Every key is checked: an unknown key (with the nearest valid one
suggested), a missing key, a wrong type or a value out of range raises :class:`ScenarioError`
naming the file, the key, the value and the allowed range. Units are SI (m, rad, s).
"""

from __future__ import annotations

import difflib
import math
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from ..engines.passage import Disturbance, simulate_passage
from ..engines.result import SimulationResult
from ..engines.single import simulate
from ..errors import PgrError, ScenarioError
from ..geometry.routes import Arc, Line, Route, s_shaped_passage
from ..hybrid.rules import Termination
from ..hybrid.switching import SwitchingConfig
from ..laws.pgr_arc import PassageTracker
from ..laws.pgr_origin import PGROrigin, PGROriginGains
from ..laws.pgr_straight import PGRSParams
from ..models import Car, Unicycle

__all__ = [
    "Scenario",
    "SCHEMA",
    "load_scenario",
    "parse_scenario",
    "run_scenario",
    "builtin_scenarios",
    "builtin_scenario_path",
    "schema_table",
]


# --------------------------------------------------------------------------------------------
# Schema
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Key:
    """One scenario key: its type, whether it is required, its allowed range and its meaning."""

    kind: str  # "number", "integer", "string", "pose", "bool"
    doc: str
    required: bool = False
    default: Any = None
    check: Callable[[Any], bool] | None = None
    allowed: str = ""
    choices: tuple[str, ...] = ()
    only_for: tuple[str, str, tuple[str, ...]] | None = None  # (table, key, values)


def _gt(lo: float) -> Callable[[float], bool]:
    return lambda v: v > lo


def _open(lo: float, hi: float) -> Callable[[float], bool]:
    return lambda v: lo < v < hi


_CAR_ONLY = ("robot", "model", ("car",))
_ORIGIN = ("controller", "law", ("pgr-origin",))
_PASSAGE = ("controller", "law", ("pgr-straight", "pgr-arc", "pgr-arc-lookahead"))
_ARC_LAWS = ("controller", "law", ("pgr-arc", "pgr-arc-lookahead"))

SCHEMA: dict[str, dict[str, Key]] = {
    "": {
        "name": Key("string", "name of the run (default: the file name without .toml)"),
        "description": Key("string", "free text"),
    },
    "robot": {
        "model": Key("string", "kinematic model", required=True, choices=("unicycle", "car")),
        "wheelbase": Key(
            "number",
            "L, rear axle to front axle (m), car only",
            check=_gt(0.0),
            allowed="wheelbase > 0",
            only_for=_CAR_ONLY,
        ),
        "max_steer": Key(
            "number",
            "u2max, steering limit (rad), car only; absent = no saturation (pi/2)",
            check=_open(0.0, math.pi / 2),
            allowed="0 < max_steer < pi/2",
            only_for=_CAR_ONLY,
        ),
    },
    "controller": {
        "law": Key(
            "string",
            "control law: PGR-O to the origin, PGR-S along a straight passage, PGR-A "
            "along arcs and routes, or PGR-A with the adjustable look-ahead",
            required=True,
            choices=("pgr-origin", "pgr-straight", "pgr-arc", "pgr-arc-lookahead"),
        ),
        "lambda": Key(
            "number",
            "lambda, heading-error gain (1/s)",
            required=True,
            check=lambda v: 0.0 < v <= 1e6,
            allowed="0 < lambda <= 1e6",
        ),
        "n": Key(
            "number",
            "exponent of the path family y = a x^n (pgr-origin)",
            required=True,
            check=lambda v: 1.0 < v <= 100.0,
            allowed="1 < n <= 100",
            only_for=_ORIGIN,
        ),
        "lambda1": Key(
            "number",
            "lambda1, weight of x^2 in V (2-11) (pgr-origin)",
            required=True,
            check=lambda v: 0.0 < v <= 1e6,
            allowed="0 < lambda1 <= 1e6",
            only_for=_ORIGIN,
        ),
        "lambda2": Key(
            "number",
            "lambda2, weight of y^2 in V (2-11) (pgr-origin)",
            required=True,
            check=lambda v: 0.0 < v <= 1e6,
            allowed="0 < lambda2 <= 1e6",
            only_for=_ORIGIN,
        ),
        "W1": Key(
            "number",
            "half-width (m): inside of a single arc; left of travel on lines and routes",
            default=2.5,
            check=_gt(0.0),
            allowed="W1 > 0 (and W1 < r on arcs)",
            only_for=_PASSAGE,
        ),
        "W2": Key(
            "number",
            "half-width (m): outside of a single arc; right of travel on lines and routes",
            default=2.5,
            check=_gt(0.0),
            allowed="W2 > 0",
            only_for=_PASSAGE,
        ),
        "a": Key(
            "number",
            "slope of the path family (2-20) (1/m)",
            default=1.0,
            check=_gt(0.0),
            allowed="a > 0",
            only_for=_PASSAGE,
        ),
        "b": Key(
            "number", "translation of the path family (2-20); does not enter the law", default=0.0, only_for=_PASSAGE
        ),
        "epsilon": Key(
            "number",
            "band (m) kept away from y = 0, W1, -W2 in (2-25)",
            default=0.001,
            check=_gt(0.0),
            allowed="0 < epsilon < min(W1, W2)/2",
            only_for=_PASSAGE,
        ),
        "V_m": Key(
            "number", "speed scale of (2-28) (m/s)", default=1.0, check=_gt(0.0), allowed="V_m > 0", only_for=_PASSAGE
        ),
        "c": Key(
            "number",
            "gain of the stabilising tanh part of (2-28)",
            default=1.0,
            check=_gt(0.0),
            allowed="c > 0",
            only_for=_PASSAGE,
        ),
        "c_m": Key(
            "number",
            "width of the weight e^(-c_m y^2) in (2-28) (1/m^2)",
            default=1.0,
            check=_gt(0.0),
            allowed="c_m > 0",
            only_for=_PASSAGE,
        ),
        "K_m": Key(
            "number",
            "weight of the advance-near-the-axis part of (2-28)",
            default=1.0,
            check=lambda v: 0.0 <= v <= 1.0,
            allowed="0 <= K_m <= 1",
            only_for=_PASSAGE,
        ),
        "frame_interval": Key(
            "number",
            "d_t (s): the local frame is re-established this often (arc laws)",
            default=0.1,
            check=_gt(0.0),
            allowed="control_period <= frame_interval",
            only_for=_ARC_LAWS,
        ),
    },
    "path": {
        "type": Key(
            "string",
            "the passage: a straight line, one arc, an S-shape (Section 3.3.4) or a route of pieces",
            choices=("line", "arc", "s-shape", "route"),
        ),
        "start": Key("point", "line: first point [x, y] (m)"),
        "end": Key("point", "line: last point [x, y] (m)"),
        "center": Key("point", "arc: centre [x0, y0] (m)"),
        "radius": Key("number", "arc: radius r (m)", check=_gt(0.0), allowed="radius > 0"),
        "direction": Key("string", "arc: sigma, direction of travel", choices=("ccw", "cw")),
        "gamma": Key("number", "arc: angle (rad) of the start point seen from the centre (3-1)"),
        "central_angle": Key(
            "number",
            "arc: theta, angle swept (rad); 2 pi = the whole circle",
            check=lambda v: 0.0 < v <= 2 * math.pi + 1e-9,
            allowed="0 < central_angle <= 2 pi",
        ),
        "center1": Key("point", "s-shape: centre o1 of the first (ccw) arc"),
        "center2": Key("point", "s-shape: centre o2 of the second (cw) arc"),
        "gamma1": Key("number", "s-shape: start angle on the first arc (rad)"),
        "central_angle2": Key(
            "number",
            "s-shape: angle swept on the second arc (rad); default pi; 2 pi: the robot keeps circling o2",
            check=lambda v: 0.0 < v <= 2 * math.pi + 1e-9,
            allowed="0 < central_angle2 <= 2 pi",
        ),
        "pieces": Key(
            "pieces",
            "route: an array of tables [[path.pieces]], each a line (type, start, end) or "
            "an arc (type, center, radius, direction, gamma, central_angle); they must join",
        ),
    },
    "disturbance": {
        "u1": Key("range", "[low, high]: uniform noise added to u1 every control period (m/s)", default=[0.0, 0.0]),
        "u2": Key("range", "[low, high]: uniform noise added to u2 (rad/s, or rad for a car)", default=[0.0, 0.0]),
        "seed": Key("integer", "seed of the noise", default=0, check=lambda v: 0 <= v, allowed="seed >= 0"),
    },
    "atlas": {
        "x": Key("axis", "start grid in x: [min, max, count] (m)"),
        "y": Key("axis", "start grid in y: [min, max, count] (m)"),
        "theta": Key("axis", "start grid in theta: [min, max, count] (rad)"),
        "engine": Key(
            "string",
            "batch engine: the compiled SIMD kernel, NumPy, or the first that works",
            default="auto",
            choices=("auto", "c", "numpy"),
        ),
        "headings": Key(
            "integer",
            "number of headings drawn as x-y outcome maps",
            default=4,
            check=lambda v: 1 <= v <= 16,
            allowed="1 <= headings <= 16",
        ),
    },
    "laser": {
        "fov": Key(
            "number",
            "field of view (rad); URG-04LX: 240 deg",
            default=math.radians(240.0),
            check=lambda v: 0.0 < v <= 2 * math.pi,
            allowed="0 < fov <= 2 pi",
        ),
        "step": Key(
            "number",
            "angle between beams (rad); URG-04LX: 360/1024 deg",
            default=math.radians(360 / 1024),
            check=lambda v: 0.0 < v <= math.pi,
            allowed="0 < step <= fov",
        ),
        "range_min": Key(
            "number", "shortest range (m)", default=0.02, check=lambda v: v >= 0.0, allowed="0 <= range_min < range_max"
        ),
        "range_max": Key(
            "number",
            "longest range (m); beyond: no return",
            default=4.0,
            check=lambda v: 0.0 < v <= 1e4,
            allowed="range_min < range_max <= 10000",
        ),
        "range_noise": Key(
            "number",
            "range noise standard deviation floor (m)",
            default=0.01,
            check=lambda v: 0.0 <= v <= 10.0,
            allowed="0 <= range_noise <= 10",
        ),
        "range_noise_fraction": Key(
            "number",
            "range noise as a fraction of the range",
            default=0.01,
            check=lambda v: 0.0 <= v <= 10.0,
            allowed="0 <= range_noise_fraction <= 10",
        ),
        "scan_period": Key(
            "number",
            "time between scans (s)",
            default=0.1,
            check=lambda v: 0.0 < v <= 1e3,
            allowed="control_period <= scan_period <= 1000",
        ),
        "mount": Key(
            "pose",
            "laser position and yaw in the vehicle frame [x m, y m, yaw rad] (from the rear axle)",
            default=[0.0, 0.0, 0.0],
        ),
        "dropout": Key(
            "number",
            "probability that a beam returns nothing",
            default=0.0,
            check=lambda v: 0.0 <= v < 1.0,
            allowed="0 <= dropout < 1",
        ),
    },
    "site": {
        "pipes": Key("points", "pipe centres [[x, y], ...] (m), or [[x, y, diameter], ...]"),
        "pipe_diameter": Key(
            "number",
            "diameter of pipes given as [x, y] (m); the dissertation's: 0.115",
            default=0.115,
            check=lambda v: 0.0 < v <= 100.0,
            allowed="0 < pipe_diameter <= 100",
        ),
        "walls": Key("segments", "wall segments [[x1, y1, x2, y2], ...] (m) that the laser also sees"),
    },
    "estimator": {
        "association": Key(
            "string",
            "data association: joint compatibility (JCBB) or nearest neighbour",
            default="jcbb",
            choices=("jcbb", "nn"),
        ),
        "signature": Key("bool", "keep the pipe diameter as a landmark signature s (6-18)", default=False),
        "speed_noise": Key(
            "number",
            "odometry speed noise, standard deviation (m/s)",
            default=0.005,
            check=lambda v: 0.0 <= v <= 10.0,
            allowed="0 <= speed_noise <= 10",
        ),
        "steer_noise": Key(
            "number",
            "odometry steering (car) or turn-rate (unicycle) noise (rad, rad/s)",
            default=math.radians(0.5),
            check=lambda v: 0.0 <= v <= 10.0,
            allowed="0 <= steer_noise <= 10",
        ),
        "range_std": Key(
            "number",
            "filter: range noise floor added to each feature (m)",
            default=0.005,
            check=lambda v: 0.0 < v <= 10.0,
            allowed="0 < range_std <= 10",
        ),
        "bearing_std": Key(
            "number",
            "filter: bearing noise floor (rad)",
            default=math.radians(0.2),
            check=lambda v: 0.0 < v <= 10.0,
            allowed="0 < bearing_std <= 10",
        ),
        "known_radius": Key("bool", "refit each circle with the pipes' known radius", default=True),
        "confirm_count": Key(
            "integer",
            "sightings before a new pipe enters the map",
            default=2,
            check=lambda v: 1 <= v <= 100,
            allowed="1 <= confirm_count <= 100",
        ),
        "gate_probability": Key(
            "number",
            "chi-square gate of the association",
            default=0.99,
            check=lambda v: 0.5 <= v < 1.0,
            allowed="0.5 <= gate_probability < 1",
        ),
        "initial_pose_std": Key(
            "nonneg3", "error of the initial estimate [sx m, sy m, stheta rad]", default=[0.0, 0.0, 0.0]
        ),
        "seed": Key(
            "integer", "seed of the odometry and laser noise", default=0, check=lambda v: v >= 0, allowed="seed >= 0"
        ),
        "feature_max_range": Key(
            "number",
            "features farther than this are not used (m); default: all",
            check=lambda v: v > 0,
            allowed="feature_max_range > 0",
        ),
    },
    "metrics": {
        "settle_time": Key(
            "number",
            "tracking metrics are taken after this time (s)",
            default=5.0,
            check=lambda v: v >= 0.0,
            allowed="settle_time >= 0",
        ),
        "band": Key(
            "number",
            "half-width (m) of the band around the path for band_entry_s / band_settle_s",
            default=0.1,
            check=_gt(0.0),
            allowed="band > 0",
        ),
        "convergence_tolerance": Key(
            "number",
            "converged_to_path when |offset| stays below this (m) over the last 10 s",
            default=0.01,
            check=_gt(0.0),
            allowed="convergence_tolerance > 0",
        ),
    },
    "run": {
        "start": Key("pose", "initial pose [x m, y m, theta rad]", required=True),
        "duration": Key(
            "number", "time-out (s)", required=True, check=lambda v: 0.0 < v <= 1e7, allowed="0 < duration <= 1e7"
        ),
        "control_period": Key(
            "number",
            "control period h (s); commands are held over it",
            required=True,
            check=lambda v: 0.0 < v <= 1e3,
            allowed="0 < control_period <= duration",
        ),
        "position_tolerance": Key(
            "number",
            "converged when |(x, y)| <= this (m)",
            default=0.01,
            check=lambda v: 0.0 < v <= 1e6,
            allowed="0 < position_tolerance <= 1e6",
        ),
        "heading_tolerance": Key(
            "number",
            "and |wrap(theta)| <= this (rad)",
            default=0.05,
            check=lambda v: 0.0 < v <= math.pi,
            allowed="0 < heading_tolerance <= pi",
        ),
    },
    "switching": {
        "strategy": Key(
            "string",
            "what to do at a singular stop: nothing, switch lambda2 (5-4), "
            "switch lambda1, or the extended switching of Section 6.7",
            default="none",
            choices=("none", "lambda2", "lambda1", "extended"),
        ),
        "restart_speed": Key(
            "number",
            "|u1'|, the restart speed after a switch (m/s); its sign is opposite to u1 before the stop",
            default=0.02,
            check=lambda v: 0.0 < v <= 1e3,
            allowed="0 < restart_speed <= 1e3",
        ),
        "max_switches": Key(
            "integer",
            "the most switches in one run; the next stop ends the run",
            default=5,
            check=lambda v: 0 <= v <= 10_000,
            allowed="0 <= max_switches <= 10000",
        ),
        "max_gain_ratio": Key(
            "number",
            "a switch is refused when (5-4) gives a gain above this many times the gain it replaces "
            "or the run's first gain (near y sin(theta) = 0 it would be enormous; repeated switches "
            "must not compound)",
            default=100.0,
            check=lambda v: 1.0 < v <= 1e6,
            allowed="1 < max_gain_ratio <= 1e6",
        ),
        "extended_max_factor": Key(
            "number",
            "extended: largest lambda1'/lambda1 tried",
            default=10.0,
            check=lambda v: 1.0 < v <= 1000.0,
            allowed="1 < extended_max_factor <= 1000",
        ),
        "stop_speed": Key(
            "number",
            "a stop is |u1| below this (m/s) away from the goal",
            default=1e-3,
            check=lambda v: 0.0 < v <= 1e3,
            allowed="0 < stop_speed <= 1e3",
        ),
        "stop_turn_rate": Key(
            "number",
            "and |theta'| below this (rad/s)",
            default=1e-2,
            check=lambda v: 0.0 < v <= 1e3,
            allowed="0 < stop_turn_rate <= 1e3",
        ),
        "stop_ratio": Key(
            "number",
            "and the singular index |u1|/|(lambda1 x, lambda2 y)| below "
            "this (tells a stall on S1/S2 from a slow final approach)",
            default=0.2,
            check=lambda v: 0.0 < v <= 1.0,
            allowed="0 < stop_ratio <= 1",
        ),
    },
}

_REQUIRED_TABLES = ("robot", "controller", "run")


def schema_table() -> str:
    """The schema as a Markdown table (for the README and ``pgr scenarios keys``)."""
    lines = ["| key | type | required | default | allowed | meaning |", "|---|---|---|---|---|---|"]
    for table, keys in SCHEMA.items():
        for name, k in keys.items():
            full = f"{table}.{name}" if table else name
            allowed = k.allowed or (" / ".join(f'"{c}"' for c in k.choices) if k.choices else "")
            default = "" if k.default is None else repr(k.default)
            req = "yes" if k.required else ""
            lines.append(f"| `{full}` | {k.kind} | {req} | {default} | {allowed} | {k.doc} |")
    return "\n".join(lines)


# --------------------------------------------------------------------------------------------
# Parsing
# --------------------------------------------------------------------------------------------


def _nearest(name: str, options) -> str:
    m = difflib.get_close_matches(name, list(options), n=1, cutoff=0.5)
    return f" (did you mean '{m[0]}'?)" if m else ""


def _label(table: str, key: str) -> str:
    return f"[{table}] {key}" if table else key


def _coerce(path: str, table: str, name: str, k: Key, value: Any) -> Any:
    label = _label(table, name)
    if k.kind in ("number", "integer"):
        ok = isinstance(value, int | float) and not isinstance(value, bool)
        if k.kind == "integer":
            ok = isinstance(value, int) and not isinstance(value, bool)
        if not ok:
            expected = "an integer" if k.kind == "integer" else "a number"
            raise ScenarioError(path, f"{label} = {value!r}: wrong type (expected {expected})")
        v = float(value) if k.kind == "number" else int(value)
        if not math.isfinite(v):
            raise ScenarioError(path, f"{label} = {value!r}: must be finite ({k.allowed})")
        if k.check is not None and not k.check(v):
            raise ScenarioError(path, f"{label} = {value!r}: out of range (allowed: {k.allowed})")
        return v
    if k.kind == "string":
        if not isinstance(value, str):
            raise ScenarioError(path, f"{label} = {value!r}: wrong type (expected a string)")
        if k.choices and value not in k.choices:
            opts = ", ".join(f'"{c}"' for c in k.choices)
            raise ScenarioError(
                path, f"{label} = {value!r}: unknown value{_nearest(value, k.choices)} (allowed: {opts})"
            )
        return value
    if k.kind == "bool":
        if not isinstance(value, bool):
            raise ScenarioError(path, f"{label} = {value!r}: wrong type (expected true or false)")
        return value
    if k.kind == "pose":
        if (
            not isinstance(value, list)
            or len(value) != 3
            or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
        ):
            raise ScenarioError(path, f"{label} = {value!r}: wrong type (expected [x, y, theta], three numbers)")
        vals = [float(v) for v in value]
        if not all(math.isfinite(v) for v in vals):
            raise ScenarioError(path, f"{label} = {value!r}: must be finite numbers")
        return vals
    if k.kind in ("point", "range"):
        if (
            not isinstance(value, list)
            or len(value) != 2
            or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
        ):
            what = "[x, y]" if k.kind == "point" else "[low, high]"
            raise ScenarioError(path, f"{label} = {value!r}: wrong type (expected {what}, two numbers)")
        vals = [float(v) for v in value]
        if not all(math.isfinite(v) for v in vals):
            raise ScenarioError(path, f"{label} = {value!r}: must be finite numbers")
        if k.kind == "range" and vals[0] > vals[1]:
            raise ScenarioError(path, f"{label} = {value!r}: low is above high (expected [low, high])")
        return vals
    if k.kind == "axis":
        if (
            not isinstance(value, list)
            or len(value) != 3
            or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in value[:2])
            or isinstance(value[2], bool)
            or not isinstance(value[2], int)
        ):
            raise ScenarioError(path, f"{label} = {value!r}: wrong type (expected [min, max, count], count an integer)")
        lo, hi, n = float(value[0]), float(value[1]), int(value[2])
        if not (math.isfinite(lo) and math.isfinite(hi)):
            raise ScenarioError(path, f"{label} = {value!r}: min and max must be finite")
        if n < 1:
            raise ScenarioError(path, f"{label} = {value!r}: empty grid (allowed: count >= 1)")
        if hi < lo:
            raise ScenarioError(path, f"{label} = {value!r}: inverted grid (allowed: min <= max)")
        if n > 1 and hi == lo:
            raise ScenarioError(path, f"{label} = {value!r}: zero resolution (min = max with count = {n} > 1)")
        return [lo, hi, n]
    if k.kind in ("points", "segments"):
        width = (2, 3) if k.kind == "points" else (4,)
        what = "[[x, y], ...] or [[x, y, diameter], ...]" if k.kind == "points" else "[[x1, y1, x2, y2], ...]"
        if not isinstance(value, list):
            raise ScenarioError(path, f"{label} = {value!r}: wrong type (expected {what})")
        rows = []
        for i, row in enumerate(value):
            if (
                not isinstance(row, list)
                or len(row) not in width
                or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in row)
            ):
                raise ScenarioError(path, f"{label}[{i + 1}] = {row!r}: wrong type (expected {what})")
            vals = [float(v) for v in row]
            if not all(math.isfinite(v) for v in vals):
                raise ScenarioError(path, f"{label}[{i + 1}] = {row!r}: must be finite numbers")
            if k.kind == "points" and len(vals) == 3 and vals[2] <= 0:
                raise ScenarioError(path, f"{label}[{i + 1}] = {row!r}: out of range (allowed: diameter > 0)")
            if k.kind == "segments" and vals[:2] == vals[2:]:
                raise ScenarioError(path, f"{label}[{i + 1}] = {row!r}: a wall of zero length")
            rows.append(vals)
        return rows
    if k.kind == "nonneg3":
        if (
            not isinstance(value, list)
            or len(value) != 3
            or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
        ):
            raise ScenarioError(path, f"{label} = {value!r}: wrong type (expected three numbers)")
        vals = [float(v) for v in value]
        if not all(math.isfinite(v) and v >= 0 for v in vals):
            raise ScenarioError(path, f"{label} = {value!r}: out of range (allowed: each finite and >= 0)")
        return vals
    if k.kind == "pieces":
        if not isinstance(value, list) or not value or not all(isinstance(v, dict) for v in value):
            raise ScenarioError(path, f"{label}: expected an array of tables [[path.pieces]] with at least one piece")
        out = []
        for i, piece in enumerate(value):
            out.append(_coerce_piece(path, i, piece))
        return out
    raise AssertionError(k.kind)  # pragma: no cover


_PIECE_KEYS = {
    "line": {
        "type": Key("string", ""),
        "start": Key("point", "", required=True),
        "end": Key("point", "", required=True),
    },
    "arc": {
        "type": Key("string", ""),
        "center": Key("point", "", required=True),
        "radius": Key("number", "", required=True, check=_gt(0.0), allowed="radius > 0"),
        "direction": Key("string", "", required=True, choices=("ccw", "cw")),
        "gamma": Key("number", "", required=True),
        "central_angle": Key(
            "number",
            "",
            required=True,
            check=lambda v: 0.0 < v <= 2 * math.pi + 1e-9,
            allowed="0 < central_angle <= 2 pi",
        ),
    },
}


def _coerce_piece(path: str, i: int, piece: dict) -> dict:
    label = f"path.pieces[{i + 1}]"
    kind = piece.get("type")
    if kind not in _PIECE_KEYS:
        raise ScenarioError(
            path,
            f'[{label}] type = {kind!r}: unknown piece type{_nearest(str(kind), _PIECE_KEYS)} (allowed: "line", "arc")',
        )
    keys = _PIECE_KEYS[kind]
    out = {}
    for name, value in piece.items():
        if name not in keys:
            raise ScenarioError(
                path,
                f"unknown key '{name}' in [{label}] ({kind}){_nearest(name, keys)}; valid keys: " + ", ".join(keys),
            )
        out[name] = _coerce(path, label, name, keys[name], value) if name != "type" else value
    for name, k in keys.items():
        if k.required and name not in out:
            raise ScenarioError(path, f"missing key [{label}] {name} (a {kind} piece needs it)")
    return out


def validate_tables(
    path: str, data: Mapping[str, Any], schema=SCHEMA, required: tuple[str, ...] | None = None
) -> dict[str, dict]:
    """Check ``data`` (a parsed TOML document) against ``schema``; return the tables with defaults.

    ``required`` lists the tables that must be present (default: robot, controller, run)."""
    required = _REQUIRED_TABLES if required is None else required
    out: dict[str, dict] = {t: {} for t in schema}
    tables = [t for t in schema if t]
    for key, value in data.items():
        if key in schema[""]:
            out[""][key] = _coerce(path, "", key, schema[""][key], value)
        elif key in schema and key:
            if not isinstance(value, dict):
                raise ScenarioError(path, f"[{key}] must be a table, not {value!r}")
        else:
            hint = _nearest(key, tables + list(schema[""]))
            raise ScenarioError(path, f"unknown key '{key}'{hint}")
    for table in tables:
        given = data.get(table)
        if given is None:
            if table in required:
                raise ScenarioError(path, f"missing table [{table}]")
            given = {}
        for name, value in given.items():
            if name not in schema[table]:
                hint = _nearest(name, schema[table])
                valid = ", ".join(schema[table])
                raise ScenarioError(path, f"unknown key '{name}' in [{table}]{hint}; valid keys: {valid}")
            out[table][name] = _coerce(path, table, name, schema[table][name], value)
    for table in schema:
        for name, k in schema[table].items():
            present = name in out[table]
            if k.only_for is not None:
                t2, k2, values = k.only_for
                applies = out.get(t2, {}).get(k2) in values
                if present and not applies:
                    raise ScenarioError(
                        path, f"{_label(table, name)} is only for {k2} = " + " or ".join(f'"{v}"' for v in values)
                    )
                if k.required and applies and not present:
                    raise ScenarioError(path, f"missing key {_label(table, name)} ({k.doc})")
                if applies and not present and k.default is not None:
                    out[table][name] = k.default
                continue
            if not present:
                if k.required:
                    raise ScenarioError(path, f"missing key {_label(table, name)} ({k.doc})")
                if k.default is not None:
                    out[table][name] = k.default
    return out


@dataclass(frozen=True)
class PassageSpec:
    """What a passage-tracking run needs beyond the robot: the tracker, the noise, the metrics."""

    tracker: PassageTracker
    disturbance: Disturbance | None = None
    settle_time: float = 5.0
    band: float = 0.1
    convergence_tolerance: float = 0.01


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
    estimation: object | None = None  # pgr.closed_loop.EstimationSpec: EKF-SLAM in the loop
    description: str = ""
    source: str = ""
    raw: dict = field(default_factory=dict, compare=False, repr=False)

    def controller(self) -> PGROrigin:
        if self.gains is None:
            raise PgrError(f"{self.source}: law {self.law!r} is not PGR-O to the origin")
        return PGROrigin(self.gains, self.model)


_METHOD = {"pgr-straight": "straight", "pgr-arc": "arc", "pgr-arc-lookahead": "lookahead"}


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
    allowed = {
        "line": {"type", "start", "end"},
        "arc": {"type", "center", "radius", "direction", "gamma", "central_angle"},
        "s-shape": {"type", "center1", "center2", "gamma1", "central_angle2"},
        "route": {"type", "pieces"},
    }[kind]
    for key in p:
        if key not in allowed:
            raise ScenarioError(
                path, f'[path] {key} is not a key of type = "{kind}" (keys: ' + ", ".join(sorted(allowed)) + ")"
            )
    try:
        if kind == "line":
            for key in ("start", "end"):
                if key not in p:
                    raise ScenarioError(path, f'missing key [path] {key} (type = "line")')
            return Route((Line(tuple(p["start"]), tuple(p["end"])),)), "left"
        if kind == "arc":
            for key in ("center", "radius"):
                if key not in p:
                    raise ScenarioError(path, f'missing key [path] {key} (type = "arc")')
            arc = Arc(
                tuple(p["center"]),
                p["radius"],
                p.get("direction", "ccw"),
                p.get("gamma", 0.0),
                p.get("central_angle", 2 * math.pi),
            )
            return Route((arc,)), "inside"
        if kind == "s-shape":
            for key in ("center1", "center2", "gamma1"):
                if key not in p:
                    raise ScenarioError(path, f'missing key [path] {key} (type = "s-shape")')
            return s_shaped_passage(
                p["center1"], p["center2"], p["gamma1"], central_angle2=p.get("central_angle2", math.pi)
            ), "left"
        if "pieces" not in p:
            raise ScenarioError(path, 'missing key [path] pieces (type = "route": [[path.pieces]] tables)')
        pieces = []
        for q in p["pieces"]:
            if q["type"] == "line":
                pieces.append(Line(tuple(q["start"]), tuple(q["end"])))
            else:
                pieces.append(Arc(tuple(q["center"]), q["radius"], q["direction"], q["gamma"], q["central_angle"]))
        return Route(tuple(pieces)), "left"
    except ScenarioError:
        raise
    except PgrError as exc:
        raise ScenarioError(path, f"[path] {exc}") from None


def parse_scenario(data: Mapping[str, Any], path: str = "<scenario>") -> Scenario:
    """Build a :class:`Scenario` from a parsed TOML document (a dict)."""
    t = validate_tables(path, data)
    robot, ctl, run, sw = t["robot"], t["controller"], t["run"], t["switching"]
    law = ctl["law"]
    if robot["model"] == "car":
        if "wheelbase" not in robot:
            raise ScenarioError(path, 'missing key [robot] wheelbase (required for model = "car")')
        model: Unicycle | Car = Car(robot["wheelbase"], robot.get("max_steer"))
    else:
        model = Unicycle()
    if run["control_period"] > run["duration"]:
        raise ScenarioError(
            path,
            f"[run] control_period = {run['control_period']!r}: out of range "
            f"(allowed: 0 < control_period <= duration = {run['duration']!r})",
        )
    given = {k for k in data if isinstance(data.get(k), dict)}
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
    try:
        term = Termination(
            run["position_tolerance"],
            run["heading_tolerance"],
            sw["stop_speed"],
            sw["stop_turn_rate"],
            sw["stop_ratio"],
        )
        switching = SwitchingConfig(sw["strategy"], sw["restart_speed"], sw["max_switches"], sw["extended_max_factor"])
        gains = None
        passage = None
        if law == "pgr-origin":
            gains = PGROriginGains(ctl["n"], ctl["lambda"], ctl["lambda1"], ctl["lambda2"])
        else:
            params = PGRSParams(
                ctl["W1"],
                ctl["W2"],
                ctl["a"],
                ctl["b"],
                ctl["epsilon"],
                ctl["V_m"],
                ctl["c"],
                ctl["c_m"],
                ctl["K_m"],
                ctl["lambda"],
            )
            dt = ctl.get("frame_interval", run["control_period"])
            if dt < run["control_period"] - 1e-12:
                raise ScenarioError(
                    path,
                    f"[controller] frame_interval = {dt!r}: out of range (allowed: "
                    f"frame_interval >= control_period = {run['control_period']!r})",
                )
            route, convention = _build_route(path, law, t["path"])
            try:
                tracker = PassageTracker(route, params, _METHOD[law], dt, convention)
            except PgrError as exc:
                raise ScenarioError(path, f"[controller] {exc}") from None
            dist = None
            if "disturbance" in given:
                d = t["disturbance"]
                dist = Disturbance(tuple(d["u1"]), tuple(d["u2"]), d["seed"])
            m = t["metrics"]
            passage = PassageSpec(tracker, dist, m["settle_time"], m["band"], m["convergence_tolerance"])
    except ScenarioError:
        raise
    except PgrError as exc:
        raise ScenarioError(path, str(exc)) from None
    estimation = _build_estimation(path, t, run) if "estimator" in given else None
    name = t[""].get("name") or Path(path).stem
    return Scenario(
        name=name,
        model=model,
        gains=gains,
        start=tuple(run["start"]),
        duration=run["duration"],
        control_period=run["control_period"],
        termination=term,
        law=law,
        switching=switching,
        passage=passage,
        atlas=dict(t["atlas"]) if "atlas" in given else None,
        estimation=estimation,
        description=t[""].get("description", ""),
        source=path,
        raw=dict(data),
    )


def laser_from_table(la: dict):
    """:class:`pgr.estimation.laser.LaserParams` from a validated [laser] table."""
    from ..estimation.laser import LaserParams

    keys = ("fov", "step", "range_min", "range_max", "range_noise", "range_noise_fraction", "scan_period")
    return LaserParams(**{k: la[k] for k in keys}, mount=tuple(la["mount"]), dropout=la["dropout"])


def estimator_from_table(es: dict):
    """:class:`pgr.closed_loop.EstimatorConfig` from a validated [estimator] table."""
    from ..engines.estimators import EstimatorConfig

    keys = (
        "association",
        "signature",
        "speed_noise",
        "steer_noise",
        "range_std",
        "bearing_std",
        "known_radius",
        "confirm_count",
        "gate_probability",
        "seed",
    )
    return EstimatorConfig(
        **{k: es[k] for k in keys},
        initial_pose_std=tuple(es["initial_pose_std"]),
        feature_max_range=es.get("feature_max_range", math.inf),
    )


def _build_estimation(path: str, t: dict, run: dict):
    """The [laser], [site] and [estimator] tables as a :class:`pgr.closed_loop.EstimationSpec`."""
    from ..engines.estimators import EstimationSpec
    from ..estimation.laser import Site

    la, si, es = t["laser"], t["site"], t["estimator"]
    pipes_in = si.get("pipes")
    if not pipes_in:
        raise ScenarioError(path, "missing key [site] pipes (the EKF-SLAM needs at least one pipe to see)")
    pipes = [[p[0], p[1], 0.5 * (p[2] if len(p) == 3 else si["pipe_diameter"])] for p in pipes_in]
    try:
        laser = laser_from_table(la)
        site = Site(pipes=pipes, walls=si.get("walls") or [])
        est = estimator_from_table(es)
    except PgrError as exc:
        raise ScenarioError(path, f"[laser]/[site]/[estimator] {exc}") from None
    if laser.scan_period < run["control_period"] - 1e-12:
        raise ScenarioError(
            path,
            f"[laser] scan_period = {laser.scan_period!r}: out of range "
            f"(allowed: scan_period >= control_period = {run['control_period']!r})",
        )
    x0, y0 = run["start"][0], run["start"][1]
    for i, (px, py, pr) in enumerate(pipes):
        if math.hypot(x0 - px, y0 - py) <= pr:
            raise ScenarioError(path, f"[run] start = {run['start']!r} is inside pipe {i + 1} of [site] pipes")
    return EstimationSpec(laser, site, est)


def read_toml(path: str | Path, what: str = "scenario") -> dict:
    """Read a TOML file; every failure is a :class:`ScenarioError` naming the file."""
    p = Path(path)
    try:
        text = p.read_bytes()
    except FileNotFoundError:
        raise ScenarioError(str(p), "no such file") from None
    except IsADirectoryError:
        raise ScenarioError(str(p), f"is a directory, not a {what} file") from None
    except OSError as exc:
        raise ScenarioError(str(p), f"cannot read: {exc.strerror or exc}") from None
    try:
        return tomllib.loads(text.decode("utf-8"))
    except UnicodeDecodeError:
        raise ScenarioError(str(p), "not a text file (TOML must be UTF-8)") from None
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(str(p), f"not valid TOML: {exc}") from None


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file; raise :class:`ScenarioError` on any problem."""
    p = Path(path)
    data = read_toml(p)
    return parse_scenario(data, str(p))


def run_scenario(scenario: Scenario) -> SimulationResult:
    """Simulate a scenario."""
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
        from ..engines.closed_loop import simulate_closed_loop

        return simulate_closed_loop(
            scenario.model,
            scenario.gains,
            scenario.start,
            scenario.estimation,
            duration=scenario.duration,
            control_period=scenario.control_period,
            termination=scenario.termination,
            switching=scenario.switching,
        )
    return simulate(
        scenario.model,
        scenario.controller(),
        scenario.start,
        duration=scenario.duration,
        control_period=scenario.control_period,
        termination=scenario.termination,
        switching=scenario.switching,
    )


def builtin_scenarios() -> list[str]:
    """Names of the scenarios shipped with pgr (``pgr scenarios list``)."""
    root = resources.files("pgr") / "data" / "scenarios"
    return sorted(p.name[:-5] for p in root.iterdir() if p.name.endswith(".toml"))


def builtin_scenario_path(name: str) -> Path:
    """Path of a shipped scenario by name (``fig2-4``), or raise :class:`ScenarioError`."""
    names = builtin_scenarios()
    stem = name[:-5] if name.endswith(".toml") else name
    if stem not in names:
        raise ScenarioError(name, f"no shipped scenario of that name{_nearest(stem, names)}")
    return Path(str(resources.files("pgr") / "data" / "scenarios" / f"{stem}.toml"))
