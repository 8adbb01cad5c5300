"""The machinery of scenario and mission files: keys derived from the declarations, type checks,
tables with defaults, and the key tables of ``pgr scenarios keys`` and docs/scenarios.md.

A :class:`Key` is a declared parameter (:class:`pgr.library.params.Param`) placed in a table of a file, with
what the file kind adds: whether it is required, its default there (a mission defaults to the
Chapter 6 car, a scenario asks for the gains) and the other key it depends on (``only_for``). The
range, units, meaning and choices are the declaration's: they are written once.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pgr.library.errors import ScenarioError
from pgr.library.geometry.routes import Arc, Line
from pgr.library.params import HEADING_LIMIT, POSITION_LIMIT, Param, declared, nearest

__all__ = [
    "Key",
    "key",
    "keys_of",
    "build",
    "validate_tables",
    "key_table",
    "read_toml",
    "coerce",
    "nearest",
    "json_schema",
    "JSON_SCHEMA_DIALECT",
]

_FROM_PARAM = object()


@dataclass(frozen=True)
class Key:
    """A key of a file's table: a declared parameter, and what this kind of file says about it."""

    param: Param
    required: bool = False
    default: Any = None
    only_for: tuple[str, str, tuple[str, ...]] | None = None  # (table, key, values) where it applies

    @property
    def kind(self) -> str:
        return self.param.kind

    @property
    def doc(self) -> str:
        return self.param.meaning

    @property
    def allowed(self) -> str:
        return self.param.allowed

    @property
    def choices(self) -> tuple[str, ...]:
        return self.param.choices

    def check(self, value: Any) -> bool:
        return self.param.contains(value)


def key(p: Param, *, required: bool = False, default: Any = _FROM_PARAM, only_for=None) -> Key:
    """The key of a parameter; its default is the declaration's unless given."""
    return Key(p, required, p.default if default is _FROM_PARAM else default, only_for)


def keys_of(
    cls: type,
    *,
    only: tuple[str, ...] | None = None,
    exclude: tuple[str, ...] = (),
    required: tuple[str, ...] = (),
    defaults: Any = None,
    no_defaults: bool = False,
    only_for=None,
) -> dict[str, Key]:
    """The keys of the declared fields of the dataclass ``cls``, in field order.

    ``defaults`` (an instance of ``cls``) gives the file's defaults instead of the declarations';
    ``no_defaults`` leaves them to the builder (a key whose default depends on another key).
    """
    out = {}
    for k, (fname, p, _) in declared(cls).items():
        if (only is not None and k not in only) or k in exclude:
            continue
        if no_defaults or k in required:
            d = None
        elif defaults is not None:
            d = getattr(defaults, fname)
        else:
            d = p.default
        if isinstance(d, tuple):
            d = list(d)  # as TOML gives it
        out[k] = Key(p, k in required, d, only_for)
    return out


def build(cls: type, table: Mapping[str, Any], **extra: Any):
    """``cls(...)`` from a validated table: every declared field whose key the table has."""
    kwargs = {fname: table[k] for k, (fname, _, _) in declared(cls).items() if k in table}
    kwargs.update(extra)
    return cls(**kwargs)


def key_table(schema: Mapping[str, Mapping[str, Key]], with_required: bool = True) -> str:
    """The keys as a Markdown table: docs/scenarios.md's and ``pgr scenarios keys``."""
    head = (
        "| key | type | required | default | allowed | meaning |"
        if with_required
        else ("| key | type | default | allowed | meaning |")
    )
    lines = [head, "|---|---|---|---|---|---|" if with_required else "|---|---|---|---|---|"]
    for table, keys in schema.items():
        for name, k in keys.items():
            full = f"{table}.{name}" if table else name
            default = "" if k.default is None else repr(k.default)
            req = ("yes | " if k.required else " | ") if with_required else ""
            lines.append(f"| `{full}` | {k.kind} | {req}{default} | {k.allowed} | {k.doc} |")
    return "\n".join(lines)


def _label(table: str, key: str) -> str:
    return f"[{table}] {key}" if table else key


