"""Batch engine: PGR-O to the origin for many starts at once, with the full hybrid behaviour.

One semantics with :func:`pgr.simulation.simulate`: zero-order hold with the exact arc, steering
saturation, the same run-ending events in the same order (converged, singular stop, time-out), gain
switching at a stop (``lambda2``, ``lambda1``, ``extended``) with the same formulas, y-axis
crossings counted. Per run it returns the outcome, the number of stops and switches, the time at
the end and the final pose; it never stores trajectories, so memory is a few tens of bytes a run.

Engines:

``c``       a C kernel (``_kernels/batch.c``) vectorised across robots by gcc with glibc's vector
            math (libmvec) and threaded with OpenMP. It is compiled on first use with the machine's
            C compiler (``cc``, or ``$CC``) and cached in ``$PGR_CACHE_DIR`` (default
            ``~/.cache/pgr``), keyed by the source, the flags, the compiler and the CPU.
``numpy``   the same kernel written with NumPy arrays (portable, no compiler, one core).
``auto``    ``c`` if it can be built here, else ``numpy``.

The car's turn rate is evaluated without atan/tan: with u2 = atan2(N sign(u1), |u1|) (4-15),
tan(u2) = N / u1, so theta' = u1 tan(sat(u2)) / L = clamp(N / L, -|u1| tan(u2max) / L, ...), the same
number up to rounding. Gain switches happen between chunks of samples: a stopped robot waits, its
own clock (``steps``) does not advance, and it restarts from the stop pose at its own time, as in the
single-run simulator.
"""

from __future__ import annotations

import ctypes
import hashlib
import math
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from .controllers import PGROriginGains
from .errors import PgrError
from .models import Car, Unicycle
from .simulation import Termination
from .switching import SwitchingConfig, switch_gains

__all__ = ["BatchResult", "simulate_batch", "kernel_available", "OUTCOME_CODES", "ENGINES"]

ENGINES = ("auto", "c", "numpy")
#: outcome codes in :attr:`BatchResult.outcome`
OUTCOME_CODES = {1: "converged", 2: "stopped", 3: "timeout"}
_FINAL_STOP = 4
_FLAGS = [
    "-O3",
    "-march=native",
    "-ffast-math",
    "-fno-associative-math",
    "-fno-reciprocal-math",
    "-fopenmp",
    "-fPIC",
]
#: linked WITHOUT -ffast-math: with it, gcc links crtfastmath.o, whose constructor sets flush-to-zero /
#: denormals-are-zero for the whole process when the library is loaded, silently changing every other
#: floating-point computation of the program (subnormals vanish)
_LINK = ["-shared", "-fopenmp"]
_HALF_PI = math.pi / 2
#: the working set is compacted when fewer than this share of its robots is still running
_COMPACT_BELOW = 0.85


class _Params(ctypes.Structure):
    _fields_ = [
        ("n", ctypes.c_double),
        ("lam", ctypes.c_double),
        ("wheelbase", ctypes.c_double),
        ("tan_max", ctypes.c_double),
        ("is_car", ctypes.c_int32),
        ("h", ctypes.c_double),
        ("n_steps", ctypes.c_int32),
        ("pos_tol2", ctypes.c_double),
        ("head_tol", ctypes.c_double),
        ("stop_speed", ctypes.c_double),
        ("stop_turn", ctypes.c_double),
        ("stop_ratio2", ctypes.c_double),
    ]


_LIB = None
_LIB_ERROR = ""


def _cache_dir() -> Path:
    d = os.environ.get("PGR_CACHE_DIR")
    return Path(d) if d else Path.home() / ".cache" / "pgr"


