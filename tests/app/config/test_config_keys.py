"""Every scenario and mission key changes the object it configures.

The test walks :data:`pgr.app.config.scenario.SCHEMA` and :data:`pgr.app.config.mission.MISSION_SCHEMA` (and the
[[pipes]] keys): for each key it parses a document where the key applies, then the same document with
the key set to another valid value (derived from the key's declaration), and asserts that the parsed
objects differ. A key that a parser forgot to pass on (as ``[switching] max_gain_ratio`` once was for
``pgr run``) fails here.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import tomllib
from importlib import resources

import numpy as np
import pytest

from pgr.app.config.mission import MISSION_SCHEMA, PIPE_KEYS, parse_mission
from pgr.app.config.scenario import SCHEMA, parse_scenario
from pgr.library.errors import PgrError
from pgr.library.hybrid.switching import STRATEGY_KEYS

ORIGIN = {
    "name": "base",
    "description": "a base scenario",
    "robot": {"model": "car", "wheelbase": 0.256, "max_steer": 0.5236},
    "controller": {"law": "pgr-origin", "n": 2, "lambda": 0.5, "lambda1": 0.1, "lambda2": 0.1},
    "run": {"start": [-4.0, 3.0, 2.6], "duration": 60.0, "control_period": 0.01},
    "switching": {"strategy": "lambda2"},
    "atlas": {"x": [-1.0, 1.0, 3], "y": [-1.0, 1.0, 3], "theta": [-3.0, 3.0, 4]},
}
CLOSED_LOOP = {
    **ORIGIN,
    "estimator": {},
    "laser": {},
    "site": {"pipes": [[1.0, 1.0], [2.0, -1.0, 0.2]], "walls": [[-3.0, 4.0, 3.0, 4.0]]},
}
ARC = {
    "robot": {"model": "unicycle"},
    "controller": {"law": "pgr-arc", "lambda": 0.5},
    "path": {"type": "arc", "center": [0.0, 4.0], "radius": 4.0},
    "run": {"start": [0.0, -1.0, -0.785], "duration": 40.0, "control_period": 0.01},
    "disturbance": {"u1": [-0.1, 0.1]},
    "metrics": {},
}
LINE = {
    **ARC,
    "controller": {"law": "pgr-straight", "lambda": 0.5},
    "path": {"type": "line", "start": [0.0, 0.0], "end": [10.0, 0.0]},
}
S_SHAPE = {**ARC, "path": {"type": "s-shape", "center1": [0.0, 4.0], "center2": [8.0, 4.0], "gamma1": -1.5}}
ROUTE = {
    **ARC,
    "path": {
        "type": "route",
        "pieces": [
            {"type": "line", "start": [-4.0, 0.0], "end": [0.0, 0.0]},
            {
                "type": "arc",
                "center": [0.0, 4.0],
                "radius": 4.0,
                "direction": "ccw",
                "gamma": -1.5707963267948966,
                "central_angle": 1.5707963267948966,
            },
        ],
    },
}


def base_scenario(table: str, name: str) -> dict:
    """A document in which ``[table] name`` applies."""
    if table in ("laser", "site", "estimator"):
        return CLOSED_LOOP
    if table == "path":
        if name in ("start", "end"):
            return LINE
        if name in ("center1", "center2", "gamma1", "central_angle2"):
            return S_SHAPE
        return ROUTE if name == "pieces" else ARC
    if table in ("disturbance", "metrics"):
        return ARC
    if table == "controller" and name not in ("law", "lambda", "n", "lambda1", "lambda2"):
        return ARC
    if table == "switching" and name in STRATEGY_KEYS:
        doc = copy.deepcopy(ORIGIN)  # a strategy the key belongs to
        doc["switching"] = {**doc.get("switching", {}), "strategy": STRATEGY_KEYS[name][-1]}
        return doc
    return ORIGIN


def fingerprint(obj):
    """A comparable picture of a parsed object (dataclasses, arrays, containers; not ``raw``/``source``)."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return (type(obj).__name__,) + tuple(
            (f.name, fingerprint(getattr(obj, f.name)))
            for f in dataclasses.fields(obj)
            if f.name not in ("raw", "source")
        )
    if isinstance(obj, np.ndarray):
        return ("array", obj.shape, tuple(obj.ravel().tolist()))
    if isinstance(obj, dict):
        return tuple(sorted((k, fingerprint(v)) for k, v in obj.items()))
    if isinstance(obj, list | tuple):
        return tuple(fingerprint(v) for v in obj)
    return obj


def alternatives(k, current):
    """Other valid values for a key, from its declaration (the parser decides which are accepted)."""
    p = k.param
    if p.choices:
        return [c for c in p.choices if c != current]
    kind = p.kind
    if kind == "string":
        return [f"{current or ''} (changed)"]
    if kind == "bool":
        return [not current]
    if kind in ("number", "integer"):
        b = current if current is not None else (p.default if p.default not in (None, math.inf) else 1.0)
        vals = [b * 1.5, b * 0.8, b + 0.5, b + 1.0, b - 0.5, 0.5, 2.0]
        if p.lo is not None and p.hi is not None and math.isfinite(p.hi):
            vals.append(0.5 * (p.lo + p.hi))
        if kind == "integer":
            vals = [int(round(v)) for v in vals] + [int(b) + 1, int(b) - 1]
        return [v for v in vals if p.contains(v) and v != current]
    if kind == "pose":
        c = current or [0.0, 0.0, 0.0]
        return [[c[0] + 0.05, c[1] - 0.05, c[2] + 0.01]]
    if kind == "point":
        return [[current[0] + 0.5, current[1] + 0.25]]
    if kind == "points":
        return [(current or []) + [[6.0, 6.0]]]
    if kind == "segments":
        return [(current or []) + [[10.0, 10.0, 11.0, 10.0]]]
    if kind == "range":
        return [[-0.05, 0.05]]
    if kind == "axis":
        return [[current[0], current[1], current[2] + 1]]
    if kind == "nonneg3":
        return [[0.01, 0.01, 0.001]]
    if kind == "bounds":
        return [[current[0] - 1.0, current[1] + 1.0, current[2] - 1.0, current[3] + 1.0]]
    if kind == "pieces":
        longer = copy.deepcopy(current)
        longer[0]["start"] = [-6.0, 0.0]
        return [longer]
    raise AssertionError(f"no alternative for kind {kind!r}")


