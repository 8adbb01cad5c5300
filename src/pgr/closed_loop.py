"""The closed loop of Fig. 6.11: PGR-O driven by the EKF-SLAM estimate, in a simulated site of pipes.

Every control period ``h``:

1. the controller reads the **estimated** pose (the EKF's sensor pose moved back to the rear axle by
   the laser mount), evaluates PGR-O (4-14)-(4-15), saturates the steering, and checks for the goal
   and for singular stops on the estimate, switching gains (Chapter 5, Section 6.7) where needed;
2. the true robot moves along its exact arc (:func:`pgr.models.arc_step`);
3. the odometry reports the speed and steering with Gaussian noise; the EKF predicts with (6-10);
4. at every laser period the laser scans the true site (:mod:`pgr.estimation.laser`), the circle
   features are extracted (:mod:`pgr.estimation.features`) and the EKF updates with unknown
   association (gating, JCBB, confirmed new pipes, rejected fakes).

The map frame is the frame of the start pose, as in (6-8) (mu_0 = 0 in the robot's start frame): the
EKF starts at the known start pose, optionally with an initial error (``initial_pose_std``). The goal
is the origin of that frame. The result is a :class:`pgr.simulation.SimulationResult` of the **true**
motion, with the estimate as extra columns and the map in ``result.estimate``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from ._validate import positive, real
from .controllers import PGROriginGains
from .errors import ParameterError
from .estimation.association import AssociationConfig
from .estimation.ekf_slam import EKFSlam, MeasurementNoise, wrap
from .estimation.features import CircleExtractor, extract_circles
from .estimation.laser import LaserParams, Site, scan, sensor_pose
from .estimation.motion import car_motion, unicycle_motion
from .models import Car, Unicycle
from .simulation import MAX_EVENTS_PER_TYPE, Event, PGROrigin, SimulationResult, Termination, _gains_dict

__all__ = ["EstimatorConfig", "EstimationSpec", "ClosedLoopEstimate", "simulate_closed_loop"]


@dataclass(frozen=True)
class EstimatorConfig:
    """The odometry noise, the filter's measurement-noise floors and its association settings."""

    association: str = "jcbb"
    signature: bool = False
    speed_noise: float = 0.005  # m/s, standard deviation of the odometry speed
    steer_noise: float = math.radians(0.5)  # rad, of the measured steering angle
    range_std: float = 0.005  # m, floor added to each feature's fitted covariance
    bearing_std: float = math.radians(0.2)
    signature_std: float = 0.005
    pose_rate_std: float = 0.002  # m and rad per sqrt(s): unmodelled motion (Euler vs exact arc)
    known_radius: bool = True  # the extractor refits each circle with the pipes' known radius
    confirm_count: int = 2
    gate_probability: float = 0.99
    initial_pose_std: tuple[float, float, float] = (0.0, 0.0, 0.0)
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("speed_noise", "steer_noise", "pose_rate_std"):
            v = real(name, getattr(self, name))
            if not (0.0 <= v <= 10.0):
                raise ParameterError(name, v, "0 <= value <= 10")
            object.__setattr__(self, name, v)
        for name in ("range_std", "bearing_std", "signature_std"):
            object.__setattr__(self, name, positive(name, getattr(self, name), 10.0))
        s = tuple(float(v) for v in self.initial_pose_std)
        if len(s) != 3 or not all(math.isfinite(v) and v >= 0 for v in s):
            raise ParameterError("initial_pose_std", self.initial_pose_std, "[sx, sy, stheta], each >= 0")
        object.__setattr__(self, "initial_pose_std", s)
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ParameterError("seed", self.seed, "an integer >= 0")
        AssociationConfig(self.association, self.gate_probability, confirm_count=self.confirm_count)


@dataclass(frozen=True)
class EstimationSpec:
    laser: LaserParams = field(default_factory=LaserParams)
    site: Site = field(default_factory=Site)
    estimator: EstimatorConfig = field(default_factory=EstimatorConfig)


