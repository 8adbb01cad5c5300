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

from .controllers import PGROriginGains
from .errors import PgrError, ScenarioError
from .models import Car, Unicycle
from .simulation import PGROrigin, SimulationResult, Termination, simulate
from .switching import SwitchingConfig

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

SCHEMA: dict[str, dict[str, Key]] = {
    "": {
        "name": Key("string", "name of the run (default: the file name without .toml)"),
        "description": Key("string", "free text"),
    },
    "robot": {
        "model": Key("string", "kinematic model", required=True, choices=("unicycle", "car")),
        "wheelbase": Key(
            "number", "L, rear axle to front axle (m), car only", check=_gt(0.0),
            allowed="wheelbase > 0", only_for=_CAR_ONLY,
        ),
        "max_steer": Key(
            "number", "u2max, steering limit (rad), car only; absent = no saturation (pi/2)",
            check=_open(0.0, math.pi / 2), allowed="0 < max_steer < pi/2", only_for=_CAR_ONLY,
        ),
    },
    "controller": {
        "law": Key("string", "control law", required=True, choices=("pgr-origin",)),
        "n": Key("number", "exponent of the path family y = a x^n", required=True,
                 check=lambda v: 1.0 < v <= 100.0, allowed="1 < n <= 100"),
        "lambda": Key("number", "lambda, heading-error gain (1/s)", required=True,
                      check=lambda v: 0.0 < v <= 1e6, allowed="0 < lambda <= 1e6"),
        "lambda1": Key("number", "lambda1, weight of x^2 in V (2-11)", required=True,
                       check=lambda v: 0.0 < v <= 1e6, allowed="0 < lambda1 <= 1e6"),
        "lambda2": Key("number", "lambda2, weight of y^2 in V (2-11)", required=True,
                       check=lambda v: 0.0 < v <= 1e6, allowed="0 < lambda2 <= 1e6"),
    },
    "run": {
        "start": Key("pose", "initial pose [x m, y m, theta rad]", required=True),
        "duration": Key("number", "time-out (s)", required=True,
                        check=lambda v: 0.0 < v <= 1e7, allowed="0 < duration <= 1e7"),
        "control_period": Key("number", "control period h (s); commands are held over it",
                              required=True, check=lambda v: 0.0 < v <= 1e3,
                              allowed="0 < control_period <= duration"),
        "position_tolerance": Key("number", "converged when |(x, y)| <= this (m)", default=0.01,
                                  check=lambda v: 0.0 < v <= 1e6,
                                  allowed="0 < position_tolerance <= 1e6"),
        "heading_tolerance": Key("number", "and |wrap(theta)| <= this (rad)", default=0.05,
                                 check=lambda v: 0.0 < v <= math.pi,
                                 allowed="0 < heading_tolerance <= pi"),
    },
    "switching": {
        "strategy": Key("string", "what to do at a singular stop: nothing, switch lambda2 (5-4), "
                        "switch lambda1, or the extended switching of Section 6.7", default="none",
                        choices=("none", "lambda2", "lambda1", "extended")),
        "restart_speed": Key("number", "|u1'|, the restart speed after a switch (m/s); its sign is "
                             "opposite to u1 before the stop", default=0.02,
                             check=lambda v: 0.0 < v <= 1e3, allowed="0 < restart_speed <= 1e3"),
        "max_switches": Key("integer", "the most switches in one run; the next stop ends the run",
                            default=5, check=lambda v: 0 <= v <= 10_000,
                            allowed="0 <= max_switches <= 10000"),
        "extended_max_factor": Key("number", "extended: largest lambda1'/lambda1 tried", default=10.0,
                                   check=lambda v: 1.0 < v <= 1000.0,
                                   allowed="1 < extended_max_factor <= 1000"),
        "stop_speed": Key("number", "a stop is |u1| below this (m/s) away from the goal",
                          default=1e-3, check=lambda v: 0.0 < v <= 1e3,
                          allowed="0 < stop_speed <= 1e3"),
        "stop_turn_rate": Key("number", "and |theta'| below this (rad/s)", default=1e-2,
                              check=lambda v: 0.0 < v <= 1e3,
                              allowed="0 < stop_turn_rate <= 1e3"),
        "stop_ratio": Key("number", "and the singular index |u1|/|(lambda1 x, lambda2 y)| below "
                          "this (tells a stall on S1/S2 from a slow final approach)", default=0.2,
                          check=lambda v: 0.0 < v <= 1.0, allowed="0 < stop_ratio <= 1"),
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
                path, f"{label} = {value!r}: unknown value{_nearest(value, k.choices)} "
                f"(allowed: {opts})"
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
            raise ScenarioError(
                path, f"{label} = {value!r}: wrong type (expected [x, y, theta], three numbers)"
            )
        vals = [float(v) for v in value]
        if not all(math.isfinite(v) for v in vals):
            raise ScenarioError(path, f"{label} = {value!r}: must be finite numbers")
        return vals
    raise AssertionError(k.kind)  # pragma: no cover


def validate_tables(path: str, data: Mapping[str, Any], schema=SCHEMA) -> dict[str, dict]:
    """Check ``data`` (a parsed TOML document) against ``schema``; return the tables with defaults."""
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
            if table in _REQUIRED_TABLES:
                raise ScenarioError(path, f"missing table [{table}]")
            given = {}
        for name, value in given.items():
            if name not in schema[table]:
                hint = _nearest(name, schema[table])
                valid = ", ".join(schema[table])
                raise ScenarioError(
                    path, f"unknown key '{name}' in [{table}]{hint}; valid keys: {valid}"
                )
            out[table][name] = _coerce(path, table, name, schema[table][name], value)
    for table in schema:
        for name, k in schema[table].items():
            present = name in out[table]
            if k.only_for is not None:
                t2, k2, values = k.only_for
                applies = out.get(t2, {}).get(k2) in values
                if present and not applies:
                    raise ScenarioError(
                        path, f"{_label(table, name)} is only for {k2} = "
                        + " or ".join(f'"{v}"' for v in values)
                    )
                if k.required and applies and not present:
                    raise ScenarioError(path, f"missing key {_label(table, name)}")
                continue
            if not present:
                if k.required:
                    raise ScenarioError(path, f"missing key {_label(table, name)} ({k.doc})")
                if k.default is not None:
                    out[table][name] = k.default
    return out


@dataclass(frozen=True)
class Scenario:
    """A validated scenario: everything one run needs."""

    name: str
    model: Unicycle | Car
    gains: PGROriginGains
    start: tuple[float, float, float]
    duration: float
    control_period: float
    termination: Termination
    law: str = "pgr-origin"
    switching: SwitchingConfig = field(default_factory=SwitchingConfig)
    description: str = ""
    source: str = ""
    raw: dict = field(default_factory=dict, compare=False, repr=False)

    def controller(self) -> PGROrigin:
        return PGROrigin(self.gains, self.model)


def parse_scenario(data: Mapping[str, Any], path: str = "<scenario>") -> Scenario:
    """Build a :class:`Scenario` from a parsed TOML document (a dict)."""
    t = validate_tables(path, data)
    robot, ctl, run, sw = t["robot"], t["controller"], t["run"], t["switching"]
    if robot["model"] == "car":
        if "wheelbase" not in robot:
            raise ScenarioError(path, "missing key [robot] wheelbase (required for model = \"car\")")
        model: Unicycle | Car = Car(robot["wheelbase"], robot.get("max_steer"))
    else:
        model = Unicycle()
    if run["control_period"] > run["duration"]:
        raise ScenarioError(
            path, f"[run] control_period = {run['control_period']!r}: out of range "
            f"(allowed: 0 < control_period <= duration = {run['duration']!r})"
        )
    try:
        gains = PGROriginGains(ctl["n"], ctl["lambda"], ctl["lambda1"], ctl["lambda2"])
        term = Termination(
            run["position_tolerance"], run["heading_tolerance"], sw["stop_speed"],
            sw["stop_turn_rate"], sw["stop_ratio"],
        )
        switching = SwitchingConfig(
            sw["strategy"], sw["restart_speed"], sw["max_switches"], sw["extended_max_factor"]
        )
    except PgrError as exc:  # pragma: no cover - the schema checks the same ranges first
        raise ScenarioError(path, str(exc)) from None
    name = t[""].get("name") or Path(path).stem
    return Scenario(
        name=name,
        model=model,
        gains=gains,
        start=tuple(run["start"]),
        duration=run["duration"],
        control_period=run["control_period"],
        termination=term,
        law=ctl["law"],
        switching=switching,
        description=t[""].get("description", ""),
        source=path,
        raw=dict(data),
    )


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file; raise :class:`ScenarioError` on any problem."""
    p = Path(path)
    try:
        text = p.read_bytes()
    except FileNotFoundError:
        raise ScenarioError(str(p), "no such file") from None
    except IsADirectoryError:
        raise ScenarioError(str(p), "is a directory, not a scenario file") from None
    except OSError as exc:
        raise ScenarioError(str(p), f"cannot read: {exc.strerror or exc}") from None
    try:
        data = tomllib.loads(text.decode("utf-8"))
    except UnicodeDecodeError:
        raise ScenarioError(str(p), "not a text file (TOML must be UTF-8)") from None
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(str(p), f"not valid TOML: {exc}") from None
    return parse_scenario(data, str(p))


def run_scenario(scenario: Scenario) -> SimulationResult:
    """Simulate a scenario."""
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
