"""Data association for EKF-SLAM with unknown correspondences: gating, nearest neighbour and JCBB.

Section 6.3.2 only says "associate, ignore fake features, add new ones". pgr makes that precise:

1. **Gating.** Each feature i and mapped landmark j get the innovation ``nu_ij`` and its covariance
   ``S_ij = H_j Sigma H_j^T + Q_i``; the pair is *individually compatible* when the Mahalanobis
   distance ``D2_ij = nu^T S^-1 nu`` is below the chi-square quantile ``chi2(m, gate_probability)``.
2. **Pairing.** ``nn``: greedy one-to-one nearest neighbour by D2. ``jcbb``: joint compatibility
   branch and bound (Neira and Tardos, IEEE T-RA 2001), the hypothesis with the most pairings whose
   *joint* innovation passes ``chi2(m p, gate_probability)``, ties broken by the smaller joint D2.
   JCBB rejects pairings that are each plausible but together inconsistent (two features on one
   landmark, a shifted scan); its search stops after ``max_nodes`` nodes and falls back to NN.
   With ``ambiguity_separation`` > 0, a feature whose individual gate holds two landmarks whose means
   lie more than that many metres apart is left out of the pairing and rejected: the pose is too
   uncertain to tell which one it saw (after a long stretch without readings, a heading 0.3 rad off
   turns a landmark 6 m away into one 2 m beside it). Landmarks closer together than that (duplicates,
   a cluster's members) do not make a feature ambiguous. With ``ambiguity_joint_features`` = n > 0
   and JCBB, a scan with n or more features inside some landmark's gate keeps its ambiguous features in
   the joint search instead: the other features of the scan pin the pose, and JCBB pairs an ambiguous
   feature only with a landmark that agrees with them (on a surveyed map, where the landmarks are
   certain, that test is sharp). If the search runs out of nodes, the nearest-neighbour fallback leaves
   the ambiguous features out as before.
3. **New or spurious.** An unpaired feature far from every landmark (all ``D2_ij`` above
   ``chi2(m, new_landmark_probability)``) is a new-landmark candidate: it enters the map after
   ``confirm_count`` sightings within ``confirm_window`` seconds (:class:`pgr.library.estimation.EKFSlam`).
   An unpaired feature near a landmark is ambiguous and rejected (a fake feature): near in D2, or
   (``new_landmark_separation`` > 0) with its position, from the current pose, within that many metres
   of a mapped landmark's mean. With ``new_landmark_distance`` > 0, an unpaired feature outside every
   gate whose position lies farther than that from every mapped landmark's mean is a candidate even
   when its D2 is below the new-landmark threshold: once the pose is uncertain, no D2 is large, and
   without the rule a landmark 2 m beside a mapped one is rejected for as long as the uncertainty
   lasts, which, with no other landmark in view, is for ever.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from pgr.library.errors import ParameterError
from pgr.library.estimation import kernel as _kernel
from pgr.library.estimation.measurement import residual, stacked_jacobian
from pgr.library.params import param, positive, real, validate_fields

__all__ = ["AssociationConfig", "AssociationResult", "associate", "chi2_quantile", "METHODS"]

METHODS = ("nn", "jcbb")


@lru_cache(maxsize=64)
def chi2_quantile(dof: int, probability: float) -> float:
    """The chi-square quantile: P(X <= q) = probability for X ~ chi2(dof)."""
    if dof == 2:
        return -2.0 * math.log1p(-probability)
    from scipy.special import chdtri

    return float(chdtri(dof, 1.0 - probability))


@dataclass(frozen=True)
class AssociationConfig:
    """How features are matched to landmarks when their identities are unknown."""

    method: str = "jcbb"
    gate_probability: float = 0.99
    new_landmark_probability: float = 0.99999
    confirm_count: int = 2
    confirm_window: float = 5.0  # s
    search_radius: float = 10.0  # m beyond the longest feature range: landmarks considered
    max_nodes: int = 2000
    known_gate: bool = True  # with known association, still reject readings outside the gate
    new_landmark_separation: float = param(
        "new_landmark_separation",
        "an unpaired feature whose position lies this close to a mapped landmark's mean is rejected, not a "
        "new-landmark candidate (0: no such rule)",
        units="m",
        lo=0.0,
        hi=100.0,
        lo_inclusive=True,
        default=0.0,
    )
    new_landmark_distance: float = param(
        "new_landmark_distance",
        "an unpaired feature outside every landmark's gate whose position lies farther than this from every "
        "mapped landmark's mean is a new-landmark candidate, even when its Mahalanobis distance to one is "
        "below the new-landmark threshold (0: no such rule)",
        units="m",
        lo=0.0,
        hi=100.0,
        lo_inclusive=True,
        default=0.0,
    )
    ambiguity_separation: float = param(
        "ambiguity_separation",
        "a feature whose individual gate holds two landmarks whose means lie farther apart than this is "
        "ambiguous: rejected, neither paired nor a new-landmark candidate (0: no such rule)",
        units="m",
        lo=0.0,
        hi=100.0,
        lo_inclusive=True,
        default=0.0,
    )
    ambiguity_joint_features: int = param(
        "ambiguity_joint_features",
        "with JCBB, in a scan with at least this many features inside some landmark's gate an ambiguous "
        "feature is not rejected but left to the joint test, which pairs it only with a landmark that agrees "
        "with the scan's other features (0: ambiguous features are always rejected; 1: never, the same as no "
        "ambiguity rule with JCBB; only with method jcbb)",
        kind="integer",
        lo=0,
        hi=10_000,
        lo_inclusive=True,
        default=0,
    )

    def __post_init__(self) -> None:
        validate_fields(self)
        if self.method not in METHODS:
            raise ParameterError("method", self.method, " / ".join(METHODS))
        for name in ("gate_probability", "new_landmark_probability"):
            v = real(name, getattr(self, name))
            if not (0.5 <= v < 1.0):
                raise ParameterError(name, v, "0.5 <= value < 1")
            object.__setattr__(self, name, v)
        if self.new_landmark_probability < self.gate_probability:
            raise ParameterError(
                "new_landmark_probability",
                self.new_landmark_probability,
                f">= gate_probability ({self.gate_probability})",
            )
        c = self.confirm_count
        if isinstance(c, bool) or not isinstance(c, int) or not (1 <= c <= 100):
            raise ParameterError("confirm_count", c, "an integer 1 <= confirm_count <= 100")
        object.__setattr__(self, "confirm_window", positive("confirm_window", self.confirm_window, 1e6))
        object.__setattr__(self, "search_radius", positive("search_radius", self.search_radius, 1e6))
        n = self.max_nodes
        if isinstance(n, bool) or not isinstance(n, int) or not (1 <= n <= 10_000_000):
            raise ParameterError("max_nodes", n, "an integer 1 <= max_nodes <= 1e7")
        if self.ambiguity_joint_features > 0 and self.method != "jcbb":
            raise ParameterError(
                "ambiguity_joint_features", self.ambiguity_joint_features, '0 unless method is "jcbb" (the joint test)'
            )


@dataclass
class AssociationResult:
    pairs: list[tuple[int, int]] = field(default_factory=list)
    unmatched: list[int] = field(default_factory=list)  # new-landmark candidates
    rejected: list[int] = field(default_factory=list)  # ambiguous or jointly incompatible
    d2: np.ndarray | None = None  # (k, Nc) individual Mahalanobis distances
    candidates: np.ndarray | None = None  # landmark indices of the D2 columns
    nodes: int = 0


def _solve_quadratic(S: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """nu^T S^-1 nu over the leading axes of ``S`` (..., m, m) and ``nu`` (..., m); closed form for m = 2
    (``S`` symmetric positive definite; infinite where it is not)."""
    if S.shape[-1] == 2:
        a, b, d = S[..., 0, 0], S[..., 1, 0], S[..., 1, 1]
        x, y = nu[..., 0], nu[..., 1]
        det = a * d - b * b
        q = d * x * x - 2.0 * b * x * y + a * y * y
        return np.divide(q, det, out=np.full(q.shape, np.inf), where=det > 0.0)
    sol = np.linalg.solve(S, nu[..., None])[..., 0]
    return np.einsum("...m,...m->...", nu, sol)


def _innovation_cov(ekf, Hr: np.ndarray, Hl: np.ndarray, cand: np.ndarray) -> np.ndarray:
    """(Nc, m, m) H Sigma H^T of each candidate landmark's reading (without the reading noise)."""
    H = np.concatenate([Hr, Hl], axis=2)  # (Nc, m, 3 + d): the pose and the landmark columns
    return H @ ekf.pose_landmark_cov(cand) @ np.transpose(H, (0, 2, 1))


