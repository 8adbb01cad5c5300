"""The closed loop of Fig. 6.11 and the mission engine: the Regulator driven by an estimate.

Every control period ``h``:

1. the estimator adapter gives the pose the controller sees (:mod:`pgr.library.simulation.estimators`: the
   EKF-SLAM estimate, or the true pose);
2. the :class:`pgr.Regulator` gives the command for it in the current goal's frame (the law, the
   saturation, the rules and the switching at stops: :mod:`pgr.library.hybrid`); the recorder keeps the
   sample and the events, with the true pose in the map frame and the estimate beside it;
3. when the goal's run ends (``converged``, ``stopped``, ``timeout``, or a collision of the true
   footprint with a pipe), the goal sequencer (:mod:`pgr.library.simulation.goals`) closes the goal and
   starts the next one (the robot stands for that period), or ends the run. A goal anchored to a
   landmark (:class:`pgr.library.simulation.goals.Anchor`) follows the landmark's estimate from the moment it
   is mapped; an approach that ends at the surveyed goal with no landmark found is ``not_found``.
   When the estimate can no longer be trusted (``watch``, :class:`pgr.library.simulation.estimators.MapWatch`:
   no laser update for too long, or the pose uncertainty too large) the goal is ``lost`` and the run
   ends there, whatever ``on_failure`` says: no goal is reached by a robot that does not know where
   it is;
4. the true robot moves along its exact arc (:func:`pgr.library.models.arc_step`); the estimator is told
   the applied inputs (odometry, prediction) and scans the true site when a scan is due.

The goal is reached when the controller's (estimated) pose is within the tolerances, or when the
car stalls within ``termination.capture_radius`` of the goal (near the goal u1 = -lambda1 x
cos(theta) - lambda2 y sin(theta) vanishes before a residual heading error does, and a car cannot
turn on the spot). The result is a :class:`pgr.library.simulation.result.ClosedLoopResult` of the **true**
motion, with the estimate as extra columns, the map in ``result.estimate`` and the goals'
records in ``result.goals``.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from pgr.library.estimation.blas import one_blas_thread
from pgr.library.geometry.pose import as_pose, wrap
from pgr.library.hybrid.events import Event, EventKind, EventLog, Outcome, Status
from pgr.library.hybrid.regulator import Regulator
from pgr.library.hybrid.rules import Termination, steps_until_timeout
from pgr.library.resources import check_recording
from pgr.library.simulation.estimators import EstimationSpec, MapWatch, PerfectEstimator, SlamEstimator
from pgr.library.simulation.goals import Body, Goal, GoalSequencer
from pgr.library.simulation.result import BASE_COLUMNS, ClosedLoopResult, Recorder
from pgr.library.simulation.settings import RunSpec, check_run, require_spec

__all__ = ["run_goals", "simulate_closed_loop", "CLOSED_LOOP_COLUMNS"]

#: the columns of a closed-loop run beyond :data:`pgr.library.simulation.result.BASE_COLUMNS`
CLOSED_LOOP_COLUMNS = (
    "est_x",
    "est_y",
    "est_theta",
    "std_x",
    "std_y",
    "std_theta",
    "landmarks",
    "goal",
    "cov_xy",
    "cov_xtheta",
    "cov_ytheta",
)
_LOOP_EVENTS = (EventKind.GOAL_START, EventKind.GOAL_REACHED, EventKind.GOAL_FAILED, EventKind.COLLISION)


#: a stall within this many position tolerances of a goal ends its approach (the capture radius)
CAPTURE_TOLERANCES = 5.0


def capture_radius(termination: Termination) -> float:
    """The capture radius of the closed loop: :data:`CAPTURE_TOLERANCES` x the position tolerance."""
    return CAPTURE_TOLERANCES * termination.position_tolerance


def simulate_closed_loop(spec: RunSpec, start, estimation: EstimationSpec) -> ClosedLoopResult:
    """The PGR-O controller of ``spec`` with EKF-SLAM (``estimation``) in the loop, to ``spec.goal`` (map frame;
    the origin in Fig. 6.11).

    A stall within five times the position tolerance of the goal ends the run as converged (the
    capture radius, see the module docstring)."""
    spec = require_spec(spec, "simulate_closed_loop")
    term = spec.termination
    if term.capture_radius == 0.0:
        spec = spec.replace(termination=replace(term, capture_radius=capture_radius(term)))
    goal = spec.goal
    res = run_goals(
        spec,
        start,
        estimation,
        [Goal(goal, "origin" if tuple(goal) == (0.0, 0.0, 0.0) else "goal")],
        scan_record_every=1,
    )
    g = res.goals[0]
    res.outcome = {"reached": Outcome.CONVERGED, "stopped": Outcome.STOPPED}.get(g.outcome, Outcome.TIMEOUT)
    res.message = g.reason
    return res


def run_goals(
    spec: RunSpec,
    start,
    estimation: EstimationSpec | None,
    goals: list[Goal],
    *,
    body: Body | None = None,
    on_failure: str = "stop",
    scan_record_every: int = 0,
    estimator=None,
    watch: MapWatch | None = None,
) -> ClosedLoopResult:
    """Drive the controller of ``spec`` to each goal in turn with the estimate in the loop (one filter, one map);
    ``spec.goal`` is not used (the goals are).

    ``estimation`` describes the EKF-SLAM (:class:`SlamEstimator`); ``estimator`` replaces it by another
    adapter (``"perfect"``: :class:`PerfectEstimator`, the true pose). At each goal the gains are
    reset. ``body`` enables collision checks of the true footprint against the pipes. Every
    ``scan_record_every``-th scan is kept in ``result.estimate.scans`` (for animations and bags).
    ``watch`` ends the run when the estimate is lost (module docstring); ``None``: never.
    """
    spec = require_spec(spec, "run_goals")
    model = spec.model
    pose = as_pose(start, "start", bounded=True)
    run = check_run(spec.duration, spec.control_period)
    reg = spec.regulator(heading="continuous")
    seq = GoalSequencer(goals, reg, run.duration, on_failure)
    if estimator is None or estimator == "slam":
        estimator = SlamEstimator(model, estimation or EstimationSpec(), pose, run.control_period, scan_record_every)
    elif estimator == "perfect":
        estimator = PerfectEstimator(model, pose, estimation.site.pipes if estimation is not None else None)
    with one_blas_thread():  # small matrices: one BLAS thread is faster
        return _drive(model, pose, run, reg, seq, estimator, estimation, body, watch)


def _drive(model, pose, run, reg: Regulator, seq: GoalSequencer, est, spec, body, watch) -> ClosedLoopResult:
    x, y, th = pose
    h = run.control_period
    n_steps = steps_until_timeout(run.duration, h)
    rec = Recorder(BASE_COLUMNS + CLOSED_LOOP_COLUMNS)
    check_recording(n_steps + 1, len(rec.names) + 2)  # and the odometry
    log = EventLog()
    odo_v: list[float] = []  # the odometry of the interval after each sample: measured speed and turn rate
    odo_w: list[float] = []
    pipes = spec.site.pipes if spec is not None else np.empty((0, 3))
    log.note(seq.start(0.0, (x, y, th)))
    for k in range(n_steps + 1):
        t = k * h
        xe, ye, the = est.pose()
        ev = seq.follow(t, (x, y, th), est.landmarks)
        if ev is not None:
            log.note(ev)
        cmd = reg.step(t, (xe, ye, the))
        true_local = reg.to_goal_frame((x, y, th))
        sx, sy, sth = est.pose_std()
        cxy, cxt, cyt = est.pose_cross_cov()
        rec.row(
            t,
            x,
            y,
            th,
            cmd.u1,
            cmd.u2,
            cmd.u2_command,
            reg.law.lyapunov(*true_local),
            xe,
            ye,
            the,
            sx,
            sy,
            sth,
            est.n_landmarks,
            seq.index,
            cxy,
            cxt,
            cyt,
        )
        est.sample(k, t)
        for ev in cmd.events:  # the controller's events, at the true pose with the estimate beside
            log.note(Event(ev.t, ev.type, (x, y, th), {**ev.data, "estimate": [xe, ye, the], "goal": seq.index}))
        status = cmd.status
        outcome = None
        lost = est.lost(t, watch) if watch is not None else ""
        if lost:
            log.note(Event(t, EventKind.MAP_LOST, (x, y, th), {"reason": lost, "goal": seq.index}))
            outcome, reason = "lost", lost
        elif status is Status.CONVERGED and seq.missing_landmark():
            ev = seq.follow(t, (x, y, th), est.landmarks)  # mapped at the last scan?
            if ev is None:
                outcome, reason = "not_found", seq.not_found_reason()
            else:  # found at last: approach the landmark's goal with the time left
                log.note(ev)
                left = seq.goal.timeout - (t - seq.t_start)
                reg.reset(reg.goal, timeout=max(min(left, run.duration - t), 1e-12), t0=t)
                odo_v.append(0.0)  # the robot stands for this period, as between two goals
                odo_w.append(0.0)
                continue
        elif status is not Status.DRIVING:
            outcome, reason = seq.outcome_of(cmd), seq.reason(cmd, t)
        elif body is not None:
            j = body.hits(x, y, th, pipes)
            if j >= 0:
                log.note(Event(t, EventKind.COLLISION, (x, y, th), {"pipe": j, "goal": seq.index}))
                outcome = "collision"
                reason = f"the body hit pipe {j + 1} at ({pipes[j, 0]:g}, {pipes[j, 1]:g}) at t = {t:.2f} s"
        if outcome is not None:
            log.note(seq.finish(t, outcome, reason, (x, y, th), cmd.local_pose))
            if not seq.advance(outcome) or k == n_steps:
                break
            log.note(seq.start(t, (x, y, th)))
            odo_v.append(0.0)  # the robot stands for this period: no odometry, the rows stay aligned
            odo_w.append(0.0)
            continue  # the next sample commands towards the new goal
        xn, yn, thn = model.step(x, y, th, cmd.u1, cmd.u2, h)
        seq.distance += math.hypot(xn - x, yn - y)
        x, y, th = xn, yn, thn
        v_m, w_m = est.advance(cmd.u1, cmd.u2, h)
        odo_v.append(v_m)
        odo_w.append(w_m)
        est.observe((x, y, th), k, t + h)
    seq.not_attempted(t)
    return _result(rec, log, seq, est, odo_v, odo_w, model)


def _result(rec: Recorder, log: EventLog, seq: GoalSequencer, est, odo_v, odo_w, model) -> ClosedLoopResult:
    results = seq.results
    if all(g.outcome == "reached" for g in results):
        outcome = Outcome.CONVERGED
    else:
        outcome = Outcome.STOPPED if any(g.outcome == "stopped" for g in results) else Outcome.TIMEOUT
    res = rec.result(
        outcome,
        log,
        "; ".join(f"{g.name}: {g.outcome} ({g.reason})" for g in results),
        seq.reg.gains.to_dict(),
        cls=ClosedLoopResult,
        model=model,
        goal=seq.goals[-1].pose if seq.goals else (0.0, 0.0, 0.0),
    )
    n = len(res.t)
    res.extra["odo_v"] = np.pad(np.asarray(odo_v, dtype=float), (0, n - len(odo_v)))
    res.extra["odo_w"] = np.pad(np.asarray(odo_w, dtype=float), (0, n - len(odo_w)))
    ex = res.extra
    err = np.hypot(ex["est_x"] - res.x, ex["est_y"] - res.y)
    single = len(seq.goals) == 1
    metrics = {
        "estimate_rmse_m": float(np.sqrt(np.mean(err**2))),
        "estimate_max_error_m": float(err.max()),
        "final_estimate_error_m": float(err[-1]),
        "final_heading_estimate_error_rad": float(abs(wrap(float(ex["est_theta"][-1] - res.theta[-1])))),
        "final_true_position_error_m": results[-1].position_error_m if single else math.nan,
        "final_true_heading_error_rad": results[-1].heading_error_rad if single else math.nan,
    }
    res.estimate = est.result(metrics, float(res.t[-1]) if n else None)
    res.goals = results
    return res
