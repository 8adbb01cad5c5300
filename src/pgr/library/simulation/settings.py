"""How long a run lasts and how often the controller acts, and the poses a run starts from and goes to.

Every engine checks its run with :func:`check_run` (:class:`RunSettings`): the single run, passage
tracking, the closed loop, the batch engine and the classical laws' batch.
"""

from __future__ import annotations

from dataclasses import dataclass

from pgr.library.errors import ParameterError
from pgr.library.params import POSE_RANGE, Param, param, validate_fields
from pgr.library.resources import MAX_SAMPLES_PER_RUN

__all__ = ["RunSettings", "check_run", "START", "GOAL"]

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