def _load_kernel():
    """Compile (once per machine) and load the C kernel; None and a reason if that is impossible."""
    global _LIB, _LIB_ERROR
    if _LIB is not None or _LIB_ERROR:
        return _LIB
    try:
        src = (resources.files("pgr") / "_kernels" / "batch.c").read_bytes()
    except OSError as exc:
        _LIB_ERROR = f"the kernel source is missing from the installed package ({exc})"
        return None
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if not cc:
        _LIB_ERROR = "no C compiler (cc) found"
        return None
    try:
        ver = subprocess.run([cc, "--version"], capture_output=True, text=True, timeout=30).stdout.splitlines()[:1]
    except (OSError, subprocess.SubprocessError) as exc:
        _LIB_ERROR = f"cannot run the C compiler {cc}: {exc}"
        return None
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            flags = next((ln for ln in fh if ln.startswith("flags")), "")
        cpu += hashlib.sha1(flags.encode()).hexdigest()[:8]
    except OSError:
        pass
    key = hashlib.sha256(src + " ".join(_FLAGS + _LINK).encode() + "".join(ver).encode() + cpu.encode()).hexdigest()[
        :16
    ]
    so = _cache_dir() / f"pgr_batch_{key}.so"
    if not so.exists():
        try:
            so.parent.mkdir(parents=True, exist_ok=True)
            with tempfile.TemporaryDirectory() as td:
                c_file = Path(td) / "batch.c"
                c_file.write_bytes(src)
                tmp_so = Path(td) / "batch.so"
                obj = Path(td) / "batch.o"
                r = subprocess.run(
                    [cc, *_FLAGS, "-c", str(c_file), "-o", str(obj)], capture_output=True, text=True, timeout=120
                )
                if r.returncode == 0:
                    for libs in (["-lmvec", "-lm"], ["-lm"]):  # libmvec is glibc's; elsewhere plain libm
                        r = subprocess.run(
                            [cc, *_LINK, str(obj), "-o", str(tmp_so), *libs],
                            capture_output=True,
                            text=True,
                            timeout=120,
                        )
                        if r.returncode == 0:
                            break
                if r.returncode != 0:
                    _LIB_ERROR = f"the C kernel did not compile: {r.stderr.strip().splitlines()[-1:]}"
                    return None
                shutil.move(str(tmp_so), so)
        except (OSError, subprocess.SubprocessError) as exc:
            _LIB_ERROR = f"cannot build the C kernel: {exc}"
            return None
    try:
        lib = ctypes.CDLL(str(so))
    except OSError as exc:
        _LIB_ERROR = f"cannot load the C kernel: {exc}"
        return None
    dp = np.ctypeslib.ndpointer(dtype=np.float64, flags="C_CONTIGUOUS")
    lib.pgr_batch_chunk.argtypes = [
        ctypes.c_long,
        ctypes.POINTER(_Params),
        ctypes.c_int32,
        ctypes.c_int32,
        dp,
        dp,
        dp,
        dp,
        dp,
        dp,
        dp,
        dp,
        dp,
        dp,
    ]
    lib.pgr_batch_chunk.restype = None
    lib.pgr_bare_steps.argtypes = [
        ctypes.c_long,
        ctypes.POINTER(_Params),
        ctypes.c_int32,
        ctypes.c_int32,
        dp,
        dp,
        dp,
        ctypes.c_double,
        ctypes.c_double,
    ]
    lib.pgr_bare_steps.restype = None
    _LIB = lib
    return lib


def kernel_available() -> tuple[bool, str]:
    """(True, path) when the C kernel is built and loaded here, else (False, the reason)."""
    lib = _load_kernel()
    return (lib is not None, _LIB_ERROR or "loaded")


@dataclass
class BatchResult:
    """Per-run results of a batch (arrays of length ``len(starts)``)."""

    outcome: np.ndarray  # uint8 codes, OUTCOME_CODES
    time: np.ndarray  # s at the end of each run
    stops: np.ndarray  # singular stops
    switches: np.ndarray  # gain switches
    crossings: np.ndarray  # y-axis crossings
    final_pose: np.ndarray  # (N, 3)
    final_lambda1: np.ndarray
    final_lambda2: np.ndarray
    first_stop: np.ndarray  # (N, 3): pose of the first singular stop (NaN where none)
    steps: int  # robot-steps simulated in all
    seconds: float
    engine: str

    def outcome_names(self) -> np.ndarray:
        return np.array([OUTCOME_CODES[int(c)] for c in self.outcome])

    def fraction(self, name: str) -> float:
        code = {v: k for k, v in OUTCOME_CODES.items()}[name]
        return float(np.mean(self.outcome == code)) if len(self.outcome) else 0.0


