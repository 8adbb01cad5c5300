"""The Regulator: PGR-O with steering saturation, stop detection and gain switching, as one object.

This is the hybrid controller of the dissertation (Chapters 2, 4-6) for a real robot loop, and the
single source of truth that every simulator calls: give it the measured or estimated pose in the map
frame at each control sample, send the command it returns::

    reg = pgr.load_scenario("fig5-5-switching").regulator(goal=(1.0, 2.0, 0.5))
    while True:
        cmd = reg.step(t, (x, y, theta))
        robot.drive(cmd.u1, cmd.u2)      # m/s; car: steering angle within max_steer, unicycle: rad/s
        if cmd.status != "driving":
            break

At each step (see :mod:`pgr.library.hybrid.rules` for the rules and their order):

1. the pose is taken into the goal's frame (the law's origin moved to the goal pose); the heading is
   followed continuously: the first heading after a reset is used as given when it lies within
   [-pi, pi] of the goal heading, else moved there by a multiple of 2 pi, and (``heading =
   "measured"``, the default) a change of more than pi between two steps is taken as a wrap of the
   measurement; the simulators, which integrate a continuous heading, say ``"continuous"``;
2. PGR-O gives (u1, u2) (2-18)-(2-19) or (4-14)-(4-15); the car's steering is saturated to u2max;
3. a ``y_axis_crossing`` since the last step is noted; the rules decide ``converged``, a singular
   stop, ``timeout`` or ``driving``; at a singular stop the switching strategy (5-3)-(5-5), Section
   6.7, switches the gains and the robot restarts from the same pose, or the run ends ``stopped``;
   with ``strategy = "complete"`` a stall (a singular stop, a stall at the goal position, PGR-O
   chattering across the y-axis) starts a manoeuvre instead (:mod:`pgr.library.hybrid.manoeuvre`): the
   commands of a Reeds-Shepp path to a staging pose, played open loop, after which PGR-O takes over;
4. a ``reversal`` is noted when u1 changes sign.

A terminal status (``converged``, ``stopped``, ``timeout``) is latched: the command is u1 = u2 = 0
(the robot stands) until :meth:`Regulator.reset` gives a new goal. ``cmd.events`` are the events of
the step as ``summary.json`` writes them (``t``, ``type``, ``pose``: the pose given to ``step``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from numbers import Real

from pgr.library.errors import ParameterError, PgrError
from pgr.library.geometry.pose import TWO_PI, Pose, as_pose, to_frame, wrap
from pgr.library.hybrid.events import Event, EventKind, Status, StatusCode
from pgr.library.hybrid.manoeuvre import Manoeuvre, command_at, plan_manoeuvre
from pgr.library.hybrid.rules import (
    Termination,
    chattering,
    evaluate,
    heading_turns,
    reversal,
    timed_out,
    y_axis_crossing,
)
from pgr.library.hybrid.switching import SwitchingConfig, check_restart_speed, restart_at_stop
from pgr.library.laws.pgr_origin import PGROrigin, PGROriginGains
from pgr.library.models import Car, Unicycle

__all__ = ["Regulator", "Command", "HEADINGS"]

_K = EventKind
_STATUS = tuple(StatusCode(c).status for c in range(4))  # by status code
_STOPPED = int(StatusCode.STOPPED)


@dataclass(slots=True)
class Command:
    """What to send to the robot at one control sample, and why (read it; the Regulator made it).

    ``u1`` (m/s) and ``u2`` (car: steering angle within ``max_steer``; two-wheeled: turn rate, rad/s)
    are the inputs to apply; ``u2_command`` is the law's output before saturation; ``turn_rate`` the
    resulting theta'. ``local_pose`` is the pose in the goal's frame, ``lyapunov`` V (2-11) there
    (a diagnostic: it overflows to inf beyond about 1e154 m, where the commands stay finite).
    """

    t: float
    u1: float
    u2: float
    u2_command: float
    status: Status
    records: tuple[Event, ...] = ()
    local_pose: Pose = (0.0, 0.0, 0.0)
    turn_rate: float = 0.0
    lyapunov: float = math.nan
    message: str = ""

    @property
    def events(self) -> list[dict]:
        """The events of this step, the same dicts as in ``summary.json``."""
        return [e.to_dict() for e in self.records]


def _timeout(value) -> float:
    if value is None:
        return math.inf
    if isinstance(value, bool) or not isinstance(value, Real) or not (value > 0):
        raise ParameterError("timeout", value, "> 0 s (inf: no time limit)")
    return float(value)


def _time(name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, Real) or not math.isfinite(value):
        raise ParameterError(name, value, "a finite time (s)")
    return float(value)


HEADINGS = ("measured", "continuous")


def arrival_message(t: float, local, at_goal: bool, capture: float, goal: str = "the goal", who: str = "") -> str:
    """Why a run converged: within the tolerances, or stalled within the capture radius. ``who`` names
    whose pose it is (the closed loop: "the estimate")."""
    if at_goal:
        return f"{who + ' ' if who else ''}reached {goal} at t = {t:.2f} s"
    xl, yl, thl = local
    return (
        f"stalled {math.hypot(xl, yl) * 1e3:.1f} mm and {abs(wrap(thl)):.3f} rad from {goal}"
        f"{' (' + who.removeprefix('the ') + ')' if who else ''} at t = {t:.2f} s, inside the capture radius "
        f"{capture:g} m"
    )


def _pose(pose) -> Pose:
    """``pose`` as three finite floats: the fast path for a tuple of floats, :func:`as_pose` else."""
    try:
        x, y, th = pose
    except (TypeError, ValueError):
        return as_pose(pose, "pose")
    if type(x) is float and type(y) is float and type(th) is float and (x - x) + (y - y) + (th - th) == 0.0:  # noqa: E721
        return x, y, th
    return as_pose(pose, "pose")


class Regulator:
    """The hybrid PGR-O controller for one robot (see the module docstring).

    Parameters
    ----------
    model:
        :class:`pgr.Unicycle` or :class:`pgr.Car` (its ``max_steer`` is the steering saturation).
    gains:
        :class:`pgr.PGROriginGains`: n, lambda, lambda1, lambda2; :meth:`reset` restores them.
    switching:
        :class:`pgr.SwitchingConfig`: what to do at a singular stop (default: nothing, the run stops).
    termination:
        :class:`pgr.Termination`: the tolerances of convergence and of the stop rule.
    goal:
        the goal pose (x, y, theta) in the map frame; default the origin.
    timeout:
        seconds allowed from the first step after a reset; ``None``: no limit.
    heading:
        ``"measured"`` (a sensor's heading, wrapped or not: a change of more than pi between two steps
        is taken as a wrap) or ``"continuous"`` (the heading is continuous already, as a simulator
        integrates it: every change is real). Either way the first heading after a reset is taken
        within [-pi, pi] of the goal heading (:func:`pgr.library.hybrid.rules.start_heading`).
    law:
        the law object (default ``PGROrigin(gains, model)``; a subclass may change ``evaluate``).
    """

    def __init__(
        self,
        model: Unicycle | Car,
        gains: PGROriginGains | None = None,
        *,
        switching: SwitchingConfig | None = None,
        termination: Termination | None = None,
        goal=(0.0, 0.0, 0.0),
        timeout: float | None = None,
        heading: str = "measured",
        law: PGROrigin | None = None,
    ) -> None:
        if not isinstance(model, Unicycle | Car):
            raise PgrError(f"model = {model!r}: expected pgr.Unicycle or pgr.Car")
        if law is None:
            if not isinstance(gains, PGROriginGains):
                raise PgrError(f"gains = {gains!r}: expected pgr.PGROriginGains")
            law = PGROrigin(gains, model)
        elif not isinstance(law, PGROrigin) or law.model != model:
            raise PgrError(f"law = {law!r}: expected a pgr.PGROrigin for the model {model!r}")
        elif gains is not None and gains != law.gains:
            raise PgrError("gains and law.gains differ: give one of them")
        for name, value, cls in (("switching", switching, SwitchingConfig), ("termination", termination, Termination)):
            if value is not None and not isinstance(value, cls):
                raise PgrError(f"{name} = {value!r}: expected a pgr.{cls.__name__}")
        if heading not in HEADINGS:
            raise ParameterError("heading", heading, " / ".join(f'"{h}"' for h in HEADINGS))
        self.model = model
        self.switching = SwitchingConfig() if switching is None else switching
        self.termination = Termination() if termination is None else termination
        check_restart_speed(self.switching, self.termination)
        self._law0 = law
        self.heading = heading
        self.timeout = _timeout(timeout)
        self.goal: Pose = as_pose(goal, "goal")
        self.reset()

    # -- state -------------------------------------------------------------------------------------

    def reset(self, goal=None, *, timeout: float | None = None, t0: float | None = None) -> None:
        """Start over towards ``goal`` (default: the same goal): the scenario's gains, no switches, the
        clock restarted at ``t0`` (default: the time of the next step); ``timeout`` (s, ``math.inf`` for
        none) replaces the time allowed."""
        if goal is not None:
            self.goal = as_pose(goal, "goal")
        if timeout is not None:
            self.timeout = _timeout(timeout)
        if t0 is not None:
            t0 = _time("t0", t0)
        self.law = self._law0
        self.switches = 0
        self.stops = 0
        self.status = Status.DRIVING
        self.message = ""
        self._t0: float | None = t0
        self._t_last = -math.inf if t0 is None else t0
        self._turns = 0
        self._last_heading: float | None = None
        self._prev_x: float | None = None
        self._sign = 0.0
        self._final: Command | None = None
        self.manoeuvres = 0
        self._crossings = 0  # y-axis crossings since the start or the last manoeuvre
        self._plan: Manoeuvre | None = None
        self._plan_t0 = 0.0

    def retarget(self, goal) -> None:
        """Move the goal (a pose in the map frame) without starting over: the gains, the switches,
        the clock, a manoeuvre under way and the heading's branch stay. For a goal that is refined as
        it is approached (a landmark's estimate); the heading should change by little."""
        self.goal = as_pose(goal, "goal")

    @property
    def gains(self) -> PGROriginGains:
        """The gains in force (switched at stops)."""
        return self.law.gains

    @property
    def initial_gains(self) -> PGROriginGains:
        """The gains a reset restores."""
        return self._law0.gains

    def to_goal_frame(self, pose) -> Pose:
        """``pose`` (map frame) in the goal's frame, with the heading on the branch the controller follows."""
        xl, yl, thl = to_frame(pose, self.goal)
        return xl, yl, thl - TWO_PI * self._turns

    def _follow_heading(self, theta: float) -> None:
        """Keep the branch of the heading: the start rule at the first step, wraps of a measurement."""
        if self._last_heading is None:
            rel = theta - self.goal[2]
            self._turns = int(heading_turns(rel))
        elif self.heading == "measured":
            jump = theta - self._last_heading
            if abs(jump) > math.pi:
                self._turns += round(jump / TWO_PI)
        self._last_heading = theta

    # -- the step ----------------------------------------------------------------------------------

    def step(self, t: float, pose) -> Command:
        """The command for the pose (x, y, theta) measured or estimated at time ``t`` (s)."""
        if type(t) is not float or not t - t == 0.0:  # noqa: E721 (the fast path is exact floats)
            t = _time("t", t)
        if t < self._t_last:
            raise ParameterError("t", t, f">= the time of the previous step ({self._t_last:g} s)")
        self._t_last = t
        if self._final is not None:
            return replace(self._final, t=t, records=())
        pose = _pose(pose)
        if self._t0 is None:
            self._t0 = t
        self._follow_heading(pose[2])
        xl, yl, thl = self.to_goal_frame(pose)
        if not (xl - xl) + (yl - yl) == 0.0:
            raise ParameterError("pose", pose, f"a pose at a finite distance from the goal {self.goal}")
        tol, model = self.termination, self.model
        records: list[Event] = []
        if self._prev_x is not None and y_axis_crossing(self._prev_x, xl, yl, tol):
            records.append(Event(t, _K.Y_AXIS_CROSSING, pose))
            self._crossings += 1
        self._prev_x = xl
        elapsed = t - self._t0
        message = ""
        if self._plan is not None:
            cmd = self._manoeuvre_step(t, pose, elapsed, records)
            if cmd is not None:
                return cmd
            xl, yl, thl = self.to_goal_frame(pose)  # PGR-O takes over, on the heading's new branch
        complete = self.switching.manoeuvres
        while True:
            u1, u2c, rho, V = self.law.evaluate(xl, yl, thl)
            u2 = model.apply_limits(u2c)
            w = model.turn_rate(u1, u2)
            chatter = complete and chattering(self._crossings, self.switching.max_crossings)
            code, at_goal = evaluate(xl, yl, thl, u1, w, rho, elapsed, self.timeout, tol, complete, chatter)
            if code != _STOPPED:
                break
            if complete:
                message = self._plan_manoeuvre(t, pose, (xl, yl, thl), u1, records)
                if message:
                    break
                cmd = self._manoeuvre_step(t, pose, elapsed, records)
                if cmd is not None:
                    return cmd
                xl, yl, thl = self.to_goal_frame(pose)  # an empty manoeuvre: PGR-O again
                continue
            message = self._singular_stop(t, pose, (xl, yl, thl), u1, records)
            if message:
                break
        status = _STATUS[code]
        if status is Status.DRIVING:
            rev, self._sign = reversal(self._sign, u1)
            if rev:
                records.append(Event(t, _K.REVERSAL, pose, {"u1": u1}))
            return Command(t, u1, u2, u2c, status, tuple(records), (xl, yl, thl), w, V)
        if status is Status.CONVERGED:
            records.append(Event(t, _K.CONVERGED, pose, {} if at_goal else {"stalled": True}))
            message = arrival_message(t, (xl, yl, thl), at_goal, tol.capture_radius)
        elif status is Status.TIMEOUT:
            records.append(Event(t, _K.TIMEOUT, pose))
            message = f"not converged after {elapsed:.2f} s"
        self.status, self.message = status, message
        self._final = Command(t, 0.0, 0.0, u2c, status, tuple(records), (xl, yl, thl), 0.0, V, message)
        return self._final

    def _plan_manoeuvre(self, t: float, pose, local, u1: float, records: list) -> str:
        """A stall with the complete strategy: plan the manoeuvre (:mod:`pgr.library.hybrid.manoeuvre`) and
        return "", or return why the run ends here."""
        self.stops += 1
        records.append(Event(t, _K.SINGULAR_STOP, pose, {"u1": u1, "gains": self.law.gains.to_dict()}))
        sw = self.switching
        if self.manoeuvres >= sw.max_manoeuvres:
            return f"stuck at t = {t:.2f} s (after {self.manoeuvres} manoeuvres, the maximum)"
        self.manoeuvres += 1
        self._plan = plan_manoeuvre(local, self.model, sw.staging_distance, sw.manoeuvre_speed)
        self._plan_t0 = t
        records.append(Event(t, _K.MANOEUVRE, pose, self._plan.to_dict()))
        return ""

    def _manoeuvre_step(self, t: float, pose, elapsed: float, records: list) -> Command | None:
        """The manoeuvre's command at ``t``, or ``None`` when it is over (PGR-O takes over)."""
        plan = self._plan
        uu = command_at(plan, self.model, t - self._plan_t0)
        if uu is None:
            self._plan = None
            self._crossings = 0
            xl, yl, thl = self.to_goal_frame(pose)
            self._turns += int(heading_turns(thl))
            return None
        u1, u2 = uu
        xl, yl, thl = self.to_goal_frame(pose)
        if timed_out(elapsed, self.timeout):
            records.append(Event(t, _K.TIMEOUT, pose))
            self.status, self.message = Status.TIMEOUT, f"not converged after {elapsed:.2f} s (in a manoeuvre)"
            V = self.law.evaluate(xl, yl, thl)[3]
            self._final = Command(t, 0.0, 0.0, u2, Status.TIMEOUT, tuple(records), (xl, yl, thl), 0.0, V, self.message)
            return self._final
        rev, self._sign = reversal(self._sign, u1)
        if rev:
            records.append(Event(t, _K.REVERSAL, pose, {"u1": u1}))
        w = self.model.turn_rate(u1, u2)
        V = self.law.evaluate(xl, yl, thl)[3]
        return Command(t, u1, u2, u2, Status.DRIVING, tuple(records), (xl, yl, thl), w, V)

    def _singular_stop(self, t: float, pose, local, u1: float, records: list) -> str:
        """A singular stop at ``local``: switch the gains (the caller evaluates the rules again) and
        return "", or return why the run ends here."""
        self.stops += 1
        gains = self.law.gains
        records.append(Event(t, _K.SINGULAR_STOP, pose, {"u1": u1, "gains": gains.to_dict()}))
        dec = restart_at_stop(
            local,
            gains,
            u1,
            self._sign,
            self.switching,
            self.switches,
            self.model,
            self.termination.stop_speed,
            self._law0.gains,
        )
        if dec is None:
            extra = f" (after {self.switches} switches, the maximum)" if self.switching.strategy != "none" else ""
            return f"stuck at a singular point at t = {t:.2f} s{extra}"
        if not dec.ok:
            records.append(Event(t, _K.SWITCH_FAILED, pose, {"reason": dec.reason}))
            return f"stuck at a singular point at t = {t:.2f} s; {dec.reason}"
        self.switches += 1
        self.law = replace(self.law, gains=dec.gains)
        u1r = self.law.command(*local)[0]
        data = {**dec.gains.to_dict(), "u1_restart": u1r, "strategy": self.switching.strategy, "reason": dec.reason}
        if dec.prediction:
            data["prediction"] = dec.prediction
        records.append(Event(t, _K.GAIN_SWITCH, pose, data))
        self._sign = 1.0 if u1r > 0 else -1.0
        return ""
