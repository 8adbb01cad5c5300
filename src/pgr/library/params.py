"""One declaration per parameter: its name, kind, range, units and meaning.

A parameter that a user can set (a scenario or mission key, a dataclass field) is declared once,
as a :class:`Param` in the metadata of the frozen dataclass field it configures::

    @dataclass(frozen=True)
    class PGROriginGains:
        lambda1: float = param("lambda1", "weight of x^2 in V (2-11)", default=0.1, lo=0.0, hi=1e6)

        def __post_init__(self) -> None:
            validate_fields(self)

The dataclass checks its fields against the declarations (:func:`validate_fields`); the scenario and
mission parsers, ``pgr scenarios keys`` and the key tables of docs/scenarios.md and docs/missions.md read
the same declarations (:func:`declared`). Ranges that involve two parameters (``control_period <=
duration``) are checked by the object that holds both and stated in ``note``.

This module is at the bottom of the package: it imports nothing of pgr but the errors.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from dataclasses import dataclass
from numbers import Integral, Real
from typing import Any

from pgr.library.errors import ParameterError

__all__ = [
    "Param",
    "param",
    "param_of",
    "validate_fields",
    "declared",
    "as_table",
    "format_number",
    "nearest",
    "real",
    "positive",
    "in_open",
    "POSITION_LIMIT",
    "HEADING_LIMIT",
    "POSE_RANGE",
    "pose_problem",
]

#: the largest |x| and |y| of a pose given as input (m): the squares and sums of the laws, the
#: metrics and the filter stay far from overflow, and positions keep a resolution of 1e-10 m
POSITION_LIMIT = 1e6
#: the largest |theta| of a pose given as input (rad): the heading keeps a resolution of 2e-12 rad,
#: so that a turn still changes it (a heading of 1e17 rad never changes: its float spacing is 16)
HEADING_LIMIT = 1e4
#: the range of a pose, as error messages state it
POSE_RANGE = "-1e6 <= x, y <= 1e6 m, -1e4 <= theta <= 1e4 rad"


def pose_problem(x: float, y: float, theta: float) -> str | None:
    """What is wrong with a pose of three floats (not finite, or outside :data:`POSE_RANGE`), or ``None``:
    the one rule for poses, shared by the file parsers and :func:`pgr.library.geometry.pose.as_pose`."""
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(theta)):
        return "must be finite numbers"
    if abs(x) > POSITION_LIMIT or abs(y) > POSITION_LIMIT or abs(theta) > HEADING_LIMIT:
        return f"out of range (allowed: {POSE_RANGE})"
    return None


def format_number(v: float) -> str:
    """A bound as a reader writes it: ``pi/2``, ``2 pi``, ``1e6``, ``0.35``."""
    if v == 0:
        return "0"
    for num, den, text in ((1, 1, "pi"), (1, 2, "pi/2"), (2, 1, "2 pi"), (1, 4, "pi/4"), (1, 3, "pi/3")):
        if math.isclose(abs(v), num * math.pi / den, rel_tol=1e-12):
            return ("-" if v < 0 else "") + text
    if abs(v) >= 1e4 and math.log10(abs(v)).is_integer():
        return f"{'-' if v < 0 else ''}1e{int(math.log10(abs(v)))}"
    return f"{v:g}"


@dataclass(frozen=True)
class Param:
    """A user-settable parameter: ``key`` is the name users write (TOML key, error messages).

    ``lo``/``hi`` bound numbers (``lo_inclusive``/``hi_inclusive`` say whether the bound is allowed);
    ``default`` is the value when the parameter is not given (a dataclass field's default);
    ``choices`` lists the values of a string; ``optional`` allows ``None`` (absent: the documented
    fallback), ``infinite_ok`` allows ``inf`` (no bound); ``note`` states a constraint that involves other parameters.
    """

    key: str
    doc: str
    kind: str = "number"
    units: str = ""
    lo: float | None = None
    hi: float | None = None
    lo_inclusive: bool = False
    hi_inclusive: bool = True
    choices: tuple[str, ...] = ()
    optional: bool = False
    infinite_ok: bool = False
    note: str = ""
    default: Any = None  # the value when absent; None: no default (required, or the documented fallback)

    @property
    def allowed(self) -> str:
        """The allowed range as text, e.g. ``0 < lambda1 <= 1e6`` or ``"none" / "lambda2"``."""
        if self.choices:
            text = " / ".join(f'"{c}"' for c in self.choices)
        elif self.lo is not None and self.hi is None:
            text = f"{self.key} {'>=' if self.lo_inclusive else '>'} {format_number(self.lo)}"
        elif self.lo is not None or self.hi is not None:
            text = ""
            if self.lo is not None:
                text += f"{format_number(self.lo)} {'<=' if self.lo_inclusive else '<'} "
            text += self.key
            if self.hi is not None:
                text += f" {'<=' if self.hi_inclusive else '<'} {format_number(self.hi)}"
        else:
            text = ""
        if self.note:
            text = f"{text} ({self.note})" if text else self.note
        return text

    @property
    def meaning(self) -> str:
        """The meaning with the units, as printed in the key tables."""
        return f"{self.doc} ({self.units})" if self.units and f"({self.units})" not in self.doc else self.doc

    def contains(self, v: Any) -> bool:
        """True if ``v`` (already of the right type) is inside the declared range or choices."""
        if self.choices:
            return v in self.choices
        if self.kind in ("number", "integer"):
            if self.lo is not None and not (v >= self.lo if self.lo_inclusive else v > self.lo):
                return False
            if self.hi is not None and not (v <= self.hi if self.hi_inclusive else v < self.hi):
                return False
        return True

    def problem(self, value: Any) -> tuple[Any, str | None]:
        """``(value converted, None)``, or ``(None, what is wrong with it)``: the one check of a value,
        shared by the dataclasses (:meth:`check`) and the file parsers (:mod:`pgr.app.config.schema`).

        Numbers, integers, strings and booleans; poses (three numbers), points and ranges (two),
        ``nonneg3`` (three numbers >= 0), ``bounds`` [xmin, xmax, ymin, ymax] and grid axes
        [min, max, count]. Lists and tuples are accepted for the structured kinds; they come back as
        lists. Other kinds come back as given (their owner checks them)."""
        if value is None and self.optional:
            return None, None
        check = _KIND_CHECKS.get(self.kind)
        if check is None:
            return value, None
        try:
            return check(self, value), None
        except _Bad as bad:
            return None, str(bad)

    def check(self, value: Any) -> Any:
        """``value`` converted to the parameter's type, or :class:`ParameterError` saying why."""
        v, why = self.problem(value)
        if why is not None:
            raise ParameterError(self.key, value, self.allowed, why)
        if isinstance(v, list):
            v = tuple(v)
        return v


class _Bad(Exception):
    """What is wrong with a value (the text after ``key = value: ``)."""


def _is_num(v: Any) -> bool:
    return isinstance(v, Real) and not isinstance(v, bool)


def _number(p: Param, value: Any):
    integer = p.kind == "integer"
    if not (isinstance(value, Integral) if integer else isinstance(value, Real)) or isinstance(value, bool):
        raise _Bad(f"wrong type (expected {'an integer' if integer else 'a number'})")
    try:
        v = int(value) if integer else float(value)
    except OverflowError:  # an integer beyond the floats
        raise _Bad(f"must be finite ({p.allowed})" if p.allowed else "must be finite") from None
    if not math.isfinite(v) and not (p.infinite_ok and v == math.inf):
        raise _Bad(f"must be finite ({p.allowed})" if p.allowed else "must be finite")
    if not p.contains(v):
        raise _Bad(f"out of range (allowed: {p.allowed})")
    return v


def _string(p: Param, value: Any):
    if not isinstance(value, str):
        raise _Bad("wrong type (expected a string)")
    if p.choices and value not in p.choices:
        opts = ", ".join(f'"{c}"' for c in p.choices)
        raise _Bad(f"unknown value{nearest(value, p.choices)} (allowed: {opts})")
    return value


def _bool(p: Param, value: Any):
    if not isinstance(value, bool):
        raise _Bad("wrong type (expected true or false)")
    return value


def _numbers(value: Any, n: int, what: str) -> list[float]:
    if not isinstance(value, list | tuple) or len(value) != n or not all(_is_num(v) for v in value):
        raise _Bad(f"wrong type (expected {what})")
    vals = [float(v) for v in value]
    if not all(math.isfinite(v) for v in vals):
        raise _Bad("must be finite numbers")
    return vals


def _pose(p: Param, value: Any):
    vals = _numbers(value, 3, "[x, y, theta], three numbers")
    why = pose_problem(*vals)
    if why is not None:
        raise _Bad(why)
    return vals


def _pair(p: Param, value: Any):
    vals = _numbers(value, 2, ("[x, y]" if p.kind == "point" else "[low, high]") + ", two numbers")
    if p.kind == "range" and vals[0] > vals[1]:
        raise _Bad("low is above high (expected [low, high])")
    return vals


def _nonneg3(p: Param, value: Any):
    if not isinstance(value, list | tuple) or len(value) != 3 or not all(_is_num(v) for v in value):
        raise _Bad("wrong type (expected three numbers)")
    vals = [float(v) for v in value]
    if not all(math.isfinite(v) and v >= 0 for v in vals):
        raise _Bad("out of range (allowed: each finite and >= 0)")
    return vals


def _bounds(p: Param, value: Any):
    if (
        not isinstance(value, list | tuple)
        or len(value) != 4
        or not all(_is_num(v) and math.isfinite(v) for v in value)
    ):
        raise _Bad("wrong type (expected [xmin, xmax, ymin, ymax])")
    x0, x1, y0, y1 = (float(v) for v in value)
    if not (x0 < x1 and y0 < y1):
        raise _Bad("empty or inverted (allowed: xmin < xmax, ymin < ymax)")
    return [x0, x1, y0, y1]


def _axis(p: Param, value: Any):
    if (
        not isinstance(value, list | tuple)
        or len(value) != 3
        or not all(_is_num(v) for v in value[:2])
        or isinstance(value[2], bool)
        or not isinstance(value[2], Integral)
    ):
        raise _Bad("wrong type (expected [min, max, count], count an integer)")
    lo, hi, n = float(value[0]), float(value[1]), int(value[2])
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise _Bad("min and max must be finite")
    if n < 1:
        raise _Bad("empty grid (allowed: count >= 1)")
    if hi < lo:
        raise _Bad("inverted grid (allowed: min <= max)")
    if n > 1 and hi == lo:
        raise _Bad(f"zero resolution (min = max with count = {n} > 1)")
    return [lo, hi, n]


_KIND_CHECKS = {
    "number": _number,
    "integer": _number,
    "string": _string,
    "bool": _bool,
    "pose": lambda p, v: _pose(p, v),
    "point": _pair,
    "range": _pair,
    "nonneg3": _nonneg3,
    "bounds": _bounds,
    "axis": _axis,
}


def nearest(name: str, options) -> str:
    """`` (did you mean 'x'?)`` for the nearest of ``options``, or empty."""
    m = difflib.get_close_matches(name, list(options), n=1, cutoff=0.5)
    return f" (did you mean '{m[0]}'?)" if m else ""


_MISSING = dataclasses.MISSING


def param(key: str, doc: str, *, default: Any = _MISSING, **kw: Any) -> Any:
    """A dataclass field declared by a :class:`Param` (``kw`` are its attributes)."""
    md = {"param": Param(key, doc, default=None if default is _MISSING else default, **kw)}
    if default is _MISSING:
        return dataclasses.field(metadata=md)
    if isinstance(default, list | dict | set):
        return dataclasses.field(default_factory=lambda d=default: type(d)(d), metadata=md)
    return dataclasses.field(default=default, metadata=md)


def param_of(p: Param, *, default: Any = _MISSING, **changes: Any) -> Any:
    """A dataclass field declared by an existing :class:`Param` (a parameter two objects share: the
    range and units stay the declaration's; ``changes`` may name it or describe it for this object)."""
    md = {"param": dataclasses.replace(p, default=None if default is _MISSING else default, **changes)}
    if default is _MISSING:
        return dataclasses.field(metadata=md)
    return dataclasses.field(default=default, metadata=md)


def validate_fields(obj: Any) -> None:
    """Check and convert every declared field of a frozen dataclass in place (structured values
    become tuples)."""
    for f in dataclasses.fields(obj):
        p = f.metadata.get("param")
        if p is not None and p.kind in _KIND_CHECKS:
            object.__setattr__(obj, f.name, p.check(getattr(obj, f.name)))


def declared(cls: type) -> dict[str, tuple[str, Param, Any]]:
    """``{key: (field name, Param, default)}`` of a dataclass, in field order (default: ``MISSING``)."""
    out = {}
    for f in dataclasses.fields(cls):
        p = f.metadata.get("param")
        if p is None:
            continue
        if f.default is not _MISSING:
            d = f.default
        elif f.default_factory is not _MISSING:  # type: ignore[misc]
            d = f.default_factory()  # type: ignore[misc]
        else:
            d = _MISSING
        out[p.key] = (f.name, p, d)
    return out


def as_table(obj: Any, only: tuple[str, ...] | None = None) -> dict[str, Any]:
    """``{key: value}`` of the declared fields of a dataclass instance, as a file would write them."""
    return {k: getattr(obj, f) for k, (f, _, _) in declared(type(obj)).items() if only is None or k in only}


# -- small validators for arguments that are not declared fields ------------------------------------


def real(name: str, value: object) -> float:
    """``value`` as a float if it is a finite real number (bool excluded)."""
    if isinstance(value, bool) or not isinstance(value, Real):
        raise ParameterError(name, value, "a finite real number")
    v = float(value)
    if not math.isfinite(v):
        raise ParameterError(name, value, "a finite real number")
    return v


def positive(name: str, value: object, upper: float = 1e6) -> float:
    """``value`` as a float in (0, upper]."""
    v = real(name, value)
    if not (0.0 < v <= upper):
        raise ParameterError(name, value, f"0 < {name} <= {format_number(upper)}")
    return v


def in_open(name: str, value: object, lo: float, hi: float, text: str) -> float:
    """``value`` as a float in the open interval (lo, hi); ``text`` states the range."""
    v = real(name, value)
    if not (lo < v < hi):
        raise ParameterError(name, value, text)
    return v
