"""A copy of ``batch.c`` compiled for the diagnostics beside this file: the kernel's own flags
(:func:`pgr.batch.kernel._flags` less the environment's, plus ``extra``), linked as
:mod:`pgr.batch.kernel` links it (without ``-ffast-math``), with libmvec."""

from __future__ import annotations

import ctypes
import subprocess
from pathlib import Path

from pgr.batch import kernel as K

#: functions declare_prototypes needs that an older batch.c lacks: stubs (never called by the diagnostics)
_STUBS = {
    "pgr_kernel_lanes": "int32_t pgr_kernel_lanes(void) { return 1; }",
    "pgr_batch_chunk_refill": "void pgr_batch_chunk_refill(void) {}",
}


def compile_kernel(src: str, extra: list[str], out_dir: Path, name: str, declare: bool = False) -> ctypes.CDLL:
    """``src`` built with ``extra`` flags into ``out_dir/name.so`` and loaded; with ``declare`` the
    prototypes of :func:`pgr.batch.kernel.declare_prototypes` set on it (a source from before one of its
    functions gets a stub of it)."""
    so = Path(out_dir) / f"{name}.so"
    if declare:
        text = Path(src).read_text()
        missing = [code for fn, code in _STUBS.items() if fn not in text]
        if missing:
            src = str(Path(out_dir) / f"{name}.c")
            Path(src).write_text(text + "\n" + "\n".join(missing) + "\n")
    subprocess.run(["cc", *K._FLAGS, *extra, "-c", str(src), "-o", f"{so}.o"], check=True)
    subprocess.run(["cc", *K._LINK, f"{so}.o", "-o", str(so), "-lmvec", "-lm"], check=True)
    lib = ctypes.CDLL(str(so))
    if declare:
        K.declare_prototypes(lib)
    return lib


def builds_of(script: str, specs: list[str], declare: bool = True) -> list[ctypes.CDLL]:
    """The builds named on a diagnostic's command line (``SRC.c[:EXTRA FLAGS]``), compiled into a temporary folder,
    or the script's exit with a one-line error (a missing source, no C kernel here)."""
    import sys
    import tempfile

    for spec in specs:
        if not Path(spec.partition(":")[0]).is_file():
            sys.exit(f"{script}: no such source file: {spec.partition(':')[0]}")
    if K.load_kernel() is None:
        sys.exit(f"{script}: needs the C kernel (pgr.batch.kernel), which is not available here")
    td = Path(tempfile.mkdtemp())
    return [
        compile_kernel(s.partition(":")[0], s.partition(":")[2].split(), td, f"v{i}", declare=declare)
        for i, s in enumerate(specs)
    ]


def bench_workload(n: int):
    """pgr bench's workload (pgr.batch.bench.run_bench): the car, the gains, ``n`` starts of seed 0 and the
    lambda2 switching."""
    import math

    import numpy as np

    from pgr.hybrid.switching import SwitchingConfig
    from pgr.laws.pgr_origin import PGROriginGains
    from pgr.models import Car

    rng = np.random.default_rng(0)
    S = np.column_stack([rng.uniform(-5, 5, n), rng.uniform(-5, 5, n), rng.uniform(-math.pi, math.pi, n)])
    return Car(0.256, math.pi / 6), PGROriginGains(2, 0.5, 0.1, 0.1), S, SwitchingConfig("lambda2", 0.02)


def settings(script: str, **defaults):
    """The diagnostic's settings from the environment (``NAME=value``), each of its default's type, in the order
    given; the script's exit with a one-line error for a value that is not of that type."""
    import os
    import sys

    out = []
    for name, default in defaults.items():
        raw = os.environ.get(name)
        try:
            out.append(default if raw is None else type(default)(raw))
        except ValueError:
            sys.exit(f"{script}: {name}={raw!r} is not {'an integer' if isinstance(default, int) else 'a number'}")
    return out
