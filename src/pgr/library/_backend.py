"""Scalar or array: one formula for one robot and for many.

The laws, the model, the hybrid rules and the switching formulas are written once, with NumPy's
names (``where``, ``maximum``, ``arctan2``, ...). :func:`ops` gives the namespace that evaluates them:
NumPy for arrays (the batch engine), :class:`ScalarOps` for plain floats (the single-run simulator,
the :class:`pgr.Regulator`), which uses :mod:`math` and is about ten times faster on one number than
NumPy is. Both evaluate the same expressions in the same order, so a robot of a batch and a single
run agree to rounding of the elementary functions.

The formulas do not branch on values: a special case is a mask that works on both (``s + (s ==
0.0)`` is ``s``, or 1 where ``s`` is 0; ``v * (x != 0.0)`` keeps ``v`` where ``x`` is not 0), so both
backends run the same lines, and the masks leave every other value bit for bit unchanged. The
backend is chosen by the type of one argument of the formula, its position (``x``): pass arrays
there to evaluate arrays (:func:`ops`); gains may be arrays or floats either way.
"""

from __future__ import annotations

import contextlib
import math

import numpy as np

__all__ = ["ScalarOps", "ops"]


class ScalarOps:
    """The subset of NumPy the shared formulas use, for Python floats."""

    pi = math.pi
    sin = staticmethod(math.sin)
    cos = staticmethod(math.cos)
    tan = staticmethod(math.tan)
    arctan = staticmethod(math.atan)
    arctan2 = staticmethod(math.atan2)
    sqrt = staticmethod(math.sqrt)
    isfinite = staticmethod(math.isfinite)

    @staticmethod
    def where(cond, a, b):
        return a if cond else b

    @staticmethod
    def maximum(a, b):
        return a if a >= b else b

    @staticmethod
    def minimum(a, b):
        return a if a <= b else b

    @staticmethod
    def clip(a, lo, hi):
        return lo if a < lo else (hi if a > hi else a)

    @staticmethod
    def sign(a):
        return 1.0 if a > 0.0 else (-1.0 if a < 0.0 else 0.0)

    @staticmethod
    def mod(a, b):
        return a % b

    @staticmethod
    def round(a):
        return float(round(a))  # half to even, as numpy.round

    @staticmethod
    def errstate(**_kw):
        return contextlib.nullcontext()


_ndarray = np.ndarray


def ops(value):
    """NumPy if ``value`` is an array, else :class:`ScalarOps`."""
    return np if isinstance(value, _ndarray) else ScalarOps