def _changes(parse, doc, table, name, k):
    base = fingerprint(parse(doc))
    where = doc[table] if table else doc
    current = where.get(name, k.default)
    tried = []
    for alt in alternatives(k, current):
        d = copy.deepcopy(doc)
        (d[table] if table else d)[name] = alt
        try:
            obj = parse(d)
        except PgrError as exc:
            tried.append((alt, str(exc)))
            continue
        if fingerprint(obj) != base:
            return None
        tried.append((alt, "parsed to the same object"))
    return tried


SCENARIO_KEYS = [(t, n) for t, keys in SCHEMA.items() for n in keys if (t, n) not in (("robot", "model"),)]


@pytest.mark.parametrize("table, name", SCENARIO_KEYS, ids=[f"{t}.{n}" if t else n for t, n in SCENARIO_KEYS])
def test_every_scenario_key_changes_the_scenario(table, name):
    doc = base_scenario(table, name)
    if table == "controller" and name == "law":
        doc = ARC  # pgr-arc -> pgr-arc-lookahead / pgr-straight: another tracker
    if table == "path" and name == "type":
        doc = LINE
        line, arc = parse_scenario(LINE, "s.toml"), parse_scenario(ARC, "s.toml")
        assert fingerprint(line) != fingerprint(arc)
        return
    failed = _changes(lambda d: parse_scenario(d, "s.toml"), doc, table, name, SCHEMA[table][name])
    assert failed is None, f"[{table}] {name}: no alternative changed the scenario: {failed}"


def test_the_robot_model_changes_the_scenario():
    uni = copy.deepcopy(ORIGIN)
    uni["robot"] = {"model": "unicycle"}
    assert fingerprint(parse_scenario(uni, "s.toml")) != fingerprint(parse_scenario(ORIGIN, "s.toml"))


def example_mission() -> dict:
    text = (resources.files("pgr.app.config") / "missions" / "landfill_survey.toml").read_text()
    return tomllib.loads(text)


MISSION_KEYS = [(t, n) for t, keys in MISSION_SCHEMA.items() for n in keys if (t, n) != ("robot", "model")]


@pytest.mark.parametrize("table, name", MISSION_KEYS, ids=[f"{t}.{n}" if t else n for t, n in MISSION_KEYS])
def test_every_mission_key_changes_the_mission(table, name):
    doc = example_mission()
    if table == "switching" and name in STRATEGY_KEYS and doc["switching"]["strategy"] not in STRATEGY_KEYS[name]:
        strategy = STRATEGY_KEYS[name][-1]  # a strategy the key belongs to, without the keys of the other
        sw = {k: v for k, v in doc["switching"].items() if strategy in STRATEGY_KEYS.get(k, (strategy,))}
        doc["switching"] = {**sw, "strategy": strategy}
    failed = _changes(lambda d: parse_mission(d, "m.toml"), doc, table, name, MISSION_SCHEMA[table][name])
    assert failed is None, f"[{table}] {name}: no alternative changed the mission: {failed}"


@pytest.mark.parametrize("name", list(PIPE_KEYS))
def test_every_pipe_key_changes_the_mission(name):
    doc = example_mission()
    k = PIPE_KEYS[name]
    base = fingerprint(parse_mission(doc, "m.toml"))
    current = doc["pipes"][0].get(name, k.default)
    alts = ["G1x"] if name == "name" else alternatives(k, current)
    for alt in alts:
        d = copy.deepcopy(doc)
        d["pipes"][0][name] = alt
        try:
            if fingerprint(parse_mission(d, "m.toml")) != base:
                return
        except PgrError:
            continue
    pytest.fail(f"[[pipes]] {name}: no alternative changed the mission")


def test_the_mission_robot_model_changes_the_mission():
    doc = example_mission()
    uni = copy.deepcopy(doc)
    uni["robot"] = {k: v for k, v in doc["robot"].items() if k not in ("wheelbase", "max_steer")}
    uni["robot"]["model"] = "unicycle"
    assert fingerprint(parse_mission(uni, "m.toml")) != fingerprint(parse_mission(doc, "m.toml"))


def test_the_walk_would_catch_a_forgotten_key(monkeypatch):
    """Drop max_gain_ratio on the way to SwitchingConfig (the bug `pgr run` had): the walk fails."""
    import pgr.app.config.scenario as sc
    from pgr.library.hybrid.switching import SwitchingConfig

    real_build = sc.build

    def forgetful(cls, table, **extra):
        if cls is SwitchingConfig:
            table = {k: v for k, v in table.items() if k != "max_gain_ratio"}
        return real_build(cls, table, **extra)

    monkeypatch.setattr(sc, "build", forgetful)
    failed = _changes(
        lambda d: parse_scenario(d, "s.toml"),
        ORIGIN,
        "switching",
        "max_gain_ratio",
        SCHEMA["switching"]["max_gain_ratio"],
    )
    assert failed is not None and all(why == "parsed to the same object" for _, why in failed)
