"""What the smoother returns: :class:`SmootherResult`, an :class:`pgr.library.estimation.result.Estimate` with
its pose nodes."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pgr.library.estimation.result import Estimate

__all__ = ["SmootherResult"]


@dataclass(kw_only=True)
class SmootherResult(Estimate):
    """What :func:`pgr.library.estimation.smoothing.smoother_loop` produced: the EKF's records (the smoothed
    path at the odometry records, its map-frame covariances at the nodes ``cov_t``, the map), the estimate
    available at each record's time (``online``, always there) and the times of the pose nodes ``node_t``."""

    backend: str = "isam2"
    node_t: np.ndarray
