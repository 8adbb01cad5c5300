"""Single-run simulator: sampled control with exact motion between samples, and run-ending events.

A run is a sequence of control periods of length ``h``. At the start of each period the law is
evaluated at the current pose, the model's limits (steering saturation) are applied, and the
commands are held over the period (zero-order hold) while the motion is integrated exactly
(:func:`pgr.models.arc_step`). The result therefore depends on ``h``, as a real sampled controller
does, and not on integrator error.

Events (:class:`Event`), in the order they are checked at each sample:

``converged``        (terminal) |(x, y)| <= position tolerance and |wrap(theta)| <= heading tolerance.
``singular_stop``    (terminal) the robot is stuck away from the goal: |u1| < ``stop_speed``,
                     |theta'| < ``stop_turn_rate``, |(x, y)| > position tolerance and, for a law
                     that has one (PGR-O), its singular index rho < ``stop_ratio``
                     (:func:`pgr.controllers.singular_index`: 0 on S1/S2, about 1 on the final
                     approach, where u1 ~ lambda1 r is small only because r is). For the car this
                     is the stall on a singular surface S1/S2 (5-1) under steering saturation.
``timeout``          (terminal) the duration is reached.
``gain_switch``      with a switching strategy, a singular stop is followed by new gains and a
                     restart from the same pose and time (:mod:`pgr.switching`); the stop is then
                     not terminal. ``switch_failed`` when the strategy cannot restart the robot.
``reversal``         u1 changed sign (the robot turned from backward to forward or back).
``y_axis_crossing``  x changed sign away from the origin: theta_r = atan(n y / x) jumps by pi.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Protocol

import numpy as np

from ._validate import positive, real
from .controllers import (
    PGROriginGains,
    lyapunov,
    pgr_origin_car,
    pgr_origin_unicycle,
    singular_index,
)
from .errors import ParameterError
from .models import Car, Unicycle

__all__ = [
    "Event",
    "Law",
    "PGROrigin",
    "SimulationResult",
    "Termination",
    "simulate",
    "wrap_angle",
]

OUTCOMES = ("converged", "stopped", "timeout")

#: Non-terminal events of one type kept in a result; the rest are only counted (``event_counts``),
#: so that a chattering run (for example along the y-axis) does not produce a huge event list.
MAX_EVENTS_PER_TYPE = 100


def wrap_angle(a: float) -> float:
    """Wrap an angle to (-pi, pi]."""
    w = math.fmod(a + math.pi, 2.0 * math.pi)
    if w <= 0.0:
        w += 2.0 * math.pi
    return w - math.pi


class Law(Protocol):
    """A control law: a pure function of the pose giving the commanded (u1, u2)."""

    def command(self, x: float, y: float, theta: float) -> tuple[float, float]: ...


@dataclass(frozen=True)
class PGROrigin:
    """PGR-O for a given model: (2-18)-(2-19) for a :class:`Unicycle`, (4-14)-(4-15) for a :class:`Car`."""

    gains: PGROriginGains
    model: Unicycle | Car

    def command(self, x: float, y: float, theta: float) -> tuple[float, float]:
        if isinstance(self.model, Car):
            return pgr_origin_car(x, y, theta, self.gains, self.model.wheelbase)
        return pgr_origin_unicycle(x, y, theta, self.gains)

    def lyapunov(self, x: float, y: float, theta: float) -> float:
        return lyapunov(x, y, theta, self.gains)

    def singular_index(self, x: float, y: float, theta: float) -> float:
        return singular_index(x, y, theta, self.gains)


@dataclass(frozen=True)
class Termination:
    """Tolerances that end a run (SI units)."""

    position_tolerance: float = 0.01
    heading_tolerance: float = 0.05
    stop_speed: float = 1e-3
    stop_turn_rate: float = 1e-2
    stop_ratio: float = 0.2

    def __post_init__(self) -> None:
        object.__setattr__(self, "position_tolerance", positive("position_tolerance", self.position_tolerance))
        ht = real("heading_tolerance", self.heading_tolerance)
        if not (0.0 < ht <= math.pi):
            raise ParameterError("heading_tolerance", self.heading_tolerance, "0 < value <= pi")
        object.__setattr__(self, "heading_tolerance", ht)
        object.__setattr__(self, "stop_speed", positive("stop_speed", self.stop_speed))
        object.__setattr__(self, "stop_turn_rate", positive("stop_turn_rate", self.stop_turn_rate))
        sr = real("stop_ratio", self.stop_ratio)
        if not (0.0 < sr <= 1.0):
            raise ParameterError("stop_ratio", self.stop_ratio, "0 < stop_ratio <= 1")
        object.__setattr__(self, "stop_ratio", sr)


@dataclass(frozen=True)
class Event:
    """Something that happened during a run, at time ``t`` (s) and pose ``pose`` = (x, y, theta)."""

    t: float
    type: str
    pose: tuple[float, float, float]
    data: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        d = {"t": self.t, "type": self.type, "pose": list(self.pose)}
        if self.data:
            d.update(self.data)
        return d


@dataclass
class SimulationResult:
    """Time series and outcome of one run.

    Arrays have one entry per control sample: the pose at ``t`` and the commands applied from
    ``t`` on (``u2_command`` is the law's output before saturation, ``u2`` the applied input).
    """

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    theta: np.ndarray
    u1: np.ndarray
    u2: np.ndarray
    u2_command: np.ndarray
    lyapunov: np.ndarray
    outcome: str
    events: list[Event]
    message: str = ""
    event_counts: dict[str, int] = field(default_factory=dict)
    final_gains: dict = field(default_factory=dict)
    extra: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def final_pose(self) -> tuple[float, float, float]:
        return float(self.x[-1]), float(self.y[-1]), float(self.theta[-1])

    @property
    def time(self) -> float:
        return float(self.t[-1])

    @property
    def success(self) -> bool:
        return self.outcome == "converged"

    def events_of(self, kind: str) -> list[Event]:
        return [e for e in self.events if e.type == kind]

    def columns(self) -> dict[str, np.ndarray]:
        """The time series as named columns (the layout of ``trajectory.csv``)."""
        return {
            "t": self.t,
            "x": self.x,
            "y": self.y,
            "theta": self.theta,
            "u1": self.u1,
            "u2": self.u2,
            "u2_command": self.u2_command,
            "lyapunov": self.lyapunov,
            **self.extra,
        }


def _gains_dict(law) -> dict:
    g = getattr(law, "gains", None)
    if g is None:
        return {}
    return {"n": g.n, "lambda": g.lam, "lambda1": g.lam1, "lambda2": g.lam2}


def _check_pose(start) -> tuple[float, float, float]:
    try:
        vals = [float(v) for v in start]
    except (TypeError, ValueError):
        raise ParameterError("start", start, "[x, y, theta] of finite numbers") from None
    if len(vals) != 3 or not all(math.isfinite(v) for v in vals):
        raise ParameterError("start", start, "[x, y, theta] of finite numbers")
    return vals[0], vals[1], vals[2]


def simulate(
    model: Unicycle | Car,
    law: Law,
    start,
    *,
    duration: float,
    control_period: float,
    termination: Termination | None = None,
    switching=None,
) -> SimulationResult:
    """Run ``law`` on ``model`` from ``start`` = (x, y, theta) for at most ``duration`` seconds.

    Returns a :class:`SimulationResult` whose ``outcome`` is ``converged``, ``stopped`` or
    ``timeout``. ``switching`` (a :class:`pgr.switching.SwitchingConfig`) restarts the robot at
    singular stops with switched gains; ``law`` must then have ``gains`` (PGR-O).
    """
    x, y, th = _check_pose(start)
    duration = positive("duration", duration, 1e7)
    h = positive("control_period", control_period, 1e3)
    if h > duration:
        raise ParameterError("control_period", control_period, f"0 < control_period <= duration ({duration:g})")
    term = termination or Termination()
    n_steps = int(math.ceil(duration / h - 1e-9))
    pos_tol = term.position_tolerance
    head_tol = term.heading_tolerance
    lyap = getattr(law, "lyapunov", None)
    sing = getattr(law, "singular_index", None)

    ts: list[float] = []
    xs: list[float] = []
    ys: list[float] = []
    ths: list[float] = []
    u1s: list[float] = []
    u2s: list[float] = []
    u2cs: list[float] = []
    vs: list[float] = []
    events: list[Event] = []
    counts: dict[str, int] = {}

    def note(ev: Event) -> None:
        c = counts.get(ev.type, 0) + 1
        counts[ev.type] = c
        if c <= MAX_EVENTS_PER_TYPE:
            events.append(ev)

    prev_u1_sign = 0.0
    outcome = "timeout"
    message = ""
    switches = 0
    strategy = getattr(switching, "strategy", "none")
    first_gains = getattr(law, "gains", None)

    for k in range(n_steps + 1):
        t = k * h
        u1, u2c = law.command(x, y, th)
        u2 = model.apply_limits(u2c)
        ts.append(t)
        xs.append(x)
        ys.append(y)
        ths.append(th)
        u1s.append(u1)
        u2s.append(u2)
        u2cs.append(u2c)
        vs.append(lyap(x, y, th) if lyap is not None else math.nan)
        pose = (x, y, th)
        r = math.hypot(x, y)
        if r <= pos_tol and abs(wrap_angle(th)) <= head_tol:
            outcome = "converged"
            note(Event(t, "converged", pose))
            message = f"reached the goal at t = {t:.2f} s"
            break
        if (
            r > pos_tol
            and abs(u1) < term.stop_speed
            and abs(model.turn_rate(u1, u2)) < term.stop_turn_rate
            and (sing is None or sing(x, y, th) < term.stop_ratio)
        ):
            note(Event(t, "singular_stop", pose, {"u1": u1, "gains": _gains_dict(law)}))
            from .switching import restart_at_stop

            dec = (
                restart_at_stop(
                    pose, law.gains, u1, prev_u1_sign, switching, switches, model, term.stop_speed, first_gains
                )
                if first_gains is not None
                else None
            )
            if dec is not None:
                if dec.ok:
                    switches += 1
                    law = replace(law, gains=dec.gains)
                    u1, u2c = law.command(x, y, th)
                    u2 = model.apply_limits(u2c)
                    u1s[-1], u2s[-1], u2cs[-1] = u1, u2, u2c
                    lyap = getattr(law, "lyapunov", None)
                    sing = getattr(law, "singular_index", None)
                    vs[-1] = lyap(x, y, th) if lyap is not None else math.nan
                    note(
                        Event(
                            t,
                            "gain_switch",
                            pose,
                            {
                                **_gains_dict(law),
                                "u1_restart": u1,
                                "strategy": strategy,
                                "reason": dec.reason,
                                **({"prediction": dec.prediction} if dec.prediction else {}),
                            },
                        )
                    )
                    prev_u1_sign = 1.0 if u1 > 0 else -1.0
                else:
                    note(Event(t, "switch_failed", pose, {"reason": dec.reason}))
                    outcome = "stopped"
                    message = f"stuck at a singular point at t = {t:.2f} s; {dec.reason}"
                    break
            else:
                outcome = "stopped"
                message = f"stuck at a singular point at t = {t:.2f} s"
                if strategy != "none":
                    message += f" (after {switches} switches, the maximum)"
                break
        if k == n_steps:
            note(Event(t, "timeout", pose))
            message = f"not converged after {t:.2f} s"
            break
        sgn = 1.0 if u1 > 0.0 else (-1.0 if u1 < 0.0 else 0.0)
        if sgn != 0.0:
            if prev_u1_sign != 0.0 and sgn != prev_u1_sign:
                note(Event(t, "reversal", pose, {"u1": u1}))
            prev_u1_sign = sgn
        xn, yn, thn = model.step(x, y, th, u1, u2, h)
        if (x < 0.0 < xn or xn < 0.0 < x) and math.hypot(xn, yn) > pos_tol:
            note(Event(t + h, "y_axis_crossing", (xn, yn, thn)))
        x, y, th = xn, yn, thn
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(th)):  # pragma: no cover
            raise FloatingPointError(f"state became non-finite at t = {t + h:g} s")

    return SimulationResult(
        t=np.asarray(ts),
        x=np.asarray(xs),
        y=np.asarray(ys),
        theta=np.asarray(ths),
        u1=np.asarray(u1s),
        u2=np.asarray(u2s),
        u2_command=np.asarray(u2cs),
        lyapunov=np.asarray(vs),
        outcome=outcome,
        events=events,
        message=message,
        event_counts=counts,
        final_gains=_gains_dict(law),
    )
