"""PGR-O beside the classical posture laws, on the same starts, with the same steering limit.

``compare_controllers`` runs every controller of :data:`CONTROLLERS` from the same starts with the
same robot, horizon, control period and tolerances, and :func:`controller_metrics` reduces each to
the numbers ``pgr compare`` writes (a contract):

==================================  ================================================================
``pgr-paper``                       PGR-O with the scenario's own ``[switching]`` strategy
``pgr-complete``                    PGR-O with the complete strategy (:mod:`pgr.library.hybrid.manoeuvre`)
``polar``                           Aicardi et al. (1995), the polar-coordinate posture law
``graceful``                        Park and Kuipers (2011), the graceful controller
``reeds-shepp-pursuit``             the Reeds-Shepp path followed by pure pursuit
==================================  ================================================================

Path ratio: the path length driven over the length of the Reeds-Shepp path from the start to the
goal (:mod:`pgr.library.geometry.reeds_shepp`: OMPL's where it is installed, else pgr's own solver, which
agrees with it), the shortest a car of that turning radius can drive.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from pgr.library.errors import PgrError
from pgr.library.geometry.reeds_shepp import ompl_available, reeds_shepp_length
from pgr.library.hybrid.switching import SwitchingConfig
from pgr.library.models import Car, Unicycle
from pgr.library.results import Result
from pgr.library.simulation.batch import simulate_batch
from pgr.library.simulation.law_batch import simulate_law_batch
from pgr.library.simulation.settings import RunSpec, check_starts, require_spec

__all__ = ["CONTROLLERS", "ControllerRuns", "compare_controllers", "controller_metrics", "METRICS"]

CONTROLLERS = ("pgr-paper", "pgr-complete", "polar", "graceful", "reeds-shepp-pursuit")
#: the law of the registry (pgr.library.laws.registry) each classical controller runs
LAW_OF = {"polar": "polar", "graceful": "graceful", "reeds-shepp-pursuit": "pursuit"}

#: the fields of each controller in ``summary.json`` (a contract)
METRICS = (
    "success_fraction",
    "median_time_s",
    "p95_time_s",
    "median_path_ratio",
    "p95_path_ratio",
    "median_reversals",
    "max_steer_rad",
    "median_final_position_error_m",
    "median_final_heading_error_rad",
)


@dataclass(kw_only=True)
class ControllerRuns(Result):
    """Per-start results of one controller (arrays over the starts), a :class:`pgr.library.results.Result`:
    ``success`` is ``converged``; ``message`` counts the starts that arrive."""

    name: str
    converged: np.ndarray  # bool
    outcome: np.ndarray  # str: converged / stopped / timeout
    time: np.ndarray  # s at the end
    path_length: np.ndarray  # m
    reversals: np.ndarray
    peak_steer: np.ndarray  # rad (car) or |theta'|/|u1| (two-wheeled)
    final_pose: np.ndarray  # (N, 3)
    seconds: float
    starts: np.ndarray | None = None  # (N, 3): the starts, in the goal's frame

    def __post_init__(self) -> None:
        if not self.message:
            self.message = f"{self.name}: {int(self.converged.sum()):,} of {len(self.converged):,} starts converged"

    @property
    def success(self) -> np.ndarray:
        return self.converged


def _runs(name: str, result, starts, t0: float) -> ControllerRuns:
    """One controller's per-start results from its engine's (a ``BatchResult`` or a ``LawBatchResult``)."""
    return ControllerRuns(
        name=name,
        converged=result.success,
        outcome=result.outcome_names(),
        time=result.time,
        path_length=result.path_length,
        reversals=result.reversals,
        peak_steer=result.peak_steer,
        final_pose=result.final_pose,
        seconds=time.perf_counter() - t0,
        starts=starts,
    )


def _pgr(name: str, spec: RunSpec, starts, threads) -> ControllerRuns:
    t0 = time.perf_counter()
    return _runs(name, simulate_batch(spec, starts, threads=threads), starts, t0)


def _baseline(name: str, spec: RunSpec, starts) -> ControllerRuns:
    t0 = time.perf_counter()
    r = simulate_law_batch(
        LAW_OF[name], spec.model, starts, duration=spec.duration, control_period=spec.control_period,
        termination=spec.termination,
    )  # fmt: skip
    return _runs(name, r, starts, t0)


def compare_controllers(
    spec: RunSpec,
    starts,
    *,
    controllers=CONTROLLERS,
    threads: int | None = None,
    progress=None,
) -> dict[str, ControllerRuns]:
    """Every controller of ``controllers`` from every start (an (N, 3) array), on the robot, the run and the
    tolerances of ``spec`` (a :class:`pgr.RunSpec`); ``pgr-paper`` is PGR-O with the spec's own switching
    strategy, ``pgr-complete`` with the complete strategy. ``progress(name)`` is called before each
    controller."""
    spec = require_spec(spec, "compare_controllers")
    unknown = [c for c in controllers if c not in CONTROLLERS]
    if unknown:
        raise PgrError(f"controllers {unknown}: unknown (allowed: {', '.join(CONTROLLERS)})")
    starts = check_starts(starts)
    out = {}
    for name in controllers:
        if progress is not None:
            progress(name)
        if name == "pgr-paper":
            out[name] = _pgr(name, spec, starts, threads)
        elif name == "pgr-complete":
            sw = spec.switching if spec.switching.strategy == "complete" else SwitchingConfig("complete")
            out[name] = _pgr(name, spec.replace(switching=sw), starts, threads)
        else:
            out[name] = _baseline(name, spec, starts)
    return out


def reeds_shepp_lengths(model: Car | Unicycle, starts) -> np.ndarray:
    """The yardstick: the Reeds-Shepp length from each start to the goal, with the car's turning radius
    (a two-wheeled robot or a car without a steering limit: the straight-line distance, its shortest
    path when it may turn on the spot, up to the turns)."""
    r = model.min_turning_radius
    starts = np.asarray(starts, dtype=float)
    if r > 0.0:
        # OMPL where it is installed (the compare extra), else pgr's own solver: they agree to 1e-14 m
        return reeds_shepp_length(starts, r, backend="ompl" if ompl_available() else "pgr")
    return np.hypot(starts[:, 0], starts[:, 1])


def _q(a: np.ndarray, q: float) -> float | None:
    return float(np.quantile(a, q)) if len(a) else None


def controller_metrics(runs: ControllerRuns, yardstick: np.ndarray) -> dict:
    """The summary of one controller (:data:`METRICS`): times and path ratios over the starts that
    arrive, final errors over all starts."""
    ok = runs.converged
    ratio = runs.path_length[ok] / yardstick[ok]
    ratio = ratio[np.isfinite(ratio) & (yardstick[ok] > 1e-9)]
    err_p = np.hypot(runs.final_pose[:, 0], runs.final_pose[:, 1])
    err_h = np.abs(np.remainder(runs.final_pose[:, 2] + np.pi, 2 * np.pi) - np.pi)
    return {
        "success_fraction": float(ok.mean()) if len(ok) else 0.0,
        "median_time_s": _q(runs.time[ok], 0.5),
        "p95_time_s": _q(runs.time[ok], 0.95),
        "median_path_ratio": _q(ratio, 0.5),
        "p95_path_ratio": _q(ratio, 0.95),
        "median_reversals": _q(runs.reversals.astype(float), 0.5),
        "max_steer_rad": float(np.max(runs.peak_steer)) if len(ok) else None,
        "median_final_position_error_m": _q(err_p, 0.5),
        "median_final_heading_error_rad": _q(err_h, 0.5),
        "outcomes": {k: int(v) for k, v in zip(*np.unique(runs.outcome, return_counts=True), strict=True)},
        "seconds": runs.seconds,
    }
