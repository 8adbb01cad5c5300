"""What a SLAM back end is run on, validated once: the initial belief, the odometry, the scans.

Symbols (dissertation -> code):

==============  ===========  ==============================================================================
symbol          name         meaning
==============  ===========  ==============================================================================
mu_0, Sigma_0   ``x0, P0``   the initial belief (6-8)-(6-9): the sensor pose ``[x, y, phi]`` and its 3 x 3
                             covariance
t_k, u_k        ``odo_t``,   odometry record k: its time (K,) and the control ``(u0, u1)`` held from t_k to
                ``controls`` t_(k+1) (at least K - 1 rows; columns beyond the second are ignored)
g               ``motion``   the motion model, ``motion(pose, u0, u1, dt) -> (pose', G, V)``: a
                             :class:`pgr.library.estimation.motion.StepModel` (which the EKF's loop runs in
                             its C kernel) or any function of that form
M_t             ``M``        the control noise: a 2 x 2 matrix per step, or ``M(u0, u1, dt)`` (e.g. a
                             :class:`pgr.library.estimation.ekf_slam.StepNoise`)
R_t             ``Q_rate``   an additive pose noise per second (3 x 3; zeros: none)
z_t             ``scan_t``,  the scans: their times (S,) and features (S arrays (n_s, m): range, bearing
                ``scans``    from the heading[, signature])
Q_t             ``R_of``     their noise: an (m, m) matrix for every feature, a function of a scan's
                             features ``R_of(z) -> (m, m) or (n, m, m)``, or one such array per scan
c_t             ``labels``   known association: one list of landmark labels per scan; ``None``: unknown
==============  ===========  ==============================================================================

:class:`SlamInputs` holds them (frozen; both back ends take it whole: the EKF's
:func:`pgr.library.estimation.loop.filter_loop` and the smoother's
:func:`pgr.library.estimation.smoothing.smoother_loop`). :func:`check_belief`, :func:`check_covariance`,
:func:`check_features` and :func:`check_labels` are the validations every estimator calls (the EKF, the
smoother, the record): a bad input is one :class:`pgr.library.errors.ParameterError` naming it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pgr.library.errors import ParameterError
from pgr.library.estimation.motion import StepModel, as_arrays

__all__ = ["SlamInputs", "check_belief", "check_covariance", "check_features", "check_labels"]


def check_covariance(name: str, C, d: int, value=None) -> np.ndarray:
    """``C`` (``None``: zeros) as a finite, symmetric positive semi-definite d x d matrix (its symmetric part),
    or a :class:`ParameterError` naming ``name`` (and ``value``, the argument as given)."""
    given = C if value is None else value
    if C is None:
        return np.zeros((d, d))
    A = np.array(C, dtype=float)
    allowed = f"a finite, symmetric positive semi-definite {d} x {d} matrix"
    if A.size != d * d:
        raise ParameterError(name, given, allowed)
    A = A.reshape(d, d)
    if not np.all(np.isfinite(A)) or np.any(np.linalg.eigvalsh(0.5 * (A + A.T)) < -1e-12):
        raise ParameterError(name, given, allowed)
    return 0.5 * (A + A.T)


def check_belief(pose, pose_cov) -> tuple[np.ndarray, np.ndarray]:
    """The initial belief (6-8)-(6-9): ``pose`` as a new (3,) array of finite numbers and ``pose_cov``
    (``None``: zeros) as :func:`check_covariance` makes it; a :class:`ParameterError` naming ``pose`` or
    ``pose_cov`` otherwise."""
    try:
        p = np.array(pose, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ParameterError("pose", pose, "[x, y, phi] of finite numbers") from None
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise ParameterError("pose", pose, "[x, y, phi] of finite numbers")
    return p, check_covariance("pose_cov", pose_cov, 3)


def check_features(z, R, m: int) -> tuple[np.ndarray, np.ndarray]:
    """The features ``z`` of one scan as a (k, m) float array (itself when it is one) and their noise ``R``
    ((m, m), or (k, m, m) per feature) as (k, m, m); (0, m) and (0, m, m) for an empty scan."""
    if not (isinstance(z, np.ndarray) and z.dtype == np.float64 and z.ndim == 2):
        z = np.atleast_2d(np.asarray(z, dtype=float))
    if z.size == 0:
        return np.empty((0, m)), np.empty((0, m, m))
    if z.shape[1] != m:
        raise ParameterError(
            "z", z.shape, f"features with {m} columns (range, bearing{', signature' if m == 3 else ''})"
        )
    if not np.all(np.isfinite(z)):
        raise ParameterError("z", "non-finite values", "finite ranges and bearings (drop bad readings first)")
    R = np.asarray(R, dtype=float)
    if R.ndim == 2 and R.shape == (m, m):
        R = np.repeat(R[None], z.shape[0], axis=0)
    if R.shape != (z.shape[0], m, m):
        raise ParameterError("R", R.shape, f"({m}, {m}) or ({z.shape[0]}, {m}, {m})")
    return z, R


def check_labels(labels, k: int) -> list:
    """The labels of a scan's ``k`` features as a list (one each), or a :class:`ParameterError`."""
    labels = list(labels)
    if len(labels) != k:
        raise ParameterError("labels", len(labels), f"one label per feature ({k})")
    return labels


