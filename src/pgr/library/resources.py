"""Bounds on the resources a command may take: samples of a run, memory, threads.

Declared once here and used by the engines, the atlas, the CLI options and the schema:

* :data:`MAX_SAMPLES_PER_RUN`: the samples of one run (``duration / control_period``), so that every
  step counter (the kernel's, NumPy's float steps, ``steps * h``) stays exact; checked with the
  pair by :class:`pgr.library.simulation.settings.RunSettings`;
* :func:`check_memory`: refuses, before the work, results that would need more than half of the
  memory available, naming the size (the atlas's results, a run's recorded series);
* :data:`THREADS`: the threads of the C kernel, 1 to :data:`MAX_THREADS`;
* the ranges of the numeric CLI options that size the work (chunks, starts, frames, time-outs): the
  option (``pgr.app.cli._common.declared``) and the function it feeds check the same declaration.

This module is at the bottom of the package: it imports nothing of pgr but the errors and params.
"""

from __future__ import annotations

import os

from pgr.library.errors import PgrError
from pgr.library.params import Param

__all__ = [
    "MAX_SAMPLES_PER_RUN",
    "MAX_THREADS",
    "THREADS",
    "CHUNK_STARTS",
    "CONNECT_TIMEOUT",
    "BENCH_STARTS",
    "BENCH_HORIZON",
    "BENCH_REPEATS",
    "SURFACE_STARTS",
    "EXTENT",
    "SEED",
    "FRAMES",
    "BYTES_PER_RECORDED_VALUE",
    "available_memory",
    "check_memory",
    "check_recording",
    "check_threads",
    "BATCH_CHUNK",
    "BATCH_LANES",
]

#: samples of one run: 2**31 - 1 keeps every counter exact in 32-bit integers and float32 times
MAX_SAMPLES_PER_RUN = 2**31 - 1

#: threads of the C kernel: four a core, and never more than 1024
MAX_THREADS = min(1024, 4 * (os.cpu_count() or 1))

THREADS = Param(
    "threads",
    "threads of the C batch kernel (default: all cores)",
    kind="integer",
    lo=1,
    lo_inclusive=True,
    hi=MAX_THREADS,
    optional=True,
)

CHUNK_STARTS = Param(
    "chunk_starts",
    "starts simulated together (the working arrays take about 100 bytes a start)",
    kind="integer",
    lo=1,
    lo_inclusive=True,
    hi=10**6,
)
BATCH_CHUNK = Param(
    "chunk", "samples the batch kernel runs between the driver's visits", kind="integer", lo=1, lo_inclusive=True,
    hi=10**6,
)  # fmt: skip
BATCH_LANES = Param(
    "lanes", "robots a worker of the batch engine drives at once", kind="integer", lo=1, lo_inclusive=True, hi=10**7
)
CONNECT_TIMEOUT = Param("connect_timeout", "seconds to wait for the Dask scheduler", units="s", lo=0.0, hi=3600.0)
BENCH_STARTS = Param("starts", "random starts of the batch engine", kind="integer", lo=1, lo_inclusive=True, hi=10**7)
BENCH_HORIZON = Param("horizon", "seconds simulated per start", units="s", lo=0.0, hi=1e4)
BENCH_REPEATS = Param(
    "repeats", "runs of the batch engine, each between two measurements of the limit", kind="integer", lo=1,
    lo_inclusive=True, hi=100, default=3,
)  # fmt: skip
SURFACE_STARTS = Param("starts", "random starts simulated", kind="integer", lo=1, lo_inclusive=True, hi=10**5)
EXTENT = Param("extent", "half-width of the x-y square of starts", units="m", lo=0.0, hi=1e4)
SEED = Param("seed", "seed of the random starts", kind="integer", lo=0, lo_inclusive=True, hi=2**63 - 1)
FRAMES = Param("frames", "frames of the mission animation", kind="integer", lo=1, lo_inclusive=True, hi=2000)

#: bytes one recorded value of a run costs until it is written (a float in a row, then in an array);
#: measured about 60 on CPython 3.11
BYTES_PER_RECORDED_VALUE = 64


def available_memory() -> int | None:
    """Bytes of memory available (``MemAvailable``, or the free physical pages), ``None`` if unknown."""
    try:
        with open("/proc/meminfo", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def check_memory(need: int, what: str, advice: str) -> None:
    """Refuse ``what`` (e.g. ``"the grid has 7,200 starts: its results"``) when it needs more than half
    of the memory available: one line with the size needed, the size available and ``advice``."""
    avail = available_memory()
    if avail is not None and need > 0.5 * avail:
        raise PgrError(
            f"{what} need {need / 2**30:.1f} GiB, more than half of the {avail / 2**30:.1f} GiB available; {advice}"
        )


def check_recording(samples: int, columns: int) -> None:
    """Refuse a run whose recorded series (``samples`` rows of ``columns`` values) would not fit."""
    check_memory(
        samples * columns * BYTES_PER_RECORDED_VALUE,
        f"the run records {samples:,} samples of {columns} values: they",
        "shorten duration or lengthen control_period",
    )


def check_threads(threads: object) -> int:
    """``threads`` checked against :data:`THREADS` (``None``: all cores)."""
    v = THREADS.check(threads)
    return int(v) if v is not None else max(1, min(os.cpu_count() or 1, MAX_THREADS))