def individual_d2(ekf, z: np.ndarray, R: np.ndarray, cand: np.ndarray) -> np.ndarray:
    """(k, Nc) Mahalanobis distances of every feature to every candidate landmark."""
    zh, Hr, Hl = ekf.predicted(cand)
    if ekf.d == 2:
        return _point_d2(ekf, z, R, cand, zh, Hl)
    S = _innovation_cov(ekf, Hr, Hl, cand)[None, :, :, :] + R[:, None, :, :]  # (k, Nc, m, m)
    return _solve_quadratic(S, residual(z[:, None, :], zh[None, :, :]))


def _point_d2(ekf, z, R, cand, zh, Hl) -> np.ndarray:
    """:func:`individual_d2` for point landmarks in closed form: the reading depends on the pose and the
    landmark only through ``w = (m - p, phi)``, ``z = A w`` with ``A = [[J, 0], [J, -1]]`` row-wise
    (``J = Hl``), so ``S = A Cov(w) A^T + R`` with ``Cov(w)`` from nine entries of Sigma per landmark.
    ``ekf.c``'s ``pgr_point_d2`` is its copy (the same bits), which runs where it is built."""
    out = _kernel.point_d2(ekf.lower_sigma(), cand, zh, Hl, z, R)
    if out is not None:
        return out
    mxpx, mxpy, mxph, mypx, mypy, myph, mxmx, mymx, mymy = ekf.point_landmark_terms(cand)
    (pxx, pxy, pxh), (_, pyy, pyh), (_, _, phh) = ekf.pose_cov.tolist()
    cxx = mxmx - 2.0 * mxpx + pxx
    cxy = mymx - mxpy - mypx + pxy
    cyy = mymy - 2.0 * mypy + pyy
    chx = mxph - pxh
    chy = myph - pyh
    a0, a1, b0, b1 = Hl[:, 0, 0], Hl[:, 0, 1], Hl[:, 1, 0], Hl[:, 1, 1]
    s00 = a0 * (a0 * cxx + a1 * cxy) + a1 * (a0 * cxy + a1 * cyy)
    s10 = b0 * (a0 * cxx + a1 * cxy) + b1 * (a0 * cxy + a1 * cyy) - (a0 * chx + a1 * chy)
    s11 = b0 * (b0 * cxx + b1 * cxy) + b1 * (b0 * cxy + b1 * cyy) - 2.0 * (b0 * chx + b1 * chy) + phh
    S00 = s00[None, :] + R[:, 0, 0, None]
    S10 = s10[None, :] + (0.5 * (R[:, 1, 0] + R[:, 0, 1]))[:, None]
    S11 = s11[None, :] + R[:, 1, 1, None]
    nu = residual(z[:, None, :], zh[None, :, :])  # (k, Nc, 2)
    x, y = nu[..., 0], nu[..., 1]
    det = S00 * S11 - S10 * S10
    q = S11 * x * x - 2.0 * S10 * x * y + S00 * y * y
    return np.divide(q, det, out=np.full(q.shape, np.inf), where=det > 0.0)


