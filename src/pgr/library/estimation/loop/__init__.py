"""A SLAM back end over a run's records: the EKF's filter loop (:mod:`.ekf`), or the iSAM2 smoother.

Both take the same inputs, a :class:`pgr.library.estimation.inputs.SlamInputs` (the initial belief, the
odometry with its motion model and noise, the scans with their noise and labels), and return a
:class:`pgr.library.estimation.result.Estimate`; :func:`estimate` runs the one named by ``backend``:

* ``ekf``: pgr's EKF-SLAM (:func:`pgr.library.estimation.loop.ekf.run_ekf`, :func:`filter_loop`);
* ``isam2``: every pose and reading smoothed by iSAM2 (:func:`pgr.library.estimation.smoothing.smoother_loop`;
  needs GTSAM, the ``smoothing`` extra).
"""

from __future__ import annotations

from pgr.library.errors import ParameterError
from pgr.library.estimation.association import AssociationConfig
from pgr.library.estimation.inputs import SlamInputs
from pgr.library.estimation.loop.ekf import COV_EVERY, FilterRecords, filter_loop, landmark_arrays, run_ekf
from pgr.library.estimation.result import Estimate

__all__ = [
    "BACKENDS",
    "COV_EVERY",
    "FilterRecords",
    "check_backend",
    "estimate",
    "filter_loop",
    "landmark_arrays",
    "run_ekf",
]

#: ``ekf``: pgr's EKF-SLAM (:mod:`pgr.library.estimation.ekf_slam`); ``isam2``: the smoother
#: (:mod:`pgr.library.estimation.smoothing`, needs GTSAM)
BACKENDS = ("ekf", "isam2")


def check_backend(backend: str) -> str:
    """``backend`` if it is one of :data:`BACKENDS`, else a :class:`ParameterError`."""
    if backend not in BACKENDS:
        raise ParameterError("backend", backend, " / ".join(f'"{b}"' for b in BACKENDS))
    return backend


def estimate(
    backend: str,
    inputs: SlamInputs,
    association: AssociationConfig | None = None,
    *,
    known_map: dict | None = None,
    smoother=None,
    signature: bool = False,
) -> Estimate:
    """Run ``backend`` (``ekf`` or ``isam2``) over ``inputs``, both with the same noise and association.

    ``known_map`` (label -> position) holds a surveyed map: the EKF gets it with zero variance, the smoother
    with a tight prior, and neither adds landmarks (localisation). ``smoother``: the smoother's settings
    (:class:`pgr.library.estimation.smoothing.SmootherConfig`; default its defaults). ``signature``: the EKF's
    landmarks keep a signature (the smoother's are points).
    """
    check_backend(backend)
    if backend == "isam2":
        if signature:
            raise ParameterError("signature", True, "False with the isam2 back end (its landmarks are points)")
        from pgr.library.estimation.smoothing import smoother_loop

        return smoother_loop(inputs, smoother, association, known_map=known_map)
    return run_ekf(inputs, association, signature=signature, known_map=known_map)
