"""What a SLAM run on a dataset produced (:class:`SlamRun`, :class:`TeamRun`) and the error metrics the
datasets share: the rigid 2-D fit of a path onto its reference, interpolation at the reference's times, RMS."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from pgr.library.estimation.result import OUTCOMES, Estimate
from pgr.library.results import Result

__all__ = ["SlamRun", "TeamRun", "rigid_align", "interp_xy", "rmse", "START_POSE_VARIANCE"]

#: the variances of the start pose in the dataset runs (x, y in m^2, phi in rad^2): the start is a GPS fix or
#: the Vicon pose, taken as known to a millimetre and a milliradian
START_POSE_VARIANCE = (1e-6, 1e-6, 1e-6)


@dataclass(kw_only=True)
class SlamRun(Result):
    """What a dataset run produced: the estimate (the pose at every odometry record ``t``, dead reckoning, the
    map with its covariances and labels, the pose covariance at ``cov_t``; the smoother's online estimate), the
    reference it is measured against (``reference`` (G, 2) at ``reference_t``: GPS, Vicon or a bag's ground
    truth, called ``reference_label``; ``reference_landmarks``: a surveyed map) and the result: ``metrics``
    (``position_rmse_m`` and the rest), ``counts``, the ``alignment`` the errors are taken after, the filter's
    ``seconds``. ``time_origin``: the dataset's own time of t = 0 (MRCLAM: the Unix time of the first odometry
    record). ``success``: the estimate finished and its position error is a number. Built by
    :meth:`from_estimate`."""

    dataset: str
    backend: str = "ekf"
    mode: str = "slam"
    t: np.ndarray
    poses: np.ndarray
    dead_reckoning: np.ndarray
    landmarks: np.ndarray
    landmark_covs: np.ndarray
    labels: list
    pose_covs: np.ndarray
    cov_t: np.ndarray
    reference_t: np.ndarray
    reference: np.ndarray
    reference_label: str = "reference"
    metrics: dict = field(default_factory=dict)
    counts: dict = field(default_factory=dict)
    alignment: dict = field(default_factory=dict)
    seconds: float = 0.0
    reference_landmarks: dict = field(default_factory=dict)
    online: np.ndarray | None = None
    time_origin: float = 0.0
    kernel: dict = field(default_factory=dict)
    outcome: str = OUTCOMES[0]

    def __post_init__(self) -> None:
        if not self.message:
            m = self.metrics
            self.message = (
                f"{self.dataset} ({self.backend}): position RMS error {m.get('position_rmse_m', math.nan):.3f} m "
                f"against {self.reference_label} (dead reckoning {m.get('dead_reckoning_rmse_m', math.nan):.3f} m), "
                f"{self.landmarks.shape[0]} landmarks"
            )

    @property
    def success(self) -> bool:
        return self.outcome == OUTCOMES[0] and math.isfinite(self.metrics.get("position_rmse_m", math.nan))

    @classmethod
    def from_estimate(cls, est: Estimate, *, counts: dict | None = None, **fields) -> SlamRun:
        """The run of a back end's estimate: its records, its outcome and its counts with ``counts`` added;
        ``fields``: the dataset's (``dataset``, ``reference_t``, ``reference``, ``metrics``, ``alignment``,
        ``seconds``, ...; ``t`` defaults to the estimate's)."""
        fields.setdefault("t", est.t)
        return cls(
            backend=est.backend,
            poses=est.poses,
            dead_reckoning=est.dead_reckoning,
            landmarks=est.landmarks,
            landmark_covs=est.landmark_covs,
            labels=est.labels,
            pose_covs=est.pose_covs,
            cov_t=est.cov_t,
            online=est.online,
            kernel=est.kernel,
            outcome=est.outcome,
            counts={**est.counts, **(counts or {})},
            **fields,
        )


@dataclass(kw_only=True)
class TeamRun(Result):
    """What :func:`pgr.studies.dataset_runs.run_mrclam_team` produced: one :class:`SlamRun` per robot of
    ``robots`` (each with the shared map), the team's ``metrics``, its wall and CPU seconds. ``success``: every
    robot's run succeeded."""

    robots: list[int]
    runs: list[SlamRun]
    metrics: dict = field(default_factory=dict)
    seconds: float = 0.0
    cpu_seconds: float = 0.0
    outcome: str = ""

    def __post_init__(self) -> None:
        if not self.outcome:  # finished when every robot's estimate did
            self.outcome = OUTCOMES[0] if all(r.outcome == OUTCOMES[0] for r in self.runs) else OUTCOMES[1]
        if not self.message:
            per = ", ".join(
                f"robot {k} {r.metrics.get('position_rmse_m', math.nan):.3f} m"
                for k, r in zip(self.robots, self.runs, strict=True)
            )
            self.message = f"a team of {len(self.robots)} in one smoother: position RMS error {per}"

    @property
    def success(self) -> bool:
        return self.outcome == OUTCOMES[0] and all(r.success for r in self.runs)


def rigid_align(src: np.ndarray, dst: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotation ``Rm`` and translation ``tv`` minimising sum |Rm src_i + tv - dst_i|^2 (no scale; Umeyama 1991)."""
    mu_s = src.mean(axis=0)
    mu_d = dst.mean(axis=0)
    C = (dst - mu_d).T @ (src - mu_s)
    U, _, Vt = np.linalg.svd(C)
    D = np.diag([1.0, np.sign(np.linalg.det(U @ Vt))])
    Rm = U @ D @ Vt
    return Rm, mu_d - Rm @ mu_s


def interp_xy(t: np.ndarray, poses: np.ndarray, tq: np.ndarray) -> np.ndarray:
    """The positions of ``poses`` (at ``t``) interpolated at the times ``tq``: (len(tq), 2)."""
    return np.column_stack([np.interp(tq, t, poses[:, 0]), np.interp(tq, t, poses[:, 1])])


def rmse(a: np.ndarray, b: np.ndarray) -> float:
    """The RMS distance between the rows of two position arrays (NaN for none)."""
    return float(np.sqrt(np.mean(np.sum((a - b) ** 2, axis=1)))) if len(a) else math.nan
