"""hybrid (8192 lanes, 1 thread, chunks of 64) vs bare (same), per thread CPU s, builds alternated.
usage: kh.py SRC.c[:EXTRA FLAGS] ...  (each build: package flags + extra)"""

import ctypes
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from _builds import compile_kernel

from pgr.batch.engine import kernel_params
from pgr.hybrid.rules import Termination
from pgr.hybrid.switching import SwitchingConfig
from pgr.laws.pgr_origin import PGROriginGains
from pgr.models import Car

CAR = Car(0.256, math.pi / 6)
G = PGROriginGains(2, 0.5, 0.1, 0.1)
td = Path(tempfile.mkdtemp())


def build(spec, i):
    src, _, extra = spec.partition(":")
    return compile_kernel(src, extra.split(), td, f"v{i}", declare=True)


specs = sys.argv[1:]
libs = [build(s, i) for i, s in enumerate(specs)]
N, reps, chunk = 8192, 30, 64
rng = np.random.default_rng(0)
S = np.column_stack([rng.uniform(-5, 5, N), rng.uniform(-5, 5, N), rng.uniform(-math.pi, math.pi, N)])
p = kernel_params(CAR, G, 0.01, 10**9, Termination(), SwitchingConfig("lambda2", 0.02))
res = {s: ([], []) for s in specs}
for r in range(5):
    for s, lib in zip(specs, libs):
        x, y, th = (np.ascontiguousarray(S[:, k]) for k in range(3))
        c0 = time.thread_time()
        for _ in range(reps):
            lib.pgr_bare_steps(N, ctypes.byref(p), chunk, 1, x, y, th, G.lam1, G.lam2)
        bc = time.thread_time() - c0
        x, y, th = (np.ascontiguousarray(S[:, k]) for k in range(3))
        z = [np.zeros(N) for _ in range(8)]
        lam1, lam2, base = np.full(N, G.lam1), np.full(N, G.lam2), np.zeros(N)
        c0 = time.thread_time()
        for _ in range(reps):
            z[0][:] = 0.0  # status: all lanes active
            lib.pgr_batch_chunk(N, ctypes.byref(p), chunk, 1, x, y, th, lam1, lam2, *z, base, None)
        hc = time.thread_time() - c0
        n = N * chunk * reps / 1e6
        res[s][0].append(n / bc)
        res[s][1].append(n / hc)
        print(f"{r} {s:40s} bare {n / bc:6.1f} hybrid {n / hc:6.1f} M/CPU s  h/b {bc / hc:.3f}", flush=True)
for s in specs:
    b, h = np.median(res[s][0]), np.median(res[s][1])
    print(f"median {s:40s} bare {b:6.1f} hybrid {h:6.1f} h/b {h / b:.3f}")
