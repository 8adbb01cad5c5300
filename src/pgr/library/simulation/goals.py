"""Goals of the closed loop and of the mission: the goal poses, the footprint, and the sequencer that
drives the :class:`pgr.Regulator` from one goal to the next and keeps each goal's record.

**Anchored goals.** A goal beside a landmark (a survey pipe) may carry an :class:`Anchor`: the
landmark's *surveyed* position (where the robot is told it is), the goal's offset from it, and a
search radius. Until a mapped landmark lies within the search radius of the surveyed position, the
goal is the surveyed position plus the offset; from the first such landmark on (the nearest, if
several), the goal is that landmark's *estimate* plus the offset, followed at every control period
(:meth:`GoalSequencer.follow`). The goal heading stays as given. An approach that ends at the
surveyed goal with no landmark found fails as ``not_found`` (:data:`NOT_FOUND`).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from pgr.library.errors import ParameterError
from pgr.library.geometry.pose import to_frame, wrap
from pgr.library.hybrid.events import Event, EventKind, Status
from pgr.library.hybrid.regulator import Command, Regulator, arrival_message
from pgr.library.hybrid.rules import timed_out
from pgr.library.params import Param, param, param_of, validate_fields
from pgr.library.results import Result

__all__ = ["Anchor", "Goal", "GoalResult", "Body", "GoalSequencer", "ON_FAILURE", "NOT_FOUND"]

ON_FAILURE = ("stop", "continue")
#: outcomes that end the run whatever ``on_failure`` says
ENDS_RUN = ("lost", "collision")
#: the reason of a goal whose landmark was not found (the ``not_found`` outcome)
NOT_FOUND = "pipe not found near its surveyed position"


#: the gate of an anchored goal
SEARCH_RADIUS = Param(
    "search_radius",
    "a mapped landmark this close to a pipe's surveyed position is that pipe (the gate)",
    units="m",
    default=0.5,
    lo=0.0,
    hi=100.0,
)


@dataclass(frozen=True)
class Anchor:
    """A goal tied to a landmark: the goal is the landmark plus ``offset`` (map frame).

    ``surveyed`` is where the landmark is believed to be before it is mapped; a mapped landmark
    within ``search_radius`` of it is taken as that landmark (the gate)."""

    surveyed: tuple[float, float]
    offset: tuple[float, float]
    search_radius: float = param_of(SEARCH_RADIUS, default=0.5)

    def __post_init__(self) -> None:
        validate_fields(self)

    def find(self, landmarks: np.ndarray) -> int:
        """Index of the landmark nearest to the surveyed position within the search radius, or -1."""
        if landmarks.size == 0:
            return -1
        d = np.hypot(landmarks[:, 0] - self.surveyed[0], landmarks[:, 1] - self.surveyed[1])
        j = int(np.argmin(d))
        return j if d[j] <= self.search_radius else -1

    def goal_at(self, point, heading: float) -> tuple[float, float, float]:
        """The goal pose for the landmark at ``point``."""
        return float(point[0]) + self.offset[0], float(point[1]) + self.offset[1], heading


@dataclass(frozen=True)
class Goal:
    """A goal pose in the map frame; PGR-O runs in its frame (the law's origin moved to the goal)."""

    pose: tuple[float, float, float]
    name: str = ""
    timeout: float = math.inf  # s allowed for this goal
    anchor: Anchor | None = None  # the goal follows a landmark (module docstring); pose: the planned goal
    true_pose: tuple[float, float, float] | None = None  # the goal the true pose is scored against

    @property
    def scored_pose(self) -> tuple[float, float, float]:
        """The goal that ``position_error_m`` and ``heading_error_rad`` are measured against."""
        return self.pose if self.true_pose is None else self.true_pose


@dataclass(kw_only=True)
class GoalResult(Result):
    """What happened on the way to one goal, a :class:`pgr.library.results.Result`: ``success`` is reaching it,
    ``message`` is ``reason``."""

    name: str
    goal: tuple[float, float, float]
    outcome: str  # reached, stopped, timeout, collision, not_found, lost, not_attempted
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
    driven_goal: tuple[float, float, float] | None = None  # the goal the controller drove to at the end
    landmark: int = -1  # the map landmark an anchored goal followed (-1: none)
    manoeuvres: int = 0  # manoeuvres of the complete strategy

    def __post_init__(self) -> None:
        self.message = self.message or self.reason

    @property
    def success(self) -> bool:
        return self.outcome == "reached"

    def to_dict(self, arrays: bool = False) -> dict:
        """The goal's record as ``summary.json`` and ``goals.csv`` write it (a contract: its keys are the
        fields, with ``time_s``)."""
        d = {k: v for k, v in asdict(self).items() if k != "message"}
        d["goal"] = list(self.goal)
        d["driven_goal"] = list(self.driven_goal) if self.driven_goal is not None else list(self.goal)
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
        self.landmark = -1  # the landmark the current goal follows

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
        self.t_start, self.distance, self.landmark = t, 0.0, -1
        return Event(t, EventKind.GOAL_START, true_pose, {"goal": self.index, "name": g.name, "pose": list(g.pose)})

    def follow(self, t: float, true_pose, landmarks) -> Event | None:
        """Move an anchored goal to its landmark's estimate (module docstring); ``landmarks`` is the
        map (N, >=2), or a callable giving it. Returns an ``anchored`` event (at ``t``, the robot at
        ``true_pose``) when the landmark is first found."""
        a = self.goal.anchor
        if a is None:
            return None
        lms = landmarks() if callable(landmarks) else landmarks
        first = self.landmark < 0
        if first:
            self.landmark = a.find(lms)
            if self.landmark < 0:
                return None
        p = lms[self.landmark]
        self.reg.retarget(a.goal_at(p, self.goal.pose[2]))
        if not first:
            return None
        return Event(
            t,
            EventKind.ANCHORED,
            true_pose,
            {
                "goal": self.index,
                "name": self.goal.name,
                "landmark": self.landmark,
                "estimate": [float(p[0]), float(p[1])],
                "surveyed": list(a.surveyed),
                "driven_goal": list(self.reg.goal),
            },
        )

    def missing_landmark(self) -> bool:
        """The current goal is anchored and its landmark has not been found."""
        return self.goal.anchor is not None and self.landmark < 0

    def not_found_reason(self) -> str:
        a = self.goal.anchor
        assert a is not None
        return f"{NOT_FOUND}: nothing mapped within {a.search_radius:g} m of ({a.surveyed[0]:g}, {a.surveyed[1]:g})"

    def reason(self, cmd: Command, t: float) -> str:
        """Why the current goal ended with ``cmd`` (a terminal command of the Regulator)."""
        if cmd.status is Status.CONVERGED:
            stalled = any(e.data.get("stalled") for e in cmd.events)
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
        tx, ty, tth = to_frame(true_pose, g.scored_pose)
        self.results.append(
            GoalResult(
                name=g.name or f"goal {self.index + 1}",
                goal=tuple(g.scored_pose),
                outcome=outcome,
                reason=reason,
                t_start=self.t_start,
                t_end=t,
                distance_m=self.distance,
                stops=self.reg.stops,
                switches=self.reg.switches,
                position_error_m=math.hypot(tx, ty),
                heading_error_rad=abs(wrap(tth)),
                estimate_position_error_m=math.hypot(estimate_local[0], estimate_local[1]),
                estimate_heading_error_rad=abs(wrap(estimate_local[2])),
                final_gains=self.reg.gains.to_dict(),
                driven_goal=tuple(self.reg.goal),
                landmark=self.landmark,
                manoeuvres=self.reg.manoeuvres,
            )
        )
        kind = EventKind.GOAL_REACHED if outcome == "reached" else EventKind.GOAL_FAILED
        return Event(t, kind, true_pose, {"goal": self.index, "name": g.name, "outcome": outcome, "reason": reason})

    @staticmethod
    def outcome_of(cmd: Command) -> str:
        """The goal's outcome for a terminal command."""
        return _OUTCOME[cmd.status]

    def advance(self, outcome: str) -> bool:
        """Move past the finished goal; True if there is a next goal to drive to. A ``lost`` goal
        (the estimate cannot be trusted) and a ``collision`` (the body touches a pipe) end the run
        whatever ``on_failure`` says."""
        self.index += 1
        if self.index == len(self.goals) or outcome in ENDS_RUN:
            return False
        return outcome == "reached" or self.on_failure == "continue"

    def not_attempted(self, t: float) -> None:
        """Records for the goals never started (after a failure with ``on_failure = "stop"``, or after
        the estimate was lost)."""
        end = next((r.outcome for r in self.results if r.outcome in ENDS_RUN), None)
        why = {
            "lost": "the run stopped: the estimate lost the map",
            "collision": "the run stopped: the body hit a pipe",
        }.get(end or "", "an earlier goal failed")
        for j in range(len(self.results), len(self.goals)):
            g = self.goals[j]
            self.results.append(
                GoalResult(
                    name=g.name or f"goal {j + 1}",
                    goal=tuple(g.scored_pose),
                    outcome="not_attempted",
                    reason=why,
                    t_start=t,
                    t_end=t,
                )
            )
