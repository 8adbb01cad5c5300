"""The posture laws by name, in one signature: what every engine runs to regulate a robot to a pose.

==================  ================================================  ===========================================
name                law                                               memory between samples
==================  ================================================  ===========================================
``pgr-origin``      PGR-O, (2-18)-(2-19) and (4-14)-(4-15)            none; ``rho`` is its singular index
``polar``           Aicardi et al. (1995), PythonRobotics'            none (its gear: the rules' sign of u1)
                    ``move_to_pose``
``graceful``        Park and Kuipers (2011), Nav2's graceful          none (idem)
``pursuit``         a Reeds-Shepp path followed by pure pursuit       the paths, the piece, the progress, the
                    (plan-then-track)                                 new plans
==================  ================================================  ===========================================

Positions and headings are in the goal's frame (the goal at the origin). A law's sample is
``law.step(model, params, x, y, theta, sign, memory) -> LawStep``, on floats or on arrays of robots:
``u1``, ``u2`` (the commanded input: the model saturates it), ``rho`` (the singular index the stop rule
reads: PGR-O's; 0 for a law that has none, ``singular = False``: for such a law every stall outside the
tolerances is a stop, as its command depends on the pose only), ``restart`` (the
robots that ask to start over from where they are: pursuit past the end of its path) and the next
``memory``. ``sign`` is the last nonzero sign of u1, which the rules keep (:func:`pgr.library.hybrid.rules.
reversal`). ``law.start(model, params, poses)`` is the memory at the starts; ``law.restart(model, params,
memory, rows, poses)`` starts the robots ``rows`` over: ``(memory, the rows that could)``; a robot that
could not gives up (a stop). The rules that end a run are the same for every law
(:func:`pgr.library.hybrid.rules.evaluate`, run on every law by :mod:`pgr.library.simulation.law_batch`).
"""

from __future__ import annotations

import difflib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from pgr.library.errors import PgrError
from pgr.library.laws.classical import (
    GracefulGains,
    PathSet,
    PolarGains,
    PursuitParams,
    graceful_law,
    plan_paths,
    polar_law,
    pursuit_law,
)
from pgr.library.laws.pgr_origin import PGROriginGains, origin_evaluate

__all__ = ["Law", "LawStep", "LAWS", "law", "PursuitMemory"]


class LawStep(NamedTuple):
    """One sample of a law (module docstring)."""

    u1: Any
    u2: Any
    rho: Any
    restart: Any
    memory: Any


@dataclass(frozen=True, kw_only=True)
class Law:
    """A posture law: its name, its parameter record and its functions (module docstring)."""

    name: str
    summary: str
    params: type
    step: Callable[..., LawStep]
    singular: bool = False  #: ``rho`` is a singular index (PGR-O's); else every stall is a stop
    start: Callable[..., Any] = lambda model, params, poses: None
    restart: Callable[..., tuple[Any, Any]] | None = None

    def check_params(self, params):
        """``params`` (``None``: the defaults) as this law's parameter record, or a clear error."""
        params = self.params() if params is None else params
        if not isinstance(params, self.params):
            raise PgrError(f"params for {self.name!r} must be a {self.params.__name__}, not {type(params).__name__}")
        return params


def _origin_step(model, gains: PGROriginGains, x, y, theta, sign, memory) -> LawStep:
    wheelbase = model.wheelbase if model.kind == "car" else None
    u1, u2, rho, _ = origin_evaluate(x, y, theta, gains.n, gains.lambda_, gains.lambda1, gains.lambda2, wheelbase)
    return LawStep(u1, u2, rho, False, None)


def _polar_step(model, gains: PolarGains, x, y, theta, sign, memory) -> LawStep:
    u1, u2 = polar_law(model, x, y, theta, gains, sign)
    return LawStep(u1, u2, 0.0, False, None)


def _graceful_step(model, gains: GracefulGains, x, y, theta, sign, memory) -> LawStep:
    u1, u2 = graceful_law(model, x, y, theta, gains, sign)
    return LawStep(u1, u2, 0.0, False, None)


@dataclass
class PursuitMemory:
    """Plan-then-track's memory, per robot: the planned Reeds-Shepp paths, the gear piece being followed,
    the distance reached along the path and the new plans made so far."""

    paths: PathSet
    piece: np.ndarray
    s: np.ndarray
    replans: np.ndarray

    def take(self, sel) -> PursuitMemory:
        """The memory of the robots ``sel`` (a mask or indices)."""
        return PursuitMemory(self.paths.take(sel), self.piece[sel], self.s[sel], self.replans[sel])


def _pursuit_start(model, params: PursuitParams, poses) -> PursuitMemory:
    poses = np.asarray(poses, dtype=float).reshape(-1, 3)
    n = len(poses)
    paths = plan_paths(poses, params.radius_for(model))
    return PursuitMemory(paths, np.zeros(n, dtype=np.int64), np.zeros(n), np.zeros(n, dtype=np.int64))


def _pursuit_step(model, params: PursuitParams, x, y, theta, sign, memory: PursuitMemory) -> LawStep:
    u1, u2, piece, s, passed = pursuit_law(model, x, y, theta, memory.paths, memory.piece, memory.s, params)
    return LawStep(u1, u2, 0.0, passed, PursuitMemory(memory.paths, piece, s, memory.replans))


def _pursuit_restart(model, params: PursuitParams, memory: PursuitMemory, rows, poses):
    """The final alignment rule: a robot past the goal outside the tolerances plans a new path from where it
    is, at most ``max_replans`` times."""
    can = memory.replans[rows] < params.max_replans
    r = rows[can]
    if len(r):
        memory.paths.put(r, plan_paths(poses[can], params.radius_for(model)))
        memory.piece[r], memory.s[r] = 0, 0.0
        memory.replans[r] += 1
    return memory, can


LAWS: dict[str, Law] = {
    "pgr-origin": Law(
        name="pgr-origin",
        summary="PGR-O to the goal (2-18)-(2-19), (4-14)-(4-15)",
        params=PGROriginGains,
        step=_origin_step,
        singular=True,
    ),
    "polar": Law(
        name="polar", summary="the polar-coordinate law of Aicardi et al. (1995)", params=PolarGains, step=_polar_step
    ),
    "graceful": Law(
        name="graceful",
        summary="the graceful law of Park and Kuipers (2011)",
        params=GracefulGains,
        step=_graceful_step,
    ),
    "pursuit": Law(
        name="pursuit",
        summary="a Reeds-Shepp path followed by pure pursuit (plan-then-track)",
        params=PursuitParams,
        step=_pursuit_step,
        start=_pursuit_start,
        restart=_pursuit_restart,
    ),
}


def law(name: str) -> Law:
    """The law called ``name`` (:data:`LAWS`), or one line naming the nearest."""
    found = LAWS.get(name)
    if found is None:
        close = difflib.get_close_matches(str(name), list(LAWS), n=1, cutoff=0.5)
        hint = f"; did you mean '{close[0]}'?" if close else ""
        raise PgrError(f"law = {name!r}: unknown (allowed: {', '.join(LAWS)}){hint}")
    return found
