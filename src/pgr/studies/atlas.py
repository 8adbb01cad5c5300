"""Convergence atlas: PGR-O from a grid of starts in x-y-theta, with the batch engine.

``run_atlas`` streams the grid through :func:`pgr.library.simulation.batch.simulate_batch` in chunks of starts
(``chunk_starts``), so memory holds only the per-start results (25 bytes a start) and one chunk's
working arrays, never trajectories. Results come back as arrays shaped (nx, ny, ntheta) with their
axes; :func:`save_atlas` writes them into one compressed ``.npz`` (reload with :func:`load_atlas`).
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from pgr.library import resources as limits
from pgr.library.params import Param, param_of, validate_fields
from pgr.library.results import Result
from pgr.library.simulation.batch import ENGINES, OUTCOME_CODES, simulate_batch
from pgr.library.simulation.settings import RunSpec, require_spec

__all__ = [
    "Grid",
    "Atlas",
    "ATLAS_PARAMS",
    "run_atlas",
    "save_atlas",
    "load_atlas",
    "BYTES_PER_START",
    "check_memory",
]

#: the [atlas] keys of a scenario: the start grid, the engine, the figures
ATLAS_PARAMS = {
    "x": Param("x", "start grid in x: [min, max, count]", kind="axis", units="m"),
    "y": Param("y", "start grid in y: [min, max, count]", kind="axis", units="m"),
    "theta": Param("theta", "start grid in theta: [min, max, count]", kind="axis", units="rad"),
    "engine": Param(
        "engine",
        "batch engine: the compiled SIMD kernel, NumPy, or the first that works",
        kind="string",
        default="auto",
        choices=ENGINES,
    ),
    "headings": Param(
        "headings",
        "number of headings drawn as x-y outcome maps",
        kind="integer",
        default=4,
        lo=1,
        lo_inclusive=True,
        hi=16,
    ),
}

#: bytes of results kept per start (outcome 1, time 4, stops 2, switches 2, crossings 4, final pose 12)
BYTES_PER_START = 25


@dataclass(frozen=True)
class Grid:
    """Axes of the start grid: each ``(min, max, count)``."""

    x: tuple[float, float, int] = param_of(ATLAS_PARAMS["x"])
    y: tuple[float, float, int] = param_of(ATLAS_PARAMS["y"])
    theta: tuple[float, float, int] = param_of(ATLAS_PARAMS["theta"])

    def __post_init__(self) -> None:
        validate_fields(self)

    def axes(self):
        return tuple(np.linspace(lo, hi, int(n)) for lo, hi, n in (self.x, self.y, self.theta))

    @property
    def shape(self) -> tuple[int, int, int]:
        return int(self.x[2]), int(self.y[2]), int(self.theta[2])

    @property
    def size(self) -> int:
        a, b, c = self.shape
        return a * b * c


def check_memory(n_starts: int) -> None:
    """Refuse a grid whose results would not fit in memory, naming the size it needs."""
    limits.check_memory(
        n_starts * BYTES_PER_START, f"the grid has {n_starts:,} starts: its results", "use a coarser grid"
    )


@dataclass(kw_only=True)
class Atlas(Result):
    """The outcome of every start of a grid, as arrays shaped (nx, ny, ntheta) with their axes (``grid``), a
    :class:`pgr.library.results.Result`: ``success`` is True where the start converged; ``message`` counts the
    outcomes. ``spec`` is the run the atlas made."""

    grid: Grid
    outcome: np.ndarray  # uint8, (nx, ny, ntheta), pgr.library.simulation.batch.OUTCOME_CODES
    time: np.ndarray  # float32
    stops: np.ndarray  # uint16
    switches: np.ndarray  # uint16
    crossings: np.ndarray  # int32
    final_pose: np.ndarray  # float32, (nx, ny, ntheta, 3)
    seconds: float
    robot_steps: int
    engine: str
    params: dict = field(default_factory=dict)
    spec: RunSpec | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        if not self.message:
            counts = ", ".join(f"{int(np.sum(self.outcome == c)):,} {n}" for c, n in OUTCOME_CODES.items())
            self.message = f"{self.outcome.size:,} starts: {counts}"

    @property
    def success(self) -> np.ndarray:
        """True where the start converged."""
        return self.outcome == 1

    @property
    def starts(self) -> int:
        return int(self.outcome.size)

    def fraction(self, code: int) -> float:
        return float(np.mean(self.outcome == code)) if self.outcome.size else 0.0


def run_atlas(
    spec: RunSpec,
    grid: Grid,
    *,
    engine: str = "auto",
    threads: int | None = None,
    chunk_starts: int = 262_144,
    progress: Callable[[int, int, float], None] | None = None,
    executor=None,
    profile: list | None = None,
) -> Atlas:
    """Simulate every start of ``grid`` with the controller of ``spec`` (a :class:`pgr.RunSpec`) to its goal;
    ``progress(done, total, elapsed)`` after each chunk.

    The grid and the goal are in the map frame, and so are the final poses
    (:func:`pgr.library.simulation.batch.simulate_batch` takes the starts into the goal's frame).

    ``profile`` (a list, optional) receives each chunk's profile of
    :func:`pgr.library.simulation.batch.simulate_batch` (its workers' wall and CPU seconds) when the chunks run
    here. ``executor`` (optional) maps chunks of starts to workers: anything with ``map_chunks(fn, list)``
    returning results in order (see :mod:`pgr.studies.cluster`); without it the chunks run here.
    """
    spec = require_spec(spec, "run_atlas")
    check_memory(grid.size)
    chunk_starts, threads = limits.CHUNK_STARTS.check(chunk_starts), limits.check_threads(threads)
    xs, ys, ts = grid.axes()
    shape = grid.shape
    N = grid.size
    out = {
        "outcome": np.zeros(N, np.uint8),
        "time": np.zeros(N, np.float32),
        "stops": np.zeros(N, np.uint16),
        "switches": np.zeros(N, np.uint16),
        "crossings": np.zeros(N, np.int32),
        "final_pose": np.zeros((N, 3), np.float32),
    }
    t0 = time.perf_counter()
    steps = 0
    used = engine
    bounds = [(a, min(a + chunk_starts, N)) for a in range(0, N, chunk_starts)]

    def starts_of(a: int, b: int) -> np.ndarray:
        i, j, k = np.unravel_index(np.arange(a, b), shape)
        return np.column_stack([xs[i], ys[j], ts[k]])

    keep = profile if executor is None else None  # the closure goes to the workers: no executor in it

    def one(ab):
        a, b = ab
        prof: dict = {}
        r = simulate_batch(spec, starts_of(a, b), engine=engine, threads=threads, profile=prof)
        if keep is not None:
            keep.append(prof)
        return a, b, r

    done = 0
    results = executor.map_chunks(one, bounds) if executor is not None else map(one, bounds)
    for a, b, r in results:
        out["outcome"][a:b] = r.outcome
        out["time"][a:b] = r.time
        out["stops"][a:b] = np.minimum(r.stops, 65535)
        out["switches"][a:b] = np.minimum(r.switches, 65535)
        out["crossings"][a:b] = r.crossings
        out["final_pose"][a:b] = r.final_pose
        steps += r.steps
        used = r.engine
        done += b - a
        if progress is not None:
            progress(done, N, time.perf_counter() - t0)
    seconds = time.perf_counter() - t0
    return Atlas(
        grid=grid,
        outcome=out["outcome"].reshape(shape),
        time=out["time"].reshape(shape),
        stops=out["stops"].reshape(shape),
        switches=out["switches"].reshape(shape),
        crossings=out["crossings"].reshape(shape),
        final_pose=out["final_pose"].reshape(shape + (3,)),
        seconds=seconds,
        robot_steps=steps,
        engine=used,
        spec=spec,
    )


def save_atlas(path, atlas: Atlas) -> None:
    """One compressed ``.npz``: the result arrays, the axes ``x``, ``y``, ``theta`` and ``params`` (JSON)."""
    xs, ys, ts = atlas.grid.axes()
    np.savez_compressed(
        path,
        outcome=atlas.outcome,
        time=atlas.time,
        stops=atlas.stops,
        switches=atlas.switches,
        crossings=atlas.crossings,
        final_pose=atlas.final_pose,
        x=xs,
        y=ys,
        theta=ts,
        params=np.array(json.dumps(atlas.params)),
        outcome_codes=np.array(json.dumps({1: "converged", 2: "stopped", 3: "timeout"})),
    )


def load_atlas(path) -> dict:
    """The arrays of a saved atlas as a dict (``params`` decoded from JSON)."""
    with np.load(path) as z:
        d = {k: z[k] for k in z.files}
    d["params"] = json.loads(str(d["params"]))
    d["outcome_codes"] = {int(k): v for k, v in json.loads(str(d["outcome_codes"])).items()}
    return d
