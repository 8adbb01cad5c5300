"""Estimation: EKF-SLAM (Section 6.3), its motion models, data association, laser and features.

Nothing here imports plotting or the CLI. See :mod:`pgr.library.estimation.ekf_slam` for the symbol table.

A run's records are one :class:`SlamInputs` (:mod:`.inputs`); the two back ends run over them and return an
:class:`Estimate` (:mod:`.result`): the EKF's filter loop (:mod:`pgr.library.estimation.loop`, which also
chooses a back end by name) and the iSAM2 smoother (:mod:`pgr.library.estimation.smoothing`, GTSAM). The
measurement model (:mod:`.measurement`: h, its Jacobians, the bearing ``residual``), the association
(:mod:`.association`) and the new-landmark rule (:mod:`.candidates`) are the two back ends' own; ``ekf.c``
(:mod:`.kernel`) is the one hand copy of the filter's hot parts.
"""

from pgr.library.estimation.association import AssociationConfig, associate
from pgr.library.estimation.ekf_slam import EKFSlam, UpdateReport
from pgr.library.estimation.inputs import SlamInputs
from pgr.library.estimation.measurement import MeasurementNoise, predict_measurement, residual
from pgr.library.estimation.motion import StepModel, car_motion, unicycle_motion, victoria_park_motion
from pgr.library.estimation.result import Estimate

__all__ = [
    "AssociationConfig",
    "EKFSlam",
    "Estimate",
    "MeasurementNoise",
    "SlamInputs",
    "StepModel",
    "UpdateReport",
    "associate",
    "car_motion",
    "predict_measurement",
    "residual",
    "unicycle_motion",
    "victoria_park_motion",
]
