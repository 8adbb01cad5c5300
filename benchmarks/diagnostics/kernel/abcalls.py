"""Kernel builds A/B, call by call: the hybrid chunk (8 192 lanes, every lane running, 64 samples) and the bare
step of each build, interleaved call by call, timed per call in thread CPU; the 10th percentile (the machine's
interference only slows a call) and the median.

usage: abcalls.py SRC.c[:EXTRA FLAGS] ...   CALLS= calls of each (300)"""

import ctypes
import math
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from _builds import compile_kernel

from pgr.batch.engine import kernel_params, lane_rows
from pgr.hybrid.rules import Termination
from pgr.hybrid.switching import SwitchingConfig
from pgr.laws.pgr_origin import PGROriginGains
from pgr.models import Car

CAR = Car(0.256, math.pi / 6)
G = PGROriginGains(2, 0.5, 0.1, 0.1)
td = Path(tempfile.mkdtemp())


def build(i, spec):
    src, _, extra = spec.partition(":")
    return compile_kernel(src, extra.split(), td, f"v{i}")


N, chunk, calls = 8192, 64, int(os.environ.get("CALLS", 300))
rng = np.random.default_rng(0)
S = np.column_stack([rng.uniform(-5, 5, N), rng.uniform(-5, 5, N), rng.uniform(-math.pi, math.pi, N)])
p = kernel_params(CAR, G, 0.01, 10**9, Termination(), SwitchingConfig("lambda2", 0.02))
specs = sys.argv[1:]
libs = [build(i, s) for i, s in enumerate(specs)]
V = ctypes.c_void_p
st = []
for lib in libs:
    A = lane_rows(14, N)
    A[:] = 0
    A[:3] = S.T
    A[3] = G.lam1
    A[4] = G.lam2
    f = lib.pgr_batch_chunk
    f.argtypes = [ctypes.c_long, V, ctypes.c_int32, ctypes.c_int32] + [V] * 15
    B = lane_rows(3, N)
    B[:] = S.T
    fb = lib.pgr_bare_steps
    fb.argtypes = [ctypes.c_long, V, ctypes.c_int32, ctypes.c_int32, V, V, V, ctypes.c_double, ctypes.c_double]
    st.append((A, f, B, fb))
T = [[[], []] for _ in specs]
R = [[] for _ in specs]  # robot-steps taken in each hybrid call (a robot that ended takes none)
for c in range(calls):
    for i, (A, f, B, fb) in enumerate(st):
        if c % 20 == 0:
            A[:] = 0
            A[:3] = S.T
            A[3] = G.lam1
            A[4] = G.lam2
            B[:] = S.T
        A[5] = 0.0
        s0 = A[6].sum()
        c0 = time.thread_time()
        f(N, ctypes.addressof(p), chunk, 1, *[A[k].ctypes.data for k in range(14)], None)
        T[i][0].append(time.thread_time() - c0)
        R[i].append(A[6].sum() - s0)
        c0 = time.thread_time()
        fb(N, ctypes.addressof(p), chunk, 1, B[0].ctypes.data, B[1].ctypes.data, B[2].ctypes.data, G.lam1, G.lam2)
        T[i][1].append(time.thread_time() - c0)
n = N * chunk / 1e6
for s, (h, b), r in zip(specs, T, R):
    h, b = np.array(h), np.array(b)
    # robot-steps per CPU second of the hybrid call against the bare step's lane-steps, call by call
    hs = np.array(r) / h / 1e6
    print(
        f"{s:50s} hybrid robot-steps p90 {np.percentile(hs, 90):5.1f} med {np.median(hs):5.1f} M/s  "
        f"(ran {np.mean(r) / (N * chunk):.3f} of the lane-samples)  vs bare p10 {hs.size and np.percentile(hs, 90) / (n / np.percentile(b, 10)):.3f}"
    )
    print(
        f"{s:50s} hybrid p10 {n / np.percentile(h, 10):5.1f} med {n / np.median(h):5.1f}  bare p10 {n / np.percentile(b, 10):5.1f} med {n / np.median(b):5.1f}  h/b p10 {np.percentile(b, 10) / np.percentile(h, 10):.3f} med {np.median(b) / np.median(h):.3f}"
    )
