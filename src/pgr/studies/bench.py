"""``pgr bench``: robot-steps per second of the three ways to simulate PGR-O, in one run.

* ``engine``: :func:`pgr.library.simulation.batch.simulate_batch` with the full hybrid behaviour (car, u2max = pi/6,
  lambda2 switching), on ``starts`` random starts in [-5, 5] m x [-5, 5] m x [-pi, pi] (seed 0);
* ``numpy``: the bare car-like PGR-O step with saturation (exact arc, no events), NumPy-vectorised
  on one thread, on the first 20 000 of the same starts for 200 steps;
* ``single``: :func:`pgr.simulate` on one of the starts for 300 s;
* ``limit``: the bare car step of the C kernel (``pgr_bare_steps`` in ``batch.c``: the same law,
  saturation and exact arc, the same compiler flags, blocks and array layout as the engine's lanes,
  every lane active, no hybrid logic),
  on the same starts for 200 steps with the same threads, the median of five runs: what the hardware
  allows the engine. ``None`` where the C kernel is not available.
* ``kernel_lanes``: the lanes of the kernel's vectors, 8 where it runs on explicit AVX-512 vectors, 4 on
  explicit AVX2 vectors, 1 where gcc vectorises its per-robot lines (``batch.c``); ``None`` without the kernel.

The engine runs ``repeats`` times (``limits.BENCH_REPEATS``, 3 by default), each run between two
measurements of the limit (limit, engine, limit, engine, ..., limit): ``engine`` is the median of the
runs, ``limit`` the median of the measurements, and ``ratio_engine_limit`` the median of each run's
ratio to the mean of the limits measured just before and just after it (``ratios_engine_limit_cpu``
lists them per CPU second). The machine's speed drifts by more than the engine's overhead over a
minute (docs/performance.md, "pgr bench: the limit timed around each run"), so a ratio is only as good
as the closeness in time of its two terms.

``engine_per_cpu_second`` and ``limit_per_cpu_second`` divide by the CPU seconds of the process
instead of the wall time: on a machine shared with other work they stay put while the wall rates
move with the load.
"""

from __future__ import annotations

import ctypes
import math
import os
import platform
import time

import numpy as np

from pgr.library.hybrid.rules import Termination
from pgr.library.hybrid.switching import SwitchingConfig
from pgr.library.laws.pgr_origin import PGROrigin, PGROriginGains
from pgr.library.models import Car
from pgr.library.resources import BENCH_HORIZON, BENCH_REPEATS, BENCH_STARTS, check_threads
from pgr.library.simulation.batch import bare_numpy_steps, kernel_params, lane_rows, simulate_batch
from pgr.library.simulation.kernel import load_kernel
from pgr.library.simulation.settings import RunSpec
from pgr.library.simulation.single import simulate

__all__ = ["run_bench"]


def _machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            cpu = next((ln.split(":", 1)[1].strip() for ln in fh if ln.startswith("model name")), cpu)
    except OSError:
        pass
    return (
        f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, {platform.system()} {platform.release()}"
    )


def _limit(car: Car, g: PGROriginGains, S: np.ndarray, threads: int, steps: int = 200, repeats: int = 3) -> tuple:
    """Robot-steps per second and per CPU second of the kernel's bare car step on the starts ``S``, the
    medians of ``repeats`` runs from the same starts (None, None without the kernel). One run is about a
    CPU second; run_bench measures this before and after each engine run."""
    lib = load_kernel()
    if lib is None:
        return None, None
    p = kernel_params(car, g, 0.01, steps, Termination())

    def state() -> np.ndarray:  # the poses laid out as the engine lays out its lanes
        a = lane_rows(3, len(S))
        a[:] = S.T
        return a

    x, y, th = state()
    lib.pgr_bare_steps(min(len(x), 4096), ctypes.byref(p), 2, threads, x, y, th, g.lambda1, g.lambda2)  # warm
    n = len(S) * steps
    wall, cpu = [], []
    for _ in range(repeats):
        x, y, th = state()
        t0, c0 = time.perf_counter(), time.process_time()
        lib.pgr_bare_steps(len(x), ctypes.byref(p), steps, threads, x, y, th, g.lambda1, g.lambda2)
        wall.append(n / (time.perf_counter() - t0))
        cpu.append(n / max(time.process_time() - c0, 1e-9))
    return float(np.median(wall)), float(np.median(cpu))


