"""The smoother's settings (:class:`SmootherConfig`) and the one line that says GTSAM is missing
(:func:`require_gtsam`, :class:`SmoothingUnavailable`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pgr.library.errors import DISTRIBUTION, PgrError
from pgr.library.params import param, validate_fields

__all__ = ["ROBUST_KERNELS", "SmootherConfig", "SmoothingUnavailable", "require_gtsam"]

ROBUST_KERNELS = ("cauchy", "huber", "none")


class SmoothingUnavailable(PgrError):
    """The iSAM2 back end was asked for and GTSAM is not installed."""


def require_gtsam():
    """The ``gtsam`` module, or :class:`SmoothingUnavailable` with the one line that says how to get it."""
    try:
        import gtsam
    except ImportError:
        raise SmoothingUnavailable(
            f"--backend isam2 needs GTSAM (the 'smoothing' extra), which is not installed: "
            f"pip install '{DISTRIBUTION}[smoothing]' (or pip install gtsam)"
        ) from None
    return gtsam


def _noise_scale(key: str, doc: str) -> float:
    """A factor-noise scale of SmootherConfig, its range written once: three orders of magnitude either
    way, never so small that a factor's noise underflows to an exact constraint."""
    return param(key, doc, lo=1e-3, hi=1e3, lo_inclusive=True, default=1.0)


