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
is the origin of that frame. The run converges when the estimate is within the termination
tolerances, or when the car stalls (|u1| below the stop speed) with its estimate within five times
the position tolerance: near the goal u1 = -lambda1 x cos(theta) - lambda2 y sin(theta) vanishes
before a residual heading error does, and a car cannot turn on the spot. The result is a
:class:`pgr.simulation.SimulationResult` of the **true** motion, with the estimate as extra columns and
the map in ``result.estimate``.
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

__all__ = [
    "Body",
    "ClosedLoopEstimate",
    "EstimationSpec",
    "EstimatorConfig",
    "Goal",
    "GoalResult",
    "run_goals",
    "simulate_closed_loop",
]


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
    feature_max_range: float = math.inf  # m: features farther than this are not used (noise grows with range)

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
        fmr = float(self.feature_max_range) if isinstance(self.feature_max_range, int | float) else math.nan
        if not fmr > 0:
            raise ParameterError("feature_max_range", self.feature_max_range, "> 0 (m)")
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
    scan_t: np.ndarray = field(default_factory=lambda: np.empty(0))
    scans: np.ndarray = field(default_factory=lambda: np.empty((0, 0), dtype=np.float32))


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
    return _closed_loop(model, gains, start, spec, duration, control_period, termination, switching)


def _closed_loop(model, gains, start, spec, duration, control_period, termination, switching) -> SimulationResult:
    res = run_goals(
        model,
        gains,
        start,
        spec,
        [Goal((0.0, 0.0, 0.0), "origin", capture_radius=5.0 * (termination or Termination()).position_tolerance)],
        duration=duration,
        control_period=control_period,
        termination=termination,
        switching=switching,
        scan_record_every=1,
    )
    g = res.goals[0]
    res.outcome = {"reached": "converged", "stopped": "stopped"}.get(g.outcome, "timeout")
    res.message = g.reason
    return res


@dataclass(frozen=True)
class Goal:
    """A goal pose in the map frame; PGR-O runs in its frame (the law's origin moved to the goal)."""

    pose: tuple[float, float, float]
    name: str = ""
    timeout: float = math.inf  # s allowed for this goal
    #: a car that stalls (|u1| < stop speed) with its estimate this close has done what PGR-O can do:
    #: near the goal u1 ~ lambda1 x vanishes before a residual heading error does. 0: off.
    capture_radius: float = 0.0


@dataclass
class GoalResult:
    """What happened on the way to one goal."""

    name: str
    goal: tuple[float, float, float]
    outcome: str  # reached, stopped, timeout, collision, not_attempted
    reason: str
    t_start: float
    t_end: float
    distance_m: float = 0.0
    stops: int = 0
    switches: int = 0
    position_error_m: float = math.nan  # true pose against the goal
    heading_error_rad: float = math.nan
    estimate_position_error_m: float = math.nan  # estimate against the goal
    estimate_heading_error_rad: float = math.nan
    final_gains: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        from dataclasses import asdict

        d = asdict(self)
        d["goal"] = list(self.goal)
        d["time_s"] = self.t_end - self.t_start
        return d


@dataclass(frozen=True)
class Body:
    """The car's footprint for collision checks (Chapter 6 robot car: 429 x 195 mm)."""

    length: float = 0.429
    width: float = 0.195
    rear_overhang: float = 0.0865  # from the rear axle to the back of the body

    def hits(self, x: float, y: float, th: float, pipes: np.ndarray) -> int:
        """Index of a pipe the body overlaps at pose (x, y, th), or -1."""
        if pipes.size == 0:
            return -1
        c, s = math.cos(th), math.sin(th)
        dx, dy = pipes[:, 0] - x, pipes[:, 1] - y
        bx, by = c * dx + s * dy, -s * dx + c * dy
        r = pipes[:, 2]
        ex = np.clip(bx, -self.rear_overhang, self.length - self.rear_overhang)
        ey = np.clip(by, -0.5 * self.width, 0.5 * self.width)
        hit = np.flatnonzero(np.hypot(bx - ex, by - ey) < r)
        return int(hit[0]) if hit.size else -1


def _to_goal(x: float, y: float, th: float, goal) -> tuple[float, float, float]:
    gx, gy, gp = goal
    c, s = math.cos(gp), math.sin(gp)
    dx, dy = x - gx, y - gy
    return c * dx + s * dy, -s * dx + c * dy, th - gp


