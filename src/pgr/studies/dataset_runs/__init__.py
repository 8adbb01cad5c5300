"""SLAM on the real datasets: Victoria Park, the MRCLAM robots (one, or a team in one smoother) and ROS 2 bags.

Each dataset's run (:mod:`.victoria_park`, :mod:`.mrclam`, :mod:`.rosbag`) reads its records into the
library's :class:`pgr.library.estimation.inputs.SlamInputs`, runs a back end over them
(:func:`pgr.library.estimation.loop.estimate`: the EKF or the iSAM2 smoother) and measures the estimate against
the dataset's reference; :mod:`.slam_run` holds what a run produced (:class:`SlamRun`, :class:`TeamRun`) and the
metrics the datasets share.

Alignments (what ``position_rmse_m`` means):

* **Victoria Park** has no ground truth, only GPS: the errors are taken after the rigid 2-D fit of the path
  onto the GPS fixes (jumps left out); see :mod:`.victoria_park`.
* **MRCLAM**: the filter starts at the Vicon pose, so the map frame *is* the ground-truth frame and no fit is
  made; see :mod:`.mrclam`.
* **A bag**: the filter starts at the first odometry pose; the reference is the bag's ground truth (its laser
  point), else its odometry; see :mod:`.rosbag`.
"""

from pgr.library.estimation.loop import BACKENDS
from pgr.studies.dataset_runs.mrclam import (
    MODES,
    MRCLAM_LOCALIZE,
    MRCLAM_LOCALIZE_UNKNOWN,
    MRCLAM_UNKNOWN,
    MRCLAMConfig,
    run_mrclam,
    run_mrclam_team,
)
from pgr.studies.dataset_runs.rosbag import slam_from_bag
from pgr.studies.dataset_runs.slam_run import SlamRun, TeamRun, interp_xy, rigid_align, rmse
from pgr.studies.dataset_runs.victoria_park import (
    VICTORIA_PARK_SMOOTHER,
    VictoriaParkConfig,
    gps_jumps,
    run_victoria_park,
)

__all__ = [
    "SlamRun",
    "TeamRun",
    "VictoriaParkConfig",
    "VICTORIA_PARK_SMOOTHER",
    "MRCLAMConfig",
    "MRCLAM_UNKNOWN",
    "MRCLAM_LOCALIZE",
    "MRCLAM_LOCALIZE_UNKNOWN",
    "run_victoria_park",
    "run_mrclam",
    "run_mrclam_team",
    "slam_from_bag",
    "rigid_align",
    "gps_jumps",
    "interp_xy",
    "rmse",
    "BACKENDS",
    "MODES",
]
