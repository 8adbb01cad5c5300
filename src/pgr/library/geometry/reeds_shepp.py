"""Reeds-Shepp shortest paths: the physical yardstick of a car that may reverse.

A car of minimum turning radius R that drives forward and backward at unit speed has a shortest path
between two poses, and Reeds & Shepp (1990) showed it is one of 48 words of at most five pieces
(arcs of radius R and straight lines, with at most two cusps). Its length is the yardstick of the
comparison: path length / Reeds-Shepp length says how far from the shortest a controller drives.

Symbols (paper -> code):

================  ======================  ========================================================
symbol            name                    meaning
================  ======================  ========================================================
R                 ``radius``              minimum turning radius (m), L / tan(u2max) (6-1) for the car
(x, y, phi)       ``_goal_in_start``      the goal (origin, heading 0) in the start's frame, / R
L, S, R           ``LEFT``, ``STRAIGHT``,  a left arc, a straight piece, a right arc (``letters``)
                  ``RIGHT``
+, -              sign of ``lengths``     gear: forward (+) or backward (-)
t, u, v           ``lengths``             signed piece lengths (m; in units of R inside)
timeflip          ``_transforms``         (x, y, phi) -> (-x, y, -phi), every gear reversed
reflect           ``_transforms``         (x, y, phi) -> (x, -y, -phi), L and R swapped
backwards         ``_transforms``         (x, y, phi) -> (x cos phi + y sin phi, x sin phi - y cos
                                          phi, phi), the word read from its end
================  ======================  ========================================================

Two computations, checked against each other by ``tests/test_baselines.py``:

``ompl``  OMPL's ``ompl.base.ReedsSheppStateSpace.distance`` (the optional dependency ``ompl``,
          ``pip install pgr[compare]``), a well-kept implementation; its Python bindings expose the
          length only (``ReedsSheppPathType.length``), not the pieces.
``pgr``   our own solver, vectorised over starts with NumPy, which also gives the pieces (a tracker
          needs them). Each word family is solved with the turning-circle construction: the first
          arc rotates the whole path about the start's turning circle, so the vector between the
          start's circle centre and the goal's circle centre, of length rho, is the vector c(u) of
          the middle pieces rotated by t; |c(u)| = rho gives the middle length u in closed form, the
          angle gives t, the goal heading gives v. The families (one of each up to the symmetries;
          both roots of |c(u)| = rho and both signs of the fixed pi/2 arcs are tried)::

              L S L (8.1)   L S R (8.2)   L R L (8.3, 8.4)   L R L R (8.7, 8.8)
              L R_pi/2 S L (8.9)   L R_pi/2 S R (8.10)   L R_pi/2 S L_pi/2 R (8.11)

          with the timeflip, the reflection and the backwards reading (8 variants each, 144
          candidates). The shortest is integrated piece by piece with the exact arc
          (:func:`pgr.library.models.arc_step`) and taken only if it ends at the goal (1e-7 R), else the next
          shortest, so a candidate that is not a path cannot be chosen.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pgr.library.errors import DISTRIBUTION, PgrError
from pgr.library.geometry.pose import wrap
from pgr.library.models import arc_step
from pgr.library.params import positive

__all__ = [
    "LEFT",
    "STRAIGHT",
    "RIGHT",
    "BACKENDS",
    "ReedsSheppPath",
    "reeds_shepp_length",
    "reeds_shepp_words",
    "reeds_shepp_path",
    "path_poses",
    "ompl_available",
    "OMPL_MISSING",
]

LEFT, STRAIGHT, RIGHT = 1, 0, -1
BACKENDS = ("ompl", "pgr")
#: the one line a user sees when the ``ompl`` backend is asked for and OMPL is not installed
OMPL_MISSING = (
    "the Reeds-Shepp length with backend 'ompl' needs OMPL (the 'compare' extra): "
    f"pip install '{DISTRIBUTION}[compare]' (or pip install ompl)"
)
#: a candidate word is a path when it ends this close to the goal (in units of R)
_END_TOL = 1e-7
_HALF_PI = 0.5 * math.pi
#: the most pieces of a word
MAX_PIECES = 5


def ompl_available() -> bool:
    """True if OMPL's Python bindings can be imported."""
    try:
        from ompl import base  # noqa: F401
    except ImportError:
        return False
    return True


