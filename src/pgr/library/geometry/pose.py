"""Poses, angles and frames: one convention for the whole package.

A **pose** is ``(x, y, theta)``: position in metres and heading in radians, counter-clockwise from
the x-axis. One robot's pose is a tuple of three floats (:data:`Pose`); many robots' poses are a
float64 array of shape (N, 3). Headings are *not* wrapped by the models or the laws: the PGR laws use
the continuous heading (the heading error e = theta - theta_r of (2-5)).

:func:`wrap` is the one angle wrap of pgr: it maps to (-pi, pi] exactly (the same value as
``math.remainder(a, 2 pi)``, but pi for -pi), for a float or an array.

A **frame** is a pose ``(ox, oy, ophi)`` of its origin in the map frame. :func:`to_frame` gives a
pose in that frame, :func:`from_frame` the inverse. The PGR-O laws regulate to the origin of their
frame: a goal pose is reached by running them in the goal's frame.
"""

from __future__ import annotations

import math
from numbers import Real

import numpy as np

from pgr.library.errors import ParameterError
from pgr.library.params import POSE_RANGE, pose_problem

__all__ = ["Pose", "wrap", "as_pose", "to_frame", "from_frame", "TWO_PI"]

Pose = tuple[float, float, float]
TWO_PI = 2.0 * math.pi
_PI = math.pi
_THREE_PI = 3.0 * math.pi


def wrap(a):
    """The angle ``a`` (a float or an array) in (-pi, pi], computed exactly: ``a - 2 pi k`` with no
    rounding (fmod is exact, and so is the one subtraction after it), so an angle already inside is
    returned unchanged. NaN for a non-finite angle."""
    if type(a) is float or (isinstance(a, float | int) and not isinstance(a, bool)):
        if -_PI < a <= _PI:
            return float(a)
        if not math.isfinite(a):
            return math.nan
        r = math.fmod(a, TWO_PI)
        return r - TWO_PI if r > _PI else (r + TWO_PI if r <= -_PI else r)
    arr = np.asarray(a, dtype=float)
    if arr.ndim and arr.size:
        lo, hi = arr.min(), arr.max()
        if -_PI < lo and hi <= _PI:  # every angle inside (NaN fails)
            return arr.copy()  # 3-4 x cheaper on the filters' small arrays than the fmod and selects below
        if -TWO_PI < lo and hi <= _THREE_PI:  # at most one turn out (a difference of two angles): one
            # step of 2 pi, exact there (Sterbenz), so the same bits as the fmod below, about twice as fast
            # (no error-state context, no fmod; one select when the angles leave on one side only). Not
            # from -2 pi itself: fmod gives -0.0 there, the step +0.0
            if lo > -_PI:
                return np.where(arr > _PI, arr - TWO_PI, arr)
            if hi <= _PI:
                return np.where(arr <= -_PI, arr + TWO_PI, arr)
            r = np.where(arr > _PI, arr - TWO_PI, arr)
            return np.where(r <= -_PI, r + TWO_PI, r)
    with np.errstate(invalid="ignore"):
        r = np.fmod(arr, TWO_PI)
        r = np.where(r > _PI, r - TWO_PI, np.where(r <= -_PI, r + TWO_PI, r))
    return r if r.ndim else float(r)


def as_pose(value, name: str = "pose", bounded: bool = False) -> Pose:
    """``value`` as a :data:`Pose` of three finite floats, or :class:`ParameterError`; ``bounded``
    (a pose given as input: a start, a goal) also within :data:`pgr.library.params.POSE_RANGE`."""
    allowed = f"[x, y, theta] of finite numbers{', ' + POSE_RANGE if bounded else ''}"
    try:
        vals = [v for v in value]
    except TypeError:
        raise ParameterError(name, value, allowed) from None
    if len(vals) != 3 or not all(isinstance(v, Real) and not isinstance(v, bool) for v in vals):
        raise ParameterError(name, value, allowed)
    out = tuple(float(v) for v in vals)
    if not all(math.isfinite(v) for v in out) or (bounded and pose_problem(*out) is not None):
        raise ParameterError(name, value, allowed)
    return out  # type: ignore[return-value]


def _columns(pose):
    """``(x, y, theta, stack)``: the three coordinates of one pose, or the columns of an (N, 3) array
    of poses, and how to put the result back together (a tuple, or an (N, 3) array)."""
    if isinstance(pose, np.ndarray) and pose.ndim == 2:
        if pose.shape[1] != 3:
            raise ParameterError("poses", pose.shape, "an array of shape (N, 3)")
        a = np.asarray(pose, dtype=float)
        return a[:, 0], a[:, 1], a[:, 2], _stack_array
    x, y, th = pose
    return x, y, th, _stack_tuple


def _stack_tuple(x, y, th):
    return x, y, th


def _stack_array(x, y, th):
    return np.column_stack([x, y, th])


def to_frame(pose, frame):
    """``pose`` (map frame) in the frame whose origin is the pose ``frame``; the heading is not wrapped.

    ``pose`` is one pose (a tuple comes back) or an (N, 3) array of poses (an array comes back): the
    same lines for one robot (the Regulator) and for a batch of starts (the batch engine)."""
    x, y, th, stack = _columns(pose)
    ox, oy, ophi = frame
    if ox == 0.0 and oy == 0.0 and ophi == 0.0:
        return stack(x, y, th)
    c, s = math.cos(ophi), math.sin(ophi)
    dx, dy = x - ox, y - oy
    return stack(c * dx + s * dy, -s * dx + c * dy, th - ophi)


def from_frame(local, frame):
    """The inverse of :func:`to_frame`: a pose (or an (N, 3) array of poses) given in ``frame`` as
    map-frame poses."""
    xl, yl, thl, stack = _columns(local)
    ox, oy, ophi = frame
    if ox == 0.0 and oy == 0.0 and ophi == 0.0:
        return stack(xl, yl, thl)
    c, s = math.cos(ophi), math.sin(ophi)
    return stack(ox + c * xl - s * yl, oy + s * xl + c * yl, thl + ophi)
