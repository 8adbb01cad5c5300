"""Kernel builds A/B on a small copy of pgr bench's workload, run by run: STARTS starts (lambda2 switching, the bench's
gains) on one thread with LANES lanes (the bench's proportion of starts to lanes: 200 000 starts on two workers of
16 384 lanes), each build swapped in as the library pgr.batch loads, builds alternated run by run, and between runs
the bare step (8 192 robots or STARTS if fewer, 64 samples) of the same build. The 10th percentile of each one's CPU time (the machine's
interference only slows a run): the engine's robot-steps per CPU s, the bare step's, and their ratio.

usage: engp10.py SRC.c[:EXTRA FLAGS] ...   RUNS= (20), STARTS= (25000), LANES= (2048), HORIZON= s (20)"""

import ctypes
import sys
import time

import numpy as np
from _builds import bench_workload, builds_of, settings

from pgr.batch import kernel as K
from pgr.batch.engine import kernel_params, lane_rows, simulate_batch
from pgr.hybrid.rules import Termination

if len(sys.argv) < 2:
    sys.exit(__doc__)
runs, n, lanes, dur = settings("engp10.py", RUNS=20, STARTS=25_000, LANES=2048, HORIZON=20.0)
libs = builds_of("engp10.py", sys.argv[1:])
car, g, S, sw = bench_workload(n)
NB, CH = min(8192, n), 64
p = kernel_params(car, g, 0.01, CH, Termination())
B = lane_rows(3, NB)
te = [[] for _ in libs]
tk = [[] for _ in libs]
tb = [[] for _ in libs]
steps = 0
for r in range(runs):
    for i, lib in enumerate(libs):
        K._LIB = lib  # what load_kernel() returns from now on
        prof: dict = {}
        c0 = time.process_time()
        b = simulate_batch(
            car, g, S, duration=dur, control_period=0.01, switching=sw, threads=1, lanes=lanes, profile=prof
        )
        te[i].append(time.process_time() - c0)
        tk[i].append(sum(w["kernel_team_cpu_seconds"] for w in prof["workers"]))
        steps = b.steps
        for _ in range(3):
            B[:] = S[:NB].T
            c0 = time.thread_time()
            lib.pgr_bare_steps(NB, ctypes.byref(p), CH, 1, B[0], B[1], B[2], g.lam1, g.lam2)
            tb[i].append(time.thread_time() - c0)
for spec, e, k, b in zip(sys.argv[1:], te, tk, tb):
    eng = steps / np.percentile(e, 10) / 1e6
    kern = steps / np.percentile(k, 10) / 1e6
    bare = NB * CH / np.percentile(b, 10) / 1e6
    print(
        f"{spec:45s} engine {eng:5.1f} (kernel alone {kern:5.1f}) bare {bare:5.1f} M / CPU s (p10); "
        f"engine / bare {eng / bare:.3f}, kernel / bare {kern / bare:.3f}"
    )
