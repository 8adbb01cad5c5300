"""One thread against two: the standard atlas, small jobs, and where a second thread starts to pay.

Run with ``python benchmarks/bench_scaling.py`` (``--grid 100`` for the standard 100 x 100 x 72 grid;
the default is a reduced grid of the same scenario, 40 x 40 x 24; ``--runs`` pairs, default 3).
Every figure is a ratio measured in the same run, the configurations alternated (1, 2, 1, 2, ...).

First the ceiling: the kernel's bare car step (``limit`` of ``pgr bench``: no hybrid logic, no driver,
every lane busy, a static split of the lanes over the threads) on one thread against two. Whatever an
engine does, it cannot scale better than that on this machine; if the bare step stays under 1.8 x, so
must any atlas.

For each run it prints the wall time and, load-independent, the CPU seconds of each worker thread
(the time the thread actually ran, from the kernel's clocks and ``time.thread_time``): on a machine
shared with other work the wall ratio says little, while ``cpu(1 thread) / cpu(busiest of 2)`` is the
speed-up the job allows on two idle cores (the busiest worker is the critical path). The load
average is printed before each run.

The standard atlas: the robot car of Chapter 6 (L = 256 mm, u2max = pi/6), lambda1 = lambda2 = 0.1,
lambda2 switching at u1' = 20 mm/s, positions in [-5, 5] m x [-5, 5] m, headings -pi .. pi, 200 s at
10 ms (``atlas-fig5-2``).
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import time

import numpy as np

import pgr.library.simulation.batch as engine_module
from pgr.library.hybrid.switching import SwitchingConfig
from pgr.library.laws.pgr_origin import PGROriginGains
from pgr.library.models import Car
from pgr.library.simulation.batch import simulate_batch
from pgr.library.simulation.settings import RunSpec
from pgr.studies.atlas import Grid, run_atlas
from pgr.studies.bench import _limit, _machine

CAR = Car(0.256, math.pi / 6)
G = PGROriginGains(2, 0.5, 0.1, 0.1)
SW = SwitchingConfig("lambda2", 0.02)


def _load() -> str:
    return "/".join(f"{v:.1f}" for v in os.getloadavg())


def _atlas(n_xy: int, n_th: int, threads: int) -> tuple[float, list[float], int]:
    """Wall seconds, CPU seconds of each worker (summed over the atlas's chunks), robot-steps."""
    grid = Grid((-5, 5, n_xy), (-5, 5, n_xy), (-math.pi, math.pi * (1 - 2 / n_th), n_th))
    prof: list = []
    t0 = time.perf_counter()
    a = run_atlas(
        RunSpec(CAR, G, duration=200.0, control_period=0.01, switching=SW), grid, threads=threads, profile=prof
    )
    wall = time.perf_counter() - t0
    cpu = np.zeros(threads)
    for p in prof:
        for k, w in enumerate(p["workers"]):
            cpu[k] += w["cpu_seconds"]
    return wall, cpu.tolist(), a.robot_steps


def _batch(starts: np.ndarray, duration: float, threads: int) -> tuple[float, list[float]]:
    prof: dict = {}
    t0 = time.perf_counter()
    simulate_batch(
        RunSpec(CAR, G, duration=duration, control_period=0.01, switching=SW), starts, threads=threads, profile=prof
    )
    return time.perf_counter() - t0, [w["cpu_seconds"] for w in prof["workers"]]


def _bare_scaling(rounds: int) -> None:
    """The bare step on 200 000 starts x 200 steps, 1 and 2 threads alternated: the machine's ceiling."""
    rng = np.random.default_rng(0)
    n = 200_000
    S = np.column_stack([rng.uniform(-5, 5, n), rng.uniform(-5, 5, n), rng.uniform(-math.pi, math.pi, n)])
    if _limit(CAR, G, S[:64], 1)[0] is None:
        print("\nno C kernel here: the bare step is not available")
        return
    print(f"\nthe bare step (pgr bench's limit), 200,000 starts x 200 steps, {rounds} rounds alternated:")
    print("| round | load (1/5/15 min) | 1 thread: M steps/s (per CPU s) | 2 threads: the same | wall ratio |")
    print("|---|---|---|---|---|")
    ratio, cpu_cost = [], []
    for r in range(rounds):
        load = _load()
        w1, c1 = _limit(CAR, G, S, 1)
        w2, c2 = _limit(CAR, G, S, 2)
        ratio.append(w2 / w1)
        cpu_cost.append(c1 / c2)  # CPU seconds per step with two threads over those with one
        one, two = f"{w1 / 1e6:.1f} ({c1 / 1e6:.1f})", f"{w2 / 1e6:.1f} ({c2 / 1e6:.1f})"
        print(f"| {r + 1} | {load} | {one} | {two} | {w2 / w1:.2f} |")
    print(f"\nbare step, wall(1) / wall(2): {_spread(ratio)}")
    print(f"CPU seconds a step costs, two threads busy over one: {_spread(cpu_cost)} (1.00 on independent cores)")


def _spread(v: list[float]) -> str:
    return f"{statistics.median(v):.2f} ({min(v):.2f}-{max(v):.2f})"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--grid", type=int, default=40, help="positions per axis (100: the standard atlas)")
    ap.add_argument("--headings", type=int, default=None, help="headings (default 72 for --grid 100, else 24)")
    ap.add_argument("--runs", type=int, default=3, help="pairs of runs (1 thread, 2 threads), alternated")
    ap.add_argument("--skip-atlas", action="store_true")
    ap.add_argument("--bare-rounds", type=int, default=7, help="rounds of the bare step, 1 and 2 threads (0: skip)")
    args = ap.parse_args()
    if args.bare_rounds < 0 or args.runs < 1:
        ap.error("--bare-rounds must be >= 0 and --runs >= 1")
    n_th = args.headings or (72 if args.grid == 100 else 24)
    print(f"machine: {_machine()}")
    if args.bare_rounds:
        _bare_scaling(args.bare_rounds)
    if not args.skip_atlas:
        print(f"\natlas {args.grid} x {args.grid} x {n_th}, 200 s:")
        print("| run | load (1/5/15 min) | threads | wall s | CPU s per worker | robot-steps |")
        print("|---|---|---|---|---|---|")
        wall_ratio, cpu_ratio = [], []
        for r in range(args.runs):
            res = {}
            for t in (1, 2):
                load = _load()
                res[t] = _atlas(args.grid, n_th, t)
                wall, cpu, steps = res[t]
                print(f"| {r + 1} | {load} | {t} | {wall:.1f} | {', '.join(f'{c:.1f}' for c in cpu)} | {steps:,} |")
            wall_ratio.append(res[1][0] / res[2][0])
            cpu_ratio.append(sum(res[1][1]) / max(res[2][1]))
        print(f"\nwall(1) / wall(2): {_spread(wall_ratio)}")
        print(f"CPU(1 thread) / CPU(busiest worker of 2), the speed-up on two idle cores: {_spread(cpu_ratio)}")
    # small jobs: never slower with two threads
    # "forced": two workers whatever the size (MIN_STARTS_PER_THREAD = 1), to see where a second one pays
    print(f"\nsmall jobs (lambda2 switching), wall seconds (median, range of {args.runs}), 1 thread against 2:")
    print(f"(MIN_STARTS_PER_THREAD = {engine_module.MIN_STARTS_PER_THREAD}: fewer starts a worker: fewer threads)")
    print("| starts | horizon s | 1 thread | 2 threads | ratio 1/2 | 2 workers forced | ratio 1/forced | load |")
    print("|---|---|---|---|---|---|---|---|")
    threshold = engine_module.MIN_STARTS_PER_THREAD
    rng = np.random.default_rng(0)
    cases = [(1, 2000.0)] + [(n, 60.0) for n in (64, 128, 256, 512, 1024, 4096)]
    for n, dur in cases:
        if n == 1:
            S = np.array([[1.505, 1.249, -0.607]])  # a time-out: runs the whole 2000 s (2e5 steps)
        else:
            S = np.column_stack([rng.uniform(-5, 5, n), rng.uniform(-5, 5, n), rng.uniform(-math.pi, math.pi, n)])
        w1, w2, wf = [], [], []
        load = _load()
        for _ in range(args.runs):
            w1.append(_batch(S, dur, 1)[0])
            w2.append(_batch(S, dur, 2)[0])
            engine_module.MIN_STARTS_PER_THREAD = 1
            try:
                wf.append(_batch(S, dur, 2)[0])
            finally:
                engine_module.MIN_STARTS_PER_THREAD = threshold
        r2 = [a / b for a, b in zip(w1, w2, strict=True)]
        rf = [a / b for a, b in zip(w1, wf, strict=True)]
        print(
            f"| {n} | {dur:.0f} | {_spread(w1)} | {_spread(w2)} | {_spread(r2)} | {_spread(wf)} | {_spread(rf)} "
            f"| {load} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