def _check_starts(starts) -> np.ndarray:
    a = np.asarray(starts, dtype=np.float64)
    if a.ndim == 1 and a.shape == (3,):
        a = a[None, :]
    if a.ndim != 2 or a.shape[1] != 3:
        raise PgrError(f"starts must have shape (N, 3), not {a.shape}")
    if not np.isfinite(a).all():
        raise PgrError("starts must be finite numbers")
    return a


def _goal_in_start(starts: np.ndarray, radius: float):
    """(x, y, phi): the goal (origin, heading 0) in the frame of each start, lengths in units of R."""
    x0, y0, th0 = starts[:, 0], starts[:, 1], starts[:, 2]
    c, s = np.cos(th0), np.sin(th0)
    return (-c * x0 - s * y0) / radius, (s * x0 - c * y0) / radius, wrap(-th0)


# -- the own solver ------------------------------------------------------------------------------


def _advance(x, y, th, letter: int, length):
    """The pose after a piece of signed ``length`` (units of R, unit radius) of ``letter``."""
    return arc_step(x, y, th, length, letter * length, 1.0)


def _integrate(letters, lengths):
    """The end pose of the word from (0, 0, 0) (``lengths``: a list of arrays, or floats)."""
    n = np.shape(lengths[0])
    x, y, th = np.zeros(n), np.zeros(n), np.zeros(n)
    for c, ln in zip(letters, lengths, strict=True):
        x, y, th = _advance(x, y, th, c, ln)
    return x, y, th


def _centre(x, y, th, letter: int):
    """The centre of the unit turning circle of ``letter`` (LEFT or RIGHT) at a pose."""
    return x - letter * np.sin(th), y + letter * np.cos(th)


def _roots_abs(rho, fam: str):
    """The middle lengths u with |c(u)| = rho for a family (a list of arrays, NaN where none)."""
    with np.errstate(invalid="ignore"):
        if fam == "LSL":
            return [rho, -rho]
        if fam == "LSR":
            u = np.sqrt(rho * rho - 4.0)
            return [u, -u]
        if fam == "LRL":
            u = 2.0 * np.arcsin(rho / 4.0)
            return [u, -u]
        if fam == "LRLR-":  # R(u) L(-u): rho = 2 |2 cos u - 1|
            a, b = np.arccos((2.0 + rho) / 4.0), np.arccos((2.0 - rho) / 4.0)
            return [a, -a, b, -b]
        if fam == "LRLR+":  # R(u) L(u): rho^2 = 20 - 16 cos u
            u = np.arccos((20.0 - rho * rho) / 16.0)
            return [u, -u]
        r = np.sqrt(rho * rho - 4.0)
        if fam == "LR-SL":  # c = (-2, u - 2)
            return [2.0 + r, 2.0 - r]
        if fam == "LR-SR":  # c = (0, u - 2)
            return [2.0 + rho, 2.0 - rho]
        if fam == "LR-SL-R":  # c = (-2, u - 4)
            return [4.0 + r, 4.0 - r]
    raise AssertionError(fam)


#: the families: (name, letters, the middle pieces as functions of u)
_FAMILIES = (
    ("LSL", (LEFT, STRAIGHT, LEFT), lambda u: [u]),
    ("LSR", (LEFT, STRAIGHT, RIGHT), lambda u: [u]),
    ("LRL", (LEFT, RIGHT, LEFT), lambda u: [u]),
    ("LRLR-", (LEFT, RIGHT, LEFT, RIGHT), lambda u: [u, -u]),
    ("LRLR+", (LEFT, RIGHT, LEFT, RIGHT), lambda u: [u, u]),
    ("LR-SL", (LEFT, RIGHT, STRAIGHT, LEFT), lambda u: [-_HALF_PI + 0 * u, u]),
    ("LR-SR", (LEFT, RIGHT, STRAIGHT, RIGHT), lambda u: [-_HALF_PI + 0 * u, u]),
    ("LR-SL-R", (LEFT, RIGHT, STRAIGHT, LEFT, RIGHT), lambda u: [-_HALF_PI + 0 * u, u, -_HALF_PI + 0 * u]),
)