@dataclass(frozen=True, eq=False, kw_only=True)
class SlamInputs:
    """The inputs of one SLAM run (one robot): the initial belief, the odometry with its motion model and
    noise, and the scans with their noise and labels (the module docstring names each). Arrays are kept as
    float arrays; :meth:`scan_noise` gives a scan's ``R`` whatever form ``R_of`` has. Validated on
    construction: sizes, finite numbers, a belief that is one."""

    x0: np.ndarray
    P0: np.ndarray
    odo_t: np.ndarray
    controls: np.ndarray
    motion: object
    M: object
    Q_rate: np.ndarray
    scan_t: np.ndarray
    scans: list
    R_of: object
    labels: list | None = None

    def __post_init__(self) -> None:
        x0, P0 = check_belief(self.x0, self.P0)
        odo_t = np.asarray(self.odo_t, dtype=float).reshape(-1)
        controls = np.asarray(self.controls, dtype=float)
        K = odo_t.size
        if K < 1:
            raise ParameterError("odo_t", "no records", "at least one odometry record")
        if controls.ndim != 2 or controls.shape[1] < 2 or controls.shape[0] < K - 1:
            raise ParameterError("controls", controls.shape, f"({max(K - 1, 0)} or more, 2) for {K} odometry records")
        if not (np.all(np.isfinite(odo_t)) and np.all(np.isfinite(controls[: max(K - 1, 0), :2]))):
            raise ParameterError("odometry", "non-finite times or controls", "finite numbers (drop bad records first)")
        if not callable(self.motion):
            raise ParameterError("motion", self.motion, "a motion model: motion(pose, u0, u1, dt) -> (pose', G, V)")
        if not callable(self.M) and not np.all(np.isfinite(np.asarray(self.M, dtype=float))):
            raise ParameterError("M", "non-finite values", "a finite control noise")
        Q = np.asarray(self.Q_rate, dtype=float)
        if not np.all(np.isfinite(Q)):
            raise ParameterError("Q_rate", "non-finite values", "a finite pose noise per second")
        if np.any(Q) and Q.shape != (3, 3):
            raise ParameterError("Q_rate", Q.shape, "a 3 x 3 pose noise per second (or zeros: none)")
        scan_t = np.asarray(self.scan_t, dtype=float).reshape(-1)
        scans = list(self.scans)
        if len(scans) != scan_t.size:
            raise ParameterError("scans", len(scans), f"one array of features per scan time ({scan_t.size})")
        if not np.all(np.isfinite(scan_t)):
            raise ParameterError("scan_t", "non-finite times", "finite scan times")
        if self.labels is not None and len(self.labels) != len(scans):
            raise ParameterError("labels", len(self.labels), f"one list of labels per scan ({len(scans)}), or None")
        for name, v in (("x0", x0), ("P0", P0), ("odo_t", odo_t), ("controls", controls), ("Q_rate", Q)):
            object.__setattr__(self, name, v)
        object.__setattr__(self, "scan_t", scan_t)
        object.__setattr__(self, "scans", scans)
        object.__setattr__(self, "_noise", self._scan_noise_table(self.R_of, len(scans)))

    @staticmethod
    def _scan_noise_table(R_of, n: int):
        """``R_of`` as (kind, value): ``("function", R_of)``, ``("matrix", R)`` or ``("per scan", [R_s])``."""
        if callable(R_of):
            return "function", R_of
        try:
            A = np.asarray(R_of, dtype=float)
        except (TypeError, ValueError):
            A = None
        allowed = "a noise matrix (m, m), one array (m, m) or (n, m, m) per scan, or a function of a scan's features"
        if A is not None and A.ndim == 2 and A.shape[0] == A.shape[1]:
            if not np.all(np.isfinite(A)):
                raise ParameterError("R_of", "non-finite values", allowed)
            return "matrix", A
        if isinstance(R_of, list | tuple) and len(R_of) == n:
            per = [np.asarray(R, dtype=float) for R in R_of]
            if any(R.ndim not in (2, 3) or not np.all(np.isfinite(R)) for R in per):
                raise ParameterError("R_of", "a per-scan list with bad entries", allowed)
            return "per scan", per
        raise ParameterError("R_of", type(R_of).__name__, allowed)

    @property
    def n_records(self) -> int:
        return int(self.odo_t.size)

    @property
    def t0(self) -> float:
        """The time of the first odometry record (where the belief holds)."""
        return float(self.odo_t[0])

    def scan_noise(self, s: int) -> np.ndarray:
        """The noise of scan ``s``'s features ((m, m) or (n, m, m))."""
        kind, value = self._noise
        if kind == "function":
            return value(self.scans[s])
        return value if kind == "matrix" else value[s]

    @property
    def motion_arrays(self):
        """``motion`` returning arrays (``(pose', G, V)`` as NumPy arrays, the same numbers), for the back ends
        that do matrix algebra on them (the smoother)."""
        return as_arrays(self.motion)

    @property
    def step_model(self) -> StepModel | None:
        """``motion`` when it is a :class:`StepModel` (the EKF's loop then runs the odometry in its C kernel)."""
        return self.motion if isinstance(self.motion, StepModel) else None
