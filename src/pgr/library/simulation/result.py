"""What the simulation engines return for one robot: its time series, events and outcome.

:class:`SimulationResult` is the run of one robot (the single-run simulator, passage tracking), a
:class:`pgr.library.results.Result`; :class:`ClosedLoopResult` adds what the estimator and the goal
sequencer of the closed loop produce. :class:`Recorder` collects the samples of a run as named columns.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pgr.library.geometry.pose import Pose
from pgr.library.hybrid.events import Event, EventLog, Outcome
from pgr.library.results import Result

__all__ = ["SimulationResult", "ClosedLoopResult", "Recorder"]

#: the columns every run has, in the order of ``trajectory.csv``
BASE_COLUMNS = ("t", "x", "y", "theta", "u1", "u2", "u2_command", "lyapunov")


@dataclass(kw_only=True)
class SimulationResult(Result):
    """Time series and outcome of one run.

    Arrays have one entry per control sample: the pose at ``t`` and the commands applied from
    ``t`` on (``u2_command`` is the law's output before saturation, ``u2`` the applied input, 0 at the
    final sample of a finished run). ``extra`` holds further columns (estimate, cross-track, ...).
    ``model`` is the robot and ``goal`` the goal pose (map frame) the run drove to; ``route`` the passage
    of a passage-tracking run (``None`` otherwise). ``success``: the run converged.
    """

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    theta: np.ndarray
    u1: np.ndarray
    u2: np.ndarray
    u2_command: np.ndarray
    lyapunov: np.ndarray
    outcome: Outcome
    events: list[Event]
    event_counts: dict[str, int] = field(default_factory=dict)
    final_gains: dict = field(default_factory=dict)
    extra: dict[str, np.ndarray] = field(default_factory=dict)
    model: object = None
    goal: Pose = (0.0, 0.0, 0.0)
    route: object = None

    @property
    def final_pose(self) -> tuple[float, float, float]:
        return float(self.x[-1]), float(self.y[-1]), float(self.theta[-1])

    @property
    def time(self) -> float:
        return float(self.t[-1])

    @property
    def success(self) -> bool:
        return self.outcome == Outcome.CONVERGED

    def events_of(self, kind: str) -> list[Event]:
        return [e for e in self.events if e.type == kind]

    def arrays(self) -> dict[str, np.ndarray]:
        """The time series as named columns (:meth:`columns`)."""
        return self.columns()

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


@dataclass(kw_only=True)
class ClosedLoopResult(SimulationResult):
    """A closed-loop run: the true motion, with the estimate as extra columns, the estimator's
    result (:class:`pgr.library.simulation.estimators.ClosedLoopEstimate`) and one result per goal."""

    estimate: object = None
    goals: list = field(default_factory=list)


class Recorder:
    """Samples of a run, one row at a time, as named columns (lists until :meth:`arrays`)."""

    def __init__(self, names) -> None:
        self.names = tuple(names)
        self._rows: list[tuple] = []

    def row(self, *values) -> None:
        """One sample: a value for each of :attr:`names`, in order."""
        self._rows.append(values)

    def __len__(self) -> int:
        return len(self._rows)

    def arrays(self) -> dict[str, np.ndarray]:
        data = np.array(self._rows, dtype=float).reshape(len(self._rows), len(self.names))
        return {n: data[:, i].copy() for i, n in enumerate(self.names)}

    def result(self, outcome: Outcome, log: EventLog, message: str = "", final_gains=None, cls=SimulationResult, **kw):
        """A result of the recorded columns: the :data:`BASE_COLUMNS` as fields, the rest as ``extra``."""
        arr = self.arrays()
        extra = {n: a for n, a in arr.items() if n not in BASE_COLUMNS}
        base = {n: arr[n] if n in arr else np.full(len(self), np.nan) for n in BASE_COLUMNS}
        return cls(
            **base,
            outcome=outcome,
            events=log.events,
            message=message,
            event_counts=dict(log.counts),
            final_gains=final_gains or {},
            extra=extra,
            **kw,
        )