def _num(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _rows(path: str, label: str, k: Key, value: Any) -> list[list[float]]:
    """Points ([x, y] or [x, y, diameter]) or wall segments, row by row."""
    points = k.kind == "points"
    width = (2, 3) if points else (4,)
    what = "[[x, y], ...] or [[x, y, diameter], ...]" if points else "[[x1, y1, x2, y2], ...]"
    if not isinstance(value, list):
        raise ScenarioError(path, f"{label} = {value!r}: wrong type (expected {what})")
    rows = []
    for i, row in enumerate(value):
        where = f"{label}[{i + 1}] = {row!r}"
        if not isinstance(row, list) or len(row) not in width or not all(_num(v) for v in row):
            raise ScenarioError(path, f"{where}: wrong type (expected {what})")
        vals = [float(v) for v in row]
        if not all(math.isfinite(v) for v in vals):
            raise ScenarioError(path, f"{where}: must be finite numbers")
        if points and len(vals) == 3 and vals[2] <= 0:
            raise ScenarioError(path, f"{where}: out of range (allowed: diameter > 0)")
        if not points and vals[:2] == vals[2:]:
            raise ScenarioError(path, f"{where}: a wall of zero length")
        rows.append(vals)
    return rows


def coerce(path: str, table: str, name: str, k: Key, value: Any) -> Any:
    """``value`` (as TOML gave it) checked against the key's declaration (:meth:`pgr.library.params.Param.problem`)
    and converted, or :class:`ScenarioError`."""
    label = _label(table, name)
    if k.kind in ("points", "segments"):
        return _rows(path, label, k, value)
    if k.kind == "pieces":
        if not isinstance(value, list) or not value or not all(isinstance(v, dict) for v in value):
            raise ScenarioError(path, f"{label}: expected an array of tables [[path.pieces]] with at least one piece")
        return [coerce_piece(path, i, piece) for i, piece in enumerate(value)]
    v, why = k.param.problem(value)
    if why is not None:
        raise ScenarioError(path, f"{label} = {value!r}: {why}")
    return v


#: the keys of one piece of a route ([[path.pieces]]): a line or an arc, every field required
PIECE_KEYS = {
    "line": {"type": Key(Param("type", "line", kind="string")), **keys_of(Line, required=("start", "end"))},
    "arc": {
        "type": Key(Param("type", "arc", kind="string")),
        **keys_of(Arc, required=("center", "radius", "direction", "gamma", "central_angle")),
    },
}


def coerce_piece(path: str, i: int, piece: dict) -> dict:
    label = f"path.pieces[{i + 1}]"
    kind = piece.get("type")
    if kind not in PIECE_KEYS:
        raise ScenarioError(
            path,
            f'[{label}] type = {kind!r}: unknown piece type{nearest(str(kind), PIECE_KEYS)} (allowed: "line", "arc")',
        )
    keys = PIECE_KEYS[kind]
    out = {}
    for name, value in piece.items():
        if name not in keys:
            raise ScenarioError(
                path,
                f"unknown key '{name}' in [{label}] ({kind}){nearest(name, keys)}; valid keys: " + ", ".join(keys),
            )
        out[name] = coerce(path, label, name, keys[name], value) if name != "type" else value
    for name, k in keys.items():
        if k.required and name not in out:
            raise ScenarioError(path, f"missing key [{label}] {name} (a {kind} piece needs it)")
    return out


def validate_tables(path: str, data: Mapping[str, Any], schema, required: tuple[str, ...]) -> dict[str, dict]:
    """Check ``data`` (a parsed TOML document) against ``schema``; return the tables with defaults.

    ``required`` lists the tables that must be present."""
    if not isinstance(data, Mapping):
        raise ScenarioError(path, f"expected a document of tables (a TOML file), not {type(data).__name__}")
    out: dict[str, dict] = {t: {} for t in schema}
    tables = [t for t in schema if t]
    for key, value in data.items():
        if key in schema[""]:
            out[""][key] = coerce(path, "", key, schema[""][key], value)
        elif key in schema and key:
            if not isinstance(value, dict):
                raise ScenarioError(path, f"[{key}] must be a table, not {value!r}")
        else:
            hint = nearest(key, tables + list(schema[""]))
            raise ScenarioError(path, f"unknown key '{key}'{hint}")
    for table in tables:
        given = data.get(table)
        if given is None:
            if table in required:
                raise ScenarioError(path, f"missing table [{table}]")
            given = {}
        for name, value in given.items():
            if name not in schema[table]:
                hint = nearest(name, schema[table])
                valid = ", ".join(schema[table])
                raise ScenarioError(path, f"unknown key '{name}' in [{table}]{hint}; valid keys: {valid}")
            out[table][name] = coerce(path, table, name, schema[table][name], value)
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


# -- the JSON Schema of a file, from the same tables ------------------------------------------------

#: the dialect of :func:`json_schema`
JSON_SCHEMA_DIALECT = "https://json-schema.org/draft/2020-12/schema"

_NUMBER = {"type": "number"}


def _bounds_of(p: Param) -> dict[str, Any]:
    """``minimum`` / ``exclusiveMinimum`` / ``maximum`` / ``exclusiveMaximum`` of a declared number."""
    out: dict[str, Any] = {}
    if p.lo is not None:
        out["minimum" if p.lo_inclusive else "exclusiveMinimum"] = p.lo
    if p.hi is not None:
        out["maximum" if p.hi_inclusive else "exclusiveMaximum"] = p.hi
    return out


def _numbers(n: int, item: dict[str, Any] | None = None) -> dict[str, Any]:
    return {"type": "array", "items": item or _NUMBER, "minItems": n, "maxItems": n}


def _pose_schema() -> dict[str, Any]:
    xy = {"type": "number", "minimum": -POSITION_LIMIT, "maximum": POSITION_LIMIT}
    th = {"type": "number", "minimum": -HEADING_LIMIT, "maximum": HEADING_LIMIT}
    return {"type": "array", "prefixItems": [xy, xy, th], "items": False, "minItems": 3, "maxItems": 3}


def _value_schema(k: Key) -> dict[str, Any]:
    """The JSON Schema of one key's value: its kind, range and choices, as :meth:`Param.problem` checks them
    (what involves another key stays in the description)."""
    p, kind = k.param, k.kind
    if kind in ("number", "integer"):
        return {"type": kind, **_bounds_of(p)}
    if kind == "string":
        return {"type": "string", **({"enum": list(p.choices)} if p.choices else {})}
    if kind == "bool":
        return {"type": "boolean"}
    if kind == "pose":
        return _pose_schema()
    if kind == "point":
        return _numbers(2)
    if kind == "range":
        return _numbers(2)
    if kind == "nonneg3":
        return _numbers(3, {"type": "number", "minimum": 0})
    if kind == "bounds":
        return _numbers(4)
    if kind == "axis":
        return {
            "type": "array",
            "prefixItems": [_NUMBER, _NUMBER, {"type": "integer", "minimum": 1}],
            "items": False,
            "minItems": 3,
            "maxItems": 3,
        }
    if kind == "points":
        return {"type": "array", "items": {"type": "array", "items": _NUMBER, "minItems": 2, "maxItems": 3}}
    if kind == "segments":
        return {"type": "array", "items": _numbers(4)}
    if kind == "pieces":
        return {"type": "array", "minItems": 1, "items": {"oneOf": [_piece_schema(t) for t in PIECE_KEYS]}}
    raise ValueError(f"no JSON Schema for the kind {kind!r} of {p.key}")  # pragma: no cover (a new kind)


def _piece_schema(kind: str) -> dict[str, Any]:
    keys = PIECE_KEYS[kind]
    props: dict[str, Any] = {"type": {"const": kind}}
    props.update({n: _key_schema(k) for n, k in keys.items() if n != "type"})
    return {
        "type": "object",
        "properties": props,
        "required": [n for n, k in keys.items() if k.required or n == "type"],
        "additionalProperties": False,
    }


def _key_schema(k: Key) -> dict[str, Any]:
    out = _value_schema(k)
    text = k.doc
    if k.allowed:
        text += f"; allowed: {k.allowed}"
    if k.only_for is not None:
        t2, k2, values = k.only_for
        text += f"; only for {_label(t2, k2)} = " + " or ".join(f'"{v}"' for v in values)
    out["description"] = text
    if k.default is not None:
        out["default"] = list(k.default) if isinstance(k.default, tuple) else k.default
    return out


def json_schema(
    schema: Mapping[str, Mapping[str, Key]], required: tuple[str, ...], title: str, description: str = ""
) -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) of a file described by the key tables ``schema`` (the ones the
    parser checks, :func:`validate_tables`): every key with its type, range, choices, default and
    meaning, the required tables and keys, no other key (``additionalProperties: false``), and the keys
    that apply only for another key's values as ``if``/``then``/``else``. What the parser checks between
    two keys (``control_period <= duration``) is stated in the descriptions."""
    props: dict[str, Any] = {n: _key_schema(k) for n, k in schema.get("", {}).items()}
    conditions: list[dict[str, Any]] = []
    for table, keys in schema.items():
        if not table:
            continue
        props[table] = {
            "type": "object",
            "properties": {n: _key_schema(k) for n, k in keys.items()},
            "required": [n for n, k in keys.items() if k.required and k.only_for is None],
            "additionalProperties": False,
        }
        groups: dict[tuple, list[tuple[str, Key]]] = {}
        for n, k in keys.items():
            if k.only_for is not None:
                t2, k2, values = k.only_for
                groups.setdefault((t2, k2, tuple(values)), []).append((n, k))
        for (t2, k2, values), members in groups.items():
            when: dict[str, Any] = {"properties": {k2: {"enum": list(values)}}, "required": [k2]}
            if t2:
                when = {"properties": {t2: when}, "required": [t2]}
            need = [n for n, k in members if k.required]
            then = {"properties": {table: {"required": need}}} if need else {}
            otherwise = {"properties": {table: {"properties": {n: False for n, _ in members}}}}
            conditions.append({"if": when, "then": then, "else": otherwise})
    out: dict[str, Any] = {
        "$schema": JSON_SCHEMA_DIALECT,
        "title": title,
        "description": description,
        "type": "object",
        "properties": props,
        "required": list(required),
        "additionalProperties": False,
    }
    if conditions:
        out["allOf"] = conditions
    return out
