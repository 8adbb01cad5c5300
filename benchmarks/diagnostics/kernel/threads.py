"""pgr bench's engine workload on THREADS threads and STARTS starts, with the limit (the bare step, same threads)
measured just before and just after: the engine's and the kernel's own rate per CPU second against their mean.

usage: threads.py THREADS STARTS [HORIZON_S]      e.g. threads.py 1 100000; threads.py 2 200000"""

import math
import sys
import time

import numpy as np

from pgr.batch.bench import _limit
from pgr.batch.engine import simulate_batch
from pgr.batch.kernel import load_kernel
from pgr.hybrid.switching import SwitchingConfig
from pgr.laws.pgr_origin import PGROriginGains
from pgr.models import Car

if not 3 <= len(sys.argv) <= 4:
    sys.exit(__doc__)
try:
    th, n = int(sys.argv[1]), int(sys.argv[2])
    dur = float(sys.argv[3]) if len(sys.argv) > 3 else 20.0
except ValueError as exc:
    sys.exit(f"threads.py: {exc} (usage: threads.py THREADS STARTS [HORIZON_S])")
if load_kernel() is None:
    sys.exit("threads.py: needs the C kernel (pgr.batch.kernel), which is not available here")
car, g = Car(0.256, math.pi / 6), PGROriginGains(2, 0.5, 0.1, 0.1)
rng = np.random.default_rng(0)
S = np.column_stack([rng.uniform(-5, 5, n), rng.uniform(-5, 5, n), rng.uniform(-math.pi, math.pi, n)])
sw = SwitchingConfig("lambda2", 0.02)
simulate_batch(car, g, S[:64], duration=0.1, control_period=0.01)
before = _limit(car, g, S, th)[1]
prof: dict = {}
c0 = time.process_time()
b = simulate_batch(car, g, S, duration=dur, control_period=0.01, switching=sw, threads=th, profile=prof)
cpu = time.process_time() - c0
after = _limit(car, g, S, th)[1]
kernel = sum(w["kernel_team_cpu_seconds"] for w in prof["workers"])
lim = (before + after) / 2
print(
    f"threads {th} starts {n} horizon {dur} s: limit {before / 1e6:.1f} / {after / 1e6:.1f} M per CPU s; "
    f"engine {b.steps / cpu / 1e6:.1f} ({b.steps / cpu / lim:.3f} of the limit); "
    f"kernel alone {b.steps / kernel / 1e6:.1f} ({b.steps / kernel / lim:.3f})"
)