def joint_d2(ekf, pairs: list[tuple[int, int]], z: np.ndarray, R: np.ndarray, keep: bool = False) -> float:
    """Joint Mahalanobis distance of a hypothesis (the pairs' stacked innovation). ``keep``: through
    :meth:`EKFSlam.joint_terms` (O(N), kept for the update that follows) instead of the small joint block
    of Sigma (JCBB's many trial hypotheses)."""
    if not pairs:
        return 0.0
    if keep:
        return ekf.joint_terms(pairs, z, R).nis
    d = ekf.d
    m = z.shape[1]
    fi = np.array([p[0] for p in pairs])
    lj = np.array([p[1] for p in pairs])
    zh, Hr, Hl = ekf.predicted(lj)
    nu = residual(z[fi], zh)
    if d == 2:  # ekf.c: S and its Cholesky factor from the joint block (inf where S is not positive definite)
        jk = _kernel.point_joint(ekf.lower_sigma(), lj, Hr, Hl, R[fi], nu.reshape(-1), False)
        if jk is not None:
            return jk[4]
    p = len(pairs)
    idx = np.concatenate([np.arange(3), (3 + d * lj[:, None] + np.arange(d)[None, :]).reshape(-1)])
    Psub = ekf.submatrix(idx)
    H = stacked_jacobian(Hr, Hl)
    S = H @ Psub @ H.T
    S.reshape(p, m, p, m)[np.arange(p), :, np.arange(p), :] += R[fi]
    v = nu.reshape(-1)
    from scipy.linalg.blas import dtrsv
    from scipy.linalg.lapack import dpotrf

    # Cholesky, as EKFSlam.joint_terms and ekf.c: inf where S is not positive definite (the joint test fails)
    L, info = dpotrf(0.5 * (S + S.T), lower=1, clean=1)
    if info != 0 or not np.all(np.isfinite(L)):
        return math.inf
    w = dtrsv(L, v, lower=1)
    return float(w @ w)