def run_goals(
    model: Unicycle | Car,
    gains: PGROriginGains,
    start,
    spec: EstimationSpec,
    goals: list[Goal],
    *,
    duration: float,
    control_period: float,
    termination: Termination | None = None,
    switching=None,
    body: Body | None = None,
    on_failure: str = "stop",
    scan_record_every: int = 0,
) -> SimulationResult:
    """Drive to each goal in turn with the EKF-SLAM estimate in the loop (one filter, one map).

    At each goal the gains are reset, the heading is taken modulo 2 pi into the goal's frame, and
    PGR-O, its stop detection and switching run on the estimated pose in that frame. A goal is
    *reached* when the estimate is within the termination tolerances. ``body`` enables collision
    checks of the true footprint against the pipes. ``on_failure`` = ``stop`` ends the run at a
    failed goal, ``continue`` goes on to the next. Every ``scan_record_every``-th scan is kept in
    ``result.estimate.scans`` (for animations and ROS bags).
    """
    from threadpoolctl import threadpool_limits

    from .simulation import _check_pose

    if on_failure not in ("stop", "continue"):
        raise ParameterError("on_failure", on_failure, "stop / continue")
    if not goals:
        raise ParameterError("goals", goals, "at least one goal")
    x, y, th = _check_pose(start)
    duration = positive("duration", duration, 1e7)
    h = positive("control_period", control_period, 1e3)
    lp = spec.laser
    if lp.scan_period < h - 1e-12:
        raise ParameterError("scan_period", lp.scan_period, f">= control_period ({h:g} s)")
    term = termination or Termination()
    with threadpool_limits(limits=1, user_api="blas"):  # small matrices: one BLAS thread is faster
        return _run_goals(
            model, gains, (x, y, th), spec, goals, duration, h, term, switching, body, on_failure, scan_record_every
        )


