"""What happens in a run: outcomes, the controller's status, events and the event log.

Enums are :class:`enum.StrEnum`: they compare equal to, format as and serialise to the strings
``summary.json`` has always written (``Outcome.CONVERGED == "converged"``).

Events (:class:`EventKind`): ``converged`` and ``timeout`` end a run; ``singular_stop`` is noted at
every stop, and ends the run unless a ``gain_switch`` follows at the same sample (Chapter 5's
switching; ``switch_failed`` when the strategy cannot restart the robot) or a ``manoeuvre`` (the
complete strategy); ``reversal`` (u1 changed
sign) and ``y_axis_crossing`` (x changed sign away from the goal: theta_r jumps by pi) explain it.
The closed loop adds ``goal_start``, ``goal_reached``, ``goal_failed`` and ``collision``; passage
tracking ``left_passage``, ``piece_switch`` and ``route_completed``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum, StrEnum

__all__ = ["Outcome", "Status", "StatusCode", "EventKind", "Event", "EventLog", "MAX_EVENTS_PER_TYPE"]

#: Non-terminal events of one kind kept in a log; the rest are only counted (``event_counts``), so
#: that a chattering run (for example along the y-axis) does not produce a huge event list.
MAX_EVENTS_PER_TYPE = 100


class Outcome(StrEnum):
    """How a run ended."""

    CONVERGED = "converged"
    STOPPED = "stopped"
    TIMEOUT = "timeout"


class Status(StrEnum):
    """The controller's state after a step: still driving, or one of the three ends of a run."""

    DRIVING = "driving"
    CONVERGED = "converged"
    STOPPED = "stopped"
    TIMEOUT = "timeout"

    @property
    def terminal(self) -> bool:
        return self is not Status.DRIVING

    @property
    def outcome(self) -> Outcome:
        """The run's :class:`Outcome` for a terminal status."""
        return Outcome(self.value)


class StatusCode(IntEnum):
    """The status as the number array engines store (``pgr.library.simulation`` outcome codes 1-3)."""

    DRIVING = 0
    CONVERGED = 1
    STOPPED = 2
    TIMEOUT = 3

    @property
    def status(self) -> Status:
        return Status[self.name]


class EventKind(StrEnum):
    CONVERGED = "converged"
    SINGULAR_STOP = "singular_stop"
    TIMEOUT = "timeout"
    REVERSAL = "reversal"
    Y_AXIS_CROSSING = "y_axis_crossing"
    GAIN_SWITCH = "gain_switch"
    SWITCH_FAILED = "switch_failed"
    MANOEUVRE = "manoeuvre"
    GOAL_START = "goal_start"
    GOAL_REACHED = "goal_reached"
    GOAL_FAILED = "goal_failed"
    COLLISION = "collision"
    ANCHORED = "anchored"
    MAP_LOST = "map_lost"
    LEFT_PASSAGE = "left_passage"
    PIECE_SWITCH = "piece_switch"
    ROUTE_COMPLETED = "route_completed"


@dataclass(frozen=True)
class Event:
    """Something that happened at time ``t`` (s) at ``pose`` = (x, y, theta), with its data."""

    t: float
    type: EventKind
    pose: tuple[float, float, float]
    data: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        """``{"t", "type", "pose", ...data}``: the event as ``summary.json`` writes it."""
        d = {"t": self.t, "type": str(self.type), "pose": list(self.pose)}
        if self.data:
            d.update(self.data)
        return d


class EventLog:
    """Events of a run in order, at most :data:`MAX_EVENTS_PER_TYPE` of a kind, every one counted."""

    def __init__(self, cap: int = MAX_EVENTS_PER_TYPE) -> None:
        self.events: list[Event] = []
        self.counts: dict[str, int] = {}
        self._cap = cap

    def note(self, ev: Event) -> None:
        key = str(ev.type)
        c = self.counts.get(key, 0) + 1
        self.counts[key] = c
        if c <= self._cap:
            self.events.append(ev)

    def extend(self, events) -> None:
        for ev in events:
            self.note(ev)
