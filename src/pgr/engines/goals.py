"""Goals of the closed loop and of the mission: the goal poses, the footprint, and the sequencer that
drives the :class:`pgr.Regulator` from one goal to the next and keeps each goal's record."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from ..errors import ParameterError
from ..geometry.pose import to_frame, wrap
from ..hybrid.events import Event, EventKind, Status
from ..hybrid.regulator import Command, Regulator, arrival_message
from ..hybrid.rules import timed_out
from ..params import param, validate_fields

__all__ = ["Goal", "GoalResult", "Body", "GoalSequencer", "ON_FAILURE"]

ON_FAILURE = ("stop", "continue")


@dataclass(frozen=True)
class Goal:
    """A goal pose in the map frame; PGR-O runs in its frame (the law's origin moved to the goal)."""

    pose: tuple[float, float, float]
    name: str = ""
    timeout: float = math.inf  # s allowed for this goal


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
        d = asdict(self)
        d["goal"] = list(self.goal)
        d["time_s"] = self.t_end - self.t_start
        return d


@dataclass(frozen=True)
class Body:
    """The car's footprint for collision checks (Chapter 6 robot car: 429 x 195 mm)."""

    length: float = param("body_length", "body length", units="m", default=0.429, lo=0.0, hi=100.0)
    width: float = param("body_width", "body width", units="m", default=0.195, lo=0.0, hi=100.0)
    rear_overhang: float = param(
        "rear_overhang",
        "rear axle to the back of the body",
        units="m",
        default=0.0865,
        lo=0.0,
        lo_inclusive=True,
        hi=100.0,
    )

    def __post_init__(self) -> None:
        validate_fields(self)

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


_OUTCOME = {Status.CONVERGED: "reached", Status.STOPPED: "stopped", Status.TIMEOUT: "timeout"}


class GoalSequencer:
    """Goals in turn: resets the Regulator at each, decides what a finished goal means for the run.

    The time allowed for a goal is its own ``timeout`` and at most what is left of ``duration``.
    ``on_failure`` = ``stop`` ends the run at a failed goal, ``continue`` goes on to the next.
    """

    def __init__(self, goals: list[Goal], regulator: Regulator, duration: float, on_failure: str = "stop") -> None:
        if on_failure not in ON_FAILURE:
            raise ParameterError("on_failure", on_failure, " / ".join(ON_FAILURE))
        if not goals:
            raise ParameterError("goals", goals, "at least one goal")
        self.goals = list(goals)
        self.reg = regulator
        self.duration = duration
        self.on_failure = on_failure
        self.index = 0
        self.results: list[GoalResult] = []
        self.t_start = 0.0
        self.distance = 0.0

    @property
    def goal(self) -> Goal:
        return self.goals[self.index]

    @property
    def label(self) -> str:
        return self.goal.name or "the goal"

    def start(self, t: float, true_pose) -> Event:
        """Begin the current goal at time ``t``; returns its ``goal_start`` event."""
        g = self.goal
        self.reg.reset(g.pose, timeout=min(g.timeout, max(self.duration - t, 1e-12)), t0=t)
        self.t_start, self.distance = t, 0.0
        return Event(t, EventKind.GOAL_START, true_pose, {"goal": self.index, "name": g.name, "pose": list(g.pose)})

    def reason(self, cmd: Command, t: float) -> str:
        """Why the current goal ended with ``cmd`` (a terminal command of the Regulator)."""
        if cmd.status is Status.CONVERGED:
            stalled = any(e.data.get("stalled") for e in cmd.records)
            cap = self.reg.termination.capture_radius
            return arrival_message(t, cmd.local_pose, not stalled, cap, self.label, "the estimate")
        if cmd.status is Status.TIMEOUT:
            if timed_out(t - self.t_start, self.goal.timeout):
                return f"not reached within its {self.goal.timeout:g} s"
            return f"not converged after {t:.2f} s"
        return cmd.message

    def finish(self, t: float, outcome: str, reason: str, true_pose, estimate_local) -> Event:
        """Close the current goal's record; returns its ``goal_reached`` or ``goal_failed`` event."""
        g = self.goal
        tx, ty, tth = to_frame(true_pose, g.pose)
        self.results.append(
            GoalResult(
                g.name or f"goal {self.index + 1}",
                tuple(g.pose),
                outcome,
                reason,
                self.t_start,
                t,
                self.distance,
                self.reg.stops,
                self.reg.switches,
                math.hypot(tx, ty),
                abs(wrap(tth)),
                math.hypot(estimate_local[0], estimate_local[1]),
                abs(wrap(estimate_local[2])),
                self.reg.gains.to_dict(),
            )
        )
        kind = EventKind.GOAL_REACHED if outcome == "reached" else EventKind.GOAL_FAILED
        return Event(t, kind, true_pose, {"goal": self.index, "name": g.name, "outcome": outcome, "reason": reason})

    @staticmethod
    def outcome_of(cmd: Command) -> str:
        """The goal's outcome for a terminal command."""
        return _OUTCOME[cmd.status]

    def advance(self, outcome: str) -> bool:
        """Move past the finished goal; True if there is a next goal to drive to."""
        self.index += 1
        if self.index == len(self.goals):
            return False
        return outcome == "reached" or self.on_failure == "continue"

    def not_attempted(self, t: float) -> None:
        """Records for the goals never started (after a failure with ``on_failure = "stop"``)."""
        for j in range(len(self.results), len(self.goals)):
            g = self.goals[j]
            self.results.append(
                GoalResult(g.name or f"goal {j + 1}", tuple(g.pose), "not_attempted", "an earlier goal failed", t, t)
            )