def _nearest_neighbour(d2: np.ndarray, gate: float) -> list[tuple[int, int]]:
    k, nc = d2.shape
    order = np.argsort(d2, axis=None)
    used_f: set[int] = set()
    used_l: set[int] = set()
    pairs = []
    for flat in order:
        i, j = divmod(int(flat), nc)
        if d2[i, j] >= gate:
            break
        if i in used_f or j in used_l:
            continue
        used_f.add(i)
        used_l.add(j)
        pairs.append((i, j))
    return sorted(pairs)


def _jcbb(ekf, z, R, d2, cand, gate_p: float, max_nodes: int):
    k = d2.shape[0]
    m = z.shape[1]
    gate = chi2_quantile(m, gate_p)
    options = [[int(j) for j in np.argsort(d2[i]) if d2[i, j] < gate] for i in range(k)]
    best: list = [[], math.inf]
    nodes = 0
    budget_hit = False

    def pairings(h):
        return sum(1 for _, j in h if j is not None)

    def rec(h: list, i: int, used: set, jd2: float) -> None:
        nonlocal nodes, budget_hit
        nodes += 1
        if nodes > max_nodes:
            budget_hit = True
            return
        if i == k:
            p = pairings(h)
            bp = pairings(best[0])
            if p > bp or (p == bp and p > 0 and jd2 < best[1]):
                best[0], best[1] = list(h), jd2
            return
        for j in options[i]:
            if j in used:
                continue
            trial = [(f, int(cand[c])) for f, c in h if c is not None] + [(i, int(cand[j]))]
            jd = joint_d2(ekf, trial, z, R)
            if jd < chi2_quantile(m * len(trial), gate_p):
                rec(h + [(i, j)], i + 1, used | {j}, jd)
            if budget_hit:
                return
        if pairings(h) + (k - i - 1) >= max(pairings(best[0]), 1) or not best[0]:
            rec(h + [(i, None)], i + 1, used, jd2)

    rec([], 0, set(), 0.0)
    if budget_hit:
        return None, nodes
    return sorted((f, c) for f, c in best[0] if c is not None), nodes