def _solve_base(x, y, phi, fam: str, letters, middle):
    """Candidate words of one family from (0, 0, 0) to (x, y, phi): a list of lists of arrays. The roots of the
    family are solved together, stacked on a first axis (each element's operations are the same: the cost of
    a few robots is mostly per NumPy call)."""
    last = letters[-1]
    xf, yf = _centre(x, y, phi, last)
    dx, dy = xf, yf - 1.0  # from the start's left circle centre (0, 1)
    rho = np.hypot(dx, dy)
    u = np.stack(_roots_abs(rho, fam))
    mid = middle(u)
    mx, my, mth = _integrate(letters[1:-1], mid)
    cx, cy = _centre(mx, my, mth, last)
    cy = cy - 1.0
    t = wrap(np.arctan2(dy, dx) - np.arctan2(cy, cx))
    v = last * wrap(phi - t - mth)
    return [[t[k], *(m[k] for m in mid), v[k]] for k in range(len(u))]


#: the 8 symmetries: (negate the gears, swap L and R, read backwards)
_SYMMETRIES = tuple((flip, swap, back) for back in (False, True) for swap in (False, True) for flip in (False, True))
#: starts solved at once (the candidates of a chunk take about 40 kB a start)
_CHUNK = 2048


def _targets(x, y, phi):
    """The goal as each symmetry sees it: arrays (8, N), in the order of :data:`_SYMMETRIES`."""
    xb, yb = x * np.cos(phi) + y * np.sin(phi), x * np.sin(phi) - y * np.cos(phi)
    tx, ty, tp = [], [], []
    for flip, swap, back in _SYMMETRIES:
        px, py = (xb, yb) if back else (x, y)
        tx.append(-px if flip else px)
        ty.append(-py if swap else py)
        tp.append(-phi if flip != swap else phi)
    return np.stack(tx), np.stack(ty), np.stack(tp)


_FLIP = np.array([-1.0 if f else 1.0 for f, _, _ in _SYMMETRIES])[:, None, None]
_SWAP = np.array([-1 if s else 1 for _, s, _ in _SYMMETRIES], dtype=np.int8)[:, None]
_BACK = np.array([b for _, _, b in _SYMMETRIES])


def _candidates(x, y, phi):
    """Every candidate word for the starts: letters (C, 5) and lengths (C, N, 5) (units of R)."""
    tx, ty, tp = _targets(x, y, phi)
    letters, lengths = [], []
    for fam, base, middle in _FAMILIES:
        k = len(base)
        word = np.zeros((len(_SYMMETRIES), MAX_PIECES), dtype=np.int8)
        word[:, :k] = np.array(base, dtype=np.int8)[None, :] * _SWAP
        word[_BACK, :k] = word[_BACK, :k][:, ::-1]
        for lens in _solve_base(tx, ty, tp, fam, base, middle):  # k arrays (8, N)
            block = np.zeros((len(_SYMMETRIES), len(x), MAX_PIECES))
            block[:, :, :k] = np.stack(lens, axis=-1) * _FLIP
            block[_BACK, :, :k] = block[_BACK, :, :k][:, :, ::-1]
            letters.append(word)
            lengths.append(block)
    return np.concatenate(letters), np.concatenate(lengths)


