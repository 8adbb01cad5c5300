"""Small validators shared by the parameter dataclasses (internal)."""

from __future__ import annotations

import math
from numbers import Real

from .errors import ParameterError


def real(name: str, value: object) -> float:
    """Return ``value`` as a float if it is a finite real number (bool excluded)."""
    if isinstance(value, bool) or not isinstance(value, Real):
        raise ParameterError(name, value, "a finite real number")
    v = float(value)
    if not math.isfinite(v):
        raise ParameterError(name, value, "a finite real number")
    return v


def positive(name: str, value: object, upper: float = 1e6) -> float:
    v = real(name, value)
    if not (0.0 < v <= upper):
        raise ParameterError(name, value, f"0 < {name} <= {upper:g}")
    return v


def in_open(name: str, value: object, lo: float, hi: float, text: str) -> float:
    v = real(name, value)
    if not (lo < v < hi):
        raise ParameterError(name, value, text)
    return v
