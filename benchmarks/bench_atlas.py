"""Wall time of a standard atlas and how it scales with the number of starts and of threads.

Run with ``python benchmarks/bench_atlas.py`` (``--quick`` for a smaller standard grid). The standard
atlas: the robot car of Chapter 6 (L = 256 mm, u2max = pi/6), lambda1 = lambda2 = 0.1, lambda2
switching at u1' = 20 mm/s, 100 x 100 positions in [-5, 5] m x [-5, 5] m x 72 headings, 200 s at
10 ms. Prints Markdown rows (the table of docs/performance.md, "Today's figures"); the ratio column is
against the one-thread run of the same grid, measured in the same run.
"""

from __future__ import annotations

import argparse
import math
import os
import time

from pgr.library.hybrid.switching import SwitchingConfig
from pgr.library.laws.pgr_origin import PGROriginGains
from pgr.library.models import Car
from pgr.library.simulation.settings import RunSpec
from pgr.studies.atlas import Grid, run_atlas
from pgr.studies.bench import _machine


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    car = Car(0.256, math.pi / 6)
    g = PGROriginGains(2, 0.5, 0.1, 0.1)
    sw = SwitchingConfig("lambda2", 0.02)
    n_xy, n_th = (40, 24) if args.quick else (100, 72)
    th_axis = (-math.pi, math.pi * (1 - 2 / n_th), n_th)
    print(f"machine: {_machine()}")
    print("| grid | starts | threads | seconds | robot-steps | M robot-steps/s | converged | vs 1 thread |")
    print("|---|---|---|---|---|---|---|---|")
    # scaling with starts (all threads), then with threads (the standard grid)
    for k in (10, 32, n_xy):
        grid = Grid((-5, 5, k), (-5, 5, k), th_axis)
        base = None
        threads = (1, os.cpu_count() or 1) if k == n_xy else (os.cpu_count() or 1,)
        for t in threads:
            t0 = time.perf_counter()
            a = run_atlas(RunSpec(car, g, duration=200.0, control_period=0.01, switching=sw), grid, threads=t)
            dt = time.perf_counter() - t0
            base = base or dt
            print(
                f"| {k} x {k} x {n_th} | {grid.size:,} | {t} | {dt:.1f} | {a.robot_steps:,} | "
                f"{a.robot_steps / dt / 1e6:.1f} | {100 * a.fraction(1):.1f} % | {base / dt:.2f}x |",
                flush=True,
            )


if __name__ == "__main__":
    main()
