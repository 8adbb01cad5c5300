"""The C kernel alone: the hybrid step (every lane active) against the bare step, per wall and CPU second.

Run with ``python benchmarks/bench_kernel.py`` (``--runs N``; ``--build=FLAGS``, with the ``=``
since the flags start with a dash, to compare builds
of ``batch.c`` with other compiler flags, e.g. ``--build=-mprefer-vector-width=256``, each built in
a temporary folder with the package's flags plus those). 100 000 random starts (seed 0), 200
samples in one call, 1 and 2 threads, the configurations alternated; the load average is printed.
The rates per CPU second (the time the threads actually ran) are the figures that survive a shared
machine; ``hybrid / bare`` is the kernel's own overhead over the limit, without the Python driver.
"""

from __future__ import annotations

import argparse
import ctypes
import math
import os
import subprocess
import tempfile
import time
from importlib import resources
from pathlib import Path

import numpy as np

from pgr.library.hybrid.rules import Termination
from pgr.library.hybrid.switching import SwitchingConfig
from pgr.library.laws.pgr_origin import PGROriginGains
from pgr.library.models import Car
from pgr.library.simulation import kernel as K
from pgr.library.simulation.batch import kernel_params

CAR = Car(0.256, math.pi / 6)
G = PGROriginGains(2, 0.5, 0.1, 0.1)


def _build(extra: str, folder: Path):
    """The package's kernel (``extra`` empty) or a build of its source with ``extra`` flags."""
    if not extra:
        return K.load_kernel()
    src = folder / "batch.c"
    src.write_bytes((resources.files("pgr.library.simulation") / "batch.c").read_bytes())
    flags = [f for f in K._FLAGS if not (f.startswith("-mprefer-vector-width") and "vector-width" in extra)]
    so = folder / f"v{abs(hash(extra))}.so"
    subprocess.run(["cc", *flags, *extra.split(), "-c", str(src), "-o", str(so) + ".o"], check=True)
    subprocess.run(["cc", *K._LINK, str(so) + ".o", "-o", str(so), "-lmvec", "-lm"], check=True)
    lib = ctypes.CDLL(str(so))
    dp = np.ctypeslib.ndpointer(dtype=np.float64, flags="C_CONTIGUOUS")
    lib.pgr_batch_chunk.argtypes = [ctypes.c_long, ctypes.POINTER(K.Params), ctypes.c_int32, ctypes.c_int32]
    lib.pgr_batch_chunk.argtypes += [dp] * 14 + [ctypes.c_void_p]
    lib.pgr_bare_steps.argtypes = [ctypes.c_long, ctypes.POINTER(K.Params), ctypes.c_int32, ctypes.c_int32]
    lib.pgr_bare_steps.argtypes += [dp, dp, dp, ctypes.c_double, ctypes.c_double]
    return lib


def _rates(lib, S: np.ndarray, threads: int, steps: int) -> tuple[float, float, float, float]:
    """(bare wall, bare CPU, hybrid wall, hybrid CPU) in M robot-steps/s."""
    N = len(S)
    p = kernel_params(CAR, G, 0.01, 10**9, Termination(), SwitchingConfig("lambda2", 0.02))
    x, y, th = (np.ascontiguousarray(S[:, k]) for k in range(3))
    t0, c0 = time.perf_counter(), time.process_time()
    lib.pgr_bare_steps(N, ctypes.byref(p), steps, threads, x, y, th, G.lambda1, G.lambda2)
    bw, bc = time.perf_counter() - t0, time.process_time() - c0
    x, y, th = (np.ascontiguousarray(S[:, k]) for k in range(3))
    z = [np.zeros(N) for _ in range(8)]
    lambda1, lambda2, base = np.full(N, G.lambda1), np.full(N, G.lambda2), np.zeros(N)
    t0, c0 = time.perf_counter(), time.process_time()
    lib.pgr_batch_chunk(N, ctypes.byref(p), steps, threads, x, y, th, lambda1, lambda2, *z, base, None)
    hw, hc = time.perf_counter() - t0, time.process_time() - c0
    n = N * steps / 1e6
    return n / bw, n / bc, n / hw, n / hc


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--starts", type=int, default=100_000)
    ap.add_argument("--build", action="append", default=[], help="extra compiler flags of a variant build")
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    n = args.starts
    S = np.column_stack([rng.uniform(-5, 5, n), rng.uniform(-5, 5, n), rng.uniform(-math.pi, math.pi, n)])
    builds = [""] + args.build
    print(f"flags: {' '.join(K._FLAGS)}; load {'/'.join(f'{v:.1f}' for v in os.getloadavg())}")
    print("| build | run | threads | bare wall | bare CPU | hybrid wall | hybrid CPU | hybrid / bare (CPU) |")
    print("|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as td:
        libs = [_build(b, Path(td)) for b in builds]
        for r in range(args.runs):
            for b, lib in zip(builds, libs, strict=True):
                for t in (1, 2):
                    bw, bc, hw, hc = _rates(lib, S, t, 200)
                    print(
                        f"| {b or 'package'} | {r + 1} | {t} | {bw:.1f} | {bc:.1f} | {hw:.1f} | {hc:.1f} "
                        f"| {hc / bc:.2f} |",
                        flush=True,
                    )


if __name__ == "__main__":
    main()
