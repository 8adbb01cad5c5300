"""Kernel builds A/B on a fixed workload, call by call: 8 192 robots of pgr bench's starts (lambda2 gains per robot),
their state snapshotted after 0, 192, 640 and 1 920 samples of the first build's kernel; each call restores one
snapshot and runs 64 samples, so that every call of a build does the same work (the robot-steps it takes are
counted from the clocks), and the builds alternate call by call, each with its bare step (8 192 robots, 64 samples).
Thread CPU per call, one thread; the 10th percentile of each (the machine's interference only slows a call).
Prints each build's hybrid robot-steps per CPU s over the four snapshots, its bare step's, and their ratio.

With RESERVE=1 each call passes the kernel an empty reserve (the state's 14 rows, no ready robot), as the engine does
once its queue is empty: lanes whose robots ended are then the kernel's to gather.

usage: absnap.py SRC.c[:EXTRA FLAGS] ...   CALLS= calls of each build and snapshot (60), RESERVE= 0 or 1 (0)"""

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

if len(sys.argv) < 2:
    sys.exit(__doc__)
try:
    calls = int(os.environ.get("CALLS", 60))
    reserve = int(os.environ.get("RESERVE", 0))
except ValueError as exc:
    sys.exit(f"absnap.py: CALLS: {exc}")
for spec in sys.argv[1:]:
    if not Path(spec.partition(":")[0]).is_file():
        sys.exit(f"absnap.py: no such source file: {spec.partition(':')[0]}")
CAR, G = Car(0.256, math.pi / 6), PGROriginGains(2, 0.5, 0.1, 0.1)
td = Path(tempfile.mkdtemp())
libs = [
    compile_kernel(s.partition(":")[0], s.partition(":")[2].split(), td, f"v{i}") for i, s in enumerate(sys.argv[1:])
]
N, chunk, AT = 8192, 64, (0, 3, 10, 30)
rng = np.random.default_rng(0)
S = np.column_stack([rng.uniform(-5, 5, N), rng.uniform(-5, 5, N), rng.uniform(-math.pi, math.pi, N)])
p = kernel_params(CAR, G, 0.01, 2000, Termination(), SwitchingConfig("lambda2", 0.02))
V = ctypes.c_void_p
for lib in libs:
    lib.pgr_batch_chunk.argtypes = [ctypes.c_long, V, ctypes.c_int32, ctypes.c_int32] + [V] * 15
    lib.pgr_batch_chunk_refill.argtypes = (
        [ctypes.c_long, V, ctypes.c_int32, ctypes.c_int32] + [V] * 16 + [ctypes.c_long, ctypes.c_int32, V, V]
    )
    lib.pgr_bare_steps.argtypes = [
        ctypes.c_long,
        V,
        ctypes.c_int32,
        ctypes.c_int32,
        V,
        V,
        V,
        ctypes.c_double,
        ctypes.c_double,
    ]
READY, NREADY = np.zeros(1, dtype=np.int64), np.zeros(1, dtype=np.int64)


def call(lib, A):
    rows = [A[k].ctypes.data for k in range(14)]
    if reserve:
        NREADY[0] = 0
        lib.pgr_batch_chunk_refill(N, ctypes.addressof(p), chunk, 1, *rows, None, A.ctypes.data, A.strides[0] // 8, 14,
                                   READY.ctypes.data, NREADY.ctypes.data)  # fmt: skip
    else:
        lib.pgr_batch_chunk(N, ctypes.addressof(p), chunk, 1, *rows, None)


A = lane_rows(14, N)
A[:] = 0
A[:3] = S.T
A[3], A[4] = G.lam1, G.lam2
snaps, k = [], 0
for at in AT:
    while k < at:
        call(libs[0], A)
        A[5][A[5] == 2.0] = 0.0  # a stopped robot restarts (the driver's switch, without the new gains)
        k += 1
    snaps.append(A.copy())
W = lane_rows(14, N)
B = lane_rows(3, N)
T = [[[] for _ in AT] for _ in libs]
Tb = [[] for _ in libs]
work = [[0.0] * len(AT) for _ in libs]
for c in range(calls):
    for i, lib in enumerate(libs):
        for j, snap in enumerate(snaps):
            W[:] = snap
            s0 = W[6].sum()
            c0 = time.thread_time()
            call(lib, W)
            T[i][j].append(time.thread_time() - c0)
            work[i][j] = W[6].sum() - s0
        B[:] = S.T
        c0 = time.thread_time()
        lib.pgr_bare_steps(
            N, ctypes.addressof(p), chunk, 1, B[0].ctypes.data, B[1].ctypes.data, B[2].ctypes.data, G.lam1, G.lam2
        )
        Tb[i].append(time.thread_time() - c0)
for spec, t, tb, w in zip(sys.argv[1:], T, Tb, work):
    hyb = sum(w) / sum(np.percentile(x, 10) for x in t) / 1e6
    bare = N * chunk / np.percentile(tb, 10) / 1e6
    per = " ".join(f"{wj / np.percentile(x, 10) / 1e6:5.1f}" for wj, x in zip(w, t))
    print(f"{spec:45s} hybrid {hyb:5.1f} (snapshots {per}) bare {bare:5.1f} M / CPU s; hybrid / bare {hyb / bare:.3f}")
