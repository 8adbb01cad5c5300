"""Reeds-Shepp paths: the shortest path of a car of minimum turning radius R that may reverse.

The lengths and the paths come from OMPL's ``ReedsSheppStateSpace`` (Reeds and Shepp 1990, the 48
path words), a well-kept implementation; pgr does not write the words again. OMPL's Python binding
gives the length and points along the path (``interpolate``) but not the words, so
:func:`reeds_shepp_segments` reads the word off ``samples`` points along the path: each piece is
an arc at full lock (left or right) or a straight line, driven forward or backward.

Symbols: R (``radius``) = L / tan(u2max), the car's minimum turning radius.

================  =================================================================================
name              meaning
================  =================================================================================
``Segment``       one piece: ``direction`` +1 forward / -1 backward, ``turn`` +1 left / 0 straight /
                  -1 right (the sign of the curvature, whatever the direction), ``length`` (m)
================  =================================================================================
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import PgrError
from .pose import TWO_PI

__all__ = ["Segment", "reeds_shepp_length", "reeds_shepp_segments", "segments_end_pose", "ompl_available"]


@dataclass(frozen=True, slots=True)
class Segment:
    direction: int  # +1 forward, -1 backward
    turn: int  # +1 left (curvature +1/R), 0 straight, -1 right
    length: float  # m, > 0


_SPACES: dict[float, object] = {}


def ompl_available() -> bool:
    try:
        import ompl.base  # noqa: F401
    except ImportError:
        return False
    return True


def _space(radius: float):
    if not (radius > 0.0 and math.isfinite(radius)):
        raise PgrError(f"turning radius = {radius!r}: expected a finite number > 0 m")
    sp = _SPACES.get(radius)
    if sp is None:
        try:
            import ompl.base as ob
        except ImportError as exc:  # pragma: no cover - ompl is a dependency
            raise PgrError(f"Reeds-Shepp paths need OMPL (pip install ompl): {exc}") from None
        sp = ob.ReedsSheppStateSpace(float(radius))
        _SPACES[radius] = sp
    return sp


def _state(sp, pose):
    s = sp.allocState()
    s.setX(float(pose[0]))
    s.setY(float(pose[1]))
    s.setYaw(float(pose[2]))
    return s


def reeds_shepp_length(starts, radius: float, goal=(0.0, 0.0, 0.0)) -> np.ndarray:
    """Length (m) of the Reeds-Shepp path from each start (an (N, 3) array or one pose) to ``goal``."""
    sp = _space(radius)
    arr = np.atleast_2d(np.asarray(starts, dtype=float))
    g = _state(sp, goal)
    s = sp.allocState()
    out = np.empty(len(arr))
    for i, (x, y, th) in enumerate(arr):
        s.setX(float(x))
        s.setY(float(y))
        s.setYaw(float(th))
        out[i] = sp.distance(s, g)
    return out


def reeds_shepp_segments(start, goal, radius: float, samples: int = 8) -> tuple[Segment, ...]:
    """The Reeds-Shepp path from ``start`` to ``goal`` as pieces (see the module docstring).

    The word is read off points along OMPL's path: between two points the displacement against the
    heading gives the direction, the heading change per length the turn. An interval that is not
    all one piece (a boundary or a cusp inside: its heading change is neither 0 nor length / R, or
    it advances less than its length) is split again, down to 1/16 of the first spacing; then the
    piece lengths are placed exactly by :func:`_refine`, so :func:`segments_end_pose` ends at ``goal``.
    A piece too short to be seen at that spacing leaves the word short of ``goal`` (or ends it there
    by a longer path than OMPL's): it is read again down to 1/16384.
    """
    sp = _space(radius)
    a, b = _state(sp, start), _state(sp, goal)
    total = sp.distance(a, b)
    if total <= 1e-12:
        return ()
    s = sp.allocState()

    def at(t: float):
        sp.interpolate(a, b, t, s)
        return s.getX(), s.getY(), s.getYaw()

    leaves: list[tuple[int, int, float]] = []

    def read(t0: float, p0, t1: float, p1, depth: int, max_depth: int) -> None:
        step = (t1 - t0) * total
        dth = p1[2] - p0[2]
        dth -= TWO_PI * round(dth / TWO_PI)
        mid = p0[2] + 0.5 * dth
        along = (p1[0] - p0[0]) * math.cos(mid) + (p1[1] - p0[1]) * math.sin(mid)
        full = step / radius
        line = abs(dth) <= 1e-6 * full
        arc = abs(abs(dth) - full) <= 1e-6 * full
        chord = step if line else 2.0 * radius * math.sin(0.5 * full)  # an arc's chord is shorter
        pure = (line or arc) and abs(abs(along) - chord) <= 1e-6 * step + 1e-12
        if pure or depth >= max_depth:
            dr = 1 if along >= 0.0 else -1
            tu = 0 if abs(dth) < 0.5 * full else (1 if dth * dr > 0.0 else -1)
            leaves.append((dr, tu, step))
            return
        tm = 0.5 * (t0 + t1)
        pm = at(tm)
        read(t0, p0, tm, pm, depth + 1, max_depth)
        read(tm, pm, t1, p1, depth + 1, max_depth)

    pts = [at(i / samples) for i in range(samples + 1)]
    for max_depth in (4, 8, 16):
        leaves.clear()
        for i in range(samples):
            read(i / samples, pts[i], (i + 1) / samples, pts[i + 1], 0, max_depth)
        pieces: list[list] = []
        for dr, tu, ln in leaves:
            if pieces and pieces[-1][0] == dr and pieces[-1][1] == tu:
                pieces[-1][2] += ln
            else:
                pieces.append([dr, tu, ln])
        words = [(int(dr), int(tu)) for dr, tu, _ in pieces]
        lengths, residual = _refine(start, goal, words, [ln for _, _, ln in pieces], radius)
        if residual < 1e-9 and abs(sum(lengths) - total) <= 1e-7 * (1.0 + total):
            break  # the word ends at the goal and is as long as OMPL's path: it is the path
    return tuple(Segment(dr, tu, float(ln)) for (dr, tu), ln in zip(words, lengths, strict=True) if ln > 0.0)


def _poses(start, words, lengths, radius: float) -> list[tuple[float, float, float]]:
    """The pose at the start and at the end of every piece."""
    x, y, th = (float(v) for v in start)
    out = [(x, y, th)]
    for (dr, tu), ln in zip(words, lengths, strict=True):
        ds = dr * ln
        if tu == 0:
            x += ds * math.cos(th)
            y += ds * math.sin(th)
        else:
            dth = tu * ds / radius
            x += radius * tu * (math.sin(th + dth) - math.sin(th))
            y -= radius * tu * (math.cos(th + dth) - math.cos(th))
            th += dth
        out.append((x, y, th))
    return out


def _refine(start, goal, words, lengths, radius: float):
    """The piece lengths placed exactly: Gauss-Newton on the end pose (the smallest change of the
    lengths read off the samples that ends the word at ``goal``), lengths kept >= 0. Returns the
    lengths and the remaining miss |dx| + |dy| + R |dtheta| (m).

    The Jacobian is exact: lengthening piece k by dl at its end pose (x_k, y_k, theta_k) moves the end
    (X, Y, Theta) by d_k (cos theta_k, sin theta_k) + (d_k c_k / R) (-(Y - y_k), X - x_k) and turns it
    by d_k c_k / R (the pieces after it are carried along rigidly)."""
    gx, gy, gth = (float(v) for v in goal)
    ln = [float(v) for v in lengths]
    miss = math.inf
    for _ in range(8):
        poses = _poses(start, words, ln, radius)
        X, Y, TH = poses[-1]
        dth = TH - gth
        r = np.array([X - gx, Y - gy, dth - TWO_PI * round(dth / TWO_PI)])
        miss = abs(r[0]) + abs(r[1]) + radius * abs(r[2])
        if miss < 1e-10:
            break
        J = np.empty((3, len(ln)))
        for k, ((dr, tu), (xk, yk, tk)) in enumerate(zip(words, poses[1:], strict=True)):
            w = dr * tu / radius
            J[0, k] = dr * math.cos(tk) - w * (Y - yk)
            J[1, k] = dr * math.sin(tk) + w * (X - xk)
            J[2, k] = w
        step = np.linalg.lstsq(J, r, rcond=None)[0]
        ln = [max(a - b, 0.0) for a, b in zip(ln, step.tolist(), strict=True)]
    return ln, miss


def segments_end_pose(start, segments, radius: float):
    """The pose reached by driving ``segments`` from ``start`` exactly (arcs of radius R, lines)."""
    return _poses(start, [(sg.direction, sg.turn) for sg in segments], [sg.length for sg in segments], radius)[-1]
