"""One robot's records through the smoother: :func:`smoother_loop`, the EKF's loop with iSAM2 (the same
inputs, the same result), and :class:`RobotRun`, which feeds a robot's odometry and scans in time order (a
team merges several, :mod:`pgr.library.estimation.smoothing.team`)."""

from __future__ import annotations

import numpy as np

from pgr.library.errors import ParameterError
from pgr.library.estimation.association import AssociationConfig
from pgr.library.estimation.blas import one_blas_thread
from pgr.library.estimation.ekf_slam import EKFSlam
from pgr.library.estimation.inputs import SlamInputs
from pgr.library.estimation.smoothing.config import SmootherConfig
from pgr.library.estimation.smoothing.isam2 import ISAM2Slam
from pgr.library.estimation.smoothing.result import SmootherResult
from pgr.library.estimation.smoothing.se2 import compose, inverse
from pgr.library.geometry.pose import wrap

__all__ = ["smoother_loop", "RobotRun", "N_COVS"]

#: the smoother's results hold the pose covariance at about this many nodes
N_COVS = 100


def smoother_loop(
    inputs: SlamInputs,
    cfg: SmootherConfig | None = None,
    association: AssociationConfig | None = None,
    *,
    known_map: dict | None = None,
    n_covs: int = N_COVS,
) -> SmootherResult:
    """The EKF's :func:`pgr.library.estimation.loop.filter_loop` with iSAM2: the same inputs (the same
    odometry intervals, the same scans, the same noise); returns the smoothed path at every odometry record,
    the online estimate and dead reckoning beside it, and the pose covariance at about ``n_covs`` nodes.
    ``known_map`` (label -> position): a surveyed map, held (localisation). Unknown association (``inputs``
    without labels) runs an EKF front end beside the smoother (``cfg.unknown_association`` ``ekf``) or
    associates on iSAM2's marginals."""
    if not isinstance(inputs, SlamInputs):
        raise ParameterError("inputs", type(inputs).__name__, "a SlamInputs (pgr.library.estimation.inputs)")
    with one_blas_thread():  # small matrices (as the EKF's loop)
        cfg = cfg or SmootherConfig()
        front_end = None
        if inputs.labels is None and cfg.unknown_association == "ekf":
            front_end = EKFSlam(inputs.x0, inputs.P0, association=association)
            if known_map is not None:
                front_end.grow_map = False
        sm = ISAM2Slam(inputs, cfg, association, known_map=known_map, front_end=front_end)
        run = RobotRun(sm, inputs, cfg)
        for _ in run.events():
            pass
        sm.finish(float(inputs.odo_t[-1]))
        return run.result(n_covs)


