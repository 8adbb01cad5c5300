"""Estimation: EKF-SLAM (Section 6.3), its motion models, data association, laser and features.

Nothing here imports plotting or the CLI. See :mod:`pgr.estimation.ekf_slam` for the symbol table.
"""

from .association import AssociationConfig, associate
from .ekf_slam import EKFSlam, UpdateReport
from .measurement import MeasurementNoise, predict_measurement
from .motion import StepModel, car_motion, unicycle_motion, victoria_park_motion

__all__ = [
    "AssociationConfig",
    "EKFSlam",
    "MeasurementNoise",
    "StepModel",
    "UpdateReport",
    "associate",
    "car_motion",
    "predict_measurement",
    "unicycle_motion",
    "victoria_park_motion",
]
