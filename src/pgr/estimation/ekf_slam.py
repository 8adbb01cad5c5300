"""EKF-SLAM of Section 6.3.1, (6-8)-(6-22), with O(N^2) updates and unknown data association.

Symbols (dissertation -> code):

=================  =====================  ======================================================
symbol             name                   meaning
=================  =====================  ======================================================
X_t, mu_t          ``mean``               augmented state [x, y, phi, m1x, m1y, (m1s), ...] (6-8)
Sigma_t            ``cov``                its covariance (6-9)
m_j                landmark ``j``         pipe centre (m) and, with ``signature=True``, its
                                          signature s (the diameter, m)
z = (r, theta, s)  ``z``                  range (m), bearing (rad), signature (6-18)
h(X, j)            ``predict_measurement``  the measurement model (6-18), :mod:`.measurement`
h_t^i, H_t^i       ``Hr``, ``Hl``         its Jacobian, split into the pose and landmark blocks
                                          (6-20)-(6-21); F_xj (6-22) is the index set
Q_t                ``R`` (per feature)    measurement noise (6-18)
g, G_t, R_t        motion model           :mod:`pgr.estimation.motion`; ``M`` the control noise
=================  =====================  ======================================================

Conventions and departures from the printed text (each is tested):

* **Bearing.** (6-18) writes ``pi/2 - phi + atan2(..)``: a scanner whose zero angle is not the
  heading (the Victoria Park convention: 0..pi, pi/2 ahead). pgr measures every bearing from the
  vehicle's heading, counter-clockwise positive: ``theta = atan2(m_y - y, m_x - x) - phi``, wrapped
  to (-pi, pi]. Loaders convert (Victoria Park: ``bearing - pi/2``); (6-22) then needs no correction.
* **Jacobian.** (6-21)'s bearing row has sign slips; the row used here is
  ``[dy/q, -dx/q, -1, -dy/q, dx/q]`` (tests compare it with central differences).
* **Prior.** (6-9) leaves landmark variances "infinite"; landmarks enter on first confirmed sight
  with (6-22) and its exact linearised covariance, so the state holds only mapped landmarks.
* **Update cost.** Only the pose and the observed landmarks' columns of the covariance enter the gain:
  ``B = Sigma H^T`` costs O(N m), and the Joseph form
  ``(I - K H) Sigma (I - K H)^T + K Q K^T = Sigma - K B^T - B K^T + K S K^T`` is one rank-2m
  correction of Sigma: O(N^2 m), never a product of full-size matrices. The identity holds for any
  gain K, so this is the Joseph form, not the short form that loses symmetry and definiteness.
  All features of one scan that are associated are applied in one joint update.
* **Prediction.** Only the pose block and the pose-map cross-covariance change: O(N).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import ParameterError
from ..geometry.pose import wrap
from .association import AssociationConfig, associate, chi2_quantile
from .measurement import MeasurementNoise, inverse_measurement, measurement_jacobians, predict_measurement

__all__ = [
    "EKFSlam",
    "control_noise",
    "MeasurementNoise",
    "UpdateReport",
    "measurement_jacobians",
    "predict_measurement",
]


_SYMMETRISE_EVERY = 20


def control_noise(M, u0: float, u1: float, dt: float) -> np.ndarray:
    """The control noise of one prediction of length ``dt`` with controls ``(u0, u1)``: ``M`` itself (a
    matrix, per step), or ``M(u0, u1, dt)`` (a callable, e.g. ``M_step + M_rate(u) / dt`` for a noise
    density: then ``V M V^T`` grows linearly with time, whatever the odometry rate)."""
    return M(u0, u1, dt) if callable(M) else M


def _rank_update(P: np.ndarray, U: np.ndarray, W: np.ndarray) -> None:
    """P += U W^T in place, with one BLAS dgemm pass over P where possible."""
    if P.flags.c_contiguous and P.dtype == np.float64 and P.shape[0] > 64:
        from scipy.linalg.blas import dgemm

        # P.T is the Fortran-ordered view of P: dgemm adds W U^T to it in place, i.e. P += U W^T
        out = dgemm(1.0, W, U, beta=1.0, c=P.T, trans_b=1, overwrite_c=1)
        if out.base is not P and out is not P.T and not np.shares_memory(out, P):  # pragma: no cover
            P[...] = out.T
    else:
        P += U @ W.T


@dataclass
class UpdateReport:
    """What one call of :meth:`EKFSlam.update` did with its features."""

    associated: list[tuple[int, int]] = field(default_factory=list)  # (feature, landmark index)
    new: list[int] = field(default_factory=list)  # feature indices that became landmarks
    tentative: list[int] = field(default_factory=list)  # features kept as unconfirmed candidates
    rejected: list[int] = field(default_factory=list)  # ambiguous (between gate and new) features
    nis: float = math.nan  # normalised innovation squared of the joint update
    dof: int = 0


@dataclass
class _Candidate:
    position: np.ndarray  # map-frame landmark (d,)
    cov: np.ndarray  # (d, d), approximate
    seen: int
    last_t: float


class EKFSlam:
    """An EKF-SLAM estimator: predict with a motion model, update with range-bearing features.

    ``pose`` and ``pose_cov`` give the initial belief (6-8)-(6-9) (the map frame is the first pose's
    frame when ``pose = (0, 0, 0)`` and ``pose_cov = 0``). ``signature=True`` keeps a third state per
    landmark (the pipe or tree diameter) and expects features (r, theta, s).
    """

    def __init__(
        self,
        pose=(0.0, 0.0, 0.0),
        pose_cov=None,
        *,
        signature: bool = False,
        association: AssociationConfig | None = None,
    ) -> None:
        p = np.asarray(pose, dtype=float).reshape(-1)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise ParameterError("pose", pose, "[x, y, phi] of finite numbers")
        self.signature = bool(signature)
        self.d = 3 if self.signature else 2
        self.association = association or AssociationConfig()
        self._x = p.copy()
        self._P = np.zeros((3, 3)) if pose_cov is None else np.array(pose_cov, dtype=float).reshape(3, 3)
        if not np.all(np.isfinite(self._P)) or np.any(np.linalg.eigvalsh(0.5 * (self._P + self._P.T)) < -1e-12):
            raise ParameterError("pose_cov", pose_cov, "a finite, symmetric positive semi-definite 3 x 3 matrix")
        self.labels: list[object] = []  # external label per landmark (known association) or its index
        self.first_seen: list[float] = []
        self._candidates: list[_Candidate] = []
        #: False holds the map: features of landmarks not on it are counted (``unmapped``), never added
        self.grow_map = True
        self.counts = {"predictions": 0, "updates": 0, "features": 0, "associated": 0, "new": 0, "rejected": 0}

    # ------------------------------------------------------------------ state access
    @property
    def mean(self) -> np.ndarray:
        return self._x

    @property
    def cov(self) -> np.ndarray:
        return self._P

    @property
    def pose(self) -> np.ndarray:
        return self._x[:3]

    @property
    def pose_cov(self) -> np.ndarray:
        return self._P[:3, :3]

    @property
    def n_landmarks(self) -> int:
        return (self._x.size - 3) // self.d

    def landmarks(self) -> np.ndarray:
        """(N, d) landmark estimates."""
        return self._x[3:].reshape(-1, self.d)

    def landmark_cov(self, j: int) -> np.ndarray:
        i = 3 + self.d * j
        return self._P[i : i + self.d, i : i + self.d]

    def _lm_index(self, j: int) -> int:
        return 3 + self.d * j

    # ------------------------------------------------------------------ prediction, O(N)
    def predict(self, new_pose, G: np.ndarray, V: np.ndarray, M: np.ndarray, Q_add: np.ndarray | None = None) -> None:
        """Prediction (6-13)-(6-17): pose <- g(u, pose); only the pose rows and columns of Sigma change.

        ``G`` = d g / d pose (3 x 3), ``V`` = d g / d u (3 x k), ``M`` the control noise (k x k),
        ``Q_add`` an optional additive pose noise (3 x 3).
        """
        P = self._P
        self._x[:3] = new_pose
        Prr = G @ P[:3, :3] @ G.T + V @ M @ V.T
        if Q_add is not None:
            Prr = Prr + Q_add
        P[:3, :3] = 0.5 * (Prr + Prr.T)
        if P.shape[0] > 3:
            cross = G @ P[:3, 3:]
            P[:3, 3:] = cross
            P[3:, :3] = cross.T
        self.counts["predictions"] += 1

    # ------------------------------------------------------------------ update, O(N^2)
    def _joint_update(self, pairs: list[tuple[int, int]], z: np.ndarray, R: np.ndarray) -> tuple[float, int]:
        """Joint EKF update with the features ``pairs`` = [(feature, landmark)]; returns (NIS, dof)."""
        if not pairs:
            return math.nan, 0
        x, P, d = self._x, self._P, self.d
        m = z.shape[1]
        lms = self.landmarks()
        fi = np.array([p[0] for p in pairs])
        lj = np.array([p[1] for p in pairs])
        zh, Hr, Hl = predict_measurement(x[:3], lms[lj], self.signature)
        nu = z[fi] - zh
        nu[:, 1] = wrap(nu[:, 1])
        k = len(pairs)
        # B = Sigma H^T, from the pose columns and each observed landmark's columns only
        B = np.empty((P.shape[0], k * m))
        Pr = P[:, :3]
        for a in range(k):
            i = self._lm_index(int(lj[a]))
            B[:, a * m : (a + 1) * m] = Pr @ Hr[a].T + P[:, i : i + d] @ Hl[a].T
        # S = H B + Q: H's non-zero columns are the pose and the observed landmark
        S = np.empty((k * m, k * m))
        Br = B[:3]
        for a in range(k):
            i = self._lm_index(int(lj[a]))
            S[a * m : (a + 1) * m] = Hr[a] @ Br + Hl[a] @ B[i : i + d]
        for a in range(k):
            S[a * m : (a + 1) * m, a * m : (a + 1) * m] += R[fi[a]]
        S = 0.5 * (S + S.T)
        nu_flat = nu.reshape(-1)
        try:
            L = np.linalg.cholesky(S)
        except np.linalg.LinAlgError:
            return math.nan, 0
        # K = B S^-1 via the Cholesky factor
        Kt = np.linalg.solve(L.T, np.linalg.solve(L, B.T))
        K = Kt.T
        w = np.linalg.solve(L, nu_flat)
        nis = float(w @ w)
        x += K @ nu_flat
        x[2] = float(wrap(x[2]))
        # Joseph form as one rank-2km correction: Sigma += [K B] [[S, -I], [-I, 0]] [K B]^T
        KS = K @ S
        U = np.concatenate([K, B], axis=1)
        W = np.concatenate([KS - B, -K], axis=1)
        _rank_update(P, U, W)
        self.counts["updates"] += 1
        if self.counts["updates"] % _SYMMETRISE_EVERY == 0:
            # the two halves round differently; restore exact symmetry now and then (an O(N^2) pass)
            P[...] = 0.5 * (P + P.T)
        return nis, k * m

    def add_landmark(self, position, cov=None, label=None, t: float = 0.0) -> int:
        """Put a landmark known beforehand (a surveyed map) into the state, uncorrelated with the rest.

        ``cov`` ``None`` (or zeros) holds it fixed: with no variance and no correlation its gain is
        zero, so updates move only the pose (localisation on a given map). Returns its index.
        """
        d = self.d
        m = np.asarray(position, dtype=float).reshape(-1)
        C = np.zeros((d, d)) if cov is None else np.asarray(cov, dtype=float).reshape(d, d)
        if m.shape != (d,) or not np.all(np.isfinite(m)):
            raise ParameterError("position", position, f"{d} finite numbers")
        if not np.all(np.isfinite(C)) or np.any(np.linalg.eigvalsh(0.5 * (C + C.T)) < -1e-12):
            raise ParameterError("cov", cov, f"a finite, symmetric positive semi-definite {d} x {d} matrix")
        n = self._x.size
        newP = np.zeros((n + d, n + d))
        newP[:n, :n] = self._P
        newP[n:, n:] = 0.5 * (C + C.T)
        self._P = newP
        self._x = np.concatenate([self._x, m])
        self.labels.append(label if label is not None else self.n_landmarks - 1)
        self.first_seen.append(t)
        return self.n_landmarks - 1

    def _augment(self, z_one: np.ndarray, R_one: np.ndarray, label, t: float) -> int:
        """Add a landmark from one feature, (6-22) with its linearised covariance. O(N^2) copy."""
        x, P = self._x, self._P
        lm, Gr, Gz = inverse_measurement(x[:3], z_one, self.signature)
        n = x.size
        d = self.d
        Pll = Gr @ P[:3, :3] @ Gr.T + Gz @ R_one @ Gz.T
        Plx = Gr @ P[:3, :]
        newP = np.empty((n + d, n + d))
        newP[:n, :n] = P
        newP[n:, :n] = Plx
        newP[:n, n:] = Plx.T
        newP[n:, n:] = 0.5 * (Pll + Pll.T)
        self._P = newP
        self._x = np.concatenate([x, lm])
        self.labels.append(label if label is not None else self.n_landmarks - 1)
        self.first_seen.append(t)
        self.counts["new"] += 1
        return self.n_landmarks - 1

    def _check_features(self, z, R):
        m = self.d
        z = np.asarray(z, dtype=float)
        if z.size == 0:
            return np.empty((0, m)), np.empty((0, m, m))
        z = np.atleast_2d(z)
        if z.shape[1] != m:
            raise ParameterError(
                "z", z.shape, f"features with {m} columns (range, bearing{', signature' if m == 3 else ''})"
            )
        if not np.all(np.isfinite(z)):
            raise ParameterError("z", "non-finite values", "finite ranges and bearings (drop bad readings first)")
        R = np.asarray(R, dtype=float)
        if R.ndim == 2:
            R = np.broadcast_to(R, (z.shape[0], m, m))
        if R.shape != (z.shape[0], m, m):
            raise ParameterError("R", R.shape, f"({m}, {m}) or ({z.shape[0]}, {m}, {m})")
        return z, R

    def update(self, z, R, *, labels=None, t: float = 0.0) -> UpdateReport:
        """Update with the features of one scan.

        ``z`` is ``(k, m)`` (range, bearing[, signature]) in the sensor frame, ``R`` the noise
        ``(m, m)`` or per feature ``(k, m, m)``. With ``labels`` (known association) each feature
        goes to the landmark of that label, or starts one. Without, features are associated by
        :func:`pgr.estimation.association.associate` (gating, NN or JCBB), unmatched ones become
        candidates and enter the map after ``confirm_count`` sightings; ambiguous ones are rejected.
        """
        z, R = self._check_features(z, R)
        rep = UpdateReport()
        k = z.shape[0]
        if k == 0:
            return rep
        self.counts["features"] += k
        if labels is not None:
            labels = list(labels)
            if len(labels) != k:
                raise ParameterError("labels", len(labels), f"one label per feature ({k})")
            index = {lab: j for j, lab in enumerate(self.labels)}
            fresh: list[int] = []
            known: list[tuple[int, int]] = []
            for i, lab in enumerate(labels):
                if lab in index:
                    known.append((i, index[lab]))
                else:
                    fresh.append(i)
            if known and self.association.known_gate:
                # the identity is known, the reading may still be an outlier: gate it
                from .association import individual_d2

                cand = np.array([j for _, j in known])
                fi = np.array([i for i, _ in known])
                d2 = individual_d2(self, z[fi], R[fi], cand)[np.arange(len(known)), np.arange(len(known))]
                gate = chi2_quantile(z.shape[1], self.association.gate_probability)
                for (i, j), v in zip(known, d2, strict=True):
                    (rep.associated if v < gate else rep.rejected).append((i, j) if v < gate else i)
            else:
                rep.associated = known
            rep.nis, rep.dof = self._joint_update(rep.associated, z, R)
            seen: dict = {}
            if not self.grow_map:
                self.counts["unmapped"] = self.counts.get("unmapped", 0) + len(fresh)
                fresh = []
            for i in fresh:
                if labels[i] in seen:  # the same new landmark twice in one scan: keep the first
                    rep.rejected.append(i)
                    continue
                seen[labels[i]] = self._augment(z[i], R[i], labels[i], t)
                rep.new.append(i)
        else:
            res = associate(self, z, R, self.association)
            rep.associated = res.pairs
            rep.rejected = res.rejected
            rep.nis, rep.dof = self._joint_update(rep.associated, z, R)
            if self.grow_map:
                self._candidates_step(z, R, res.unmatched, t, rep)
            else:
                self.counts["unmapped"] = self.counts.get("unmapped", 0) + len(res.unmatched)
        self.counts["associated"] += len(rep.associated)
        self.counts["rejected"] += len(rep.rejected)
        return rep

    # ------------------------------------------------------------------ new-landmark confirmation
    def _candidates_step(self, z, R, unmatched: list[int], t: float, rep: UpdateReport) -> None:
        cfg = self.association
        self._candidates = [c for c in self._candidates if t - c.last_t <= cfg.confirm_window]
        gate = chi2_quantile(2, cfg.gate_probability)
        pose = self._x[:3]
        Prr = self._P[:3, :3]
        used: set[int] = set()
        for i in unmatched:
            lm, Gr, Gz = inverse_measurement(pose, z[i], self.signature)
            C = Gr @ Prr @ Gr.T + Gz @ R[i] @ Gz.T
            if cfg.confirm_count <= 1:
                self._augment(z[i], R[i], None, t)
                rep.new.append(i)
                continue
            best, best_d2 = -1, math.inf
            for ci, c in enumerate(self._candidates):
                if ci in used:
                    continue
                e = lm[:2] - c.position[:2]
                S2 = C[:2, :2] + c.cov[:2, :2]
                try:
                    d2 = float(e @ np.linalg.solve(S2, e))
                except np.linalg.LinAlgError:
                    continue
                if d2 < best_d2:
                    best, best_d2 = ci, d2
            if best >= 0 and best_d2 < gate:
                c = self._candidates[best]
                used.add(best)
                c.seen += 1
                c.last_t = t
                if c.seen >= cfg.confirm_count:
                    self._augment(z[i], R[i], None, t)
                    rep.new.append(i)
                    self._candidates.pop(best)
                    used = {u if u < best else u - 1 for u in used if u != best}
                else:
                    # keep the latest sighting: the pose has moved on since the first
                    c.position, c.cov = lm, C
                    rep.tentative.append(i)
            else:
                self._candidates.append(_Candidate(lm, C, 1, t))
                used.add(len(self._candidates) - 1)
                rep.tentative.append(i)

    # ------------------------------------------------------------------ diagnostics
    def pose_nees(self, true_pose) -> float:
        """Normalised estimation error squared of the pose against ``true_pose``."""
        e = np.asarray(true_pose, dtype=float) - self._x[:3]
        e[2] = float(wrap(e[2]))
        return float(e @ np.linalg.solve(self._P[:3, :3], e))

    def check(self) -> None:
        """Raise if the state is not finite or the covariance lost its symmetry (a self-test hook)."""
        if not (np.all(np.isfinite(self._x)) and np.all(np.isfinite(self._P))):
            raise FloatingPointError("EKF-SLAM state became non-finite")
        scale = max(float(np.max(np.abs(self._P))), 1e-300)
        if float(np.max(np.abs(self._P - self._P.T))) > 1e-9 * scale:
            raise FloatingPointError("EKF-SLAM covariance is not symmetric")