def _params(model, gains: PGROriginGains, h: float, n_steps: int, term: Termination) -> _Params:
    is_car = isinstance(model, Car)
    tan_max = math.tan(model.steer_limit) if is_car else 0.0
    return _Params(
        gains.n,
        gains.lam,
        model.wheelbase if is_car else 1.0,
        tan_max,
        1 if is_car else 0,
        h,
        n_steps,
        term.position_tolerance**2,
        term.heading_tolerance,
        term.stop_speed,
        term.stop_turn_rate,
        term.stop_ratio**2,
    )


def _numpy_chunk(p: _Params, chunk: int, x, y, th, lam1, lam2, status, steps, crossings, u1_at_stop, u1_sign):
    """The C kernel in NumPy (same formulas, same order): the portable engine."""
    n, lam, L, T, h = p.n, p.lam, p.wheelbase, p.tan_max, p.h
    idx = np.flatnonzero(status == 0)
    for _ in range(chunk):
        if len(idx) == 0:
            break
        xi, yi, ti, l1, l2 = x[idx], y[idx], th[idx], lam1[idx], lam2[idx]
        c, s = np.sin(ti + _HALF_PI), np.sin(ti)
        u1 = -(l1 * xi * c + l2 * yi * s)
        sc = np.maximum(np.abs(xi), n * np.abs(yi))
        origin = sc == 0.0
        scs = np.where(origin, 1.0, sc)
        xs, ys = xi / scs, yi / scs
        den = xs * xs + (n * ys) * (n * ys)
        u1s = -(l1 * xs * c + l2 * ys * s)
        ff = np.where(origin, 0.0, n * (xs * s - ys * c) * u1s / np.where(origin, 1.0, den))
        x0 = xi == 0.0
        thr = np.where(
            x0, np.where(yi > 0, _HALF_PI, np.where(yi < 0, -_HALF_PI, 0.0)), np.arctan(n * yi / np.where(x0, 1.0, xi))
        )
        w = -lam * (ti - thr) + ff
        if p.is_car:
            lim = np.abs(u1) * T / L
            omega = np.minimum(np.maximum(w, -lim), lim)
        else:
            omega = w
        r2 = xi * xi + yi * yi
        wrapped = ti - 2 * math.pi * np.rint(ti / (2 * math.pi))
        conv = (r2 <= p.pos_tol2) & (np.abs(wrapped) <= p.head_tol)
        g2 = (l1 * xi) ** 2 + (l2 * yi) ** 2
        stop = (
            ~conv
            & (r2 > p.pos_tol2)
            & (np.abs(u1) < p.stop_speed)
            & (np.abs(omega) < p.stop_turn)
            & (u1 * u1 < p.stop_ratio2 * g2)
        )
        tout = ~conv & ~stop & (steps[idx] >= p.n_steps)
        go = ~conv & ~stop & ~tout
        half = 0.5 * omega * h
        hs = half * half
        with np.errstate(invalid="ignore", divide="ignore"):
            sinc = np.where(
                np.abs(half) < 1e-4, 1.0 - hs / 6.0 + hs * hs / 120.0, np.sin(half) / np.where(half == 0.0, 1.0, half)
            )
        ds = u1 * h * sinc
        mid = ti + half
        xn, yn, tn = xi + ds * np.sin(mid + _HALF_PI), yi + ds * np.sin(mid), ti + 2.0 * half
        cross = (((xi < 0) & (xn > 0)) | ((xn < 0) & (xi > 0))) & (xn * xn + yn * yn > p.pos_tol2)
        status[idx] = np.where(conv, 1.0, np.where(stop, 2.0, np.where(tout, 3.0, 0.0)))
        u1_at_stop[idx] = np.where(stop, u1, u1_at_stop[idx])
        sg = np.sign(u1)
        u1_sign[idx] = np.where(go & (sg != 0), sg, u1_sign[idx])
        gi = idx[go]
        x[gi], y[gi], th[gi] = xn[go], yn[go], tn[go]
        steps[gi] += 1.0
        crossings[gi] += cross[go]
        idx = gi


