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
g, G_t, R_t        motion model           :mod:`pgr.library.estimation.motion`; ``M`` the control noise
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
  ``B = Sigma H^T`` costs O(N m). With the gain ``K = B S^-1`` the Joseph form
  ``(I - K H) Sigma (I - K H)^T + K Q K^T = Sigma - K B^T - B K^T + K S K^T`` equals
  ``Sigma - B S^-1 B^T = Sigma - Y^T Y`` with ``Y = L^-1 B^T`` (``S = L L^T``): one symmetric
  rank-km correction, O(N^2 m), applied by BLAS ``dsyrk`` to the lower triangle of Sigma, the only
  one kept (so Sigma is symmetric by construction). All features of one scan that are associated are
  applied in one joint update.
* **Prediction.** Only the pose block and the pose-map cross-covariance change: the pose block in
  floats, O(1); the cross-covariance is ``G_k ... G_1`` times its value at the last update, so the
  product of the G's is kept and applied once, when the map part is next needed (an update, a new
  landmark, ``cov``): O(N) per scan instead of per odometry step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from pgr.library.errors import ParameterError
from pgr.library.estimation import kernel as _kernel
from pgr.library.estimation.association import AssociationConfig, associate, chi2_quantile, individual_d2
from pgr.library.estimation.candidates import NewLandmarks
from pgr.library.estimation.inputs import check_belief, check_covariance, check_features, check_labels
from pgr.library.estimation.measurement import (
    MeasurementNoise,
    inverse_measurement,
    measurement_jacobians,
    predict_measurement,
    residual,
    stacked_jacobian,
)
from pgr.library.geometry.pose import wrap

__all__ = [
    "EKFSlam",
    "StepNoise",
    "control_noise",
    "MeasurementNoise",
    "UpdateReport",
    "measurement_jacobians",
    "predict_measurement",
]


@dataclass(frozen=True)
class StepNoise:
    """The control noise of one step of length ``dt`` with controls ``(u0, u1)``: a per-step floor plus a noise
    density, ``M_step + diag(q0, q1 + q2 u1^2) / dt``, so that ``V M V^T`` grows linearly with time whatever
    the odometry rate. Called as ``M(u0, u1, dt)`` (:func:`control_noise`); the filter's C kernel
    (:mod:`pgr.library.estimation.kernel`) computes the same numbers in its odometry runs. ``step`` is the 2 x 2
    ``M_step``, ``density`` ``(q0, q1, q2)`` (e.g. speed and turn-rate variances per second, and the turn's
    own share per turn rate squared)."""

    step: tuple
    density: tuple

    def __post_init__(self) -> None:
        st = np.asarray(self.step, dtype=float)
        de = np.asarray(self.density, dtype=float).reshape(-1)
        if st.shape != (2, 2) or not np.all(np.isfinite(st)):
            raise ParameterError("step", self.step, "a finite 2 x 2 control noise")
        if de.shape != (3,) or not np.all(np.isfinite(de)) or np.any(de < 0.0):
            raise ParameterError("density", self.density, "three finite numbers >= 0")
        object.__setattr__(self, "step", tuple(tuple(r) for r in st.tolist()))
        object.__setattr__(self, "density", tuple(de.tolist()))

    def __call__(self, u0: float, u1: float, dt: float) -> np.ndarray:
        (m00, m01), (m10, m11) = self.step
        q0, q1, q2 = self.density
        return np.array([[m00 + q0 / dt, m01], [m10, m11 + (q1 + q2 * u1 * u1) / dt]])


def control_noise(M, u0: float, u1: float, dt: float) -> np.ndarray:
    """The control noise of one prediction of length ``dt`` with controls ``(u0, u1)``: ``M`` itself (a
    matrix, per step), or ``M(u0, u1, dt)`` (a callable, e.g. ``M_step + M_rate(u) / dt`` for a noise
    density: then ``V M V^T`` grows linearly with time, whatever the odometry rate)."""
    return M(u0, u1, dt) if callable(M) else M


