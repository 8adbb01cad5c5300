"""The single-run simulator: the Regulator in a loop with the exact motion of the model.

A run is a sequence of control periods of length ``h``. At the start of each period the
:class:`pgr.Regulator` gives the command for the current pose (the law, the steering saturation,
the rules that end the run and the switching at stops: :mod:`pgr.library.hybrid`), and the command is held
over the period (zero-order hold) while the motion is integrated exactly
(:func:`pgr.library.models.arc_step`). The result therefore depends on ``h``, as a real sampled controller
does, and not on integrator error. The run ends when the Regulator's status is no longer
``driving``: ``converged``, ``stopped`` (a singular stop with no restart left) or ``timeout`` (the
duration has passed).
"""

from __future__ import annotations

from pgr.library.geometry.pose import as_pose
from pgr.library.hybrid.events import EventLog, Outcome, Status
from pgr.library.hybrid.regulator import regulator_step
from pgr.library.hybrid.rules import steps_until_timeout
from pgr.library.models import arc_step
from pgr.library.resources import check_recording
from pgr.library.simulation.result import BASE_COLUMNS, Recorder, SimulationResult
from pgr.library.simulation.settings import RunSpec, require_spec

__all__ = ["simulate"]


def simulate(spec: RunSpec, start) -> SimulationResult:
    """Run the PGR-O controller of ``spec`` (a :class:`pgr.RunSpec`) from ``start`` = (x, y, theta) for at most
    ``spec.duration`` seconds.

    Returns a :class:`SimulationResult` whose ``outcome`` is ``converged``, ``stopped`` or ``timeout``; its
    ``events`` say why.
    """
    spec = require_spec(spec, "simulate")
    model = spec.model
    x, y, th = as_pose(start, "start", bounded=True)
    h = spec.control_period
    reg = spec.regulator(heading="continuous")
    log = EventLog()
    rec = Recorder(BASE_COLUMNS)
    n_steps = steps_until_timeout(spec.duration, h)
    check_recording(n_steps + 1, len(rec.names))
    config, state, row, driving = reg.config, reg.state, rec.row, Status.DRIVING
    for k in range(n_steps + 1):
        t = k * h
        state, cmd = regulator_step(config, state, t, (x, y, th))
        if cmd.events:
            log.extend(cmd.events)
        row(t, x, y, th, cmd.u1, cmd.u2, cmd.u2_command, cmd.lyapunov)
        if cmd.status is not driving:
            break
        x, y, th = arc_step(x, y, th, cmd.u1, cmd.turn_rate, h)  # = model.step(..., cmd.u2, h)
        if not (x - x) + (y - y) + (th - th) == 0.0:  # pragma: no cover (a NaN or an infinity)
            raise FloatingPointError(f"state became non-finite at t = {t + h:g} s")
    reg.state = state
    outcome = reg.status.outcome if reg.status is not Status.DRIVING else Outcome.TIMEOUT
    return rec.result(outcome, log, reg.message, reg.gains.to_dict(), model=model, goal=reg.goal)