def simulate_batch(
    model: Unicycle | Car,
    gains: PGROriginGains,
    starts,
    *,
    duration: float,
    control_period: float,
    termination: Termination | None = None,
    switching: SwitchingConfig | None = None,
    engine: str = "auto",
    threads: int | None = None,
    chunk: int = 64,
) -> BatchResult:
    """Run PGR-O from every start in ``starts`` (shape (N, 3)); see the module docstring."""
    if engine not in ENGINES:
        raise PgrError(f"engine = {engine!r}: unknown (allowed: {', '.join(ENGINES)})")
    starts = np.asarray(starts, dtype=np.float64)
    if starts.ndim != 2 or starts.shape[1] != 3:
        raise PgrError(f"starts must have shape (N, 3), not {starts.shape}")
    if not np.isfinite(starts).all():
        raise PgrError("starts must be finite numbers")
    term = termination or Termination()
    sw = switching or SwitchingConfig()
    h = float(control_period)
    if not (0 < h <= duration):
        raise PgrError(f"control_period = {control_period!r}: out of range (allowed: 0 < control_period <= duration)")
    n_steps = int(math.ceil(duration / h - 1e-9))
    lib = None
    if engine in ("auto", "c"):
        lib = _load_kernel()
        if lib is None and engine == "c":
            raise PgrError(f"the C engine is not available here: {_LIB_ERROR}")
    used = "c" if lib is not None else "numpy"
    threads = int(threads or os.cpu_count() or 1)
    N = len(starts)
    # working set: the robots still running (and those that just stopped); compacted between chunks so
    # that finished robots do not occupy vector lanes
    ids = np.arange(N)
    x = np.ascontiguousarray(starts[:, 0]).copy()
    y = np.ascontiguousarray(starts[:, 1]).copy()
    th = np.ascontiguousarray(starts[:, 2]).copy()
    lam1 = np.full(N, gains.lam1)
    lam2 = np.full(N, gains.lam2)
    # every per-robot array is float64 (the kernel vectorises only then; counts are exact to 2^53)
    status = np.zeros(N)
    steps = np.zeros(N)
    crossings = np.zeros(N)
    u1_at_stop = np.zeros(N)
    u1_sign = np.zeros(N)
    stops = np.zeros(N, dtype=np.int32)
    switches = np.zeros(N, dtype=np.int32)
    first_stop = np.full((N, 3), np.nan)
    out = {k: np.zeros(N) for k in ("x", "y", "th", "lam1", "lam2", "status", "steps", "crossings")}
    p = _params(model, gains, h, n_steps, term)
    t0 = time.perf_counter()

    def write_back(sel):
        for k, arr in (
            ("x", x),
            ("y", y),
            ("th", th),
            ("lam1", lam1),
            ("lam2", lam2),
            ("status", status),
            ("steps", steps),
            ("crossings", crossings),
        ):
            out[k][ids[sel]] = arr[sel]

    while True:
        if lib is not None:
            lib.pgr_batch_chunk(
                len(ids),
                ctypes.byref(p),
                chunk,
                threads,
                x,
                y,
                th,
                lam1,
                lam2,
                status,
                steps,
                crossings,
                u1_at_stop,
                u1_sign,
            )
        else:
            _numpy_chunk(p, chunk, x, y, th, lam1, lam2, status, steps, crossings, u1_at_stop, u1_sign)
        st = np.flatnonzero(status == 2)
        if len(st):
            new = st[stops[ids[st]] == 0]
            first_stop[ids[new]] = np.column_stack([x[new], y[new], th[new]])
            stops[ids[st]] += 1
            sw_count = switches[ids[st]]
            _switch(st, x, y, th, lam1, lam2, status, sw_count, u1_at_stop, u1_sign, gains, sw, model, term)
            switches[ids[st]] = sw_count
        running = status == 0
        if not running.any():
            write_back(running | True)
            break
        if running.mean() < _COMPACT_BELOW:  # compacting costs a copy: only when enough lanes are idle
            write_back(~running)
            ids = ids[running]
            x, y, th, lam1, lam2 = (np.ascontiguousarray(a[running]) for a in (x, y, th, lam1, lam2))
            status, steps, crossings, u1_at_stop, u1_sign = (
                np.ascontiguousarray(a[running]) for a in (status, steps, crossings, u1_at_stop, u1_sign)
            )
    seconds = time.perf_counter() - t0
    status = out["status"]
    outcome = np.where(status == _FINAL_STOP, 2, status).astype(np.uint8)
    steps = out["steps"]
    return BatchResult(
        outcome=outcome,
        time=steps * h,
        stops=stops,
        switches=switches,
        crossings=out["crossings"].astype(np.int64),
        final_pose=np.column_stack([out["x"], out["y"], out["th"]]),
        final_lambda1=out["lam1"],
        final_lambda2=out["lam2"],
        first_stop=first_stop,
        steps=int(steps.sum()),
        seconds=seconds,
        engine=used,
    )


