"""The EKF over a run's records: predictions on every odometry interval, an update at every scan.

The loop is event-driven: odometry record k holds its control from t_k to t_(k+1); a scan that falls inside
that interval is preceded by a prediction to its time (scans before the first record are taken at the
initial pose). Dead reckoning integrates the same motion model with the same controls and no updates, so the
two are compared on equal terms. Where the motion model is a :class:`pgr.library.estimation.motion.StepModel`,
the control noise a matrix or a :class:`pgr.library.estimation.ekf_slam.StepNoise` and the times sorted, the
odometry between two scans runs in the filter's C kernel (:class:`pgr.library.estimation.kernel.OdometryRuns`,
the same bits; it sets the EKF's state as :meth:`EKFSlam.predict` does, without calling it).
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

import numpy as np

from pgr.library.errors import ParameterError
from pgr.library.estimation import kernel as _kernel
from pgr.library.estimation.association import AssociationConfig
from pgr.library.estimation.blas import one_blas_thread
from pgr.library.estimation.ekf_slam import EKFSlam, StepNoise, control_noise
from pgr.library.estimation.inputs import SlamInputs
from pgr.library.estimation.motion import StepModel
from pgr.library.estimation.result import Estimate
from pgr.library.geometry.pose import wrap

__all__ = ["FilterRecords", "filter_loop", "run_ekf", "landmark_arrays", "COV_EVERY"]

#: the filter loop keeps the pose covariance every this many odometry intervals
COV_EVERY = 200


@dataclass
class FilterRecords:
    """The filter loop's records, filled in place (by the loop, and by the kernel's odometry runs): the pose
    and the dead reckoning at each record (row k + 1 for interval k), the pose covariance at the start and
    every ``cov_every``-th interval (``cov_t``, ``pose_covs``; ``n_covs`` of them so far)."""

    poses: np.ndarray
    dead_reckoning: np.ndarray
    cov_t: np.ndarray
    pose_covs: np.ndarray
    cov_every: int
    n_covs: int = 0

    @classmethod
    def empty(cls, n_records: int, cov_every: int) -> FilterRecords:
        K = n_records
        n_cov = max(K - 1, 0) // cov_every + 1
        return cls(
            np.empty((max(K, 1), 3)), np.empty((max(K, 1), 3)), np.empty(n_cov), np.empty((n_cov, 3, 3)), cov_every
        )


def filter_loop(ekf: EKFSlam, inputs: SlamInputs, cov_every: int = COV_EVERY) -> Estimate:
    """Run ``ekf`` over the odometry and the scans of ``inputs`` (see the module docstring); returns the
    :class:`Estimate`: the pose and the dead reckoning (from the filter's pose) at every odometry record, the
    pose covariance every ``cov_every`` intervals, the map at the end. ``ekf`` holds the initial belief
    (:func:`run_ekf` makes it from ``inputs.x0``, ``inputs.P0``; a caller may add a surveyed map first);
    ``ekf.kernel_use`` says which parts ran in the C kernel.

    BLAS runs on one thread here (:func:`pgr.library.estimation.blas.one_blas_thread`).
    """
    if isinstance(cov_every, bool) or not isinstance(cov_every, int | np.integer) or cov_every < 1:
        raise ParameterError("cov_every", cov_every, "an integer >= 1")
    if not isinstance(inputs, SlamInputs):
        raise ParameterError("inputs", type(inputs).__name__, "a SlamInputs (pgr.library.estimation.inputs)")
    rec = FilterRecords.empty(inputs.n_records, int(cov_every))
    with one_blas_thread():
        used = _filter_loop(ekf, inputs, rec)
    lms, lcovs = landmark_arrays(ekf)
    return Estimate(
        backend="ekf",
        t=inputs.odo_t,
        poses=rec.poses,
        dead_reckoning=rec.dead_reckoning,
        cov_t=rec.cov_t[: rec.n_covs],
        pose_covs=rec.pose_covs[: rec.n_covs],
        scans_used=used,
        landmarks=lms,
        landmark_covs=lcovs,
        labels=list(ekf.labels),
        counts=dict(ekf.counts),
        kernel=dict(ekf.kernel_use),
    )


def run_ekf(
    inputs: SlamInputs,
    association: AssociationConfig | None = None,
    *,
    signature: bool = False,
    known_map: dict | None = None,
    cov_every: int = COV_EVERY,
) -> Estimate:
    """pgr's EKF-SLAM over ``inputs``: the filter from the initial belief, with ``association``; ``known_map``
    (label -> position) a surveyed map, held fixed (zero variance) and never grown (localisation)."""
    ekf = EKFSlam(inputs.x0, inputs.P0, signature=signature, association=association)
    if known_map is not None:
        for lab, xy in known_map.items():
            ekf.add_landmark(xy, None, lab)
        ekf.grow_map = False
    return filter_loop(ekf, inputs, cov_every)


def landmark_arrays(ekf: EKFSlam) -> tuple[np.ndarray, np.ndarray]:
    """The filter's map (N, d) and the landmarks' covariances (N, d, d), as copies."""
    n = ekf.n_landmarks
    covs = np.array([ekf.landmark_cov(j) for j in range(n)]) if n else np.empty((0, ekf.d, ekf.d))
    return ekf.landmarks().copy(), covs


def _odometry_in_python(inputs: SlamInputs) -> str:
    """Why the filter loop's odometry cannot run in the filter's C kernel ("Python: ..."), or ""."""
    M = inputs.M
    if not isinstance(inputs.motion, StepModel):
        return "Python: the motion model is not a StepModel"
    if not isinstance(M, StepNoise) and (callable(M) or np.shape(M) != (2, 2)):
        return "Python: the control noise is neither a 2 x 2 matrix nor a StepNoise"
    if not np.all(np.diff(inputs.odo_t) >= 0.0):
        return "Python: the odometry times are not sorted"
    return ""


def _kernel_odometry(ekf: EKFSlam, inputs: SlamInputs, rec: FilterRecords):
    """The kernel's odometry runs for this loop (or None), and ``ekf.kernel_use`` set."""
    fast = None
    why = _odometry_in_python(inputs)
    if not why:
        fast = _kernel.odometry_runs(inputs, rec)
        why = "" if fast is not None else f"Python: {_kernel.available()[1]}"
    ok, reason = _kernel.available()
    ekf.kernel_use = {
        "scans": "C" if ok and ekf.d == 2 else ("NumPy: " + (reason if not ok else "landmarks with a signature")),
        "odometry": "C" if fast is not None else why,
    }
    return fast


def _filter_loop(ekf: EKFSlam, inputs: SlamInputs, rec: FilterRecords) -> int:
    """The loop into ``rec``; returns the number of scans with features."""
    # plain floats in the loop: a NumPy scalar or a 3-element array per odometry step costs more than
    # the arithmetic (the motion model may return tuples: the ``*_step`` models of .motion)
    K = inputs.n_records
    odo = inputs.odo_t.tolist()
    ctl = inputs.controls[:, :2].tolist()
    st = inputs.scan_t.tolist()
    scans, labels, motion, cov_every = inputs.scans, inputs.labels, inputs.motion, rec.cov_every
    Mc = inputs.M if callable(inputs.M) else np.asarray(inputs.M, dtype=float).tolist()
    Ql = inputs.Q_rate.tolist() if np.any(inputs.Q_rate) else None

    def Q_of(dt: float):
        return None if Ql is None else [[q * dt for q in r] for r in Ql]

    def update(s: int) -> bool:
        z = scans[s]
        if len(z):
            ekf.update(z, inputs.scan_noise(s), labels=None if labels is None else labels[s], t=st[s])
        return bool(len(z))

    poses, dr = rec.poses, rec.dead_reckoning
    x = ekf.pose
    poses[0] = x
    dr[0] = x
    dr_pose = tuple(x.tolist())
    t_last = odo[0]
    s = 0
    S = len(st)
    while s < S and st[s] < t_last:  # scans before the first control: at the initial pose
        update(s)
        s += 1
    rec.cov_t[0] = t_last
    rec.pose_covs[0] = ekf.pose_cov
    ncov = 1
    fast = _kernel_odometry(ekf, inputs, rec)  # the odometry between two scans in the C kernel, where it can
    scans_used = 0
    k = 0
    while k < K - 1:
        if fast is not None:
            # intervals k .. end - 1 hold no scan (interval k from where the last scan left it), interval end holds
            # the next one: the kernel runs the former and the prediction to that scan, the scans are taken below,
            # the rest of interval end is the next run's first
            end = K - 1 if s >= S else min(max(k, bisect.bisect_right(odo, st[s]) - 1), K - 1)
            t_last, dr_pose, ncov = fast.run(ekf, k, end, st[s] if end < K - 1 else None, t_last, dr_pose, ncov)
            k = end
            if k >= K - 1:
                break
        u0, u1 = ctl[k]
        t_next = odo[k + 1]
        s0 = s
        while s < S and st[s] < t_next:
            dt = st[s] - t_last
            if dt > 0:
                new, G, V = motion(ekf.pose, u0, u1, dt)
                ekf.predict(new, G, V, control_noise(Mc, u0, u1, dt), Q_of(dt))
                t_last = st[s]
            scans_used += update(s)
            s += 1
        if fast is not None and s > s0:
            continue
        dt = t_next - t_last
        x = ekf.pose
        if dt > 0:
            new, G, V = motion(x, u0, u1, dt)
            ekf.predict(new, G, V, control_noise(Mc, u0, u1, dt), Q_of(dt))
            t_last = t_next
        h = float(x[2])
        if not -math.pi < h <= math.pi:
            x[2] = wrap(h)
        dr_pose = motion(dr_pose, u0, u1, t_next - odo[k])[0]
        poses[k + 1] = x
        dr[k + 1] = dr_pose
        if (k + 1) % cov_every == 0:
            rec.cov_t[ncov] = t_next
            rec.pose_covs[ncov] = ekf.pose_cov
            ncov += 1
        k += 1
    rec.n_covs = ncov
    return scans_used
