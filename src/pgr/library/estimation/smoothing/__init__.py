"""A smoothing back end beside the EKF: every pose and reading kept, re-estimated by iSAM2 (GTSAM).

The factor graph (Kaess et al., iSAM2, IJRR 2012; the GTSAM library, Dellaert et al.):

* **Pose nodes** ``X_i``: the sensor pose ``(x, y, phi)``, the EKF's pose, at every scan time and at most
  ``node_interval`` s apart when nothing is seen. A prior on ``X_0`` holds the initial belief.
* **Pose-to-pose factors** (``BetweenFactorPose2``) from the odometry between two nodes, integrated with
  pgr's motion model (the function the EKF predicts with, :mod:`pgr.library.estimation.motion`) from the
  identity in node i's frame; their covariance is propagated with the same Jacobians and noise,
  ``Sigma <- G Sigma G^T + V M V^T + Q dt``, so the EKF and the smoother see the same process model.
* **Range-bearing factors** (``BearingRangeFactor2D``) ``X_i - L_j`` with a **robust kernel**: Cauchy
  by default, ``rho(e) = k^2/2 log(1 + e^2/k^2)`` on the whitened residual ``e`` with ``k = robust_k``
  (2.5: weight 1/2 at 2.5 sigma, 1/17 at 10 sigma), or Huber (quadratic within ``k`` sigma, linear
  outside), or none. Bearings are measured from the heading, counter-clockwise, as in the EKF.
* **Self-calibration** (off by default; ``speed_scale_std``, ``turn_scale_std``, ``turn_bias_std``
  > 0): a vector ``C`` of corrections of the controls, ``u0 (1 + c_v)``, ``u1 (1 + c_w) + b_w``, with a
  zero-mean prior of those standard deviations. The preintegrator carries ``J = d delta / d c``
  (``J <- G J + V B``), and each pose-to-pose factor joins ``X_i``, ``X_i+1`` and ``C`` with the
  odometry ``delta + J c`` (:func:`calibrated_between_error`, a ``gtsam.CustomFactor`` with analytic
  Jacobians). Measured on the datasets (notes of issue 17): no gain on MRCLAM Dataset 6, 0.1 m on
  Victoria Park at about 5x the time; hence off.
* **Noise against the residuals** (:func:`factor_residuals`, :func:`robust_scale`, :func:`redundancy`):
  each component's whitened residuals at the estimate, their robust scale (1.4826 MAD) and the
  components' redundancy numbers ``1 - (J C J^T)_kk / Sigma_kk`` (C from iSAM2's joint marginals), for
  variance-component estimation: ``sigma <- sigma * scale / sqrt(mean redundancy)``, iterated. The
  factors' noise can then differ from the association's (``range_scale``, ``bearing_scale``,
  ``odometry_scale_x``, ``_y``, ``_heading``; 1 by default; Victoria Park's are
  :data:`pgr.studies.dataset_runs.VICTORIA_PARK_SMOOTHER`).
* **The final estimate** (``final_batch``, off by default): after the last reading the whole graph is
  solved once more by Levenberg-Marquardt from iSAM2's estimate, to convergence, and the smoothed path,
  the map and their covariances are that solution's (iSAM2 relinearises only the variables that moved
  more than its threshold); the online estimate stays iSAM2's as it ran.
* In **localisation** (a surveyed map given) each landmark has a prior of ``map_prior_std``
  (1e-4 m): the map is held, only the poses are estimated.

**Incremental.** One ``ISAM2.update`` every ``update_every`` (5) nodes (relinearisation threshold
``relinearize_threshold`` 0.1, checked every ``relinearize_skip`` (10) updates: GTSAM's defaults), so
the newest pose is estimated as the data arrive:
``online`` is that estimate at each record (the newest node and the odometry since), the smoothed
path is every node re-estimated at the end with all readings.

**Association** (what a reading must pass before it becomes a factor):

* *known* (labels): a reading of a mapped landmark is **gated** at ``chi2(2, gate_probability)`` on its
  Mahalanobis distance with ``S = H C H^T + R``, ``C`` the joint marginal covariance of the newest
  pose and that landmark from iSAM2, propagated to the reading's time with the odometry's
  covariance. Readings outside the gate (barcode misreads) are rejected and counted.
* *unknown*, by default (``unknown_association`` ``ekf``): an EKF beside the smoother (the *front end*)
  associates each scan as pgr's EKF does and its new landmarks become the smoother's; its mean is
  replaced by the smoother's estimate every ``front_end_reset`` s.
* *unknown* on the marginals (``unknown_association`` ``marginals``): pgr's EKF association
  (:func:`pgr.library.estimation.association.associate`: the chi-square gate, JCBB, the new-landmark test),
  run unchanged on a view of the smoother that holds the predicted pose and the landmarks within reach with
  their joint marginal covariance from iSAM2. Unpaired
  features far from every landmark are candidates, confirmed by the EKF's rule
  (:mod:`pgr.library.estimation.candidates`); a confirmed candidate becomes a landmark and **all** its
  sightings become factors (the EKF can use only the last one).

**A team** (:func:`team_smoother_loop`, :class:`SharedGraph`): several robots in one iSAM2, known
association. Each robot has its own pose chain (keys ``x(i + robot * 2^40)``), start prior, odometry
factors and calibration; the landmarks are shared by label, so a landmark mapped by one robot is the
same variable for every robot that reads it, and its readings constrain every robot's heading (a
robot alone cannot observe a heading error made before its first reading: the map turns with it).
The robots' scans and nodes are fed in time order, as one robot's.

GTSAM is an optional dependency (``pip install 'pgr[smoothing]'``); without it the back end is one
line of error (:class:`SmoothingUnavailable`). Marginal covariances from GTSAM are in the pose's
tangent space (body frame); they are rotated into the map frame here before pgr's formulas see them.

The package, one concept a module:

=====================  ====================================================================================
``config``             :class:`SmootherConfig`, :func:`require_gtsam`, :class:`SmoothingUnavailable`
``se2``                composing and inverting poses, the tangent-to-map rotation
``preintegration``     the odometry between two nodes (``Preintegrator``), :func:`calibrated_between_error`
``graph``              :class:`SharedGraph`: one iSAM2 and one landmark table (one robot's, or a team's)
``isam2``              :class:`ISAM2Slam`: the nodes, the factors, the association
``result``             :class:`SmootherResult`
``loop``               :func:`smoother_loop`: one robot's :class:`pgr.library.estimation.inputs.SlamInputs`
``team``               :func:`team_smoother_loop`
``residuals``          :func:`factor_residuals`, :func:`robust_scale`, :func:`redundancy`
=====================  ====================================================================================
"""

from pgr.library.estimation.smoothing.config import ROBUST_KERNELS, SmootherConfig, SmoothingUnavailable, require_gtsam
from pgr.library.estimation.smoothing.graph import ROBOT_KEY_STRIDE, SharedGraph
from pgr.library.estimation.smoothing.isam2 import ISAM2Slam
from pgr.library.estimation.smoothing.loop import smoother_loop
from pgr.library.estimation.smoothing.preintegration import calibrated_between_error
from pgr.library.estimation.smoothing.residuals import FactorResiduals, factor_residuals, redundancy, robust_scale
from pgr.library.estimation.smoothing.result import SmootherResult
from pgr.library.estimation.smoothing.team import RobotStream, team_smoother_loop

__all__ = [
    "SmootherConfig",
    "SmoothingUnavailable",
    "SmootherResult",
    "ISAM2Slam",
    "SharedGraph",
    "RobotStream",
    "ROBOT_KEY_STRIDE",
    "smoother_loop",
    "team_smoother_loop",
    "require_gtsam",
    "ROBUST_KERNELS",
    "calibrated_between_error",
    "FactorResiduals",
    "factor_residuals",
    "robust_scale",
    "redundancy",
]
