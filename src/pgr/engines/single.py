"""The single-run simulator: the Regulator in a loop with the exact motion of the model.

A run is a sequence of control periods of length ``h``. At the start of each period the
:class:`pgr.Regulator` gives the command for the current pose (the law, the steering saturation,
the rules that end the run and the switching at stops: :mod:`pgr.hybrid`), and the command is held
over the period (zero-order hold) while the motion is integrated exactly
(:func:`pgr.models.arc_step`). The result therefore depends on ``h``, as a real sampled controller
does, and not on integrator error. The run ends when the Regulator's status is no longer
``driving``: ``converged``, ``stopped`` (a singular stop with no restart left) or ``timeout`` (the
duration has passed).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import ParameterError
from ..geometry.pose import as_pose
from ..hybrid.events import EventLog, Outcome, Status
from ..hybrid.regulator import Regulator
from ..hybrid.rules import Termination, steps_until_timeout
from ..hybrid.switching import SwitchingConfig
from ..laws.pgr_origin import PGROrigin
from ..limits import MAX_SAMPLES_PER_RUN, check_recording
from ..models import Car, Unicycle, arc_step
from ..params import POSE_RANGE, Param, param, validate_fields
from .result import BASE_COLUMNS, Recorder, SimulationResult

__all__ = ["simulate", "RunSettings", "check_run", "START", "GOAL"]

#: the start pose of a run
START = Param("start", "initial pose [x m, y m, theta rad]", kind="pose", note=POSE_RANGE)
#: the goal pose of a run (PGR-O works in its frame)
GOAL = Param(
    "goal",
    "goal pose [x m, y m, theta rad] in the map frame: the robot stops there with that heading (pgr-origin)",
    kind="pose",
    note=POSE_RANGE,
    default=(0.0, 0.0, 0.0),
)


@dataclass(frozen=True)
class RunSettings:
    """How long a run lasts and how often the controller acts."""

    duration: float = param("duration", "time-out", units="s", lo=0.0, hi=1e7)
    control_period: float = param(
        "control_period",
        "control period h; commands are held over it",
        units="s",
        lo=0.0,
        hi=1e3,
        note="control_period <= duration, duration / control_period <= 2^31 - 1",
    )

    def __post_init__(self) -> None:
        validate_fields(self)
        if self.control_period > self.duration:
            raise ParameterError(
                "control_period", self.control_period, f"0 < control_period <= duration ({self.duration:g})"
            )
        if self.duration / self.control_period > MAX_SAMPLES_PER_RUN:
            raise ParameterError(
                "control_period",
                self.control_period,
                "",
                f"duration / control_period = {self.duration / self.control_period:.3g} samples, more than the "
                f"{MAX_SAMPLES_PER_RUN:,} a run may have (lengthen control_period or shorten duration)",
            )


def check_run(duration, control_period) -> RunSettings:
    """The validated duration and control period (:class:`ParameterError` naming the range)."""
    return RunSettings(duration, control_period)


def simulate(
    model: Unicycle | Car,
    law: PGROrigin,
    start,
    *,
    duration: float,
    control_period: float,
    termination: Termination | None = None,
    switching: SwitchingConfig | None = None,
    goal=(0.0, 0.0, 0.0),
) -> SimulationResult:
    """Run PGR-O ``law`` on ``model`` from ``start`` = (x, y, theta) for at most ``duration`` seconds.

    Returns a :class:`SimulationResult` whose ``outcome`` is ``converged``, ``stopped`` or
    ``timeout``. ``switching`` (a :class:`pgr.SwitchingConfig`) restarts the robot at singular stops
    with switched gains; ``goal`` is the goal pose (default: the origin).
    """
    x, y, th = as_pose(start, "start", bounded=True)
    run = check_run(duration, control_period)
    h = run.control_period
    reg = Regulator(
        model,
        law=law,
        switching=switching,
        termination=termination,
        goal=goal,
        timeout=run.duration,
        heading="continuous",
    )
    log = EventLog()
    rec = Recorder(BASE_COLUMNS)
    n_steps = steps_until_timeout(run.duration, h)
    check_recording(n_steps + 1, len(rec.names))
    for k in range(n_steps + 1):
        t = k * h
        cmd = reg.step(t, (x, y, th))
        if cmd.records:
            log.extend(cmd.records)
        rec.row(t, x, y, th, cmd.u1, cmd.u2, cmd.u2_command, cmd.lyapunov)
        if cmd.status is not Status.DRIVING:
            break
        x, y, th = arc_step(x, y, th, cmd.u1, cmd.turn_rate, h)  # = model.step(..., cmd.u2, h)
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(th)):  # pragma: no cover
            raise FloatingPointError(f"state became non-finite at t = {t + h:g} s")
    outcome = reg.status.outcome if reg.status is not Status.DRIVING else Outcome.TIMEOUT
    return rec.result(outcome, log, reg.message, reg.gains.to_dict())