def _switch(st, x, y, th, lam1, lam2, status, sw_count, u1_at_stop, u1_sign, gains, sw, model, term):
    """Gain switches for the robots ``st`` that just stopped (the formulas of pgr.switching).

    ``sw_count[k]`` is the number of switches robot ``st[k]`` has had; it is updated in place.
    """
    if sw.strategy == "none":
        status[st] = _FINAL_STOP
        return
    ok = sw_count < sw.max_switches
    status[st[~ok]] = _FINAL_STOP
    pos = np.flatnonzero(ok)
    st = st[ok]
    if not len(st):
        return
    before = np.where(u1_sign[st] != 0, u1_sign[st], np.where(u1_at_stop[st] >= 0, 1, -1)).astype(float)
    u1p = -before * sw.restart_speed
    xs, ys, ts = x[st], y[st], th[st]
    if sw.strategy in ("lambda2", "lambda1") or (
        sw.strategy == "extended" and (not isinstance(model, Car) or model.max_steer is None)
    ):
        with np.errstate(divide="ignore", invalid="ignore"):
            if sw.strategy == "lambda1":
                den = xs * np.cos(ts)
                new = (-u1p - lam2[st] * ys * np.sin(ts)) / den
            else:
                den = ys * np.sin(ts)
                new = (-u1p - lam1[st] * xs * np.cos(ts)) / den
        target = lam1 if sw.strategy == "lambda1" else lam2
        first = gains.lam1 if sw.strategy == "lambda1" else gains.lam2  # the run's first gain (pgr.switching)
        good = (
            (den != 0)
            & np.isfinite(new)
            & (new > 0)
            & (new <= 1e6)
            & (new <= sw.max_gain_ratio * target[st])
            & (new <= sw.max_gain_ratio * first)
        )
        target[st[good]] = new[good]
        status[st[good]] = 0
        sw_count[pos[good]] += 1
        status[st[~good]] = _FINAL_STOP
        return
    # extended: the restart analysis is scalar Python (pgr.analysis); it runs only at stops
    for k, i in enumerate(st):
        g = PGROriginGains(gains.n, gains.lam, float(lam1[i]), float(lam2[i]))
        d = switch_gains((float(x[i]), float(y[i]), float(th[i])), g, before[k], sw, model, term.stop_speed, gains)
        if d.ok:
            lam1[i], lam2[i] = d.gains.lam1, d.gains.lam2
            status[i] = 0
            sw_count[pos[k]] += 1
        else:
            status[i] = _FINAL_STOP


def _bare_numpy(p: _Params, x, y, th, l1, l2, n_steps: int):
    """The NumPy contender of the benchmark: the bare car step with saturation, no events."""
    n, lam, L, T, h = p.n, p.lam, p.wheelbase, p.tan_max, p.h
    for _ in range(n_steps):
        c, s = np.cos(th), np.sin(th)
        u1 = -(l1 * x * c + l2 * y * s)
        sc = np.maximum(np.abs(x), n * np.abs(y))
        scs = np.where(sc == 0, 1.0, sc)
        xs, ys = x / scs, y / scs
        den = xs * xs + (n * ys) ** 2
        ff = n * (xs * s - ys * c) * (-(l1 * xs * c + l2 * ys * s)) / np.where(sc == 0, 1.0, den)
        thr = np.arctan(n * y / np.where(x == 0, 1.0, x))
        w = -lam * (th - thr) + ff
        lim = np.abs(u1) * T / L
        omega = np.clip(w, -lim, lim)
        half = 0.5 * omega * h
        with np.errstate(invalid="ignore", divide="ignore"):
            sinc = np.where(np.abs(half) < 1e-4, 1.0 - half * half / 6.0, np.sin(half) / np.where(half == 0, 1.0, half))
        ds = u1 * h * sinc
        mid = th + half
        x = x + ds * np.cos(mid)
        y = y + ds * np.sin(mid)
        th = th + 2.0 * half
    return x, y, th


if __name__ == "__main__":  # pragma: no cover
    print(kernel_available(), file=sys.stderr)
