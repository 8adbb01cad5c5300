"""The engine's wall clock in phases, on pgr bench's workload with 2 threads: the set-up before the workers start
(one thread), the workers (when the first and the last of them ends: between the two one worker runs alone) and the
assembly of the result after them (one thread), ROUNDS runs.

usage: phases.py   ROUNDS= (3), STARTS= (200000), HORIZON= s (20)   (run from this folder)"""

import time

from _builds import bench_workload, settings

import pgr.batch.engine as E

rounds, n, dur = settings("phases.py", ROUNDS=3, STARTS=200_000, HORIZON=20.0)
car, g, S, sw = bench_workload(n)
E.simulate_batch(car, g, S[:64], duration=0.1, control_period=0.01)
drive, marks = E._drive, []


def timed(c, width):
    t = time.perf_counter()
    try:
        return drive(c, width)
    finally:
        marks.append((t, time.perf_counter()))


E._drive = timed
for _ in range(rounds):
    marks.clear()
    t0 = time.perf_counter()
    E.simulate_batch(car, g, S, duration=dur, control_period=0.01, switching=sw, threads=2)
    t1 = time.perf_counter()
    start, ends = min(m[0] for m in marks), sorted(m[1] for m in marks)
    print(
        f"wall {t1 - t0:.3f} s: before the workers {start - t0:.3f} s, the first worker ends at {ends[0] - start:.3f} s "
        f"and the last at {ends[-1] - start:.3f} s (alone {ends[-1] - ends[0]:.3f} s), after them {t1 - ends[-1]:.3f} s"
    )
