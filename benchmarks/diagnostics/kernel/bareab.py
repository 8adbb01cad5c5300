"""The bare step (pgr bench's limit) of three builds in one process, alternated, with pgr bench's setup
(200 000 starts, 200 steps, the engine's lane layout), per CPU second of the process: OLD.c (any earlier
batch.c, built as it was), the current batch.c (explicit AVX-512 vectors where the machine has them) and
the current batch.c with -DPGR_NO_EXPLICIT (per-robot lines gcc vectorises).

usage: python benchmarks/diagnostics/kernel/bareab.py OLD.c [THREADS [ROUNDS]]
       (e.g. OLD.c from git show 17083cb:src/pgr/batch/batch.c > /tmp/old.c)"""

import ctypes
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from _builds import compile_kernel

from pgr.batch.engine import kernel_params, lane_rows
from pgr.hybrid.rules import Termination
from pgr.laws.pgr_origin import PGROriginGains
from pgr.models import Car

td = tempfile.mkdtemp()


def build(src, extra, name):
    return compile_kernel(src, extra, td, name, declare=True)


CUR = str(Path(__file__).resolve().parents[3] / "src/pgr/batch/batch.c")
libs = {
    "old": build(sys.argv[1], [], "old"),
    "current": build(CUR, [], "new"),
    "current-portable": build(CUR, ["-DPGR_NO_EXPLICIT"], "newp"),
}
car, g = Car(0.256, math.pi / 6), PGROriginGains(2, 0.5, 0.1, 0.1)
rng = np.random.default_rng(0)
N = 200_000
S = np.column_stack([rng.uniform(-5, 5, N), rng.uniform(-5, 5, N), rng.uniform(-math.pi, math.pi, N)])
p = kernel_params(car, g, 0.01, 200, Termination())
threads = int(sys.argv[2]) if len(sys.argv) > 2 else 2
res = {k: [] for k in libs}
for r in range(int(sys.argv[3]) if len(sys.argv) > 3 else 6):
    for k, lib in libs.items():
        a = lane_rows(3, N)
        a[:] = S.T
        x, y, th = a
        c0 = time.process_time()
        lib.pgr_bare_steps(N, ctypes.byref(p), 200, threads, x, y, th, g.lam1, g.lam2)
        res[k].append(N * 200 / (time.process_time() - c0) / 1e6)
    print(r, {k: round(v[-1], 1) for k, v in res.items()}, flush=True)
print("median", {k: round(float(np.median(v)), 1) for k, v in res.items()})