def _kernel_lanes() -> int | None:
    lib = load_kernel()
    return int(lib.pgr_kernel_lanes()) if lib is not None else None


def run_bench(
    starts: int = 200_000, horizon: float = 20.0, threads: int | None = None, repeats: int = BENCH_REPEATS.default
) -> dict:
    starts, horizon, threads = BENCH_STARTS.check(starts), BENCH_HORIZON.check(horizon), check_threads(threads)
    repeats = int(BENCH_REPEATS.check(repeats))
    car = Car(0.256, math.pi / 6)
    g = PGROriginGains(2, 0.5, 0.1, 0.1)
    rng = np.random.default_rng(0)
    S = np.column_stack(
        [rng.uniform(-5, 5, starts), rng.uniform(-5, 5, starts), rng.uniform(-math.pi, math.pi, starts)]
    )
    sw = SwitchingConfig("lambda2", 0.02)
    simulate_batch(RunSpec(car, g, duration=0.1, control_period=0.01), S[:64])  # build / load the kernel first
    limits = [_limit(car, g, S, threads)]  # (wall, CPU) before the first run and after each
    runs = []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        b = simulate_batch(RunSpec(car, g, duration=horizon, control_period=0.01, switching=sw), S, threads=threads)
        runs.append((b.steps / (time.perf_counter() - t0), b.steps / max(time.process_time() - c0, 1e-9)))
        limits.append(_limit(car, g, S, threads))
    engine, engine_cpu = (float(np.median([r[k] for r in runs])) for k in (0, 1))
    ratios = [
        [r[k] / (0.5 * (limits[i][k] + limits[i + 1][k])) if limits[i][k] else None for i, r in enumerate(runs)]
        for k in (0, 1)
    ]
    n_np = min(20_000, starts)
    x, y, th = (S[:n_np, k].copy() for k in range(3))
    t0 = time.perf_counter()
    bare_numpy_steps(car, g, x, y, th, 0.01, 200)
    numpy_rate = n_np * 200 / (time.perf_counter() - t0)
    limit, limit_cpu = (float(np.median([m[k] for m in limits])) if limits[0][k] else None for k in (0, 1))
    law = PGROrigin(Car(0.256), g)
    t0 = time.perf_counter()
    r = simulate(RunSpec(Car(0.256), law.gains, duration=300.0, control_period=0.01), (0.0, 1.0, 0.1))
    single = (len(r.t) - 1) / (time.perf_counter() - t0)
    return {
        "engine": engine,
        "numpy": numpy_rate,
        "single": single,
        "ratio_engine_numpy": engine / numpy_rate,
        "ratio_engine_single": engine / single,
        "limit": limit,
        "ratio_engine_limit": float(np.median(ratios[0])) if limit else None,
        # per CPU second of the process (the time its threads actually ran): load-independent
        "engine_per_cpu_second": engine_cpu,
        "limit_per_cpu_second": limit_cpu,
        "ratio_engine_limit_cpu": float(np.median(ratios[1])) if limit_cpu else None,
        "ratios_engine_limit_cpu": ratios[1] if limit_cpu else None,
        "repeats": repeats,
        "engine_kind": b.engine,
        "kernel_lanes": _kernel_lanes(),
        "starts": starts,
        "horizon_s": horizon,
        "robot_steps": b.steps,
        "threads": threads,
        "machine": _machine(),
    }
