"""How a run is set up: the controller and its run (:class:`RunSpec`), how long a run lasts and how often the
controller acts (:class:`RunSettings`), the poses it starts from and goes to.

Every engine checks its run with :func:`check_run` and its starts with :func:`check_starts`: the single run,
passage tracking, the closed loop, the batch engine and the classical laws' batch.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from pgr.library.errors import ParameterError, PgrError
from pgr.library.geometry.pose import Pose, as_pose
from pgr.library.hybrid.regulator import Regulator
from pgr.library.hybrid.rules import Termination
from pgr.library.hybrid.switching import SwitchingConfig, check_restart_speed
from pgr.library.laws.pgr_origin import PGROrigin, PGROriginGains
from pgr.library.models import Car, Unicycle
from pgr.library.params import POSE_RANGE, Param, param, pose_problem, validate_fields
from pgr.library.resources import MAX_SAMPLES_PER_RUN

__all__ = ["RunSettings", "RunSpec", "check_run", "check_starts", "require_spec", "START", "GOAL"]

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


def check_starts(starts, name: str = "starts") -> np.ndarray:
    """``starts`` as a float64 (N, 3) array of poses within :data:`pgr.library.params.POSE_RANGE`, or one
    :class:`PgrError` that says what is wrong: the one check of every engine that takes many starts."""
    try:
        a = np.asarray(starts, dtype=np.float64)
    except (TypeError, ValueError):
        raise PgrError(f"{name} must be an (N, 3) array of poses (x m, y m, theta rad)") from None
    if a.ndim != 2 or a.shape[1] != 3:
        raise PgrError(f"{name} must have shape (N, 3), not {a.shape}")
    if not np.isfinite(a).all():
        raise PgrError(f"{name} must be finite numbers")
    if len(a) and pose_problem(*np.abs(a).max(axis=0).tolist()) is not None:
        raise PgrError(f"{name} must be within {POSE_RANGE}")
    return a


@dataclass(frozen=True)
class RunSpec:
    """A PGR-O controller and how it runs: what every engine needs besides the start (or the starts).

    ``model``, ``gains`` and, where not the defaults, ``termination`` (the tolerances), ``switching`` (what to
    do at a singular stop) and ``goal`` (the goal pose in the map frame) make the controller; ``duration`` and
    ``control_period`` the run. ``None`` for ``termination`` or ``switching`` means the defaults. ``law``
    replaces the evaluation of PGR-O (a subclass of :class:`pgr.library.laws.pgr_origin.PGROrigin`; default
    ``PGROrigin(model, gains)``). The same spec runs one robot (:func:`pgr.library.simulation.single.simulate`),
    many (:func:`pgr.library.simulation.batch.simulate_batch`), an atlas and a comparison, and builds the
    controller of a robot loop (:meth:`regulator`). Checked when made: a bad value is one
    :class:`ParameterError`.
    """

    model: Unicycle | Car
    gains: PGROriginGains
    duration: float
    control_period: float
    termination: Termination | None = field(default_factory=Termination)
    switching: SwitchingConfig | None = field(default_factory=SwitchingConfig)
    goal: Pose = (0.0, 0.0, 0.0)
    law: PGROrigin | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.model, Unicycle | Car):
            raise PgrError(f"model = {self.model!r}: expected pgr.Unicycle or pgr.Car")
        if not isinstance(self.gains, PGROriginGains):
            raise PgrError(f"gains = {self.gains!r}: expected pgr.PGROriginGains")
        for name, cls in (("termination", Termination), ("switching", SwitchingConfig)):
            if getattr(self, name) is None:  # the defaults
                object.__setattr__(self, name, cls())
            if not isinstance(getattr(self, name), cls):
                raise PgrError(f"{name} = {getattr(self, name)!r}: expected a pgr.{cls.__name__}")
        run = check_run(self.duration, self.control_period)
        object.__setattr__(self, "duration", run.duration)
        object.__setattr__(self, "control_period", run.control_period)
        object.__setattr__(self, "goal", as_pose(self.goal, "goal", bounded=True))
        law = PGROrigin(self.model, self.gains) if self.law is None else self.law
        if not isinstance(law, PGROrigin) or law.model != self.model or law.gains != self.gains:
            raise PgrError(f"law = {self.law!r}: expected a pgr.PGROrigin of this spec's model and gains")
        object.__setattr__(self, "law", law)
        check_restart_speed(self.switching, self.termination)

    def regulator(self, goal=None, *, timeout: float | None = None, heading: str = "measured") -> Regulator:
        """The controller of this spec for a robot loop: towards ``goal`` (default the spec's), with ``timeout``
        seconds (default ``duration``); ``heading`` as :class:`pgr.Regulator` takes it."""
        return Regulator(
            self.model,
            law=self.law,
            switching=self.switching,
            termination=self.termination,
            goal=self.goal if goal is None else goal,
            timeout=self.duration if timeout is None else timeout,
            heading=heading,
        )

    def replace(self, **changes) -> RunSpec:
        """A copy with some fields changed (checked again), e.g.
        ``spec.replace(switching=SwitchingConfig("complete"))``; new ``gains`` or a new ``model`` make a new
        default law."""
        if ("gains" in changes or "model" in changes) and "law" not in changes:
            changes["law"] = None
        return dataclasses.replace(self, **changes)


def require_spec(spec, where: str) -> RunSpec:
    """``spec`` if it is a :class:`RunSpec`, else one line that says how ``where`` is called (pgr 0.2 took the
    robot, the gains and the run as separate arguments)."""
    if not isinstance(spec, RunSpec):
        raise PgrError(
            f"{where} takes a pgr.RunSpec, not {type(spec).__name__}: "
            f"{where}(RunSpec(model, gains, duration=..., control_period=...), ...) (CHANGELOG.md, 0.3)"
        )
    return spec