@dataclass
class ClosedLoopEstimate:
    """The estimator's side of a closed-loop run."""

    landmarks: np.ndarray  # (N, d) map estimate
    landmark_covs: np.ndarray  # (N, d, d)
    pipes: np.ndarray  # (P, 3) the true site
    walls: np.ndarray
    cov_t: np.ndarray
    pose_covs: np.ndarray  # (E, 3, 3) of the sensor pose
    counts: dict
    metrics: dict


def _rear_from_sensor(sp: np.ndarray, theta: float, mount) -> tuple[float, float]:
    mx, my, _ = mount
    c, s = math.cos(theta), math.sin(theta)
    return float(sp[0] - c * mx + s * my), float(sp[1] - s * mx - c * my)


def _map_metrics(lms: np.ndarray, pipes: np.ndarray, max_dist: float = 0.3) -> dict:
    if lms.size == 0 or pipes.size == 0:
        return {"map_landmarks": int(lms.shape[0]), "map_matched": 0, "map_rmse_m": math.nan, "map_spurious": 0}
    from scipy.optimize import linear_sum_assignment

    D = np.linalg.norm(lms[:, None, :2] - pipes[None, :, :2], axis=2)
    ri, ci = linear_sum_assignment(D)
    ok = D[ri, ci] <= max_dist
    d = D[ri[ok], ci[ok]]
    return {
        "map_landmarks": int(lms.shape[0]),
        "map_matched": int(ok.sum()),
        "map_rmse_m": float(np.sqrt(np.mean(d**2))) if d.size else math.nan,
        "map_spurious": int(lms.shape[0] - ok.sum()),
    }