@dataclass(frozen=True)
class SmootherConfig:
    """Settings of the iSAM2 back end (the process and measurement noise are the EKF's; ``range_scale``,
    ``bearing_scale`` and ``odometry_scale_*`` scale them in the factors only, e.g. to the scatter of the
    residuals: :func:`factor_residuals`, :func:`robust_scale`, :func:`redundancy`)."""

    robust: str = param(
        "robust", "robust kernel of the range-bearing factors", kind="string", choices=ROBUST_KERNELS, default="cauchy"
    )
    robust_k: float = param(
        "robust_k",
        "width of the robust kernel, in standard deviations of the whitened residual",
        lo=0.0,
        hi=1e3,
        default=2.5,
    )
    node_interval: float = param(
        "node_interval",
        "longest time between two pose nodes when nothing is seen",
        units="s",
        lo=0.0,
        hi=1e4,
        default=1.0,
    )
    relinearize_threshold: float = param(
        "relinearize_threshold",
        "iSAM2 relinearises a variable whose update exceeds this",
        lo=0.0,
        hi=10.0,
        lo_inclusive=True,
        default=0.1,
    )
    relinearize_skip: int = param(
        "relinearize_skip",
        "updates between two relinearisation checks",
        kind="integer",
        lo=1,
        hi=1000,
        lo_inclusive=True,
        default=10,
    )
    odometry_floor: float = param(
        "odometry_floor",
        "standard deviation added to each axis of a pose-to-pose factor (a robot at rest has no lateral "
        "noise, and an exact constraint makes the system indeterminate)",
        units="m, rad",
        lo=0.0,
        hi=1.0,
        lo_inclusive=True,
        default=1e-3,
    )
    odometry_scale_x: float = _noise_scale(
        "odometry_scale_x",
        "factor on the standard deviation of each pose-to-pose factor along its x axis (along track; the "
        "factor's frame), the odometry noise of the vehicle model otherwise (1: the model's)",
    )
    odometry_scale_y: float = _noise_scale(
        "odometry_scale_y",
        "the same across track (the factor's y axis)",
    )
    odometry_scale_heading: float = _noise_scale(
        "odometry_scale_heading",
        "the same for the heading change",
    )
    range_scale: float = _noise_scale(
        "range_scale",
        "factor on the range standard deviation in the range-bearing factors (the association keeps the "
        "readings' own noise; 1: the readings' noise everywhere)",
    )
    bearing_scale: float = _noise_scale(
        "bearing_scale",
        "the same for the bearing standard deviation",
    )
    final_iterations: int = param(
        "final_iterations",
        "extra iSAM2 updates after the last reading (to converge the relinearisation)",
        kind="integer",
        lo=0,
        hi=100,
        lo_inclusive=True,
        default=3,
    )
    final_batch: bool = param(
        "final_batch",
        "after the last reading, the whole graph solved once more by Levenberg-Marquardt from iSAM2's "
        "estimate, to convergence: the smoothed path, the map and their covariances are that solution's "
        "(iSAM2 relinearises only the variables that moved more than the threshold at each update)",
        kind="bool",
        default=False,
    )
    map_prior_std: float = param(
        "map_prior_std",
        "standard deviation of the prior on a surveyed landmark (localisation)",
        units="m",
        lo=0.0,
        hi=1e3,
        default=1e-4,
    )
    wildfire_threshold: float = param(
        "wildfire_threshold",
        "iSAM2 stops back-substitution where the update falls below this",
        lo=0.0,
        hi=10.0,
        lo_inclusive=True,
        default=0.001,
    )
    update_every: int = param(
        "update_every",
        "pose nodes sent to iSAM2 together (1: an update at every node)",
        kind="integer",
        lo=1,
        hi=10_000,
        lo_inclusive=True,
        default=5,
    )
    gate: bool = param("gate", "gate known-association readings on the iSAM2 marginals", kind="bool", default=True)
    unknown_association: str = param(
        "unknown_association",
        "unknown association by the EKF front end run beside the smoother (ekf) or on iSAM2's joint marginals",
        kind="string",
        choices=("ekf", "marginals"),
        default="ekf",
    )
    front_end_reset: float = param(
        "front_end_reset",
        "the EKF front end's mean is replaced by the smoother's estimate this often (0: never)",
        units="s",
        lo=0.0,
        hi=1e6,
        lo_inclusive=True,
        default=10.0,
    )
    speed_scale_std: float = param(
        "speed_scale_std",
        "self-calibration: prior standard deviation of a relative correction of the first control "
        "(the speed: u0 (1 + c_v)), estimated with the path (0: not estimated)",
        lo=0.0,
        hi=1.0,
        lo_inclusive=True,
        default=0.0,
    )
    turn_scale_std: float = param(
        "turn_scale_std",
        "self-calibration: prior standard deviation of a relative correction of the second control "
        "(turn rate or steering angle: u1 (1 + c_w)) (0: not estimated)",
        lo=0.0,
        hi=1.0,
        lo_inclusive=True,
        default=0.0,
    )
    turn_bias_std: float = param(
        "turn_bias_std",
        "self-calibration: prior standard deviation of a bias added to the second control "
        "(u1 + b_w, in its units: rad/s for a turn rate, rad for a steering angle) (0: not estimated)",
        units="control units",
        lo=0.0,
        hi=10.0,
        lo_inclusive=True,
        default=0.0,
    )
    candidate_radius: float = param(
        "candidate_radius",
        "unknown association: landmarks this close to a feature's predicted position are tested against it",
        units="m",
        lo=0.0,
        hi=1e4,
        default=5.0,
    )

    def __post_init__(self) -> None:
        validate_fields(self)

    @property
    def calibration_stds(self) -> tuple[float, ...]:
        """The prior standard deviations of the estimated calibration (speed scale, turn scale, turn
        bias), the ones not estimated left out; empty: no self-calibration."""
        return tuple(v for v in (self.speed_scale_std, self.turn_scale_std, self.turn_bias_std) if v > 0)

    def calibration_columns(self, u0: float, u1: float) -> np.ndarray:
        """d (u0', u1') / d c for the estimated corrections: u0' = u0 (1 + c_v), u1' = u1 (1 + c_w) + b_w."""
        cols = []
        if self.speed_scale_std > 0:
            cols.append((u0, 0.0))
        if self.turn_scale_std > 0:
            cols.append((0.0, u1))
        if self.turn_bias_std > 0:
            cols.append((0.0, 1.0))
        return np.array(cols, dtype=float).T.reshape(2, len(cols))

    @property
    def calibration_names(self) -> tuple[str, ...]:
        names = (
            ("speed_scale", self.speed_scale_std),
            ("turn_scale", self.turn_scale_std),
            ("turn_bias", self.turn_bias_std),
        )
        return tuple(n for n, v in names if v > 0)
