"""Estimation: EKF-SLAM (Section 6.3), its motion models, data association, laser and features.

Nothing here imports plotting or the CLI. See :mod:`pgr.library.estimation.ekf_slam` for the symbol table.
"""

from pgr.library.estimation.association import AssociationConfig, associate
from pgr.library.estimation.ekf_slam import EKFSlam, UpdateReport
from pgr.library.estimation.measurement import MeasurementNoise, predict_measurement
from pgr.library.estimation.motion import StepModel, car_motion, unicycle_motion, victoria_park_motion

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
