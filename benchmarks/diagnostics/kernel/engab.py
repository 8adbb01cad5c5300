"""Kernel builds A/B on pgr bench's own workload: for each build in turn, round by round, the limit (the bare step),
one engine run (simulate_batch, lambda2 switching, the bench's starts) and the limit again, each build swapped in
as the library pgr.batch loads. Prints each build's engine rate and its ratio to the mean of the limits around it
(per CPU second), the median over the rounds, and the spread; and the kernel's own rate (robot-steps per CPU second
inside the kernel, from its clocks).

usage: engab.py SRC.c[:EXTRA FLAGS] ...   ROUNDS= (5), STARTS= (100000), TH= threads (1), HORIZON= s (20)"""

import sys
import time

import numpy as np
from _builds import bench_workload, builds_of, settings

from pgr.batch import kernel as K
from pgr.batch.bench import _limit
from pgr.batch.engine import simulate_batch

if len(sys.argv) < 2:
    sys.exit(__doc__)
rounds, n, th, dur = settings("engab.py", ROUNDS=5, STARTS=100_000, TH=1, HORIZON=20.0)
libs = builds_of("engab.py", sys.argv[1:])
car, g, S, sw = bench_workload(n)
eng = [[] for _ in libs]
rat = [[] for _ in libs]
kern = [[] for _ in libs]  # the kernel's own CPU (its clocks): robot-steps per kernel CPU s
for r in range(rounds):
    for i, lib in enumerate(libs):
        K._LIB = lib  # what load_kernel() returns from now on
        simulate_batch(car, g, S[:64], duration=0.1, control_period=0.01)
        before = _limit(car, g, S, th)[1]
        prof: dict = {}
        c0 = time.process_time()
        b = simulate_batch(car, g, S, duration=dur, control_period=0.01, switching=sw, threads=th, profile=prof)
        rate = b.steps / (time.process_time() - c0)
        kern[i].append(b.steps / sum(w["kernel_team_cpu_seconds"] for w in prof["workers"]) / 1e6)
        after = _limit(car, g, S, th)[1]
        eng[i].append(rate / 1e6)
        rat[i].append(rate / (0.5 * (before + after)))
for spec, e, q, k in zip(sys.argv[1:], eng, rat, kern):
    print(
        f"{spec:45s} engine med {np.median(e):5.1f} M per CPU s ({min(e):5.1f}-{max(e):5.1f}), kernel alone "
        f"{np.median(k):5.1f};  "
        f"engine / limit med {np.median(q):.3f} ({min(q):.3f}-{max(q):.3f})  [{' '.join(f'{x:.3f}' for x in q)}]"
    )
