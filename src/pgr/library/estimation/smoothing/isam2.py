"""The iSAM2 back end: :class:`ISAM2Slam`, range-bearing SLAM (or localisation on a surveyed map) smoothed
incrementally, fed like the EKF (odometry intervals, scans); its association on iSAM2's marginals, or by an EKF
front end beside it (see :mod:`pgr.library.estimation.smoothing`)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pgr.library.errors import ParameterError
from pgr.library.estimation.association import AssociationConfig, associate, chi2_quantile, individual_d2
from pgr.library.estimation.candidates import NewLandmarks
from pgr.library.estimation.ekf_slam import EKFSlam, control_noise
from pgr.library.estimation.inputs import SlamInputs, check_features, check_labels
from pgr.library.estimation.measurement import inverse_measurement
from pgr.library.estimation.smoothing.config import SmootherConfig, require_gtsam
from pgr.library.estimation.smoothing.graph import ROBOT_KEY_STRIDE, SharedGraph
from pgr.library.estimation.smoothing.preintegration import Preintegrator, calibrated_between_error
from pgr.library.estimation.smoothing.se2 import compose, rot3, spd
from pgr.library.geometry.pose import wrap

__all__ = ["ISAM2Slam"]


@dataclass
class _FrontEndLandmark:
    xy: np.ndarray  # a new landmark as the EKF front end placed it


class ISAM2Slam:
    """Range-bearing SLAM (or localisation on a given map) smoothed incrementally by iSAM2.

    Drive it like the EKF: :meth:`advance` with each odometry interval, :meth:`scan` with each scan's
    features (and labels, for known association), :meth:`node` where a pose node is wanted without
    readings, :meth:`finish` at the end. New nodes and factors go to iSAM2 every ``update_every``
    nodes (and whenever the association needs the marginals of something not yet sent).
    """

    def __init__(
        self,
        inputs: SlamInputs,
        cfg: SmootherConfig | None = None,
        association: AssociationConfig | None = None,
        *,
        known_map: dict | None = None,
        front_end=None,
        shared: SharedGraph | None = None,
        robot: int = 0,
    ) -> None:
        """``inputs``: the run (the initial belief, the motion model and its noise, the time of the first
        record; the odometry and the scans are fed by :meth:`advance` and :meth:`scan`). ``known_map`` (label
        -> position): a surveyed map held by tight priors (localisation). ``front_end``: an EKF beside the
        smoother that does its unknown association (:class:`pgr.library.estimation.ekf_slam.EKFSlam`).
        ``shared``, ``robot``: a team's graph and this robot's index in it."""
        gtsam = require_gtsam()
        self.gtsam = gtsam
        self.cfg = cfg or SmootherConfig()
        if not isinstance(inputs, SlamInputs):
            raise ParameterError("inputs", type(inputs).__name__, "a SlamInputs (pgr.library.estimation.inputs)")
        if shared is not None and (known_map is not None or front_end is not None):
            raise ParameterError("shared", "a team", "known association in SLAM (no known map, no front end)")
        if isinstance(robot, bool) or not isinstance(robot, int) or not 0 <= robot < 1 << 15:
            raise ParameterError("robot", robot, "an integer in [0, 32767]")
        if shared is not None and any(r.robot == robot for r in shared.robots):
            raise ParameterError("robot", robot, "a robot index not yet in the team")
        self.robot = robot
        self._key0 = robot * ROBOT_KEY_STRIDE
        self.association = association or AssociationConfig()
        p, t0 = inputs.x0, inputs.t0
        self._sh = shared if shared is not None else SharedGraph(self.cfg)
        self._sh.robots.append(self)
        # self-calibration: a correction c of the controls, estimated with the path (SmootherConfig)
        self.n_cal = len(self.cfg.calibration_stds)
        motion = inputs.motion_arrays
        # the odometry since the newest node
        self.pre = Preintegrator(motion, inputs.M, inputs.Q_rate, self.cfg if self.n_cal else None)
        self._cal = np.zeros(self.n_cal)  # the latest estimate of c
        self.node_t: list[float] = [t0]
        self.deltas: list[np.ndarray] = []  # the odometry from node i to node i + 1, in node i's frame
        self.delta_J: list[np.ndarray] = []  # its Jacobian with respect to the calibration (3, n_cal)
        self._candidates = NewLandmarks(self.association)
        self._models: dict = {}
        sc = (self.cfg.odometry_scale_x, self.cfg.odometry_scale_y, self.cfg.odometry_scale_heading)
        self._odo_scale = None if sc == (1.0, 1.0, 1.0) else np.array(sc)
        self.counts = {"predictions": 0, "updates": 0, "nodes": 1, "features": 0, "associated": 0, "new": 0}
        self.counts.update(rejected=0, factors=0)
        self.localize = known_map is not None
        # unknown association by an EKF beside the smoother (:class:`pgr.library.estimation.ekf_slam.EKFSlam`):
        # its landmark j is the smoother's landmark _fe_map[j]
        self.front_end = front_end
        self._fe_motion = (motion, inputs.M, inputs.Q_rate)
        self._fe_map: dict[int, int] = {}
        self._fe_reset_t = t0
        self._fresh_map: dict[int, int] = {}
        self._priors(p, inputs.P0, known_map)
        # the newest node in iSAM2, its estimate, and the odometry from it to the newest node
        self._sent = 0
        self._last = p.copy()
        self._chain = (np.zeros(3), np.zeros((3, 3)))
        self._unsent_nodes = 0
        self.node_est = [p.copy()]  # each node's estimate when it was added (the online estimate)
        self.flush()

    def _priors(self, p: np.ndarray, P0: np.ndarray, known_map: dict | None) -> None:
        """The prior on the first pose (the map-frame covariance into the tangent, body, frame), on the
        calibration, and on each landmark of a surveyed map."""
        gtsam = self.gtsam
        Rt = rot3(float(p[2])).T
        prior = gtsam.noiseModel.Gaussian.Covariance(spd(Rt @ P0 @ Rt.T))
        self._sh.graph.add(gtsam.PriorFactorPose2(self._X(0), gtsam.Pose2(*p), prior))
        self._sh.values.insert(self._X(0), gtsam.Pose2(*p))
        if self.n_cal:
            stds = np.array(self.cfg.calibration_stds)
            self._sh.graph.add(
                gtsam.PriorFactorVector(self._C, np.zeros(self.n_cal), gtsam.noiseModel.Diagonal.Sigmas(stds))
            )
            self._sh.values.insert(self._C, np.zeros(self.n_cal))
        if known_map:
            mp = gtsam.noiseModel.Isotropic.Sigma(2, max(self.cfg.map_prior_std, 1e-9))
            for lab, xy in known_map.items():
                j = self._new_landmark_id(lab, np.asarray(xy, dtype=float)[:2])
                if self.front_end is not None:
                    self._fe_map[self.front_end.add_landmark(self._sh.lm_cache[j], None, lab)] = j
                self._sh.graph.add(gtsam.PriorFactorPoint2(self._L(j), gtsam.Point2(*self._sh.lm_cache[j]), mp))
                self._sh.values.insert(self._L(j), gtsam.Point2(*self._sh.lm_cache[j]))

    # ------------------------------------------------------------------ keys and bookkeeping
    # the iSAM2, the waiting factors and the landmarks are the shared graph's (one robot: its own)
    @property
    def isam(self):
        return self._sh.isam

    @property
    def labels(self) -> list:
        return self._sh.labels

    def _X(self, i: int) -> int:
        return self.gtsam.symbol("x", self._key0 + i)

    def _L(self, j: int) -> int:
        return self.gtsam.symbol("l", j)

    @property
    def _C(self) -> int:
        return self.gtsam.symbol("c", self.robot)

    def _pre_delta(self) -> np.ndarray:
        """The odometry since the newest node, corrected by the latest calibration estimate."""
        if not self.n_cal:
            return self.pre.delta
        d = self.pre.delta + self.pre.J @ self._cal
        d[2] = float(wrap(d[2]))
        return d

    def calibrated_controls(self, u0: float, u1: float) -> tuple[float, float]:
        """The controls corrected by the latest calibration estimate."""
        if not self.n_cal:
            return u0, u1
        B = self.cfg.calibration_columns(u0, u1)
        du = B @ self._cal
        return u0 + float(du[0]), u1 + float(du[1])

    def calibration_estimate(self) -> np.ndarray:
        """The calibration c from all readings (empty without self-calibration)."""
        if not self.n_cal:
            return np.zeros(0)
        if self._sh.final is not None:
            return np.asarray(self._sh.final.atVector(self._C), dtype=float)
        return np.asarray(self.isam.calculateEstimateVector(self._C), dtype=float)

    def calibration(self) -> dict:
        """name -> (estimate, standard deviation) of the self-calibration (empty without)."""
        if not self.n_cal:
            return {}
        c = self.calibration_estimate()
        sd = np.sqrt(np.diag(self._sh.marginal_covariance(self._C)))
        return {n: (float(v), float(e)) for n, v, e in zip(self.cfg.calibration_names, c, sd, strict=True)}

    @property
    def n_nodes(self) -> int:
        return len(self.node_t)

    @property
    def n_landmarks(self) -> int:
        return len(self.labels)

    def _new_landmark_id(self, label, xy: np.ndarray) -> int:
        j = len(self.labels)
        self.labels.append(j if label is None else label)
        if label is not None:
            self._sh.index[label] = j
        self._sh.lm_cache.append(np.asarray(xy, dtype=float).copy())
        return j

    def flush(self) -> None:
        """Send the new nodes, landmarks and factors to iSAM2 (one incremental update).

        Without a front end the newest node's estimate is read back (the online estimate, the guess
        for the next node); with one, the front end's pose serves and the estimate is read back only
        when the front end is reset (reading it costs a back-substitution over the changed tree).
        """
        self.counts["factors"] += self._sh.send()
        self.counts["updates"] += 1
        for r in self._sh.robots:
            r._sent_newest()

    def _sent_newest(self) -> None:
        """After an update: the newest node is in iSAM2; its estimate (the online estimate) read back."""
        newest = self.n_nodes - 1
        if self.n_cal:
            self._cal = np.asarray(self.isam.calculateEstimateVector(self._C), dtype=float)
        if self.front_end is None:
            e = self.isam.calculateEstimatePose2(self._X(newest))
            self._last = np.array([e.x(), e.y(), e.theta()])
            self.node_est[newest] = self._last.copy()
        else:
            self._last = self.node_est[newest].copy()
        self._sent = newest
        self._chain = (np.zeros(3), np.zeros((3, 3)))
        self._unsent_nodes = 0

    def _noise(self, R: np.ndarray):
        """The range-bearing noise model of one reading (pgr's R is (range, bearing); GTSAM's is (bearing, range))."""
        key = R.tobytes()
        model = self._models.get(key)
        if model is None:
            g = self.gtsam
            Rg = np.array([[R[1, 1], R[1, 0]], [R[0, 1], R[0, 0]]])
            sc = (self.cfg.bearing_scale, self.cfg.range_scale)
            if sc != (1.0, 1.0):  # SmootherConfig.range_scale, bearing_scale: the factors' noise only
                Rg = np.array(sc)[:, None] * Rg * np.array(sc)[None, :]
            if Rg[0, 1] == 0.0:
                base = g.noiseModel.Diagonal.Sigmas(np.sqrt(np.diag(Rg)))
            else:
                base = g.noiseModel.Gaussian.Covariance(spd(Rg))
            k = self.cfg.robust_k
            if self.cfg.robust == "cauchy":
                model = g.noiseModel.Robust.Create(g.noiseModel.mEstimator.Cauchy.Create(k), base)
            elif self.cfg.robust == "huber":
                model = g.noiseModel.Robust.Create(g.noiseModel.mEstimator.Huber.Create(k), base)
            else:
                model = base
            if len(self._models) < 4096:
                self._models[key] = model
        return model

    def _factor(self, node: int, j: int, z: np.ndarray, R: np.ndarray) -> None:
        g = self.gtsam
        f = g.BearingRangeFactor2D(self._X(node), self._L(j), g.Rot2(float(z[1])), float(z[0]), self._noise(R))
        self._sh.graph.add(f)

    # ------------------------------------------------------------------ odometry and nodes
    def advance(self, u0: float, u1: float, dt: float) -> None:
        """Integrate one odometry interval (the EKF's prediction)."""
        if dt > 0:
            self.pre.step(u0, u1, dt)
            self.counts["predictions"] += 1
            fe = self.front_end
            if fe is not None:
                motion, M, Q = self._fe_motion
                new, G, V = motion(fe.pose, *self.calibrated_controls(u0, u1), dt)
                new[2] = float(wrap(new[2]))
                fe.predict(new, G, V, control_noise(M, u0, u1, dt), Q * dt)

    def _since_sent(self) -> tuple[np.ndarray, np.ndarray]:
        """The odometry from the newest node in iSAM2 to now (its frame) and its covariance."""
        a, Ca = self._chain
        b, Cb = self._pre_delta(), self.pre.cov
        c, s = math.cos(a[2]), math.sin(a[2])
        Ja = np.array([[1.0, 0.0, -s * b[0] - c * b[1]], [0.0, 1.0, c * b[0] - s * b[1]], [0.0, 0.0, 1.0]])
        Jb = rot3(float(a[2]))
        return compose(a, b), Ja @ Ca @ Ja.T + Jb @ Cb @ Jb.T

    @property
    def predicted_pose(self) -> np.ndarray:
        """The online estimate now: the newest node in iSAM2 with the odometry since (with a front end,
        the front end's pose, which is reset to the smoother's every ``front_end_reset`` s)."""
        if self.front_end is not None:
            return self.front_end.pose.copy()
        return compose(self._last, self._since_sent()[0])

    def _marginals(self, keys: list[int]) -> np.ndarray:
        """Joint marginal covariance of the newest node in iSAM2 and landmarks ``keys``, in the map frame."""
        if keys and max(keys) >= self._sh.lm_sent:
            self.flush()
        qk = [self._X(self._sent)] + [self._L(j) for j in keys]
        C = np.array(self.isam.jointMarginalCovariance(qk).fullMatrix(), dtype=float)  # blocks in qk's order
        T = rot3(float(self._last[2]))
        C[:3, :] = T @ C[:3, :]
        C[:, :3] = C[:, :3] @ T.T
        return C

    def _predicted_joint(self, keys: list[int]) -> tuple[np.ndarray, np.ndarray]:
        """(pose now, joint covariance of the pose now and landmarks ``keys``) in the map frame: the
        newest node in iSAM2 and its marginals carried forward by the odometry since (an EKF prediction)."""
        C = self._marginals(keys)
        d, Cd = self._since_sent()
        last = self._last
        c, s = math.cos(last[2]), math.sin(last[2])
        Ji = np.array([[1.0, 0.0, -s * d[0] - c * d[1]], [0.0, 1.0, c * d[0] - s * d[1]], [0.0, 0.0, 1.0]])
        Jd = rot3(float(last[2]))
        P = C.copy()
        P[:3, :3] = Ji @ C[:3, :3] @ Ji.T + Jd @ Cd @ Jd.T
        P[:3, 3:] = Ji @ C[:3, 3:]
        P[3:, :3] = P[:3, 3:].T
        return compose(last, d), 0.5 * (P + P.T)

    def _new_node(self, t: float) -> int:
        """A node at ``t`` joined to the newest one by the odometry since (sent at the next flush)."""
        g = self.gtsam
        i = self.n_nodes - 1
        d = self.pre.delta
        A = rot3(float(d[2])).T  # the covariance of delta, (x, y, phi) in node i's frame, into the tangent at delta
        C = A @ self.pre.cov @ A.T
        if self._odo_scale is not None:  # SmootherConfig.odometry_scale_*: per axis of the factor's frame
            C = self._odo_scale[:, None] * C * self._odo_scale[None, :]
        noise = g.noiseModel.Gaussian.Covariance(spd(C, self.cfg.odometry_floor**2))
        if self.n_cal:
            self._sh.graph.add(self._calibrated_factor(i, noise))
        else:
            self._sh.graph.add(g.BetweenFactorPose2(self._X(i), self._X(i + 1), g.Pose2(*d), noise))
        self.deltas.append(d.copy())  # uncorrected; with self-calibration d + delta_J[i] c
        self.delta_J.append(self.pre.J.copy())
        self._chain = self._since_sent()
        guess = self.predicted_pose if self.front_end is not None else compose(self._last, self._chain[0])
        self._sh.values.insert(self._X(i + 1), g.Pose2(*guess))
        self.node_t.append(float(t))
        self.node_est.append(guess)
        self.pre.reset()
        self.counts["nodes"] += 1
        self._unsent_nodes += 1
        return i + 1

    def _calibrated_factor(self, i: int, noise):
        """The pose-to-pose factor X_i - X_(i+1) - C: the odometry delta0 + J c (:func:`calibrated_between_error`)."""
        g = self.gtsam
        delta0, J = self.pre.delta.copy(), self.pre.J.copy()
        kc = self._C

        def error(this, values, H):
            pi, pj = values.atPose2(this.keys()[0]), values.atPose2(this.keys()[1])
            xi = (pi.x(), pi.y(), pi.theta())
            xj = (pj.x(), pj.y(), pj.theta())
            out: list | None = [] if H is not None else None
            e = calibrated_between_error(xi, xj, values.atVector(this.keys()[2]), delta0, J, out)
            if H is not None:
                H[0], H[1], H[2] = out
            return e

        return g.CustomFactor(noise, [self._X(i), self._X(i + 1), kc], error)

    def _maybe_flush(self) -> None:
        if self._unsent_nodes >= self.cfg.update_every:
            self.flush()

    def node(self, t: float) -> None:
        """A pose node at ``t`` with no readings (nothing seen for ``node_interval`` s)."""
        if self.pre.steps == 0:
            return
        self._new_node(t)
        self._maybe_flush()

    # ------------------------------------------------------------------ readings
    def _refresh(self, js) -> None:
        for j in js:
            if j < self._sh.lm_sent:
                self._sh.lm_cache[j] = np.asarray(self.isam.calculateEstimatePoint2(self._L(j)), dtype=float)

    def scan(self, z: np.ndarray, R: np.ndarray, t: float, labels=None) -> None:
        """The features ``z`` (k, 2: range, bearing) of one scan at ``t`` with noise ``R`` ((2, 2) or (k, 2, 2))."""
        z, R = check_features(z, R, 2)  # point landmarks: range and bearing
        k = z.shape[0]
        if k == 0:
            return
        self.counts["features"] += k
        pending = None
        if labels is not None:
            labels = check_labels(labels, k)
            pairs, fresh = self._known(z, R, labels)
        elif self.front_end is not None:
            pairs, fresh = self._front_end(z, R, t)
        else:
            pairs, pending = self._unknown(z, R)
            fresh = []
        fresh_map = self._fresh_map if labels is None and self.front_end is not None else {}
        guess = self.predicted_pose
        node = self.n_nodes - 1 if self.pre.steps == 0 else self._new_node(t)  # no motion: the newest node
        for i, j in pairs:
            self._factor(node, j, z[i], R[i])
        self.counts["associated"] += len(pairs)
        for i, lab in fresh:
            if isinstance(lab, _FrontEndLandmark):  # the front end's estimate, and no label
                xy, lab = lab.xy, None
            else:
                xy = inverse_measurement(guess, z[i], False)[0]
            j = self._new_landmark_id(lab, xy)
            j_fe = fresh_map.get(i)
            if j_fe is not None:
                self._fe_map[j_fe] = j
            self._sh.values.insert(self._L(j), self.gtsam.Point2(*xy))
            self._factor(node, j, z[i], R[i])
            self.counts["new"] += 1
        if pending is not None:
            self._candidates_step(node, t, *pending)
        self._maybe_flush()

    def _known(self, z, R, labels):
        pairs, fresh, seen = [], [], set()
        known = [(i, self._sh.index[lab]) for i, lab in enumerate(labels) if lab in self._sh.index]
        for i, lab in enumerate(labels):
            if lab in self._sh.index:
                continue
            if self.localize:  # not on the given map: the map is held
                self.counts["unmapped"] = self.counts.get("unmapped", 0) + 1
                continue
            if lab in seen:  # the same new landmark twice in one scan: keep the first
                self.counts["rejected"] += 1
                continue
            seen.add(lab)
            fresh.append((i, lab))
        if not known or not self.cfg.gate:
            return known, fresh
        js = sorted({j for _, j in known})
        if not self.localize:
            self._refresh(js)
        pose, C = self._predicted_joint(js)
        view = EKFSlam.from_state(np.concatenate([pose, np.ravel([self._sh.lm_cache[j] for j in js])]), C)
        local = {j: a for a, j in enumerate(js)}
        fi = np.array([i for i, _ in known])
        cand = np.array([local[j] for _, j in known])
        d2 = individual_d2(view, z[fi], R[fi], cand)[np.arange(len(known)), np.arange(len(known))]
        gate = chi2_quantile(2, self.association.gate_probability)
        for (i, j), v in zip(known, d2, strict=True):
            if v < gate:
                pairs.append((i, j))
            else:
                self.counts["rejected"] += 1
        return pairs, fresh

    def _front_end(self, z, R, t):
        """Unknown association by the EKF front end: its pairs, its new landmarks."""
        fe = self.front_end
        if self.cfg.front_end_reset > 0 and t - self._fe_reset_t >= self.cfg.front_end_reset:
            self._reset_front_end()
            self._fe_reset_t = t
        n0 = fe.n_landmarks
        rep = fe.update(z, R, t=t)
        self.counts["rejected"] += len(rep.rejected)
        pairs = [(i, self._fe_map[j]) for i, j in rep.associated if j in self._fe_map]
        fresh = []
        self._fresh_map = {}
        for a, i in enumerate(rep.new):
            j_fe = n0 + a
            fresh.append((i, _FrontEndLandmark(fe.landmarks()[j_fe, :2].copy())))
            self._fresh_map[i] = j_fe
        return pairs, fresh

    def _reset_front_end(self) -> None:
        """The front end's mean (pose and landmarks) replaced by the smoother's estimate; its covariance kept."""
        self.flush()
        fe = self.front_end
        est = self.isam.calculateEstimate()
        e = est.atPose2(self._X(self._sent))
        self._last = np.array([e.x(), e.y(), e.theta()])
        self.node_est[self._sent] = self._last.copy()
        x = fe.mean
        x[:3] = compose(self._last, self.pre.delta)
        for j_fe, j in self._fe_map.items():
            if j < self._sh.lm_sent and not self.localize:
                xy = np.asarray(est.atPoint2(self._L(j)), dtype=float)
                x[3 + fe.d * j_fe : 5 + fe.d * j_fe] = xy
                self._sh.lm_cache[j] = xy
        self.counts["front_end_resets"] = self.counts.get("front_end_resets", 0) + 1

    def _unknown(self, z, R):
        cfg = self.association
        pose = self.predicted_pose
        js: list[int] = []
        if self.n_landmarks:
            # the landmarks within candidate_radius of a feature's predicted position (the joint
            # marginal is computed for these only)
            ang = pose[2] + z[:, 1]
            fx = pose[0] + z[:, 0] * np.cos(ang)
            fy = pose[1] + z[:, 0] * np.sin(ang)
            lm = np.array(self._sh.lm_cache)
            d = np.hypot(lm[:, None, 0] - fx[None, :], lm[:, None, 1] - fy[None, :]).min(axis=1)
            js = [int(j) for j in np.flatnonzero(d <= self.cfg.candidate_radius)]
        self._refresh(js)
        pose, C = self._predicted_joint(js)
        pairs: list = []
        unmatched = list(range(z.shape[0]))
        if js:
            view = EKFSlam.from_state(np.concatenate([pose, np.ravel([self._sh.lm_cache[j] for j in js])]), C)
            res = associate(view, z, R, cfg)
            pairs = [(i, js[c]) for i, c in res.pairs]
            unmatched = res.unmatched
            self.counts["rejected"] += len(res.rejected)
        if self.localize:  # the map is held: nothing new enters it
            self.counts["unmapped"] = self.counts.get("unmapped", 0) + len(unmatched)
            return pairs, None
        return pairs, (pose, C[:3, :3], z, R, unmatched)

    def _candidates_step(self, node: int, t: float, pose, Prr, z, R, unmatched) -> None:
        """New-landmark candidates (unknown association), the EKF's rule
        (:mod:`pgr.library.estimation.candidates`); a confirmed one enters the graph with every sighting."""
        confirmed, _ = self._candidates.step(
            pose, Prr, z, R, unmatched, t, keep=lambda i: (node, z[i].copy(), np.array(R[i]))
        )
        for _, c in confirmed:
            j = self._new_landmark_id(None, c.position)
            self._sh.values.insert(self._L(j), self.gtsam.Point2(*c.position))
            for nd, zz, RR in c.sightings:
                self._factor(nd, j, zz, RR)
            self.counts["new"] += 1
            self.counts["associated"] += len(c.sightings) - 1

    # ------------------------------------------------------------------ the end
    def finish(self, t: float, iterate: bool = True) -> None:
        """A node at ``t`` for the odometry after the newest node, the last update, the extra iterations
        (``iterate=False``: not yet; a team iterates once all its robots have finished)."""
        if self.pre.steps:
            self._new_node(max(float(t), self.node_t[-1] + 1e-9))
        self.flush()
        if not iterate:
            return
        for _ in range(self.cfg.final_iterations):
            self.isam.update()
            self.counts["updates"] += 1
        if self.cfg.final_batch:
            self._sh.solve_batch()
            self.counts["final_batch_iterations"] = self._sh.batch_iterations

    def estimate(self) -> tuple[np.ndarray, np.ndarray]:
        """(node poses (n, 3), landmarks (N, 2)) from all readings."""
        est = self._sh.estimate()
        nodes = np.array([[p.x(), p.y(), p.theta()] for p in (est.atPose2(self._X(i)) for i in range(self.n_nodes))])
        lms = np.array([est.atPoint2(self._L(j)) for j in range(self.n_landmarks)]).reshape(-1, 2)
        return nodes, lms

    def pose_cov(self, i: int, pose: np.ndarray) -> np.ndarray:
        """The map-frame marginal covariance of node ``i`` (at its estimate ``pose``)."""
        T = rot3(float(pose[2]))
        return T @ self._sh.marginal_covariance(self._X(i)) @ T.T

    def landmark_cov(self, j: int) -> np.ndarray:
        return self._sh.marginal_covariance(self._L(j))
