"""One declaration per parameter: its name, kind, range, units and meaning.

A parameter that a user can set (a scenario or mission key, a dataclass field) is declared once,
as a :class:`Param` in the metadata of the frozen dataclass field it configures::

    @dataclass(frozen=True)
    class PGROriginGains:
        lam1: float = param("lambda1", "weight of x^2 in V (2-11)", default=0.1, lo=0.0, hi=1e6)

        def __post_init__(self) -> None:
            validate_fields(self)

The dataclass checks its fields against the declarations (:func:`validate_fields`); the scenario and
mission parsers, ``pgr scenarios keys`` and the README tables read the same declarations
(:func:`declared`). Ranges that involve two parameters (``control_period <= duration``) are checked by
the object that holds both and stated in ``note``.

This module is at the bottom of the package: it imports nothing of pgr but the errors.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from numbers import Real
from typing import Any

from .errors import ParameterError

__all__ = [
    "Param",
    "param",
    "param_of",
    "validate_fields",
    "declared",
    "as_table",
    "format_number",
    "real",
    "positive",
    "in_open",
]

#: kinds a :class:`Param` checks itself; the others (poses, point lists, grids) are checked by the
#: object or parser that reads them
SCALAR_KINDS = ("number", "integer", "string", "bool")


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

    def check(self, value: Any) -> Any:
        """``value`` converted to the parameter's type, or :class:`ParameterError` naming the range."""
        if value is None and self.optional:
            return None
        kind = self.kind
        if kind in ("number", "integer"):
            if isinstance(value, bool) or not isinstance(value, Real):
                raise ParameterError(
                    self.key, value, self.allowed or f"a finite {'integer' if kind == 'integer' else 'number'}"
                )
            if kind == "integer":
                if int(value) != value:
                    raise ParameterError(self.key, value, self.allowed or "an integer")
                v: Any = int(value)
            else:
                v = float(value)
                if not math.isfinite(v) and not (self.infinite_ok and v == math.inf):
                    raise ParameterError(self.key, value, self.allowed or "a finite real number")
        elif kind == "string":
            if not isinstance(value, str):
                raise ParameterError(self.key, value, self.allowed or "a string")
            v = value
        elif kind == "bool":
            if not isinstance(value, bool):
                raise ParameterError(self.key, value, "true or false")
            v = value
        else:
            return value
        if not self.contains(v):
            raise ParameterError(self.key, value, self.allowed)
        return v


_MISSING = dataclasses.MISSING


def param(key: str, doc: str, *, default: Any = _MISSING, **kw: Any) -> Any:
    """A dataclass field declared by a :class:`Param` (``kw`` are its attributes)."""
    md = {"param": Param(key, doc, default=None if default is _MISSING else default, **kw)}
    if default is _MISSING:
        return dataclasses.field(metadata=md)
    if isinstance(default, list | dict | set):
        return dataclasses.field(default_factory=lambda d=default: type(d)(d), metadata=md)
    return dataclasses.field(default=default, metadata=md)


def param_of(p: Param, *, default: Any = _MISSING) -> Any:
    """A dataclass field declared by an existing :class:`Param` (a parameter two objects share)."""
    md = {"param": dataclasses.replace(p, default=None if default is _MISSING else default)}
    if default is _MISSING:
        return dataclasses.field(metadata=md)
    return dataclasses.field(default=default, metadata=md)


def validate_fields(obj: Any) -> None:
    """Check and convert every declared scalar field of a frozen dataclass in place."""
    for f in dataclasses.fields(obj):
        p = f.metadata.get("param")
        if p is not None and p.kind in SCALAR_KINDS:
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