def simulate_closed_loop(
    model: Unicycle | Car,
    gains: PGROriginGains,
    start,
    spec: EstimationSpec,
    *,
    duration: float,
    control_period: float,
    termination: Termination | None = None,
    switching=None,
) -> SimulationResult:
    """PGR-O with EKF-SLAM in the loop (see the module docstring)."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):  # small matrices: one BLAS thread is faster
        return _closed_loop(model, gains, start, spec, duration, control_period, termination, switching)


def _closed_loop(model, gains, start, spec, duration, control_period, termination, switching) -> SimulationResult:
    from .simulation import _check_pose

    x, y, th = _check_pose(start)
    duration = positive("duration", duration, 1e7)
    h = positive("control_period", control_period, 1e3)
    lp, site, ec = spec.laser, spec.site, spec.estimator
    if lp.scan_period < h - 1e-12:
        raise ParameterError("scan_period", lp.scan_period, f">= control_period ({h:g} s)")
    term = termination or Termination()
    rng = np.random.default_rng(ec.seed)
    law = PGROrigin(gains, model)
    strategy = getattr(switching, "strategy", "none")
    is_car = isinstance(model, Car)
    a, b, myaw = lp.mount

    # the EKF tracks the sensor pose; it starts at the (known) start pose, perhaps with an error
    sp0 = sensor_pose((x, y, th), lp)
    err0 = rng.standard_normal(3) * np.asarray(ec.initial_pose_std)
    P0 = np.diag(np.square(np.maximum(ec.initial_pose_std, 1e-6)))
    assoc = AssociationConfig(
        ec.association, ec.gate_probability, confirm_count=ec.confirm_count, confirm_window=10 * lp.scan_period
    )
    ekf = EKFSlam(sp0 + err0, P0, signature=ec.signature, association=assoc)
    floor = MeasurementNoise(ec.range_std, ec.bearing_std, ec.signature_std).matrix(ec.signature)
    radius = float(np.median(site.pipes[:, 2])) if (ec.known_radius and site.pipes.size) else None
    extractor = CircleExtractor(known_radius=radius)
    M = np.diag([ec.speed_noise**2 + 1e-12, ec.steer_noise**2 + 1e-12])
    Q_rate = np.eye(3) * ec.pose_rate_std**2

    n_steps = int(math.ceil(duration / h - 1e-9))
    scan_every = max(1, int(round(lp.scan_period / h)))
    th_est_cont = th + err0[2]
    rec = {k: [] for k in ("t", "x", "y", "theta", "u1", "u2", "u2c", "V", "ex", "ey", "eth", "sx", "sy", "sth", "nl")}
    events: list[Event] = []
    counts: dict[str, int] = {}
    cov_t: list[float] = []
    covs: list[np.ndarray] = []
    feat_counts = {"scans": 0, "features": 0, "bad_readings": 0}

    def note(ev: Event) -> None:
        c = counts.get(ev.type, 0) + 1
        counts[ev.type] = c
        if c <= MAX_EVENTS_PER_TYPE:
            events.append(ev)

    outcome, message = "timeout", ""
    switches = 0
    prev_sign = 0.0
    for k in range(n_steps + 1):
        t = k * h
        sp = ekf.pose
        th_est_cont = th_est_cont + float(wrap(sp[2] - myaw - th_est_cont))
        xe, ye = _rear_from_sensor(sp, th_est_cont, lp.mount)
        u1, u2c = law.command(xe, ye, th_est_cont)
        u2 = model.apply_limits(u2c)
        C = ekf.pose_cov
        for key, v in (
            ("t", t),
            ("x", x),
            ("y", y),
            ("theta", th),
            ("u1", u1),
            ("u2", u2),
            ("u2c", u2c),
            ("V", law.lyapunov(x, y, th)),
            ("ex", xe),
            ("ey", ye),
            ("eth", th_est_cont),
            ("sx", math.sqrt(max(C[0, 0], 0))),
            ("sy", math.sqrt(max(C[1, 1], 0))),
            ("sth", math.sqrt(max(C[2, 2], 0))),
            ("nl", ekf.n_landmarks),
        ):
            rec[key].append(v)
        if k % 10 == 0:
            cov_t.append(t)
            covs.append(C.copy())
        pose_e = (xe, ye, th_est_cont)
        r_e = math.hypot(xe, ye)
        if r_e <= term.position_tolerance and abs(float(wrap(th_est_cont))) <= term.heading_tolerance:
            outcome = "converged"
            note(Event(t, "converged", (x, y, th), {"estimate": list(pose_e)}))
            message = f"the estimate reached the goal at t = {t:.2f} s"
            break
        if (
            r_e > term.position_tolerance
            and abs(u1) < term.stop_speed
            and abs(model.turn_rate(u1, u2)) < term.stop_turn_rate
            and law.singular_index(xe, ye, th_est_cont) < term.stop_ratio
        ):
            note(Event(t, "singular_stop", (x, y, th), {"estimate": list(pose_e), "gains": _gains_dict(law)}))
            if strategy != "none" and switches < switching.max_switches:
                from .switching import switch_gains

                before = prev_sign if prev_sign != 0.0 else (1.0 if u1 >= 0 else -1.0)
                dec = switch_gains(pose_e, law.gains, before, switching, model, term.stop_speed)
                if dec.ok:
                    switches += 1
                    law = replace(law, gains=dec.gains)
                    u1, u2c = law.command(xe, ye, th_est_cont)
                    u2 = model.apply_limits(u2c)
                    rec["u1"][-1], rec["u2"][-1], rec["u2c"][-1] = u1, u2, u2c
                    note(
                        Event(
                            t,
                            "gain_switch",
                            (x, y, th),
                            {**_gains_dict(law), "estimate": list(pose_e), "strategy": strategy, "reason": dec.reason},
                        )
                    )
                    prev_sign = 1.0 if u1 > 0 else -1.0
                else:
                    note(Event(t, "switch_failed", (x, y, th), {"reason": dec.reason}))
                    outcome, message = "stopped", f"stuck at a singular point at t = {t:.2f} s; {dec.reason}"
                    break
            else:
                outcome, message = "stopped", f"stuck at a singular point at t = {t:.2f} s"
                break
        if k == n_steps:
            note(Event(t, "timeout", (x, y, th)))
            message = f"not converged after {t:.2f} s"
            break
        sgn = 1.0 if u1 > 0 else (-1.0 if u1 < 0 else 0.0)
        if sgn != 0.0:
            if prev_sign != 0.0 and sgn != prev_sign:
                note(Event(t, "reversal", (x, y, th), {"u1": u1}))
            prev_sign = sgn
        # the true robot moves; the odometry measures what it did, with noise
        x, y, th = model.step(x, y, th, u1, u2, h)
        v_m = u1 + rng.standard_normal() * ec.speed_noise
        u2_m = u2 + rng.standard_normal() * ec.steer_noise
        if is_car:
            new, G, V = car_motion(ekf.pose, v_m, u2_m, h, model.wheelbase, a, b)
        else:
            new, G, V = unicycle_motion(ekf.pose, v_m, u2_m, h, a, b)
        ekf.predict(new, G, V, M, Q_rate * h)
        ekf.pose[2] = float(wrap(ekf.pose[2]))
        if (k + 1) % scan_every == 0:
            ranges = scan((x, y, th), site, lp, rng)
            f = extract_circles(ranges, lp, extractor)
            feat_counts["scans"] += 1
            feat_counts["features"] += len(f.features)
            feat_counts["bad_readings"] += f.bad_readings
            if f.features:
                z = f.z()
                Rk = f.covs()
                z[:, 1] = wrap(z[:, 1] + myaw)
                if not ec.signature:
                    z = z[:, :2]
                    Rk = Rk[:, :2, :2]
                ekf.update(z, Rk + floor[None], t=t + h)
    res = SimulationResult(
        t=np.asarray(rec["t"]),
        x=np.asarray(rec["x"]),
        y=np.asarray(rec["y"]),
        theta=np.asarray(rec["theta"]),
        u1=np.asarray(rec["u1"]),
        u2=np.asarray(rec["u2"]),
        u2_command=np.asarray(rec["u2c"]),
        lyapunov=np.asarray(rec["V"]),
        outcome=outcome,
        events=events,
        message=message,
        event_counts=counts,
        final_gains=_gains_dict(law),
        extra={
            "est_x": np.asarray(rec["ex"]),
            "est_y": np.asarray(rec["ey"]),
            "est_theta": np.asarray(rec["eth"]),
            "std_x": np.asarray(rec["sx"]),
            "std_y": np.asarray(rec["sy"]),
            "std_theta": np.asarray(rec["sth"]),
            "landmarks": np.asarray(rec["nl"], dtype=float),
        },
    )
    ex = res.extra
    err = np.hypot(ex["est_x"] - res.x, ex["est_y"] - res.y)
    lms = ekf.landmarks().copy()
    metrics = {
        "estimate_rmse_m": float(np.sqrt(np.mean(err**2))),
        "estimate_max_error_m": float(err.max()),
        "final_estimate_error_m": float(err[-1]),
        "final_heading_estimate_error_rad": float(abs(wrap(ex["est_theta"][-1] - res.theta[-1]))),
        "final_true_position_error_m": float(math.hypot(res.x[-1], res.y[-1])),
        "final_true_heading_error_rad": float(abs(wrap(res.theta[-1]))),
        **_map_metrics(lms, site.pipes),
    }
    n = ekf.n_landmarks
    res.estimate = ClosedLoopEstimate(  # type: ignore[attr-defined]
        landmarks=lms,
        landmark_covs=np.array([ekf.landmark_cov(j).copy() for j in range(n)]) if n else np.empty((0, ekf.d, ekf.d)),
        pipes=site.pipes.copy(),
        walls=site.walls.copy(),
        cov_t=np.asarray(cov_t),
        pose_covs=np.asarray(covs),
        counts={**ekf.counts, **feat_counts},
        metrics=metrics,
    )
    return res
