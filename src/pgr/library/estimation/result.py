"""What a SLAM back end returns over a run's records: :class:`Estimate`, a :class:`pgr.library.results.Result`.

Both back ends return one for the same inputs (:class:`pgr.library.estimation.inputs.SlamInputs`): the EKF
(:func:`pgr.library.estimation.loop.filter_loop`) and the smoother, whose
:class:`pgr.library.estimation.smoothing.SmootherResult` adds its pose nodes. ``outcome`` is ``finished``
(every record estimated, the path and the map finite) or ``non-finite``; ``success`` is ``finished``.
``plot()`` draws the path, the dead reckoning and the map (:func:`pgr.app.plotting.slam.plot_estimate`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pgr.library.results import Result

__all__ = ["Estimate", "OUTCOMES"]

#: the outcomes of an estimate
OUTCOMES = ("finished", "non-finite")


@dataclass(kw_only=True)
class Estimate(Result):
    """The estimate of one run: at each odometry record ``t`` (K,) the pose ``poses`` (K, 3) and the dead
    reckoning of the same odometry (K, 3); the pose covariance ``pose_covs`` (E, 3, 3) at ``cov_t`` (E,); the
    map ``landmarks`` (N, d) with ``landmark_covs`` (N, d, d) and ``labels``; ``scans_used`` (the scans with
    features), the back end's ``counts``; ``online``: the smoother's estimate as the data arrived (K, 3);
    ``calibration``: the smoother's self-calibration, name -> (estimate, standard deviation); ``kernel``: the
    EKF's parts that ran in its C kernel (:attr:`pgr.library.estimation.ekf_slam.EKFSlam.kernel_use`)."""

    backend: str
    t: np.ndarray
    poses: np.ndarray
    dead_reckoning: np.ndarray
    cov_t: np.ndarray
    pose_covs: np.ndarray
    scans_used: int
    landmarks: np.ndarray
    landmark_covs: np.ndarray
    labels: list
    counts: dict = field(default_factory=dict)
    online: np.ndarray | None = None
    calibration: dict = field(default_factory=dict)
    kernel: dict = field(default_factory=dict)
    outcome: str = ""

    def __post_init__(self) -> None:
        finite = bool(np.all(np.isfinite(self.poses)) and np.all(np.isfinite(self.landmarks)))
        if not self.outcome:
            self.outcome = OUTCOMES[0] if finite else OUTCOMES[1]
        if not self.message:
            self.message = (
                f"{self.backend}: {self.t.size} odometry records, {self.scans_used} scans with features, "
                f"{self.landmarks.shape[0]} landmarks" + ("" if finite else "; the estimate is not finite")
            )

    @property
    def success(self) -> bool:
        return self.outcome == OUTCOMES[0]
