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
the step (:class:`pgr.library.hybrid.events.Event`: ``t``, ``type``, ``pose``, the pose given to ``step``,
and ``data``; ``event.to_dict()`` is what ``summary.json`` writes).

**Explicit state.** The controller is two records and a pure function: :class:`RegulatorConfig` (the
robot, the law with its initial gains, the switching strategy, the tolerances: fixed while it drives),
:class:`pgr.library.hybrid.state.RegulatorState` (what it remembers between samples: the goal, the gains
in force, the heading's branch, the clock, the counts, a manoeuvre under way, a latched end) and
:func:`regulator_step` ``(config, state, t, pose) -> (state, command)``. :class:`Regulator` wraps them for a
robot loop; ``reg.state`` is its state, and assigning a saved one restores it exactly (the same commands
to the bit from there on).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from numbers import Real

from pgr.library.errors import ParameterError, PgrError
from pgr.library.geometry.pose import TWO_PI, Pose, as_pose, to_frame, wrap
from pgr.library.hybrid.events import Event, EventKind, Status, StatusCode
from pgr.library.hybrid.manoeuvre import command_at, plan_manoeuvre
from pgr.library.hybrid.rules import (
    Termination,
    chattering,
    evaluate,
    heading_turns,
    reversal,
    timed_out,
    y_axis_crossing,
)
from pgr.library.hybrid.state import RegulatorState, initial_state
from pgr.library.hybrid.switching import SwitchingConfig, check_restart_speed, restart_at_stop
from pgr.library.laws.pgr_origin import PGROrigin, PGROriginGains
from pgr.library.models import Car, Unicycle

__all__ = ["Regulator", "RegulatorConfig", "RegulatorState", "Command", "regulator_step", "HEADINGS"]

_K = EventKind
#: a record from its values in field order, without the keyword machinery of RegulatorState(...)
_new_state = tuple.__new__
_STATUS = tuple(StatusCode(c).status for c in range(4))  # by status code
_DRIVING, _STOPPED = int(StatusCode.DRIVING), int(StatusCode.STOPPED)


@dataclass(slots=True)
class Command:
    """What to send to the robot at one control sample, and why (read it; the Regulator made it).

    ``u1`` (m/s) and ``u2`` (car: steering angle within ``max_steer``; two-wheeled: turn rate, rad/s)
    are the inputs to apply; ``u2_command`` is the law's output before saturation; ``turn_rate`` the
    resulting theta'. ``events`` are the events of the step (:class:`pgr.library.hybrid.events.Event`).
    ``local_pose`` is the pose in the goal's frame, ``lyapunov`` V (2-11) there (a diagnostic: it
    overflows to inf beyond about 1e154 m, where the commands stay finite).
    """

    t: float
    u1: float
    u2: float
    u2_command: float
    status: Status
    events: tuple[Event, ...] = ()
    local_pose: Pose = (0.0, 0.0, 0.0)
    turn_rate: float = 0.0
    lyapunov: float = math.nan
    message: str = ""

    def to_dict(self) -> dict:
        """The command as JSON-ready values (its events by :meth:`Event.to_dict`)."""
        from pgr.library.results import jsonable

        return {
            "t": self.t,
            "u1": self.u1,
            "u2": self.u2,
            "u2_command": self.u2_command,
            "status": str(self.status),
            "events": [e.to_dict() for e in self.events],
            "local_pose": list(self.local_pose),
            "turn_rate": self.turn_rate,
            "lyapunov": jsonable(self.lyapunov),
            "message": self.message,
        }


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


@dataclass(frozen=True)
class RegulatorConfig:
    """What the controller is, fixed while it drives: the robot, the law with its initial gains (a
    :class:`pgr.library.laws.pgr_origin.PGROrigin`, or a subclass that changes ``evaluate``), what to do at
    a singular stop, the tolerances, and how the heading is measured (:data:`HEADINGS`)."""

    model: Unicycle | Car
    law: PGROrigin
    switching: SwitchingConfig = field(default_factory=SwitchingConfig)
    termination: Termination = field(default_factory=Termination)
    heading: str = "measured"
    #: the law with switched gains, made once per gains (a cache, not state: the same law for the same gains)
    _laws: dict = field(default_factory=dict, init=False, repr=False, compare=False)
    #: what every sample reads, looked up once: (the law, its gains, the chatter rule's limit or None, the
    #: tolerances, heading "measured")
    _fast: tuple = field(default=(), init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not isinstance(self.model, Unicycle | Car):
            raise PgrError(f"model = {self.model!r}: expected pgr.Unicycle or pgr.Car")
        if not isinstance(self.law, PGROrigin) or self.law.model != self.model:
            raise PgrError(f"law = {self.law!r}: expected a pgr.PGROrigin for the model {self.model!r}")
        for name, value, cls in (
            ("switching", self.switching, SwitchingConfig),
            ("termination", self.termination, Termination),
        ):
            if not isinstance(value, cls):
                raise PgrError(f"{name} = {value!r}: expected a pgr.{cls.__name__}")
        if self.heading not in HEADINGS:
            raise ParameterError("heading", self.heading, " / ".join(f'"{h}"' for h in HEADINGS))
        check_restart_speed(self.switching, self.termination)
        chatter = self.switching.max_crossings if self.switching.manoeuvres else None
        fast = (self.law, self.law.gains, chatter, self.termination, self.heading == "measured")
        object.__setattr__(self, "_fast", fast)

    @property
    def gains(self) -> PGROriginGains:
        """The initial gains (a reset restores them)."""
        return self.law.gains

    def law_for(self, gains: PGROriginGains) -> PGROrigin:
        """The law with ``gains`` in force."""
        law, law_gains = self._fast[:2]
        if gains is law_gains:
            return law
        law = self._laws.get(gains)
        if law is None:
            law = self._laws[gains] = replace(self.law, gains=gains)
        return law


def _local(pose: Pose, s: RegulatorState) -> Pose:
    """``pose`` (map frame) in the goal's frame, on the branch of the heading the law follows."""
    xl, yl, thl = to_frame(pose, s.goal)
    return xl, yl, thl - TWO_PI * s.turns


def regulator_step(config: RegulatorConfig, state: RegulatorState, t: float, pose) -> tuple[RegulatorState, Command]:
    """One control sample of the hybrid controller: the next state and the command for the pose (x, y,
    theta) measured or estimated at time ``t`` (s), in the map frame. Pure: ``state`` is not changed, and the
    same (config, state, t, pose) give the same result to the bit (the module docstring lists the steps).

    The usual sample (driving on, no manoeuvre) keeps the state in local variables and builds the next
    record once; a rare sample (a manoeuvre, a stop, the end) works on the record (``s``) through the
    functions below."""
    if type(t) is not float or not t - t == 0.0:  # noqa: E721 (the fast path is exact floats)
        t = _time("t", t)
    (status, crossings, turns, sign, crossings_base, goal, timeout, gains, message, t0, t_last, last_heading, prev_x,
     stops, switches, manoeuvres, plan, plan_t0, final) = state  # fmt: skip
    if t < t_last:
        raise ParameterError("t", t, f">= the time of the previous step ({t_last:g} s)")
    if final is not None:
        return state._replace(t_last=t), replace(final, t=t, events=())
    pose = _pose(pose)
    law0, gains0, max_crossings, termination, measured = config._fast
    if t0 is None:
        t0 = t
    # 1. the goal's frame, on the heading's branch: the start rule at the first step, wraps of a measurement
    theta = pose[2]
    if last_heading is None:
        turns = int(heading_turns(theta - goal[2]))
    elif measured and abs(theta - last_heading) > math.pi:
        turns += round((theta - last_heading) / TWO_PI)
    xl, yl, thl = to_frame(pose, goal)
    thl -= TWO_PI * turns
    if not (xl - xl) + (yl - yl) == 0.0:
        raise ParameterError("pose", pose, f"a pose at a finite distance from the goal {goal}")
    events: list[Event] = []
    if prev_x is not None and y_axis_crossing(prev_x, xl, yl, termination):
        events.append(Event(t, _K.Y_AXIS_CROSSING, pose))
        crossings += 1
    elapsed = t - t0
    s = None  # the record, once a rare sample needs it
    if plan is not None:  # a manoeuvre under way: its command, or PGR-O again once it is over
        s = state._replace(t0=t0, t_last=t, turns=turns, last_heading=theta, prev_x=xl, crossings=crossings)
        s, cmd = _manoeuvre_command(config, s, t, pose, events, elapsed)
        if cmd is not None:
            return s, cmd
        gains, crossings_base, (xl, yl, thl) = s.gains, s.crossings_base, _local(pose, s)
    model, complete = config.model, max_crossings is not None
    while True:  # 2.-3. the law and the rules; again after a switch or an empty manoeuvre
        u1, u2c, rho, V = (law0 if gains is gains0 else config.law_for(gains)).evaluate(xl, yl, thl)
        u2 = model.apply_limits(u2c)
        w = model.turn_rate(u1, u2)
        chatter = complete and chattering(crossings - crossings_base, max_crossings)
        code, at_goal = evaluate(xl, yl, thl, u1, w, rho, elapsed, timeout, termination, complete, chatter)
        if code != _STOPPED:
            break
        if s is None:
            s = state._replace(t0=t0, t_last=t, turns=turns, last_heading=theta, prev_x=xl, crossings=crossings)
        local = (xl, yl, thl)
        if complete:  # the complete strategy: a manoeuvre into PGR-O's funnel
            s, message = _plan_manoeuvre(config, s, t, pose, local, u1, events)
            if message:
                break
            s, cmd = _manoeuvre_command(config, s, t, pose, events, elapsed)
            if cmd is not None:
                return s, cmd
        else:  # Chapter 5's switching: new gains, and the rules again from the same pose
            s, message = _singular_stop(config, s, t, pose, local, u1, events)
            if message:
                break
        gains, crossings_base, (xl, yl, thl) = s.gains, s.crossings_base, _local(pose, s)
    local = (xl, yl, thl)
    if code == _DRIVING:
        rev, sign = reversal(s.sign if s is not None else sign, u1)  # 4. a reversal
        if rev:
            events.append(Event(t, _K.REVERSAL, pose, {"u1": u1}))
        if s is None:  # the usual sample: the next record from the local variables
            s = _new_state(RegulatorState, (status, crossings, turns, sign, crossings_base, goal, timeout, gains,
                           message, t0, t, theta, xl, stops, switches, manoeuvres, plan, plan_t0, final))  # fmt: skip
        else:
            s = s._replace(sign=sign)
        return s, Command(t, u1, u2, u2c, Status.DRIVING, tuple(events), local, w, V)
    if s is None:
        s = state._replace(t0=t0, t_last=t, turns=turns, last_heading=theta, prev_x=xl, crossings=crossings)
    status = _STATUS[code]
    if status is Status.CONVERGED:
        events.append(Event(t, _K.CONVERGED, pose, {} if at_goal else {"stalled": True}))
        message = arrival_message(t, local, at_goal, termination.capture_radius)
    elif status is Status.TIMEOUT:
        events.append(Event(t, _K.TIMEOUT, pose))
        message = f"not converged after {elapsed:.2f} s"
    return _end(s, t, status, message, u2c, local, V, events)


def _end(s: RegulatorState, t: float, status: Status, message: str, u2c: float, local: Pose, V: float, events):
    """A terminal status: the command u1 = u2 = 0, latched until a reset."""
    final = Command(t, 0.0, 0.0, u2c, status, tuple(events), local, 0.0, V, message)
    return s._replace(status=status, message=message, final=final), final


def _plan_manoeuvre(config: RegulatorConfig, s: RegulatorState, t: float, pose, local: Pose, u1: float, events):
    """A stall with the complete strategy: (the state with the manoeuvre planned, ""), or (the state, why the
    run ends here) (:mod:`pgr.library.hybrid.manoeuvre`)."""
    sw = config.switching
    s = s._replace(stops=s.stops + 1)
    events.append(Event(t, _K.SINGULAR_STOP, pose, {"u1": u1, "gains": s.gains.to_dict()}))
    if s.manoeuvres >= sw.max_manoeuvres:
        return s, f"stuck at t = {t:.2f} s (after {s.manoeuvres} manoeuvres, the maximum)"
    plan = plan_manoeuvre(local, config.model, sw.staging_distance, sw.manoeuvre_speed)
    events.append(Event(t, _K.MANOEUVRE, pose, plan.to_dict()))
    return s._replace(manoeuvres=s.manoeuvres + 1, plan=plan, plan_t0=t), ""


def _manoeuvre_command(config: RegulatorConfig, s: RegulatorState, t: float, pose, events, elapsed: float):
    """(the state, the manoeuvre's command at ``t``), or (the state, ``None``) when the manoeuvre is over: PGR-O
    takes over from the heading's new branch, and the chatter rule counts crossings from here."""
    model = config.model
    uu = command_at(s.plan, model, t - s.plan_t0)
    if uu is None:
        s = s._replace(plan=None, crossings_base=s.crossings)
        return s._replace(turns=s.turns + int(heading_turns(_local(pose, s)[2]))), None
    u1, u2 = uu
    local = _local(pose, s)
    V = config.law_for(s.gains).evaluate(*local)[3]
    if timed_out(elapsed, s.timeout):
        events.append(Event(t, _K.TIMEOUT, pose))
        return _end(s, t, Status.TIMEOUT, f"not converged after {elapsed:.2f} s (in a manoeuvre)", u2, local, V, events)
    rev, sign = reversal(s.sign, u1)
    if rev:
        events.append(Event(t, _K.REVERSAL, pose, {"u1": u1}))
    cmd = Command(t, u1, u2, u2, Status.DRIVING, tuple(events), local, model.turn_rate(u1, u2), V)
    return s._replace(sign=sign), cmd


def _singular_stop(config: RegulatorConfig, s: RegulatorState, t: float, pose, local: Pose, u1: float, events):
    """A singular stop: (the state with the gains switched, "") and the caller evaluates the rules again, or
    (the state, why the run ends here)."""
    sw = config.switching
    s = s._replace(stops=s.stops + 1)
    events.append(Event(t, _K.SINGULAR_STOP, pose, {"u1": u1, "gains": s.gains.to_dict()}))
    dec = restart_at_stop(
        local, s.gains, u1, s.sign, sw, s.switches, config.model, config.termination.stop_speed, config.gains
    )
    if dec is None:
        extra = f" (after {s.switches} switches, the maximum)" if sw.strategy != "none" else ""
        return s, f"stuck at a singular point at t = {t:.2f} s{extra}"
    if not dec.ok:
        events.append(Event(t, _K.SWITCH_FAILED, pose, {"reason": dec.reason}))
        return s, f"stuck at a singular point at t = {t:.2f} s; {dec.reason}"
    u1r = config.law_for(dec.gains).command(*local)[0]
    data = {**dec.gains.to_dict(), "u1_restart": u1r, "strategy": sw.strategy, "reason": dec.reason}
    if dec.prediction:
        data["prediction"] = dec.prediction
    events.append(Event(t, _K.GAIN_SWITCH, pose, data))
    return s._replace(switches=s.switches + 1, gains=dec.gains, sign=1.0 if u1r > 0 else -1.0), ""


class Regulator:
    """The hybrid PGR-O controller for one robot (see the module docstring): :func:`regulator_step` with its
    state kept between samples.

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
        the law object (default ``PGROrigin(model, gains)``; a subclass may change ``evaluate``).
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
            law = PGROrigin(model, gains)
        elif isinstance(law, PGROrigin) and gains is not None and gains != law.gains:
            raise PgrError("gains and law.gains differ: give one of them")
        self.config = RegulatorConfig(
            model,
            law,
            SwitchingConfig() if switching is None else switching,
            Termination() if termination is None else termination,
            heading,
        )
        self._state = initial_state(as_pose(goal, "goal"), _timeout(timeout), self.config.gains)

    # -- state -------------------------------------------------------------------------------------

    @property
    def state(self) -> RegulatorState:
        """The hybrid state (a frozen record). Assigning a state saved earlier from this controller restores
        it: the steps from there give the same commands to the bit."""
        return self._state

    @state.setter
    def state(self, value: RegulatorState) -> None:
        if not isinstance(value, RegulatorState):
            raise PgrError(f"state = {value!r}: expected a pgr.RegulatorState (a saved reg.state)")
        self._state = value

    def step(self, t: float, pose) -> Command:
        """The command for the pose (x, y, theta) measured or estimated at time ``t`` (s)."""
        self._state, cmd = regulator_step(self.config, self._state, t, pose)
        return cmd

    def reset(self, goal=None, *, timeout: float | None = None, t0: float | None = None) -> None:
        """Start over towards ``goal`` (default: the same goal): the scenario's gains, no switches, the
        clock restarted at ``t0`` (default: the time of the next step); ``timeout`` (s, ``math.inf`` for
        none) replaces the time allowed."""
        s = self._state
        self._state = initial_state(
            s.goal if goal is None else as_pose(goal, "goal"),
            s.timeout if timeout is None else _timeout(timeout),
            self.config.gains,
            None if t0 is None else _time("t0", t0),
        )

    def retarget(self, goal) -> None:
        """Move the goal (a pose in the map frame) without starting over: the gains, the switches,
        the clock, a manoeuvre under way and the heading's branch stay. For a goal that is refined as
        it is approached (a landmark's estimate); the heading should change by little."""
        self._state = self._state._replace(goal=as_pose(goal, "goal"))

    def to_goal_frame(self, pose) -> Pose:
        """``pose`` (map frame) in the goal's frame, with the heading on the branch the controller follows."""
        return _local(pose, self._state)

    # -- what the state holds, by name -------------------------------------------------------------

    model = property(lambda self: self.config.model, doc="the robot model")
    switching = property(lambda self: self.config.switching, doc="what the controller does at a singular stop")
    termination = property(lambda self: self.config.termination, doc="the tolerances of the rules")
    heading = property(lambda self: self.config.heading, doc="how the heading is measured (HEADINGS)")
    goal = property(lambda self: self._state.goal, doc="the goal pose in the map frame")
    timeout = property(lambda self: self._state.timeout, doc="seconds allowed from the first step after a reset")
    status = property(lambda self: self._state.status, doc="the status after the last step")
    message = property(lambda self: self._state.message, doc="why the run ended, once it has")
    stops = property(lambda self: self._state.stops, doc="singular stops since the reset")
    switches = property(lambda self: self._state.switches, doc="gain switches since the reset")
    manoeuvres = property(lambda self: self._state.manoeuvres, doc="manoeuvres since the reset")
    gains = property(lambda self: self._state.gains, doc="the gains in force (switched at stops)")
    initial_gains = property(lambda self: self.config.gains, doc="the gains a reset restores")

    @property
    def law(self) -> PGROrigin:
        """The law with the gains in force."""
        return self.config.law_for(self._state.gains)