def _rows(A):
    """A small matrix as nested sequences of floats (``tolist`` for an array; sequences as they are)."""
    return A.tolist() if isinstance(A, np.ndarray) else A


def _syrk_lower(P: np.ndarray, Y: np.ndarray) -> None:
    """P -= Y^T Y on the lower triangle of P (row >= column), in place, by BLAS dsyrk."""
    from scipy.linalg.blas import dsyrk

    # P.T is the Fortran-ordered view of P; its upper triangle is P's lower one
    out = dsyrk(-1.0, Y, beta=1.0, c=P.T, trans=1, lower=0, overwrite_c=1)
    if not np.shares_memory(out, P):  # pragma: no cover (a copy was made: write it back)
        low = np.tril_indices(P.shape[0])
        P[low] = out.T[low]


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
class _JointTerms:
    nu: np.ndarray  # (k m,) the stacked innovation
    B: np.ndarray  # (n, k m) Sigma H^T
    S: np.ndarray  # (k m, k m)
    L: np.ndarray | None  # its Cholesky factor
    w: np.ndarray | None  # L^-1 nu
    nis: float  # nu^T S^-1 nu


class EKFSlam:
    """An EKF-SLAM estimator: predict with a motion model, update with range-bearing features.

    ``pose`` and ``pose_cov`` give the initial belief (6-8)-(6-9) (the map frame is the first pose's
    frame when ``pose = (0, 0, 0)`` and ``pose_cov = 0``). ``signature=True`` keeps a third state per
    landmark (the pipe or tree diameter) and expects features (r, theta, s).

    Storage: ``_P`` holds Sigma's lower triangle (row >= column; the upper one is stale); while
    predictions are pending, the pose block lives in ``_prr`` and the product of their G's in ``_phi``
    (:meth:`_sync` applies them). ``cov``, ``pose_cov`` and ``landmark_cov`` return symmetric copies.
    """

    def __init__(
        self,
        pose=(0.0, 0.0, 0.0),
        pose_cov=None,
        *,
        signature: bool = False,
        association: AssociationConfig | None = None,
    ) -> None:
        self._x, self._P = check_belief(pose, pose_cov)
        self.signature = bool(signature)
        self.d = 3 if self.signature else 2
        self.association = association or AssociationConfig()
        self._prr: tuple | None = None  # the pose block (p00, p10, p11, p20, p21, p22) while not in _P
        self._phi: tuple | None = None  # the product of the G's not yet applied to the cross-covariance
        self._version = 0  # counts the changes of the mean (the key of the predicted readings' cache)
        self._readings: tuple | None = None
        self._joint: tuple | None = None
        self.labels: list[object] = []  # external label per landmark (known association) or its index
        self.first_seen: list[float] = []
        self._candidates = NewLandmarks(self.association)
        #: False holds the map: features of landmarks not on it are counted (``unmapped``), never added
        self.grow_map = True
        self.counts = {"predictions": 0, "updates": 0, "features": 0, "associated": 0, "new": 0, "rejected": 0}
        #: where the filter loop (pgr.library.estimation.loop.filter_loop) ran the filter's parts: {"scans": "C" or
        #: "NumPy: why", "odometry": "C" or "Python: why"} (pgr.library.estimation.kernel); empty before a loop
        self.kernel_use: dict[str, str] = {}

    @classmethod
    def from_state(cls, mean, cov, *, signature: bool = False, association: AssociationConfig | None = None):
        """An EKF holding the belief ``mean`` ``[x, y, phi, landmarks...]`` with covariance ``cov`` (e.g. a
        smoother's joint marginals, for :func:`pgr.library.estimation.association.associate`)."""
        x = np.array(mean, dtype=float).reshape(-1)
        P = np.array(cov, dtype=float, order="C")  # the kernels read it in C order
        d = 3 if signature else 2
        if x.size < 3 or (x.size - 3) % d or P.shape != (x.size, x.size):
            raise ParameterError("cov", P.shape, f"({x.size}, {x.size}) for a mean of 3 + {d} N numbers")
        ekf = cls(x[:3], None, signature=signature, association=association)
        ekf._x = x
        ekf._P = P
        ekf.labels = list(range(ekf.n_landmarks))
        ekf.first_seen = [0.0] * ekf.n_landmarks
        return ekf

    # ------------------------------------------------------------------ state access
    @property
    def mean(self) -> np.ndarray:
        """The state vector itself (writable: whoever takes it may change it, so the readings predicted
        from the old one are dropped)."""
        self._version += 1
        return self._x

    @property
    def cov(self) -> np.ndarray:
        """Sigma, a symmetric copy (O(N^2))."""
        self._sync()
        L = np.tril(self._P)
        return L + np.tril(L, -1).T

    @property
    def pose(self) -> np.ndarray:
        return self._x[:3]

    @property
    def pose_cov(self) -> np.ndarray:
        """The pose block of Sigma (a symmetric 3 x 3 copy)."""
        if self._prr is not None:
            a, b, c, d, e, f = self._prr
            return np.array([[a, b, d], [b, c, e], [d, e, f]])
        (a, _, _), (b, c, _), (d, e, f) = self._P[:3, :3].tolist()  # the lower triangle
        return np.array([[a, b, d], [b, c, e], [d, e, f]])

    @property
    def n_landmarks(self) -> int:
        return (self._x.size - 3) // self.d

    def landmarks(self) -> np.ndarray:
        """(N, d) landmark estimates."""
        return self._x[3:].reshape(-1, self.d)

    def landmark_cov(self, j: int) -> np.ndarray:
        """The covariance of landmark ``j`` (a symmetric d x d copy; predictions leave it unchanged)."""
        return self.block(3 + self.d * j, self.d)

    def _lm_index(self, j: int) -> int:
        return 3 + self.d * j

    # ------------------------------------------------------------------ blocks of Sigma (lower storage)
    def block(self, i: int, d: int) -> np.ndarray:
        """Sigma[i:i+d, i:i+d], symmetric, from the lower triangle."""
        self._sync()
        B = self._P[i : i + d, i : i + d].tolist()
        return np.array([[B[r][c] if r >= c else B[c][r] for c in range(d)] for r in range(d)])

    def columns(self, idx) -> np.ndarray:
        """Sigma[:, idx] (n x len(idx)), from the lower triangle: O(n len(idx))."""
        self._sync()
        P = self._P
        out = np.empty((P.shape[0], len(idx)))
        for c, j in enumerate(np.asarray(idx, dtype=np.intp).tolist()):  # column j: row j left of the
            out[:j, c] = P[j, :j]  # diagonal, then column j from it down (2.4 x faster than a select
            out[j:, c] = P[j:, j]  # over gathered copies at a scan's 10 columns)
        return out

    def submatrix(self, idx) -> np.ndarray:
        """Sigma[ix_(idx, idx)] (symmetric), from the lower triangle."""
        self._sync()
        idx = np.asarray(idx, dtype=np.intp)
        return self._P[np.maximum.outer(idx, idx), np.minimum.outer(idx, idx)]

    def pose_landmark_blocks(self, cand: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """For the landmarks ``cand``: Sigma_rl (Nc, 3, d) and Sigma_ll (Nc, d, d)."""
        C = self.pose_landmark_cov(cand)
        return C[:, :3, 3:], C[:, 3:, 3:]

    def pose_landmark_cov(self, cand: np.ndarray) -> np.ndarray:
        """(Nc, 3 + d, 3 + d): the joint covariance of the pose and each landmark of ``cand``."""
        self._sync()
        d = self.d
        lm = 3 + d * np.asarray(cand, dtype=np.intp)[:, None] + np.arange(d)[None, :]
        idx = np.concatenate([np.broadcast_to(np.arange(3), (lm.shape[0], 3)), lm], axis=1)  # (Nc, 3 + d)
        a, b = idx[:, :, None], idx[:, None, :]
        return self._P[np.maximum(a, b), np.minimum(a, b)]

    def point_landmark_terms(self, cand: np.ndarray) -> np.ndarray:
        """For point landmarks (d = 2), the entries of Sigma a range-bearing reading of each landmark of
        ``cand`` needs, as a (9, Nc) array: Sigma(mx, px), (mx, py), (mx, phi), (my, px), (my, py),
        (my, phi), (mx, mx), (my, mx), (my, my). One gather from the lower triangle: O(Nc)."""
        self._sync()
        n = self._P.shape[0]
        i = 3 + 2 * np.asarray(cand, dtype=np.intp)
        off = np.array([0, 1, 2, n, n + 1, n + 2, 0, n, n + 1], dtype=np.intp)
        col = np.array([0, 0, 0, 0, 0, 0, 1, 1, 1], dtype=np.intp)  # the last three: columns i, i, i + 1
        flat = (i * n)[None, :] + off[:, None] + col[:, None] * i[None, :]
        return self._P.reshape(-1)[flat]

    def predicted(self, lj) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """h(X, j) with its Jacobians (:func:`predict_measurement`) for the landmarks ``lj`` at the current
        state, kept until the state changes: gating, the joint test and the update of one scan share it."""
        lj = np.asarray(lj, dtype=np.intp)
        key = (self._version, *self._x[:3].tolist())
        c = self._readings
        if c is not None and c[0] == key:
            rows = c[1][lj]
            if rows.size and rows.min() >= 0:
                return c[2][rows], c[3][rows], c[4][rows]
        out = None if self.signature else _kernel.point_readings(self._x[:3].tolist(), self.landmarks(), lj)
        zh, Hr, Hl = out if out is not None else predict_measurement(self._x[:3], self.landmarks()[lj], self.signature)
        pos = np.full(self.n_landmarks, -1, dtype=np.intp)
        pos[lj] = np.arange(lj.size)
        self._readings = (key, pos, zh, Hr, Hl)
        return zh, Hr, Hl

    def lower_sigma(self) -> np.ndarray:
        """Sigma's lower triangle: the filter's own (n, n) array (C order, rows >= columns kept), with the
        pending predictions applied. For the kernels that read it (:mod:`pgr.library.estimation.kernel`); not to be
        written."""
        self._sync()
        return self._P

    def _sync(self) -> None:
        """Apply the pending predictions to ``_P``: the pose block and the cross-covariance, O(N)."""
        if self._prr is None:
            return
        P = self._P
        a, b, c, d, e, f = self._prr
        P[:3, :3] = ((a, b, d), (b, c, e), (d, e, f))
        if P.shape[0] > 3 and self._phi is not None:
            # Sigma_mr <- Sigma_mr Phi^T, Phi = G_k ... G_1 (rows >= 3, columns 0-2: the lower triangle)
            P[3:, :3] = P[3:, :3] @ np.array(self._phi).T
        self._prr = None
        self._phi = None

    # ------------------------------------------------------------------ prediction, O(1) (+ O(N) per scan)
    def predict(self, new_pose, G, V, M, Q_add=None) -> None:
        """Prediction (6-13)-(6-17): pose <- g(u, pose); only the pose rows and columns of Sigma change.

        ``G`` = d g / d pose (3 x 3), ``V`` = d g / d u (3 x k), ``M`` the control noise (k x k),
        ``Q_add`` an optional additive pose noise (3 x 3); arrays or nested sequences of floats.
        """
        self._x[:3] = new_pose
        self._version += 1
        if self._prr is None:
            P = self._P
            a, b, c, d, e, f = P[0, 0], P[1, 0], P[1, 1], P[2, 0], P[2, 1], P[2, 2]
            a, b, c, d, e, f = float(a), float(b), float(c), float(d), float(e), float(f)
        else:
            a, b, c, d, e, f = self._prr
        (g00, g01, g02), (g10, g11, g12), (g20, g21, g22) = _rows(G)
        unit = g00 == 1.0 and g11 == 1.0 and g22 == 1.0 and g01 == 0.0 and g10 == 0.0 and g20 == 0.0 and g21 == 0.0
        if unit:  # G = I + (g02, g12, 0) e_phi^T, the motion models' form: the terms with 0 and 1 dropped
            a00, a01, a02 = a + g02 * d, b + g02 * e, d + g02 * f
            a10, a11, a12 = b + g12 * d, c + g12 * e, e + g12 * f
            n00 = a00 + a02 * g02
            n10 = a10 + a12 * g02
            n11 = a11 + a12 * g12
            n20 = d + f * g02
            n21 = e + f * g12
            n22 = f
        else:
            # A = G Sigma_rr (Sigma_rr = [[a, b, d], [b, c, e], [d, e, f]])
            a00 = g00 * a + g01 * b + g02 * d
            a01 = g00 * b + g01 * c + g02 * e
            a02 = g00 * d + g01 * e + g02 * f
            a10 = g10 * a + g11 * b + g12 * d
            a11 = g10 * b + g11 * c + g12 * e
            a12 = g10 * d + g11 * e + g12 * f
            a20 = g20 * a + g21 * b + g22 * d
            a21 = g20 * b + g21 * c + g22 * e
            a22 = g20 * d + g21 * e + g22 * f
            # A G^T, lower triangle
            n00 = a00 * g00 + a01 * g01 + a02 * g02
            n10 = a10 * g00 + a11 * g01 + a12 * g02
            n11 = a10 * g10 + a11 * g11 + a12 * g12
            n20 = a20 * g00 + a21 * g01 + a22 * g02
            n21 = a20 * g10 + a21 * g11 + a22 * g12
            n22 = a20 * g20 + a21 * g21 + a22 * g22
        # V M V^T
        Vl = _rows(V)
        Ml = _rows(M)
        if len(Ml) == 2 and len(Vl[0]) == 2:
            (m00, m01), (m10, m11) = Ml
            ms = 0.5 * (m01 + m10)
            w = []
            for v0, v1 in Vl:
                w.append((v0 * m00 + v1 * ms, v0 * ms + v1 * m11))
            (v00, v01), (v10, v11), (v20, v21) = Vl
            n00 += w[0][0] * v00 + w[0][1] * v01
            n10 += w[1][0] * v00 + w[1][1] * v01
            n11 += w[1][0] * v10 + w[1][1] * v11
            n20 += w[2][0] * v00 + w[2][1] * v01
            n21 += w[2][0] * v10 + w[2][1] * v11
            n22 += w[2][0] * v20 + w[2][1] * v21
        else:
            Vm = np.asarray(Vl, dtype=float)
            N = Vm @ np.asarray(Ml, dtype=float) @ Vm.T
            N = 0.5 * (N + N.T)
            n00 += N[0, 0]
            n10 += N[1, 0]
            n11 += N[1, 1]
            n20 += N[2, 0]
            n21 += N[2, 1]
            n22 += N[2, 2]
        if Q_add is not None:
            (q00, q01, q02), (q10, q11, q12), (q20, q21, q22) = _rows(Q_add)
            n00 += q00
            n10 += 0.5 * (q10 + q01)
            n11 += q11
            n20 += 0.5 * (q20 + q02)
            n21 += 0.5 * (q21 + q12)
            n22 += q22
        self._prr = (float(n00), float(n10), float(n11), float(n20), float(n21), float(n22))
        if self._x.size > 3:
            ph = self._phi
            if ph is None:
                self._phi = ((g00, g01, g02), (g10, g11, g12), (g20, g21, g22))
            elif unit:  # Phi <- G Phi
                r0, r1, r2 = ph
                self._phi = (
                    (r0[0] + g02 * r2[0], r0[1] + g02 * r2[1], r0[2] + g02 * r2[2]),
                    (r1[0] + g12 * r2[0], r1[1] + g12 * r2[1], r1[2] + g12 * r2[2]),
                    r2,
                )
            else:
                self._phi = tuple(
                    tuple(r0 * c0 + r1 * c1 + r2 * c2 for c0, c1, c2 in zip(*ph, strict=True))
                    for r0, r1, r2 in ((g00, g01, g02), (g10, g11, g12), (g20, g21, g22))
                )
        self.counts["predictions"] += 1

    # ------------------------------------------------------------------ update, O(N^2)
    def joint_terms(self, pairs: list[tuple[int, int]], z: np.ndarray, R: np.ndarray) -> _JointTerms:
        """The joint innovation of the hypothesis ``pairs`` = [(feature, landmark)]: ``nu``, ``B = Sigma
        H^T``, ``S = H B + Q``, its Cholesky factor ``L`` (``None`` if S is not positive definite),
        ``w = L^-1 nu`` and the joint Mahalanobis distance ``nis = w^T w``. O(N k m); kept until the state
        changes, so the joint test of an association and the update that follows share it."""
        key = (self._version, tuple(pairs))
        c = self._joint
        if c is not None and c[0] == key and c[1] is z and c[2] is R:
            return c[3]
        self._sync()
        d = self.d
        m = z.shape[1]
        fi = np.array([p[0] for p in pairs])
        lj = np.array([p[1] for p in pairs])
        zh, Hr, Hl = self.predicted(lj)
        nu = residual(z[fi], zh)
        nu_flat = nu.reshape(-1)
        jk = None if d != 2 else _kernel.point_joint(self._P, lj, Hr, Hl, R[fi], nu_flat, True)
        if jk is not None:
            B, S, L, w, nis = jk
            out = _JointTerms(nu_flat, B, S, L, w, nis)
            self._joint = (key, z, R, out)
            return out
        k = len(pairs)
        idx = np.concatenate([np.arange(3), ((3 + d * lj)[:, None] + np.arange(d)[None, :]).reshape(-1)])
        H = stacked_jacobian(Hr, Hl)  # (k m, 3 + k d): H's non-zero columns, the pose and the landmarks
        B = self.columns(idx) @ H.T  # Sigma H^T from Sigma's columns idx: O(N k m)
        S = H @ B[idx]  # H Sigma H^T
        S.reshape(k, m, k, m)[np.arange(k), :, np.arange(k), :] += R[fi]
        S = 0.5 * (S + S.T)
        from scipy.linalg.blas import dtrsv
        from scipy.linalg.lapack import dpotrf

        L, info = dpotrf(S, lower=1, clean=1)  # LAPACK directly: np.linalg's checks cost more at this size
        if info != 0 or not np.all(np.isfinite(L)):
            out = _JointTerms(nu_flat, B, S, None, None, math.inf)
        else:
            w = dtrsv(L, nu_flat, lower=1)
            out = _JointTerms(nu_flat, B, S, L, w, float(w @ w))
        self._joint = (key, z, R, out)
        return out

    def _joint_update(self, pairs: list[tuple[int, int]], z: np.ndarray, R: np.ndarray) -> tuple[float, int]:
        """Joint EKF update with the features ``pairs`` = [(feature, landmark)]; returns (NIS, dof)."""
        if not pairs:
            return math.nan, 0
        jt = self.joint_terms(pairs, z, R)
        if jt.L is None:
            return math.nan, 0
        from scipy.linalg.blas import dtrsm

        x = self._x
        # Y = L^-1 B^T (k m x n), w = L^-1 nu: the gain is K = Y^T L^-1, K nu = Y^T w
        Y = dtrsm(1.0, jt.L, jt.B.T, lower=1)
        x += Y.T @ jt.w
        x[2] = float(wrap(x[2]))
        self._version += 1
        # Sigma - K S K^T = Sigma - Y^T Y (the Joseph form with this gain), lower triangle only
        _syrk_lower(self._P, Y)
        self.counts["updates"] += 1
        return jt.nis, jt.nu.size

    def add_landmark(self, position, cov=None, label=None, t: float = 0.0) -> int:
        """Put a landmark known beforehand (a surveyed map) into the state, uncorrelated with the rest.

        ``cov`` ``None`` (or zeros) holds it fixed: with no variance and no correlation its gain is
        zero, so updates move only the pose (localisation on a given map). Returns its index.
        """
        d = self.d
        m = np.asarray(position, dtype=float).reshape(-1)
        if m.shape != (d,) or not np.all(np.isfinite(m)):
            raise ParameterError("position", position, f"{d} finite numbers")
        C = check_covariance("cov", cov, d)
        self._sync()
        n = self._x.size
        newP = np.zeros((n + d, n + d))
        newP[:n, :n] = self._P
        newP[n:, n:] = C
        self._P = newP
        self._x = np.concatenate([self._x, m])
        self._version += 1
        self.labels.append(label if label is not None else self.n_landmarks - 1)
        self.first_seen.append(t)
        return self.n_landmarks - 1

    def _augment(self, z_one: np.ndarray, R_one: np.ndarray, label, t: float) -> int:
        """Add a landmark from one feature, (6-22) with its linearised covariance. O(N^2) copy."""
        self._sync()
        x, P = self._x, self._P
        lm, Gr, Gz = inverse_measurement(x[:3], z_one, self.signature)
        n = x.size
        d = self.d
        Pll = Gr @ self.block(0, 3) @ Gr.T + Gz @ R_one @ Gz.T
        Plx = Gr @ self.columns(np.arange(3)).T  # Gr Sigma[:3, :]
        newP = np.empty((n + d, n + d))
        newP[:n, :n] = P
        newP[n:, :n] = Plx
        newP[:n, n:] = 0.0  # the upper triangle is not used
        newP[n:, n:] = 0.5 * (Pll + Pll.T)
        self._P = newP
        self._x = np.concatenate([x, lm])
        self._version += 1
        self.labels.append(label if label is not None else self.n_landmarks - 1)
        self.first_seen.append(t)
        self.counts["new"] += 1
        return self.n_landmarks - 1

    def update(self, z, R, *, labels=None, t: float = 0.0) -> UpdateReport:
        """Update with the features of one scan.

        ``z`` is ``(k, m)`` (range, bearing[, signature]) in the sensor frame, ``R`` the noise
        ``(m, m)`` or per feature ``(k, m, m)``. With ``labels`` (known association) each feature
        goes to the landmark of that label, or starts one. Without, features are associated by
        :func:`pgr.library.estimation.association.associate` (gating, NN or JCBB), unmatched ones become
        candidates and enter the map after ``confirm_count`` sightings; ambiguous ones are rejected.
        """
        z, R = check_features(z, R, self.d)
        rep = UpdateReport()
        k = z.shape[0]
        if k == 0:
            return rep
        self._sync()
        self.counts["features"] += k
        if labels is not None:
            labels = check_labels(labels, k)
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
        """The unmatched features through the new-landmark candidates (:mod:`pgr.library.estimation.candidates`);
        a confirmed one enters the map from this sighting (6-22), in the order of the features."""
        confirmed, rep.tentative = self._candidates.step(
            self._x[:3].copy(), self.pose_cov, z, R, unmatched, t, self.signature
        )
        for i, _ in confirmed:
            self._augment(z[i], R[i], None, t)
            rep.new.append(i)

    # ------------------------------------------------------------------ diagnostics
    def pose_nees(self, true_pose) -> float:
        """Normalised estimation error squared of the pose against ``true_pose``."""
        e = np.asarray(true_pose, dtype=float) - self._x[:3]
        e[2] = float(wrap(e[2]))
        return float(e @ np.linalg.solve(self.pose_cov, e))

    def check(self) -> None:
        """Raise if the state is not finite or a variance went negative (a self-test hook; Sigma is kept as
        one triangle, so it is symmetric by construction)."""
        P = self.cov
        if not (np.all(np.isfinite(self._x)) and np.all(np.isfinite(P))):
            raise FloatingPointError("EKF-SLAM state became non-finite")
        if np.any(np.diag(P) < -1e-12 * max(float(np.max(np.abs(P))), 1e-300)):
            raise FloatingPointError("EKF-SLAM covariance has a negative variance")