def _solve(x, y, phi):
    """(letters (N, 5) int8, lengths (N, 5), total (N,)) of the shortest word, units of R."""
    n = len(x)
    best = np.full(n, np.inf)
    best_letters = np.zeros((n, MAX_PIECES), dtype=np.int8)
    best_lengths = np.zeros((n, MAX_PIECES))
    with np.errstate(invalid="ignore"):
        for a in range(0, n, _CHUNK):
            sl = slice(a, min(n, a + _CHUNK))
            cx, cy, cp = x[sl], y[sl], phi[sl]
            letters, lengths = _candidates(cx, cy, cp)  # (C, 5), (C, m, 5)
            total = np.abs(lengths).sum(axis=2)
            total = np.where(np.isfinite(total), total, np.inf)  # no solution: NaN -> inf
            cols = np.arange(len(cx))
            # the shortest candidate, integrated from (0, 0, 0): taken only if it ends at the goal,
            # else the next shortest (by construction every finite candidate does; this is the check)
            pending = np.ones(len(cx), dtype=bool)
            for _ in range(len(letters)):
                # the first of the shortest, lengths equal to 1e-12 R counted equal: optimal words tie (symmetric
                # poses), and the rounding of NumPy's vector and scalar loops must not choose between them
                mn = total.min(axis=0)
                k = np.argmax(total <= mn + 1e-12 * (1.0 + mn), axis=0)
                word, lens = letters[k], lengths[k, cols]
                ex, ey, eth = np.zeros(len(cx)), np.zeros(len(cx)), np.zeros(len(cx))
                for j in range(MAX_PIECES):
                    ex, ey, eth = _advance(ex, ey, eth, word[:, j], lens[:, j])
                miss = np.hypot(ex - cx, ey - cy) + np.abs(wrap(eth - cp))
                ok = miss <= _END_TOL * (1.0 + np.hypot(cx, cy))
                take = pending & ok
                idx = np.arange(sl.start, sl.stop)[take]
                best[idx] = total[k, cols][take]
                best_letters[idx] = word[take]
                best_lengths[idx] = lens[take]
                pending &= ~ok
                pending &= np.isfinite(total[k, cols])
                if not pending.any():
                    break
                total[k[pending], cols[pending]] = np.inf
    return best_letters, best_lengths, best


def reeds_shepp_words(starts, radius: float):
    """The pieces of a shortest Reeds-Shepp path from each start to the goal (origin, heading 0).

    Returns ``(letters, lengths)``: ``letters`` (N, 5) int8 (``LEFT`` 1, ``STRAIGHT`` 0, ``RIGHT`` -1),
    ``lengths`` (N, 5) signed piece lengths in metres (+ forward, - backward; unused pieces 0). Our
    own solver (module docstring), vectorised; no OMPL needed.
    """
    a = _check_starts(starts)
    radius = positive("radius", radius)
    letters, lengths, _ = _solve(*_goal_in_start(a, radius))
    return letters, lengths * radius


def reeds_shepp_length(starts, radius: float, *, backend: str = "ompl") -> np.ndarray:
    """The length (m) of a shortest Reeds-Shepp path from each start (N, 3) to the goal (origin,
    heading 0) for the minimum turning radius ``radius`` (m).

    ``backend``: ``"ompl"`` (OMPL's ``ReedsSheppStateSpace``; :class:`PgrError` if it is not
    installed) or ``"pgr"`` (our own vectorised solver; the two agree, see the tests).
    """
    if backend not in BACKENDS:
        raise PgrError(f"backend = {backend!r}: unknown (allowed: {', '.join(BACKENDS)})")
    a = _check_starts(starts)
    radius = positive("radius", radius)
    if backend == "pgr":
        return _solve(*_goal_in_start(a, radius))[2] * radius
    try:
        from ompl import base as ob
    except ImportError:
        raise PgrError(OMPL_MISSING) from None
    space = ob.ReedsSheppStateSpace(radius)
    s, g = space.allocState(), space.allocState()
    g.setX(0.0)
    g.setY(0.0)
    g.setYaw(0.0)
    out = np.empty(len(a))
    dist = space.distance
    for i, (x, y, th) in enumerate(a.tolist()):
        s.setX(x)
        s.setY(y)
        s.setYaw(th)
        out[i] = dist(s, g)
    return out


# -- the path ------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ReedsSheppPath:
    """A shortest Reeds-Shepp path from ``start`` to the goal (origin, heading 0), sampled.

    ``letters``/``lengths``: the pieces (``LEFT``/``STRAIGHT``/``RIGHT``, signed length in m, zero
    pieces dropped); ``poses`` (M, 3): the poses along it, every piece end included (headings
    continuous from the start's); ``direction`` (M,): +1 forward / -1 backward, the gear of the
    motion from sample k to k + 1 (the last sample repeats the last gear); ``s`` (M,): the distance
    driven to each sample.
    """

    start: tuple[float, float, float]
    radius: float
    letters: tuple[int, ...]
    lengths: tuple[float, ...]
    poses: np.ndarray
    direction: np.ndarray
    s: np.ndarray

    @property
    def length(self) -> float:
        """The path length (m): the sum of |piece length|."""
        return float(sum(abs(v) for v in self.lengths))

    @property
    def cusps(self) -> int:
        """The number of gear changes."""
        g = [math.copysign(1.0, v) for v in self.lengths]
        return sum(1 for a, b in zip(g, g[1:], strict=False) if a != b)


