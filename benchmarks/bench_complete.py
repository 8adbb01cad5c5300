"""The complete strategy against lambda2 switching in the batch engine, on the same starts.

Run with ``python benchmarks/bench_complete.py [NX NTHETA]`` (default 40 36: the 57,600-start atlas
of the Chapter 6 car over [-5, 5] m x [-5, 5] m, 300 s at 10 ms). Prints, per strategy, the share
that converges, the seconds, the robot-steps per second, and the ratio complete / lambda2.
"""

from __future__ import annotations

import json
import math
import sys

import numpy as np

import pgr
from pgr.library.hybrid.switching import SwitchingConfig
from pgr.library.simulation.batch import simulate_batch
from pgr.library.simulation.settings import RunSpec


def main(nx: int = 40, nth: int = 36) -> dict:
    car = pgr.Car(0.256, math.pi / 6)
    gains = pgr.PGROriginGains(2, 0.5, 0.1, 0.1)
    xs = np.linspace(-5.0, 5.0, nx)
    ts = np.linspace(-math.pi, math.pi * (1 - 2 / nth), nth)
    starts = np.stack(np.meshgrid(xs, xs, ts, indexing="ij"), axis=-1).reshape(-1, 3)
    out = {"starts": len(starts)}
    for strategy in ("lambda2", "complete"):
        sw = SwitchingConfig(strategy) if strategy == "complete" else SwitchingConfig(strategy, 0.02, 5)
        b = simulate_batch(RunSpec(car, gains, duration=300.0, control_period=0.01, switching=sw), starts)
        out[strategy] = {
            "converged": b.fraction("converged"),
            "seconds": b.seconds,
            "robot_steps": b.steps,
            "rate": b.steps / b.seconds,
        }
        print(
            f"{strategy:>9}: {100 * b.fraction('converged'):.2f} % converge, {b.seconds:.1f} s, "
            f"{b.steps / b.seconds / 1e6:.1f} M robot-steps/s"
        )
    out["ratio_rate"] = out["complete"]["rate"] / out["lambda2"]["rate"]
    print(f"complete / lambda2: {out['ratio_rate']:.2f} in robot-steps per second")
    return out


if __name__ == "__main__":
    args = [int(a) for a in sys.argv[1:3]]
    print(json.dumps(main(*args)))
