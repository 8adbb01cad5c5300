"""The result family: what every engine, study and estimator of pgr returns.

A result is a dataclass built by keyword, and every one has:

* ``outcome``: how it ended, in the words ``summary.json`` uses (``converged``, ``stopped``,
  ``timeout``, ...; per robot for a batch);
* ``success`` and ``message``: whether it did what was asked, and why, in one line;
* its named arrays (:meth:`Result.arrays`): the NumPy arrays among its fields, by name;
* :meth:`Result.to_dict`: the result as JSON-ready values (arrays as lists only when asked for);
* :meth:`Result.plot`: a figure of it, drawn by the plotting layer (matplotlib is imported then).

The library never imports the plotting layer (``tests/test_layers.py``). :meth:`Result.plot` finds its
plotter among the entry points of the group :data:`PLOTTERS` named after the result's class (or the
nearest base class that has one), the way pandas finds its plotting backend; pgr's own plotters are
declared in ``pyproject.toml`` and registered by installing pgr.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, is_dataclass
from enum import Enum
from functools import cache
from typing import Any

import numpy as np

from pgr.library.errors import PgrError

__all__ = ["Result", "PLOTTERS", "jsonable"]

#: the entry-point group of the plotters: the name is a result class's name, the object a function
#: ``plot(result, **options) -> matplotlib.figure.Figure``
PLOTTERS = "pgr.plotters"


def jsonable(value: Any, arrays: bool = True) -> Any:
    """``value`` as what :func:`json.dumps` writes without loss of meaning: results and events by their
    ``to_dict()``, enums by their string, NumPy numbers as Python numbers, NaN and infinities as ``None``,
    tuples as lists, arrays as (nested) lists (``arrays=False``: arrays as ``None``)."""
    if isinstance(value, Result):
        return value.to_dict(arrays=arrays)
    if isinstance(value, Enum):
        return str(value.value)
    if isinstance(value, bool | str) or value is None:
        return value
    if isinstance(value, np.ndarray):
        if not arrays:
            return None
        return jsonable(value.tolist(), arrays) if value.dtype.kind in "fc" else value.tolist()
    if isinstance(value, np.generic):
        return jsonable(value.item(), arrays)
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, int):
        return value
    if isinstance(value, dict):
        return {str(k): jsonable(v, arrays) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [jsonable(v, arrays) for v in value]
    to_dict = getattr(value, "to_dict", None)
    if callable(to_dict):
        return jsonable(to_dict(), arrays)
    if is_dataclass(value):
        return {f.name: jsonable(getattr(value, f.name), arrays) for f in fields(value)}
    return str(value)


@cache
def _plotters() -> dict[str, Any]:
    from importlib.metadata import entry_points

    return {ep.name: ep for ep in entry_points(group=PLOTTERS)}


@dataclass(kw_only=True)
class Result:
    """The base of every result (see the module docstring). A subclass declares ``outcome`` and its
    arrays as fields and says what ``success`` is."""

    message: str = ""

    @property
    def success(self) -> bool:  # pragma: no cover - every subclass says what success is
        raise NotImplementedError

    def arrays(self) -> dict[str, np.ndarray]:
        """The NumPy arrays among the fields, by field name (a subclass with columns adds them)."""
        return {f.name: v for f in fields(self) if isinstance(v := getattr(self, f.name), np.ndarray)}

    def to_dict(self, arrays: bool = False) -> dict[str, Any]:
        """The result as JSON-ready values (:func:`jsonable`): ``success``, ``message``, ``outcome`` and
        the other fields; arrays as lists with ``arrays=True``, else left out."""
        out: dict[str, Any] = {"success": jsonable(self.success)}
        for f in fields(self):
            if f.name.startswith("_") or not f.repr:
                continue
            v = getattr(self, f.name)
            if isinstance(v, np.ndarray) and not arrays:
                continue
            out[f.name] = jsonable(v, arrays)
        return out

    def plot(self, **options: Any):
        """A figure of this result (a ``matplotlib.figure.Figure``), drawn by the plotting layer:
        matplotlib is imported now, not before. ``options`` go to the plotter (its docstring)."""
        plotters = _plotters()
        for cls in type(self).__mro__:
            ep = plotters.get(cls.__name__)
            if ep is not None:
                return ep.load()(self, **options)
        raise PgrError(
            f"no plotter for a {type(self).__name__}: the entry points '{PLOTTERS}' of the installed pgr have none "
            "(reinstall pgr: pip install -e .)"
        )
