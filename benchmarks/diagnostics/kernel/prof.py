"""Breakdown of pgr bench's engine workload: kernel CPU, driver CPU, useful lane-samples."""

import ctypes
import math
import os
import sys
import time

import numpy as np

import pgr.batch.engine as E
from pgr.batch.kernel import load_kernel
from pgr.hybrid.switching import SwitchingConfig
from pgr.laws.pgr_origin import PGROriginGains
from pgr.models import Car

starts = int(sys.argv[1]) if len(sys.argv) > 1 else 200_000
count = "--count" in sys.argv
CH = int(os.environ.get("CH", 256))
LN = int(os.environ.get("LN", E.LANES))
E.RESERVE = float(os.environ.get("RS", E.RESERVE))
car = Car(0.256, math.pi / 6)
g = PGROriginGains(2, 0.5, 0.1, 0.1)
rng = np.random.default_rng(0)
S = np.column_stack([rng.uniform(-5, 5, starts), rng.uniform(-5, 5, starts), rng.uniform(-math.pi, math.pi, starts)])
sw = SwitchingConfig("lambda2", 0.02)
lib = load_kernel()
stats = {"calls": 0, "lane_samples": 0, "running_at_call": 0, "kernel_steps": 0}
if count:

    def _array(address, n):
        return np.ctypeslib.as_array(ctypes.cast(address, ctypes.POINTER(ctypes.c_double)), shape=(n,))

    class Proxy:
        """The kernel, counting the lane-samples of each call (the driver calls pgr_batch_chunk_refill_at with
        its arrays' addresses: x, y, th, lam1, lam2, status, steps, ...)."""

        def __init__(self, lib):
            self.lib = lib

        def __getattr__(self, k):
            return getattr(self.lib, k)

        def pgr_batch_chunk_refill_at(self, n, p, chunk, nt, *addresses):
            status = _array(addresses[5], n)
            r0 = int((status == 0).sum())
            self.lib.pgr_batch_chunk_refill_at(n, p, chunk, nt, *addresses)
            stats["calls"] += 1
            stats["lane_samples"] += n * chunk
            stats["running_at_call"] += r0

    px = Proxy(lib)
    E.load_kernel = lambda: px
E.simulate_batch(car, g, S[:64], duration=0.1, control_period=0.01)
prof = {}
t0, c0 = time.perf_counter(), time.process_time()
b = E.simulate_batch(
    car, g, S, duration=20.0, control_period=0.01, switching=sw, threads=2, profile=prof, chunk=CH, lanes=LN
)
wall, cpu = time.perf_counter() - t0, time.process_time() - c0
print(
    f"steps {b.steps / 1e6:.1f} M wall {wall:.2f} cpu {cpu:.2f} -> {b.steps / cpu / 1e6:.2f} M/CPU s; load {os.getloadavg()[0]:.1f}"
)
for w in prof["workers"]:
    print(
        f"  worker cpu {w['cpu_seconds']:.2f} kernel cpu {w['kernel_cpu_seconds']:.2f} driver cpu {w['cpu_seconds'] - w['kernel_cpu_seconds']:.2f} (wall {w['seconds']:.2f}, kernel wall {w['kernel_seconds']:.2f})"
    )
kc = sum(w["kernel_team_cpu_seconds"] for w in prof["workers"])  # every thread of the kernel
print(f"  kernel cpu total {kc:.2f} = {kc / cpu:.1%} of process cpu; kernel-only rate {b.steps / kc / 1e6:.2f} M/CPU s")
if count:
    print(
        f"  calls {stats['calls']} lane-samples {stats['lane_samples'] / 1e6:.1f} M useful {b.steps / stats['lane_samples']:.1%}; running lanes at call {stats['running_at_call'] / (stats['lane_samples'] / CH):.1%}"
    )
