"""pgr bench's engine workload (two threads) with the lanes compacted below each share of running robots in
VALUES, alternated ROUNDS times, each run against the limit measured just before and after it.

usage: compact.py VALUES ROUNDS      e.g. compact.py 0.85,0.97 3"""

import math
import sys
import time

import numpy as np

import pgr.batch.engine as E
from pgr.batch.bench import _limit
from pgr.batch.kernel import load_kernel
from pgr.hybrid.switching import SwitchingConfig
from pgr.laws.pgr_origin import PGROriginGains
from pgr.models import Car

if len(sys.argv) != 3:
    sys.exit(__doc__)
try:
    vals = [float(v) for v in sys.argv[1].split(",")]
    rounds = int(sys.argv[2])
except ValueError as exc:
    sys.exit(f"compact.py: {exc} (usage: compact.py VALUES ROUNDS, e.g. compact.py 0.85,0.97 3)")
if load_kernel() is None:
    sys.exit("compact.py: needs the C kernel (pgr.batch.kernel), which is not available here")
car = Car(0.256, math.pi / 6)
g = PGROriginGains(2, 0.5, 0.1, 0.1)
n = 200000
rng = np.random.default_rng(0)
S = np.column_stack([rng.uniform(-5, 5, n), rng.uniform(-5, 5, n), rng.uniform(-math.pi, math.pi, n)])
sw = SwitchingConfig("lambda2", 0.02)
E.simulate_batch(car, g, S[:64], duration=0.1, control_period=0.01)
res = {v: [] for v in vals}
lim = [_limit(car, g, S, 2)[1]]
for _ in range(rounds):
    for v in vals:
        E._COMPACT_BELOW = v
        prof = {}
        c0 = time.process_time()
        b = E.simulate_batch(car, g, S, duration=20.0, control_period=0.01, switching=sw, threads=2, profile=prof)
        cpu = time.process_time() - c0
        kc = sum(w["kernel_team_cpu_seconds"] for w in prof["workers"])
        lim.append(_limit(car, g, S, 2)[1])
        L = (lim[-1] + lim[-2]) / 2
        res[v].append((b.steps / cpu / L, b.steps / kc / L))
for v in vals:
    print(v, "engine/limit", [round(a, 3) for a, _ in res[v]], "kernel/limit", [round(k, 3) for _, k in res[v]])