class RobotRun:
    """One robot's records through the smoother: :meth:`events` feeds its odometry and scans in time
    order (a generator that yields the time of its next event before doing it, so that a team can
    merge several robots' streams), :meth:`result` makes the path at the records at the end."""

    def __init__(self, sm: ISAM2Slam, inputs: SlamInputs, cfg: SmootherConfig) -> None:
        self.sm, self.inputs, self.cfg = sm, inputs, cfg
        self.odo_t, self.controls, self.motion = inputs.odo_t, inputs.controls, inputs.motion_arrays
        self.scan_t, self.scans, self.labels = inputs.scan_t, inputs.scans, inputs.labels
        self.x0 = inputs.x0
        K = self.odo_t.size
        self.rec_node = np.zeros(K, dtype=np.int64)
        self.rec_delta = np.zeros((K, 3))  # the odometry since the record's node (uncorrected)
        self.rec_J = np.zeros((K, 3, sm.n_cal))  # its Jacobian with respect to the calibration
        self.rec_online = np.zeros((K, 3))  # the same, corrected by the calibration estimated by then
        self.dr = np.empty((K, 3))
        self.dr[0] = self.x0
        self.used = 0

    def _scan(self, si: int) -> None:
        z = self.scans[si]
        if len(z):
            labels = None if self.labels is None else self.labels[si]
            self.sm.scan(z, self.inputs.scan_noise(si), float(self.scan_t[si]), labels)
            self.used += 1

    def events(self):
        sm, odo_t, controls, motion, scan_t, cfg = (
            self.sm,
            self.odo_t,
            self.controls,
            self.motion,
            self.scan_t,
            self.cfg,
        )
        K = odo_t.size
        dr_pose = self.dr[0].copy()
        t_last = float(odo_t[0])
        s, S = 0, len(scan_t)
        while s < S and scan_t[s] < t_last:  # scans before the first control: at the initial pose
            yield t_last
            self._scan(s)
            s += 1
        for k in range(K - 1):
            u0, u1 = float(controls[k, 0]), float(controls[k, 1])
            t_next = float(odo_t[k + 1])
            while s < S and scan_t[s] < t_next:
                ts = float(scan_t[s])
                yield ts
                sm.advance(u0, u1, ts - t_last)
                t_last = max(t_last, ts)
                self._scan(s)
                s += 1
            sm.advance(u0, u1, t_next - t_last)
            t_last = max(t_last, t_next)
            if t_next - sm.node_t[-1] >= cfg.node_interval:
                yield t_next  # a node: it enters the shared graph
                sm.node(t_next)
            self.rec_node[k + 1] = sm.n_nodes - 1
            self.rec_delta[k + 1] = sm.pre.delta
            if sm.n_cal:
                self.rec_J[k + 1] = sm.pre.J
                self.rec_online[k + 1] = sm._pre_delta()
            dr_pose = motion(dr_pose, u0, u1, t_next - float(odo_t[k]))[0]
            self.dr[k + 1] = dr_pose

    def result(self, n_covs: int) -> SmootherResult:
        """The smoothed path at every record (after :meth:`ISAM2Slam.finish`), the online estimate, the rest."""
        sm, odo_t, rec_node, rec_delta = self.sm, self.odo_t, self.rec_node, self.rec_delta
        # the online estimate at each record: its node as estimated when it was added, with the odometry since
        online = compose(np.array(sm.node_est)[rec_node], self.rec_online if sm.n_cal else rec_delta)
        online[0] = self.x0
        nodes, lms = sm.estimate()
        node_t = np.asarray(sm.node_t)
        total = np.zeros((len(nodes), 3))
        total[: len(sm.deltas)] = np.array(sm.deltas).reshape(-1, 3)
        if sm.n_cal:  # the odometry corrected by the final calibration
            c = sm.calibration_estimate()
            rec_delta = rec_delta + self.rec_J @ c
            rec_delta[:, 2] = wrap(rec_delta[:, 2])
            total[: len(sm.deltas)] += np.array(sm.delta_J).reshape(-1, 3, sm.n_cal) @ c
            total[:, 2] = wrap(total[:, 2])
        # the path: each record from the node before it with the odometry since, blended towards the node
        # after it so that the path is continuous (the odometry between two nodes is not their estimate's)
        a = compose(nodes[rec_node], rec_delta)
        nxt = np.minimum(rec_node + 1, len(nodes) - 1)
        has_next = nxt > rec_node
        poses = a.copy()
        if np.any(has_next):
            # b: the same record reached backwards from node i+1, X_{i+1} (-) Delta_i,i+1^-1 (+) delta
            b = compose(nodes[nxt], compose(inverse(total[rec_node]), rec_delta))
            span = np.maximum(node_t[nxt] - node_t[rec_node], 1e-12)
            w = np.clip((odo_t - node_t[rec_node]) / span, 0.0, 1.0)[:, None] * has_next[:, None]
            diff = b - a
            diff[:, 2] = wrap(diff[:, 2])
            poses = a + w * diff
            poses[:, 2] = wrap(poses[:, 2])
        step = max(1, sm.n_nodes // max(n_covs, 1))
        cov_idx = list(range(0, sm.n_nodes, step))
        covs = np.array([sm.pose_cov(i, nodes[i]) for i in cov_idx]).reshape(-1, 3, 3)
        lcovs = np.array([sm.landmark_cov(j) for j in range(sm.n_landmarks)]).reshape(-1, 2, 2)
        return SmootherResult(
            t=odo_t,
            poses=poses,
            dead_reckoning=self.dr,
            online=online,
            cov_t=node_t[cov_idx],
            pose_covs=covs,
            scans_used=self.used,
            landmarks=lms,
            landmark_covs=lcovs,
            labels=list(sm.labels),
            node_t=node_t,
            counts=dict(sm.counts),
            calibration=sm.calibration(),
        )
