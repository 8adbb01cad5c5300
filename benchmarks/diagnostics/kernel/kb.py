"""Hybrid kernel (every lane active, 8 192 lanes, one thread, chunks of 64) against the bare step, builds and
array layouts alternated, per thread CPU second; the arrays passed as addresses, as the engine's driver does.

usage: kb.py SRC.c[:EXTRA FLAGS][@LAYOUT] ...  LAYOUT: sep (14 separate NumPy arrays, the default) or a number
P: the rows of one buffer, each on a cache line, N + P doubles apart. R= rounds (5), REPS= calls a round (30)."""

import ctypes
import math
import os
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
cache = {}


def build(spec):
    if spec in cache:
        return cache[spec]
    src, _, extra = spec.partition(":")
    lib = compile_kernel(src, extra.split(), td, f"v{len(cache)}")
    cache[spec] = lib
    return lib


N, reps, chunk = 8192, int(os.environ.get("REPS", 30)), 64
rng = np.random.default_rng(0)
S = np.column_stack([rng.uniform(-5, 5, N), rng.uniform(-5, 5, N), rng.uniform(-math.pi, math.pi, N)])
p = kernel_params(CAR, G, 0.01, 10**9, Termination(), SwitchingConfig("lambda2", 0.02))


def arrays(kind):
    if kind == "sep":
        A = [np.zeros(N) for _ in range(14)]
    else:
        pad = int(kind)
        buf = np.zeros(14 * (N + pad) + 8)
        off = (-buf.ctypes.data % 64) // 8
        A = [buf[off + k * (N + pad) : off + k * (N + pad) + N] for k in range(14)]
    for k in range(3):
        A[k][:] = S[:, k]
    A[3][:] = G.lam1
    A[4][:] = G.lam2
    return A


specs = sys.argv[1:]
libs = [build(s.split("@")[0]) for s in specs]
V = ctypes.c_void_p
res = {s: ([], []) for s in specs}
for r in range(int(os.environ.get("R", 5))):
    for s, lib in zip(specs, libs):
        kind = s.split("@")[1] if "@" in s else "sep"
        x, y, th = (np.ascontiguousarray(S[:, k]) for k in range(3))
        f = lib.pgr_bare_steps
        f.argtypes = [ctypes.c_long, V, ctypes.c_int32, ctypes.c_int32, V, V, V, ctypes.c_double, ctypes.c_double]
        c0 = time.thread_time()
        for _ in range(reps):
            f(N, ctypes.addressof(p), chunk, 1, x.ctypes.data, y.ctypes.data, th.ctypes.data, G.lam1, G.lam2)
        bc = time.thread_time() - c0
        A = arrays(kind)
        ptrs = [a.ctypes.data for a in A]
        f = lib.pgr_batch_chunk
        f.argtypes = [ctypes.c_long, V, ctypes.c_int32, ctypes.c_int32] + [V] * 15
        c0 = time.thread_time()
        for _ in range(reps):
            A[5][:] = 0.0
            f(N, ctypes.addressof(p), chunk, 1, *ptrs, None)
        hc = time.thread_time() - c0
        n = N * chunk * reps / 1e6
        res[s][0].append(n / bc)
        res[s][1].append(n / hc)
        print(f"{r} {s:40s} bare {n / bc:6.1f} hybrid {n / hc:6.1f} h/b {bc / hc:.3f}", flush=True)
for s in specs:
    b, h = np.median(res[s][0]), np.median(res[s][1])
    hb = np.median(np.array(res[s][0]) ** -1 / np.array(res[s][1]) ** -1)
    print(f"median {s:40s} bare {b:6.1f} hybrid {h:6.1f} h/b(median of ratios) {hb:.3f}")
