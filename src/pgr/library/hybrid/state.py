"""The hybrid state of PGR-O, declared once: what a robot under the controller remembers between samples.

:data:`FIELDS` is the one list. Three places hold a robot's state and all three are declared from it:

* the :class:`~pgr.library.hybrid.regulator.Regulator` holds one robot's as a frozen record,
  :class:`RegulatorState` (``reg.state``; assigning a saved one restores it): the fields marked
  ``regulator``, by these names, in this order;
* the batch engine (:mod:`pgr.library.simulation.batch`) holds many robots' as float64 rows, one an
  array: the fields marked ``row``, in the order of :data:`ROWS` (its working set is laid out so);
* the C kernel (``batch.c``) takes the rows marked ``kernel`` as its arguments, in the order of
  :data:`KERNEL_ARGS`, and says which rows they are (``pgr_state_rows``) and their names
  (``pgr_state_names``); ``tests/library/simulation/test_kernel_builds.py`` holds the C side equal to this list.

Some quantities are kept differently by the two kinds of engine, and the list says how: the Regulator keeps
the gains in force as one :class:`~pgr.library.laws.pgr_origin.PGROriginGains` (``gains``), the array
engines as ``lambda1`` and ``lambda2`` rows; the Regulator keeps the clock as the time of its first sample
(``t0``), the array engines count samples (``steps``); the array engines keep the pose (the Regulator is
given it at every step) and the run's statistics (``reversals``, ``path``, ``kappa``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple

from pgr.library.geometry.pose import Pose
from pgr.library.hybrid.events import Status
from pgr.library.hybrid.manoeuvre import Manoeuvre
from pgr.library.laws.pgr_origin import PGROriginGains

__all__ = ["Field", "FIELDS", "ROWS", "KERNEL_ARGS", "RESULT_ROWS", "RegulatorState", "initial_state"]


@dataclass(frozen=True)
class Field:
    """One quantity of the hybrid state: its name, its meaning, and who keeps it."""

    name: str
    meaning: str
    regulator: bool = False  #: a field of :class:`RegulatorState`
    row: bool = False  #: a per-robot row of the array engines
    kernel: bool = False  #: an argument of the C kernel (a row it reads or writes)
    result: bool = False  #: a row written back into the batch engine's results


#: the hybrid state, in the order of the array engines' rows, then the Regulator's own fields
FIELDS: tuple[Field, ...] = (
    Field("x", "position x in the goal's frame (m)", row=True, kernel=True, result=True),
    Field("y", "position y in the goal's frame (m)", row=True, kernel=True, result=True),
    Field("theta", "heading in the goal's frame, on the branch the law follows (rad)", row=True, kernel=True,
          result=True),
    Field("lambda1", "lambda1 in force, switched at stops (the Regulator: gains.lambda1)", row=True, kernel=True,
          result=True),
    Field("lambda2", "lambda2 in force, switched at stops (the Regulator: gains.lambda2)", row=True, kernel=True,
          result=True),
    Field("status", "the run's status: a Status for the Regulator, its StatusCode for the array engines (the batch "
          "engine adds 4 final stop, 5 in a manoeuvre, 6 no robot)", regulator=True, row=True, kernel=True,
          result=True),
    Field("steps", "samples run: the robot's own clock is steps h (the Regulator: t0)", row=True, kernel=True,
          result=True),
    Field("crossings", "y-axis crossings since the start", regulator=True, row=True, kernel=True, result=True),
    Field("reversals", "sign changes of u1", row=True, kernel=True, result=True),
    Field("path", "distance driven, the sum of |u1| h (m)", row=True, kernel=True, result=True),
    Field("kappa", "the largest |theta'| / |u1| so far (1/m)", row=True, kernel=True, result=True),
    Field("turns", "whole turns taken off the measured heading: theta = heading - 2 pi turns", regulator=True,
          row=True, result=True),
    Field("u1_at_stop", "u1 at the last singular stop (its sign sets the restart's)", row=True, kernel=True),
    Field("sign", "the last nonzero sign of u1 (the reversal rule, the direction of a restart)", regulator=True,
          row=True, kernel=True),
    Field("crossings_base", "crossings at the end of the last manoeuvre: the chatter rule counts from it",
          regulator=True, row=True, kernel=True),
    Field("id", "the start this robot runs (its row in the results)", row=True),
    Field("goal", "the goal pose in the map frame (x m, y m, theta rad)", regulator=True),
    Field("timeout", "seconds allowed from the first sample (inf: no limit)", regulator=True),
    Field("gains", "the gains in force (lambda1, lambda2 switched at stops)", regulator=True),
    Field("message", "why the run ended, once it has", regulator=True),
    Field("t0", "the time of the first sample since the reset (None before it)", regulator=True),
    Field("t_last", "the time of the last sample (a step may not go back in time)", regulator=True),
    Field("last_heading", "the heading measured at the last sample (None before the first)", regulator=True),
    Field("prev_x", "x in the goal's frame at the last sample (the y-axis crossing rule)", regulator=True),
    Field("stops", "singular stops so far (the batch engine: a per-start count beside the rows)", regulator=True),
    Field("switches", "gain switches so far (idem)", regulator=True),
    Field("manoeuvres", "manoeuvres of the complete strategy so far (idem)", regulator=True),
    Field("plan", "the manoeuvre being played (None: PGR-O drives)", regulator=True),
    Field("plan_t0", "the time the manoeuvre started", regulator=True),
    Field("final", "the latched command of a finished run (None while driving)", regulator=True),
)  # fmt: skip

#: the array engines' rows, in their order
ROWS: tuple[str, ...] = tuple(f.name for f in FIELDS if f.row)
#: the rows written back into the results: the first rows, in order
RESULT_ROWS: tuple[str, ...] = tuple(f.name for f in FIELDS if f.result)
#: the C kernel's arguments, in the order of ``pgr_batch_chunk``'s parameters (the kernel's own order)
KERNEL_ARGS: tuple[str, ...] = (
    "x", "y", "theta", "lambda1", "lambda2", "status", "steps", "crossings", "u1_at_stop", "sign", "reversals",
    "path", "kappa", "crossings_base",
)  # fmt: skip
assert sorted(KERNEL_ARGS) == sorted(f.name for f in FIELDS if f.kernel)
assert ROWS[: len(RESULT_ROWS)] == RESULT_ROWS


class RegulatorState(NamedTuple):
    """One robot's hybrid state under the :class:`~pgr.library.hybrid.regulator.Regulator`: a frozen record
    (:data:`FIELDS` says what each field is). :func:`pgr.library.hybrid.regulator.regulator_step` takes one
    and returns the next; ``reg.state`` is the Regulator's, and assigning a saved one restores it."""

    status: Status
    crossings: int
    turns: int
    sign: float
    crossings_base: int
    goal: Pose
    timeout: float
    gains: PGROriginGains
    message: str
    t0: float | None
    t_last: float
    last_heading: float | None
    prev_x: float | None
    stops: int
    switches: int
    manoeuvres: int
    plan: Manoeuvre | None
    plan_t0: float
    final: Any  # Command | None: the Regulator's latched command

    def to_dict(self) -> dict[str, Any]:
        """The state as JSON-ready values (for a log): the gains, the plan and the latched command by their own
        ``to_dict()``."""
        from pgr.library.results import jsonable

        return {k: jsonable(v) for k, v in self._asdict().items()}


def initial_state(goal: Pose, timeout: float, gains: PGROriginGains, t0: float | None = None) -> RegulatorState:
    """The state after a reset towards ``goal``: the initial gains, no stops, switches or manoeuvres, the
    clock started at ``t0`` (``None``: at the first step)."""
    return RegulatorState(
        status=Status.DRIVING,
        crossings=0,
        turns=0,
        sign=0.0,
        crossings_base=0,
        goal=goal,
        timeout=timeout,
        gains=gains,
        message="",
        t0=t0,
        t_last=-math.inf if t0 is None else t0,
        last_heading=None,
        prev_x=None,
        stops=0,
        switches=0,
        manoeuvres=0,
        plan=None,
        plan_t0=0.0,
        final=None,
    )
