"""The cost of the hybrid controller in a robot loop: ``Regulator.step`` against the bare law.

Run with ``python benchmarks/bench_regulator.py``. In one process, on the same poses of a Fig. 5.5
run of the Chapter 6 car, median of 7 repeats of 20 000 calls each:

* the bare law, ``PGROrigin.evaluate`` (u1, u2, rho, V of one pose): the baseline;
* ``Regulator.step``: the goal frame, the law, the saturation, the rules, the events;
* ``simulate`` per control period (the Regulator plus the exact arc and the recording).

Prints microseconds per call and the ratios to the baseline, and one JSON line.
"""

from __future__ import annotations

import json
import math
import platform
import statistics
import time

import pgr


def _per_call(fn, n: int) -> float:
    t0 = time.perf_counter()
    fn(n)
    return (time.perf_counter() - t0) / n * 1e6


def main() -> dict:
    car = pgr.Car(0.256, math.pi / 6)
    gains = pgr.PGROriginGains(2, 0.5, 0.1, 0.1)
    law = pgr.PGROrigin(car, gains)
    r = pgr.simulate(pgr.RunSpec(car, law.gains, duration=9.0, control_period=0.01), (-4.0, 3.0, 5 * math.pi / 6))
    poses = list(zip(r.x.tolist(), r.y.tolist(), r.theta.tolist(), strict=True))[:800]
    m = len(poses)
    n = 20_000

    def bare(k):
        for i in range(k):
            law.evaluate(*poses[i % m])

    def regulator(k):
        reg = pgr.Regulator(car, gains, heading="continuous")
        for i in range(k):
            if i % m == 0:
                reg.reset()
            reg.step(0.01 * (i % m), poses[i % m])

    def single(k):
        steps = 0
        while steps < k:
            steps += len(
                pgr.simulate(pgr.RunSpec(car, law.gains, duration=60.0, control_period=0.01), (0.0, 1.0, 0.1)).t
            )

    out = {}
    for name, fn in (("law", bare), ("regulator_step", regulator), ("simulate_step", single)):
        fn(1000)  # warm-up
        out[name] = statistics.median(_per_call(fn, n) for _ in range(7))
    out["ratio_regulator_law"] = out["regulator_step"] / out["law"]
    out["ratio_simulate_law"] = out["simulate_step"] / out["law"]
    out["machine"] = f"{platform.processor() or platform.machine()}, Python {platform.python_version()}"
    return out


if __name__ == "__main__":
    res = main()
    for k in ("law", "regulator_step", "simulate_step"):
        print(f"{k:>15}: {res[k]:7.2f} us per call")
    print(
        f"Regulator.step / law: {res['ratio_regulator_law']:.1f}x;"
        f" simulate step / law: {res['ratio_simulate_law']:.1f}x"
    )
    print(json.dumps(res))