def _on_piece(px, py, pth, letter: int, sig, radius: float):
    """The poses a signed distance ``sig`` (m, float or array) along a piece that starts at (px, py, pth);
    floats in, floats out."""
    sig_a = np.asarray(sig, dtype=float)
    th = np.full(sig_a.shape, float(pth))
    x, y, t = arc_step(
        np.full(sig_a.shape, float(px)), np.full(sig_a.shape, float(py)), th, sig_a, letter * sig_a / radius, 1.0
    )
    if sig_a.ndim == 0:
        return float(x), float(y), float(t)
    return x, y, t


def path_poses(start, letters, lengths, radius: float, s):
    """The poses (x, y, theta) at distances ``s`` (m, clipped to [0, length]) along a word from ``start``.

    ``letters``/``lengths`` as :func:`reeds_shepp_words` gives them for one start (lengths in m)."""
    x0, y0, th0 = (float(v) for v in start)
    s = np.clip(np.asarray(s, dtype=float), 0.0, float(np.sum(np.abs(lengths))))
    x, y, th = np.full(s.shape, x0), np.full(s.shape, y0), np.full(s.shape, th0)
    px, py, pth, done = x0, y0, th0, 0.0
    for c, ln in zip(letters, lengths, strict=True):
        a = abs(float(ln))
        if a == 0.0:
            continue
        d = math.copysign(1.0, ln)
        inside = (s >= done) & (s <= done + a)
        x[inside], y[inside], th[inside] = _on_piece(px, py, pth, int(c), d * (s[inside] - done), radius)
        px, py, pth = _on_piece(px, py, pth, int(c), d * a, radius)
        done += a
    return x, y, th


def reeds_shepp_path(start, radius: float, *, step: float = 0.01) -> ReedsSheppPath:
    """A shortest Reeds-Shepp path from ``start`` = (x, y, theta) to the goal, sampled at most every
    ``step`` metres (our own solver: OMPL's bindings do not give the pieces)."""
    a = _check_starts(start)
    if a.shape[0] != 1:
        raise PgrError("reeds_shepp_path takes one start (x, y, theta)")
    radius = positive("radius", radius)
    step = positive("step", step)
    letters, lengths = reeds_shepp_words(a, radius)
    keep = lengths[0] != 0.0
    lets, lens = tuple(int(v) for v in letters[0][keep]), tuple(float(v) for v in lengths[0][keep])
    ends = np.concatenate([[0.0], np.cumsum(np.abs(lens))])
    parts, gears = [], []
    for k, ln in enumerate(lens):
        n = max(1, math.ceil(abs(ln) / step))
        parts.append(np.linspace(ends[k], ends[k + 1], n + 1)[:-1])
        gears.append(np.full(n, math.copysign(1.0, ln)))
    s = np.concatenate([*parts, ends[-1:]])
    direction = np.concatenate([*gears, [gears[-1][-1] if gears else 1.0]])
    # sample k of piece j starts at ends[j]; evaluate each piece's samples on that piece (a cusp
    # belongs to the piece that starts there)
    x, y, th = np.empty(len(s)), np.empty(len(s)), np.empty(len(s))
    px, py, pth = (float(v) for v in a[0])
    i = 0
    for k, ln in enumerate(lens):
        n = len(parts[k])
        d = math.copysign(1.0, ln)
        x[i : i + n], y[i : i + n], th[i : i + n] = _on_piece(
            px, py, pth, lets[k], d * (s[i : i + n] - ends[k]), radius
        )
        px, py, pth = _on_piece(px, py, pth, lets[k], ln, radius)
        i += n
    x[-1], y[-1], th[-1] = px, py, pth
    return ReedsSheppPath(tuple(float(v) for v in a[0]), radius, lets, lens, np.column_stack([x, y, th]), direction, s)
