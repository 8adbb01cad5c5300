"""Where the engine's wall clock goes beyond its CPU time, with 2 threads on pgr bench's workload: for each of ROUNDS
rounds, one engine run (profile=: each worker's wall and CPU seconds, and its kernel's) and four runs of the limit,
each with the machine's /proc/stat ticks around it (user, system, idle, steal: idle is a CPU with nothing to run,
steal the hypervisor's). Linux only.

usage: idle.py   ROUNDS= (2), STARTS= (200000), HORIZON= s (20)"""

import os
import sys
import time

from _builds import bench_workload, settings

from pgr.batch.bench import _limit
from pgr.batch.engine import simulate_batch


def ticks() -> list[int]:
    with open("/proc/stat", encoding="ascii") as fh:
        return [int(v) for v in fh.readline().split()[1:]]  # user nice system idle iowait irq softirq steal


def delta(a: list[int], b: list[int]) -> str:
    d = [y - x for x, y in zip(a, b, strict=False)]
    return f"ticks user {d[0]} system {d[2]} idle {d[3]} steal {d[7]}"


rounds, n, dur = settings("idle.py", ROUNDS=2, STARTS=200_000, HORIZON=20.0)
if not os.path.exists("/proc/stat"):
    sys.exit("idle.py: needs /proc/stat (Linux)")
car, g, S, sw = bench_workload(n)
simulate_batch(car, g, S[:64], duration=0.1, control_period=0.01)
for _ in range(rounds):
    prof: dict = {}
    a, t0, c0 = ticks(), time.perf_counter(), time.process_time()
    simulate_batch(car, g, S, duration=dur, control_period=0.01, switching=sw, threads=2, profile=prof)
    w, c, b = time.perf_counter() - t0, time.process_time() - c0, ticks()
    workers = " ".join(
        f"[wall {r['seconds']:.3f} cpu {r['cpu_seconds']:.3f} kernel wall {r['kernel_seconds']:.3f} "
        f"cpu {r['kernel_cpu_seconds']:.3f}]"
        for r in prof["workers"]
    )
    print(f"engine wall {w:.3f} s, {c / w:.3f} CPUs, {delta(a, b)}; workers {workers}")
    a, t0 = ticks(), time.perf_counter()
    for _ in range(4):
        _limit(car, g, S, 2, repeats=1)
    print(f"limit x4 wall {time.perf_counter() - t0:.3f} s, {delta(a, ticks())}")