def _run_goals(model, gains, start, spec, goals, duration, h, term, switching, body, on_failure, scan_record_every):
    x, y, th = start
    lp, site, ec = spec.laser, spec.site, spec.estimator
    rng = np.random.default_rng(ec.seed)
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
    keys = ("t", "x", "y", "theta", "u1", "u2", "u2c", "V", "ex", "ey", "eth", "sx", "sy", "sth", "nl", "goal")
    rec = {k: [] for k in keys}
    events: list[Event] = []
    counts: dict[str, int] = {}
    cov_t: list[float] = []
    covs: list[np.ndarray] = []
    scans_t: list[float] = []
    scans_r: list[np.ndarray] = []
    feat_counts = {"scans": 0, "features": 0, "bad_readings": 0}
    odo_v: list[float] = []  # the odometry of the interval after each sample: measured speed and turn rate
    odo_w: list[float] = []

    def note(ev: Event) -> None:
        c = counts.get(ev.type, 0) + 1
        counts[ev.type] = c
        if c <= MAX_EVENTS_PER_TYPE:
            events.append(ev)

    results: list[GoalResult] = []
    gi = 0
    law = PGROrigin(gains, model)
    goal = goals[0]
    turns = 0.0  # 2 pi multiple taken off the heading in the current goal frame
    g_t0, g_dist, g_stops, switches, prev_sign = 0.0, 0.0, 0, 0, 0.0

    def start_goal(t: float) -> None:
        nonlocal law, turns, g_t0, g_dist, g_stops, switches, prev_sign
        law = PGROrigin(gains, model)
        turns = th_est_cont - goals[gi].pose[2] - float(wrap(th_est_cont - goals[gi].pose[2]))
        g_t0, g_dist, g_stops, switches, prev_sign = t, 0.0, 0, 0, 0.0
        note(Event(t, "goal_start", (x, y, th), {"goal": gi, "name": goals[gi].name, "pose": list(goals[gi].pose)}))

    def finish_goal(t: float, outcome: str, reason: str, pose_l) -> None:
        tx, ty, tth = _to_goal(x, y, th, goal.pose)
        results.append(
            GoalResult(
                goal.name or f"goal {gi + 1}",
                tuple(goal.pose),
                outcome,
                reason,
                g_t0,
                t,
                g_dist,
                g_stops,
                switches,
                math.hypot(tx, ty),
                abs(float(wrap(tth))),
                math.hypot(pose_l[0], pose_l[1]),
                abs(float(wrap(pose_l[2]))),
                _gains_dict(law),
            )
        )
        note(
            Event(
                t,
                "goal_" + ("reached" if outcome == "reached" else "failed"),
                (x, y, th),
                {"goal": gi, "name": goal.name, "outcome": outcome, "reason": reason},
            )
        )

    start_goal(0.0)
    done = False
    for k in range(n_steps + 1):
        t = k * h
        sp = ekf.pose
        th_est_cont = th_est_cont + float(wrap(sp[2] - myaw - th_est_cont))
        xe, ye = _rear_from_sensor(sp, th_est_cont, lp.mount)
        xl, yl, thl = _to_goal(xe, ye, th_est_cont, goal.pose)
        thl -= turns
        u1, u2c = law.command(xl, yl, thl)
        u2 = model.apply_limits(u2c)
        C = ekf.pose_cov
        txl, tyl, tthl = _to_goal(x, y, th, goal.pose)
        for key, v in (
            ("t", t),
            ("x", x),
            ("y", y),
            ("theta", th),
            ("u1", u1),
            ("u2", u2),
            ("u2c", u2c),
            ("V", law.lyapunov(txl, tyl, tthl - turns)),
            ("ex", xe),
            ("ey", ye),
            ("eth", th_est_cont),
            ("sx", math.sqrt(max(C[0, 0], 0))),
            ("sy", math.sqrt(max(C[1, 1], 0))),
            ("sth", math.sqrt(max(C[2, 2], 0))),
            ("nl", ekf.n_landmarks),
            ("goal", gi),
        ):
            rec[key].append(v)
        if k % 10 == 0:
            cov_t.append(t)
            covs.append(C.copy())
        pose_l = (xl, yl, thl)
        r_e = math.hypot(xl, yl)
        failed = None
        if r_e <= term.position_tolerance and abs(float(wrap(thl))) <= term.heading_tolerance:
            note(Event(t, "converged", (x, y, th), {"estimate": [xe, ye, th_est_cont], "goal": gi}))
            finish_goal(t, "reached", f"the estimate reached {goal.name or 'the goal'} at t = {t:.2f} s", pose_l)
            gi += 1
            if gi == len(goals):
                break
            goal = goals[gi]
            start_goal(t)
            continue  # the next sample commands towards the new goal
        if goal.capture_radius > 0 and r_e <= goal.capture_radius and abs(u1) < term.stop_speed:
            note(Event(t, "converged", (x, y, th), {"estimate": [xe, ye, th_est_cont], "goal": gi, "stalled": True}))
            finish_goal(
                t,
                "reached",
                f"stalled {r_e * 1e3:.1f} mm and {abs(float(wrap(thl))):.3f} rad from {goal.name or 'the goal'} "
                f"(estimate) at t = {t:.2f} s, inside the capture radius {goal.capture_radius:g} m",
                pose_l,
            )
            gi += 1
            if gi == len(goals):
                break
            goal = goals[gi]
            start_goal(t)
            continue
        if (
            r_e > term.position_tolerance
            and abs(u1) < term.stop_speed
            and abs(model.turn_rate(u1, u2)) < term.stop_turn_rate
            and law.singular_index(xl, yl, thl) < term.stop_ratio
        ):
            g_stops += 1
            note(
                Event(
                    t,
                    "singular_stop",
                    (x, y, th),
                    {"estimate": [xe, ye, th_est_cont], "goal": gi, "gains": _gains_dict(law)},
                )
            )
            from .switching import restart_at_stop

            dec = restart_at_stop(pose_l, law.gains, u1, prev_sign, switching, switches, model, term.stop_speed, gains)
            if dec is not None:
                if dec.ok:
                    switches += 1
                    law = replace(law, gains=dec.gains)
                    u1, u2c = law.command(xl, yl, thl)
                    u2 = model.apply_limits(u2c)
                    rec["u1"][-1], rec["u2"][-1], rec["u2c"][-1] = u1, u2, u2c
                    note(
                        Event(
                            t,
                            "gain_switch",
                            (x, y, th),
                            {
                                **_gains_dict(law),
                                "estimate": [xe, ye, th_est_cont],
                                "goal": gi,
                                "strategy": strategy,
                                "reason": dec.reason,
                            },
                        )
                    )
                    prev_sign = 1.0 if u1 > 0 else -1.0
                else:
                    note(Event(t, "switch_failed", (x, y, th), {"reason": dec.reason, "goal": gi}))
                    failed = ("stopped", f"stuck at a singular point at t = {t:.2f} s; {dec.reason}")
            else:
                extra = f" (after {switches} switches, the maximum)" if strategy != "none" else ""
                failed = ("stopped", f"stuck at a singular point at t = {t:.2f} s{extra}")
        if failed is None and t - g_t0 >= goal.timeout - 1e-9:
            failed = ("timeout", f"not reached within its {goal.timeout:g} s")
        if failed is None and k == n_steps:
            note(Event(t, "timeout", (x, y, th)))
            failed = ("timeout", f"not converged after {t:.2f} s")
        if failed is None and body is not None:
            j = body.hits(x, y, th, site.pipes)
            if j >= 0:
                note(Event(t, "collision", (x, y, th), {"pipe": j, "goal": gi}))
                failed = (
                    "collision",
                    f"the body hit pipe {j + 1} at ({site.pipes[j, 0]:g}, {site.pipes[j, 1]:g}) at t = {t:.2f} s",
                )
        if failed is not None:
            finish_goal(t, failed[0], failed[1], pose_l)
            gi += 1
            if on_failure == "stop" or gi == len(goals) or k == n_steps:
                done = True
            else:
                goal = goals[gi]
                start_goal(t)
                continue
        if done:
            break
        sgn = 1.0 if u1 > 0 else (-1.0 if u1 < 0 else 0.0)
        if sgn != 0.0:
            if prev_sign != 0.0 and sgn != prev_sign:
                note(Event(t, "reversal", (x, y, th), {"u1": u1}))
            prev_sign = sgn
        # the true robot moves; the odometry measures what it did, with noise
        xn, yn, thn = model.step(x, y, th, u1, u2, h)
        g_dist += math.hypot(xn - x, yn - y)
        x, y, th = xn, yn, thn
        v_m = u1 + rng.standard_normal() * ec.speed_noise
        u2_m = u2 + rng.standard_normal() * ec.steer_noise
        odo_v.append(v_m)
        odo_w.append(v_m * math.tan(u2_m) / model.wheelbase if is_car else u2_m)
        if is_car:
            new, G, V = car_motion(ekf.pose, v_m, u2_m, h, model.wheelbase, a, b, midpoint=True)
        else:
            new, G, V = unicycle_motion(ekf.pose, v_m, u2_m, h, a, b, midpoint=True)
        ekf.predict(new, G, V, M, Q_rate * h)
        ekf.pose[2] = float(wrap(ekf.pose[2]))
        if (k + 1) % scan_every == 0:
            ranges = scan((x, y, th), site, lp, rng)
            if scan_record_every and feat_counts["scans"] % scan_record_every == 0:
                scans_t.append(t + h)
                scans_r.append(ranges.astype(np.float32))
            f = extract_circles(ranges, lp, extractor)
            feat_counts["scans"] += 1
            feat_counts["features"] += len(f.features)
            feat_counts["bad_readings"] += f.bad_readings
            feats = [ft for ft in f.features if ft.range <= ec.feature_max_range]
            if feats:
                z = np.array([ft.z for ft in feats])
                Rk = np.array([ft.cov for ft in feats])
                z[:, 1] = wrap(z[:, 1] + myaw)
                if not ec.signature:
                    z = z[:, :2]
                    Rk = Rk[:, :2, :2]
                ekf.update(z, Rk + floor[None], t=t + h)
    for j in range(gi, len(goals)):  # goals never started
        results.append(
            GoalResult(
                goals[j].name or f"goal {j + 1}", tuple(goals[j].pose), "not_attempted", "an earlier goal failed", t, t
            )
        )
    outcome = (
        "converged"
        if all(g.outcome == "reached" for g in results)
        else ("stopped" if any(g.outcome == "stopped" for g in results) else "timeout")
    )
    law_final = law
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
        message="; ".join(f"{g.name}: {g.outcome} ({g.reason})" for g in results),
        event_counts=counts,
        final_gains=_gains_dict(law_final),
        extra={
            "est_x": np.asarray(rec["ex"]),
            "est_y": np.asarray(rec["ey"]),
            "est_theta": np.asarray(rec["eth"]),
            "std_x": np.asarray(rec["sx"]),
            "std_y": np.asarray(rec["sy"]),
            "std_theta": np.asarray(rec["sth"]),
            "landmarks": np.asarray(rec["nl"], dtype=float),
            "goal": np.asarray(rec["goal"], dtype=float),
            "odo_v": np.pad(np.asarray(odo_v, dtype=float), (0, len(rec["t"]) - len(odo_v))),
            "odo_w": np.pad(np.asarray(odo_w, dtype=float), (0, len(rec["t"]) - len(odo_w))),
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
        "final_true_position_error_m": results[-1].position_error_m if len(goals) == 1 else math.nan,
        "final_true_heading_error_rad": results[-1].heading_error_rad if len(goals) == 1 else math.nan,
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
        scan_t=np.asarray(scans_t),
        scans=np.asarray(scans_r) if scans_r else np.empty((0, lp.n_beams), dtype=np.float32),
    )
    res.goals = results  # type: ignore[attr-defined]
    return res
