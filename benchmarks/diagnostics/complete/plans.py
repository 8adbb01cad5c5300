"""The complete strategy's planning inside the batch engine: calls of the planner, the stalls planned and the
CPU seconds they take (each worker's thread CPU inside ``_Manoeuvres.add``), against the whole run's.

usage: plans.py [NX NTHETA]      (default 40 36: bench_complete.py's 57,600-start atlas of the Chapter 6 car)"""

import math
import sys
import threading
import time

import numpy as np

import pgr
import pgr.batch.engine as E
from pgr.hybrid.switching import SwitchingConfig

try:
    nx, nth = (int(a) for a in sys.argv[1:3]) if len(sys.argv) > 1 else (40, 36)
except ValueError as exc:
    sys.exit(f"plans.py: {exc} (usage: plans.py [NX NTHETA])")
car, gains = pgr.Car(0.256, math.pi / 6), pgr.PGROriginGains(2, 0.5, 0.1, 0.1)
xs = np.linspace(-5.0, 5.0, nx)
ts = np.linspace(-math.pi, math.pi * (1 - 2 / nth), nth)
starts = np.stack(np.meshgrid(xs, xs, ts, indexing="ij"), axis=-1).reshape(-1, 3)
add = E._Manoeuvres.add
stats = {"calls": 0, "stalls": 0, "cpu_s": 0.0}
lock = threading.Lock()


def timed_add(self, s, lanes):
    c0 = time.thread_time()
    add(self, s, lanes)
    dt = time.thread_time() - c0
    with lock:
        stats["calls"] += 1
        stats["stalls"] += len(lanes)
        stats["cpu_s"] += dt


E._Manoeuvres.add = timed_add
c0, t0 = time.process_time(), time.perf_counter()
b = E.simulate_batch(car, gains, starts, duration=300.0, control_period=0.01, switching=SwitchingConfig("complete"))
wall, cpu = time.perf_counter() - t0, time.process_time() - c0
print(
    f"{len(starts)} starts: wall {wall:.2f} s, CPU {cpu:.2f} s; planning: {stats['calls']} calls, "
    f"{stats['stalls']} stalls, {stats['cpu_s']:.2f} CPU s ({stats['cpu_s'] / cpu:.0%}); manoeuvres {int(b.manoeuvres.sum())}"
)