def associate(ekf, z: np.ndarray, R: np.ndarray, cfg: AssociationConfig) -> AssociationResult:
    """Pair the features ``z`` (k, m) with the landmarks of ``ekf`` (see the module docstring)."""
    k, m = z.shape
    res = AssociationResult()
    n = ekf.n_landmarks
    if n == 0:
        res.unmatched = list(range(k))
        return res
    lms = ekf.landmarks()
    dist = np.hypot(lms[:, 0] - ekf.pose[0], lms[:, 1] - ekf.pose[1])
    cand = np.flatnonzero(dist <= float(np.max(z[:, 0])) + cfg.search_radius)
    if cand.size == 0:
        res.unmatched = list(range(k))
        return res
    d2 = individual_d2(ekf, z, R, cand)
    res.d2, res.candidates = d2, cand
    gate = chi2_quantile(m, cfg.gate_probability)
    nearest = np.min(d2, axis=1).tolist()
    ambiguous = _ambiguous(d2 < gate, lms[cand], cfg.ambiguity_separation)
    masked = d2
    if any(ambiguous):
        masked = d2.copy()
        masked[ambiguous] = math.inf  # neither paired nor new: rejected below
    # with enough gated features in the scan the others pin the pose and JCBB may pair an ambiguous one
    # (ambiguity_joint_features); the nearest-neighbour fallback never does
    gated = int(np.count_nonzero(np.any(d2 < gate, axis=1)))
    d2 = d2 if cfg.method == "jcbb" and 0 < cfg.ambiguity_joint_features <= gated else masked
    pairs_c = None
    if cfg.method == "jcbb":
        compat = d2 < gate
        nn = _nearest_neighbour(d2, gate)
        # at most one candidate per feature and one feature per candidate: then (and only then) the greedy
        # nearest neighbour takes every compatible pair (its pairs have distinct rows and columns)
        one_to_one = int(np.count_nonzero(compat)) == len(nn)
        trial = [(i, int(cand[c])) for i, c in nn]
        joint_gate = chi2_quantile(m * max(len(trial), 1), cfg.gate_probability)
        if one_to_one and joint_d2(ekf, trial, z, R, keep=True) < joint_gate:
            pairs_c = nn  # every feature has at most one candidate and together they agree: JCBB's answer
        else:
            pairs_c, res.nodes = _jcbb(ekf, z, R, d2, cand, cfg.gate_probability, cfg.max_nodes)
    if pairs_c is None:
        pairs_c = _nearest_neighbour(masked, gate)
    res.pairs = [(i, int(cand[c])) for i, c in pairs_c]
    paired = {i for i, _ in pairs_c}
    new_t = chi2_quantile(m, cfg.new_landmark_probability)
    sep, far_d = cfg.new_landmark_separation, cfg.new_landmark_distance
    mapped = _mapped_distance(ekf, z, lms) if sep > 0.0 or far_d > 0.0 else None
    close = [False] * k if sep <= 0.0 else (mapped < sep).tolist()
    far = [False] * k if far_d <= 0.0 else (mapped > far_d).tolist()
    for i in range(k):
        if i in paired:
            continue
        if (nearest[i] > new_t or (far[i] and nearest[i] >= gate)) and not close[i] and not ambiguous[i]:
            res.unmatched.append(i)
        else:
            res.rejected.append(i)
    return res


def _ambiguous(compat: np.ndarray, lms: np.ndarray, separation: float) -> np.ndarray:
    """Per feature: do two of the landmarks in its individual gate (``compat`` (k, Nc), ``lms`` the
    candidates' means) lie more than ``separation`` apart? (All False when ``separation`` is 0.)"""
    k = compat.shape[0]
    out = np.zeros(k, dtype=bool)
    if separation <= 0.0:
        return out
    for i in np.flatnonzero(compat.sum(axis=1) >= 2).tolist():
        p = lms[compat[i], :2]
        gap = np.hypot(p[:, None, 0] - p[None, :, 0], p[:, None, 1] - p[None, :, 1])
        out[i] = bool(np.max(gap) > separation)
    return out


def _mapped_distance(ekf, z: np.ndarray, lms: np.ndarray) -> np.ndarray:
    """Per feature: the distance from its position (from the current pose) to the nearest mapped
    landmark's mean."""
    x, y, h = ekf.pose.tolist()
    fx = x + z[:, 0] * np.cos(h + z[:, 1])
    fy = y + z[:, 0] * np.sin(h + z[:, 1])
    return np.min(np.hypot(fx[:, None] - lms[None, :, 0], fy[:, None] - lms[None, :, 1]), axis=1)
