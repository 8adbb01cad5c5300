"""Dump the bench workload's per-start results (and the complete strategy on a smaller set) to an npz."""

import math
import sys

import numpy as np

from pgr.batch import simulate_batch
from pgr.hybrid.switching import SwitchingConfig
from pgr.laws.pgr_origin import PGROriginGains
from pgr.models import Car, Unicycle

car = Car(0.256, math.pi / 6)
g = PGROriginGains(2, 0.5, 0.1, 0.1)
rng = np.random.default_rng(0)
n = int(sys.argv[2])
S = np.column_stack([rng.uniform(-5, 5, n), rng.uniform(-5, 5, n), rng.uniform(-math.pi, math.pi, n)])
out = {}
runs = {
    "lam2": dict(model=car, switching=SwitchingConfig("lambda2", 0.02), duration=20.0),
    "complete": dict(model=car, switching=SwitchingConfig(manoeuvres=True) if False else None, duration=20.0),
    "uni": dict(model=Unicycle(), switching=SwitchingConfig("lambda2", 0.02), duration=20.0),
}
for name, kw in runs.items():
    model = kw.pop("model")
    if name == "complete":
        try:
            kw["switching"] = SwitchingConfig("complete")
        except Exception as e:
            print("complete config:", e)
            continue
    m = n if name == "lam2" else min(n, 20000)
    b = simulate_batch(model, g, S[:m], control_period=0.01, threads=2, engine="c", **kw)
    for k in (
        "outcome",
        "time",
        "stops",
        "switches",
        "crossings",
        "final_pose",
        "final_lambda1",
        "final_lambda2",
        "first_stop",
        "reversals",
        "path_length",
        "peak_steer",
        "manoeuvres",
    ):
        out[f"{name}.{k}"] = np.asarray(getattr(b, k))
    print(name, b.engine, b.steps)
np.savez(sys.argv[1], **out)
