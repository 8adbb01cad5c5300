"""The kernel's builds of its one source (src/pgr/batch/batch.c): explicit vectors where the machine has them
(8 lanes with AVX-512, 4 with AVX2 and FMA), and the per-robot lines in gcc-vectorised loops (-DPGR_NO_EXPLICIT,
every other machine). For every robot they must give the same events and counts (status, steps, crossings, reversals,
sign of u1) and the same poses, u1 at a stop, path lengths and peak curvatures up to rounding, in each copy
of the loop (car or two-wheeled, complete strategy, time-out, capture radius); and the same bare step on a
count of robots that is not a whole number of vectors."""

from __future__ import annotations

import ctypes
import platform
import shutil
import subprocess

import numpy as np
import pytest

from pgr.library.hybrid.rules import Termination
from pgr.library.hybrid.state import KERNEL_ARGS
from pgr.library.hybrid.switching import SwitchingConfig
from pgr.library.laws.pgr_origin import PGROriginGains
from pgr.library.models import Unicycle
from pgr.library.simulation import kernel as K
from pgr.library.simulation.batch import LANES, RESERVE, _Lanes, kernel_params, lane_rows
from pgr.library.simulation.settings import RunSpec
from support import CAR, random_starts

CC = shutil.which("cc") or shutil.which("gcc")
pytestmark = [pytest.mark.skipif(CC is None or K.load_kernel() is None, reason="needs the C kernel"), pytest.mark.slow]
G = PGROriginGains(2, 0.5, 0.1, 0.1)
EVENTS = (5, 6, 7, 9, 10)  # status, steps, crossings, sign of u1, reversals
ROUNDED = (0, 1, 2, 8, 11, 12)  # x, y, theta, u1 at a stop, path, peak curvature


@pytest.fixture(scope="module")
def builds(tmp_path_factory):
    """The default build and the portable one, compiled with the kernel's own flags."""
    td = tmp_path_factory.mktemp("kernel-builds")
    src = K.__file__.replace("kernel.py", "batch.c")
    out = {}
    for name, extra in (("default", []), ("portable", ["-DPGR_NO_EXPLICIT"])):
        obj, so = td / f"{name}.o", td / f"{name}.so"
        subprocess.run([CC, *K._FLAGS, *extra, "-c", src, "-o", str(obj)], check=True, capture_output=True)
        for libs in (["-lmvec", "-lm"], ["-lm"]):
            r = subprocess.run([CC, *K._LINK, str(obj), "-o", str(so), *libs], capture_output=True)
            if r.returncode == 0:
                break
        lib = ctypes.CDLL(str(so))
        K.declare_prototypes(lib)
        out[name] = lib
    return out


def _run(lib, p, starts, gains, chunks, cross_base=None, not_running=None):
    n = len(starts)
    A = [np.zeros(n) for _ in range(14)]
    for k in range(3):
        A[k][:] = starts[:, k]
    A[3][:], A[4][:] = gains
    if cross_base is not None:
        A[13][:] = cross_base
    if not_running is not None:
        A[5][not_running] = 7.0  # a status the kernel never sets: these robots never run
    for _ in range(chunks):
        lib.pgr_batch_chunk(n, ctypes.byref(p), 64, 1, *A, None)
        A[5][A[5] == 2.0] = 0.0  # a stopped robot goes on, as after a gain switch
    return A


def _starts(seed, n, span):
    return random_starts(n, seed, span, 3.0)


CASES = {
    "car": (CAR, Termination(), None, 10**9),
    "two-wheeled": (Unicycle(), Termination(), None, 10**9),
    "complete": (CAR, Termination(), SwitchingConfig("complete", 0.02, max_crossings=1), 10**9),
    "time-out": (CAR, Termination(), None, 700),
    "capture": (CAR, Termination(capture_radius=0.05), None, 10**9),
}


def _explicit_lanes_here() -> int:
    """The lanes of the default build here: 8 with AVX-512F, 4 with AVX2 and FMA (both with glibc >= 2.35, whose
    libmvec has the vector atan), else 1 (the portable build)."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            flags = next((ln for ln in fh if ln.startswith("flags")), "").split()
    except OSError:
        return 1
    libc, ver = platform.libc_ver()
    if libc != "glibc" or tuple(map(int, ver.split(".")[:2])) < (2, 35):
        return 1
    if "avx512f" in flags:
        return 8
    return 4 if "avx2" in flags and "fma" in flags else 1


def test_the_builds_are_the_ones_named(builds):
    assert builds["portable"].pgr_kernel_lanes() == 1
    assert builds["default"].pgr_kernel_lanes() == _explicit_lanes_here()


@pytest.mark.parametrize("case", sorted(CASES))
def test_both_builds_give_the_same_events_and_counts(builds, case):
    if builds["default"].pgr_kernel_lanes() == 1:
        pytest.skip("no explicit build on this machine: both builds are the portable one")
    model, term, sw, n_steps = CASES[case]
    p = kernel_params(model, G, 0.01, n_steps, term, sw)
    starts = _starts(3, 8 * 64 + 5, 2.0)  # 64 whole vectors and a tail of 5
    rng = np.random.default_rng(4)
    gains = (rng.uniform(0.5, 2.0, len(starts)), rng.uniform(0.05, 0.2, len(starts)))
    base = rng.integers(0, 2, len(starts)).astype(float) if sw is not None else None
    a = _run(builds["default"], p, starts, gains, 20, base)
    b = _run(builds["portable"], p, starts, gains, 20, base)
    for k in EVENTS:
        assert np.array_equal(a[k], b[k]), (case, k, int(np.sum(a[k] != b[k])))
    for k in ROUNDED:
        np.testing.assert_allclose(a[k], b[k], rtol=1e-7, atol=1e-9, err_msg=f"{case} array {k}")
    # the case exercises what it names: its events happen
    assert a[6].max() > 100 and np.isin(a[5], [0.0, 1.0]).any()
    assert a[7].sum() > 0, case  # crossings
    if case == "two-wheeled":
        assert a[10].sum() > 100  # reversals (a car on these starts never reverses)
    else:
        assert (a[8] != 0).sum() > 100  # stops (u1 at the stop), each restarted by the next chunk
    if case == "time-out":
        assert (a[5] == 3.0).sum() > 10
    if case == "capture":
        assert (a[5] == 1.0).sum() > 10
    if case == "complete":  # the chatter rule: a stop at the first crossing past cross_base
        assert ((a[7] - base >= 1) & (a[8] != 0)).sum() > 10


def _layout(lib, addresses) -> int:
    """batch.c's pgr_state_layout on the kernel's 14 arrays (their addresses, in its arguments' order)."""
    return int(lib.pgr_state_layout((ctypes.c_void_p * 14)(*addresses)))


def test_the_kernel_s_rows_are_the_engine_s_and_its_state_takes_the_one_register_path(builds):
    """batch.c addresses the engine's state from x at constant offsets (pgr_state_rows, PGR_STATE_STRIDE) where its
    14 arrays lie so (pgr_state_layout): its rows are the engine's (_Lanes.ARRAYS), and the engine's state lies so at
    its default lanes and reserve, with fewer robots and after a compaction; lanes that do not fit take the addresses
    given, and so does a layout one row off."""
    gains = G
    for lib in builds.values():
        rows = np.zeros(14, dtype=np.int32)
        lib.pgr_state_rows(rows)
        assert tuple(rows) == KERNEL_ROWS
        assert K.state_names(lib) == KERNEL_ARGS  # the C names are the field list's (pgr.library.hybrid.state)
        stride = int(lib.pgr_state_stride())
        # a row starts on a cache line, and the rows are 5 cache lines apart modulo 4 KiB (lane_rows)
        assert stride % 8 == 0 and stride * 8 % 4096 == 320
        for width in (LANES, 1000, 8):
            s = _Lanes(width, int(width * RESERVE), gains, np.zeros((1, _Lanes.RESULTS)), stride)
            assert s.stride == stride and _layout(lib, s.addresses) == 1, width
            s.compact(np.arange(s.a.shape[1]) % 3 == 0)
            assert _layout(lib, s.addresses) == 1, width
        big = _Lanes(2 * LANES, LANES, gains, np.zeros((1, _Lanes.RESULTS)), stride)
        assert big.stride != stride and _layout(lib, big.addresses) == 0
        a = lane_rows(len(_Lanes.ARRAYS) + 1, 64, stride)
        shifted = [a[k + (k == KERNEL_ROWS[-1])].ctypes.data for k in KERNEL_ROWS]  # crossings_base one row down
        assert _layout(lib, shifted) == 0


def test_the_engine_s_workers_run_their_state_on_the_one_register_path(monkeypatch):
    """In simulate_batch itself every worker's state, from the start and after each compaction, lies as
    pgr_state_layout wants it (the engine passes the kernel's stride to its lanes)."""
    import pgr.library.simulation.batch as E
    from pgr.library.simulation.batch import simulate_batch

    lib, seen = K.load_kernel(), []
    use = E._Lanes._use

    def recording(self, a, width):
        use(self, a, width)
        seen.append((self.a.shape[1], _layout(lib, self.addresses)))

    monkeypatch.setattr(E._Lanes, "_use", recording)
    sw = SwitchingConfig("lambda2", 0.02)
    spec = RunSpec(CAR, G, duration=20.0, control_period=0.01, switching=sw)
    simulate_batch(spec, _starts(6, 5000, 3.0), threads=2)
    assert len(seen) > 2 and all(ok == 1 for _, ok in seen), seen  # the workers' first states and compactions


@pytest.mark.parametrize("case", sorted(CASES))
def test_the_engine_s_layout_gives_the_bits_of_separate_arrays(builds, case):
    """The loop on the engine's layout (its rows addressed from x) and on separate arrays (the addresses it is given):
    every row the same to the bit, in each build and each copy of the loop, 8 x 64 + 5 robots (whole vectors and a
    tail of 5) over 12 chunks with stops restarted."""
    model, term, sw, n_steps = CASES[case]
    p = kernel_params(model, G, 0.01, n_steps, term, sw)
    starts = _starts(3, 8 * 64 + 5, 2.0)
    rng = np.random.default_rng(4)
    gains = (rng.uniform(0.5, 2.0, len(starts)), rng.uniform(0.05, 0.2, len(starts)))
    base = rng.integers(0, 2, len(starts)).astype(float) if sw is not None else None
    for name, lib in builds.items():
        sep = _run(lib, p, starts, gains, 12, base)
        a = lane_rows(len(_Lanes.ARRAYS), len(starts), int(lib.pgr_state_stride()))
        a[:] = 0.0
        a[:3] = starts.T
        a[3], a[4] = gains
        if base is not None:
            a[KERNEL_ROWS[13]] = base
        rows = [a[k] for k in KERNEL_ROWS]
        assert _layout(lib, [r.ctypes.data for r in rows]) == 1
        for _ in range(12):
            lib.pgr_batch_chunk(len(starts), ctypes.byref(p), 64, 1, *rows, None)
            rows[5][rows[5] == 2.0] = 0.0
        for k in range(14):
            assert np.array_equal(sep[k], rows[k]), (name, case, k)
        assert rows[6].max() > 100 and rows[7].sum() > 0


@pytest.mark.parametrize("alone", (0, 1))
@pytest.mark.parametrize("case", sorted(CASES))
def test_a_robot_s_bits_do_not_depend_on_the_vector_beside_it(builds, case, alone):
    """The explicit build steps two vectors side by side; where every robot of both runs and none can meet a rule it
    takes the plain step (batch.c: pgr_maybe), where a neighbour's robots have all ended the pair goes through the
    rules, and an odd vector at the end runs alone: a robot's numbers are the same to the bit either way (a product
    that gcc fused into a multiply-add in one copy of the loop and not in the other once changed the path length by an
    ulp). Either vector of a pair beside ended robots (alone: 0, the first; 1, the second), on 33 vectors of 8 lanes
    (the last one has no neighbour; with 4 lanes a block holds an even number of vectors, and a vector is odd only
    after a gather, past the running robots) and 5 robots past them (run_tail)."""
    model, term, sw, n_steps = CASES[case]
    p = kernel_params(model, G, 0.01, n_steps, term, sw)
    lib = builds["default"]
    lanes = max(int(lib.pgr_kernel_lanes()), 4)  # the portable build (1) has no vectors: any grouping holds
    starts = _starts(3, 8 * 33 + 5, 2.0)
    rng = np.random.default_rng(4)
    gains = (rng.uniform(0.5, 2.0, len(starts)), rng.uniform(0.05, 0.2, len(starts)))
    base = rng.integers(0, 2, len(starts)).astype(float) if sw is not None else None
    vec = np.arange(len(starts)) // lanes
    off = (vec % 4 == 1 - alone) & (vec < 33)  # alone 0: vectors 1, 5, ... off, so 0, 4, ... run alone; 1: 0, 4, ...
    a = _run(lib, p, starts, gains, 12, base)
    b = _run(lib, p, starts, gains, 12, base, not_running=off)
    for k in range(14):
        assert np.array_equal(a[k][~off], b[k][~off]), (case, k, int(np.sum(a[k][~off] != b[k][~off])))
    assert (b[5][off] == 7.0).all() and a[6].max() > 100


@pytest.mark.skipif(platform.machine() != "x86_64" or shutil.which("nm") is None, reason="x86-64 and nm")
def test_the_portable_build_calls_no_library_fma_where_the_machine_has_no_multiply_add(tmp_path):
    """The path length is an explicit multiply-add (VFMA) where the machine has one; on one without (x86-64-v2) the
    portable build keeps the product and the sum of the loop of pgr 0.2, not a call to libm's fma a robot-step (a
    rounding 0.2 never had)."""
    src = K.__file__.replace("kernel.py", "batch.c")
    flags = [f for f in K._FLAGS if not f.startswith("-march")] + ["-march=x86-64-v2", "-DPGR_NO_EXPLICIT"]
    obj = tmp_path / "v2.o"
    subprocess.run([CC, *flags, "-c", src, "-o", str(obj)], check=True, capture_output=True)
    undefined = subprocess.run(["nm", "-u", str(obj)], check=True, capture_output=True, text=True).stdout.split()
    assert "fma" not in undefined and "sin" in undefined  # scalar libm calls are listed: the check can see them


def test_the_bare_step_is_the_same_on_a_count_that_is_not_whole_vectors(builds):
    p = kernel_params(CAR, G, 0.01, 10**9, Termination())
    s = _starts(5, 13, 5.0)
    out = {}
    for name, lib in builds.items():
        x, y, th = (np.ascontiguousarray(s[:, k]) for k in range(3))
        lib.pgr_bare_steps(len(s), ctypes.byref(p), 300, 1, x, y, th, G.lambda1, G.lambda2)
        out[name] = np.column_stack([x, y, th])
    assert np.all(np.isfinite(out["default"])) and not np.allclose(out["default"], s)
    np.testing.assert_allclose(out["default"], out["portable"], rtol=1e-7, atol=1e-9)


#: the engine's state rows that the kernel takes, in its arguments' order
KERNEL_ROWS = tuple(_Lanes.ARRAYS.index(k) for k in _Lanes.KERNEL)
ID_ROW = _Lanes.ARRAYS.index("id")


def _reserve_state():
    """Two vectors of lanes (16 robots, young) and a reserve of 4 columns, laid out as the engine's state."""
    s = _starts(8, 20, 3.0)
    a = lane_rows(len(_Lanes.ARRAYS), 20)
    a[:] = 0.0
    a[:3] = s.T
    a[3], a[4] = G.lambda1, G.lambda2
    a[ID_ROW] = np.arange(20.0)  # the robot's id: a row the kernel does not read, moved with the robot
    a[6, :16] = np.arange(16.0)  # young clocks
    a[5, 3], a[6, 3] = 1.0, 40.0  # lane 3: converged (its robot leaves the lane)
    a[5, 10], a[6, 10] = 5.0, 30.0  # lane 10: in a manoeuvre (the driver plays it outside the kernel)
    a[6, 16] = 90.0  # a robot restarted after a stop, 10 samples before its time-out
    a[5, 18] = 6.0  # no robot
    return a


@pytest.mark.parametrize("name", ["default", "portable"])
def test_a_lane_takes_a_ready_robot_of_the_reserve_with_its_own_clock(builds, name):
    """A lane whose robot no longer runs takes the reserve's next ready robot: every row of the two columns is
    swapped (the robot that left keeps its numbers, the id goes with each robot), and a robot that comes in 10
    samples before its time-out times out there, in a block of young robots, to the same bits as a run of it
    alone."""
    lib = builds[name]
    p = kernel_params(CAR, G, 0.01, 100, Termination())
    a = _reserve_state()
    before = a.copy()
    ready = np.array([17, 19, 16], dtype=np.int64)  # taken from the end: 16 first
    nready = np.array([3], dtype=np.int64)
    rows = [a[k].ctypes.data for k in KERNEL_ROWS]
    lib.pgr_batch_chunk_refill_at(16, ctypes.addressof(p), 32, 1, *rows, None, a.ctypes.data, a.strides[0] // 8,
                                  len(a), ready.ctypes.data, nready.ctypes.data)  # fmt: skip
    # segment 1 (samples 0-15): lanes 3 and 10 take robots 16 and 19; robot 16 times out at sample 10; segment 2:
    # lane 3 takes robot 17 (PGR_SEGMENT = 16)
    assert nready[0] == 0
    assert a[ID_ROW, 3] == 17.0 and a[ID_ROW, 10] == 19.0  # the ids moved with the robots
    assert np.array_equal(a[:, 16], before[:, 3]) and np.array_equal(a[:, 19], before[:, 10])  # waiting, untouched
    assert np.array_equal(a[:, 18], before[:, 18])
    assert a[ID_ROW, 17] == 16.0 and a[5, 17] == 3.0 and a[6, 17] == 100.0  # timed out at its own clock
    assert a[5, 3] == 0.0 and a[6, 3] == 16.0  # robot 17 ran the second segment
    others = [i for i in range(16) if i not in (3, 10)]
    assert (a[5, :16] == 0.0).all() and np.array_equal(a[6, others], before[6, others] + 32.0)
    assert a[6, 10] == 32.0  # robot 19 from its clock 0
    # robot 16 alone (in every lane of a vector, no reserve) from the same state: the same numbers
    alone = [np.full(8, before[k, 16]) for k in KERNEL_ROWS]
    lib.pgr_batch_chunk(8, ctypes.byref(p), 32, 1, *alone, None)
    for j, k in enumerate(KERNEL_ROWS):
        assert alone[j][0] == a[k, 17], k


def test_the_running_robots_gather_in_the_first_lanes_when_the_reserve_has_none_ready(builds):
    """Explicit vectors: lanes left idle after the reserve's ready robots are taken (here it has none) are filled by
    the block's last running robots, every row of the two columns swapped, and the segment runs only the vectors
    that hold them. 25 running robots in 32 lanes (not a whole number of vectors), three segments: the running
    robots sit in the first lanes, the idle ones keep their numbers, and every robot ends with the same events and
    counts as in the portable build (which runs every lane and moves no robot) and the same numbers as in a block of
    its own."""
    p = kernel_params(CAR, G, 0.01, 1000, Termination())
    n, idle = 32, [1, 4, 6, 9, 13, 20, 27]
    s = _starts(9, n, 3.0)
    a = lane_rows(len(_Lanes.ARRAYS), n)
    a[:] = 0.0
    a[:3] = s.T
    a[3], a[4] = G.lambda1, G.lambda2
    a[ID_ROW] = np.arange(float(n))
    a[6] = np.arange(float(n))  # clocks
    a[5, idle] = [1.0, 5.0, 6.0, 1.0, 3.0, 6.0, 1.0]  # converged, in a manoeuvre, no robot, timed out
    before = a.copy()
    running = [i for i in range(n) if i not in idle]
    out = {}
    for name in ("default", "portable"):
        lib, b = builds[name], before.copy()
        ready, nready = np.zeros(1, dtype=np.int64), np.zeros(1, dtype=np.int64)
        rows = [b[k].ctypes.data for k in KERNEL_ROWS]
        lib.pgr_batch_chunk_refill_at(n, ctypes.addressof(p), 48, 1, *rows, None, b.ctypes.data, b.strides[0] // 8,
                                      len(b), ready.ctypes.data, nready.ctypes.data)  # fmt: skip
        out[name] = b[:, np.argsort(b[ID_ROW])]  # the columns in the robots' order
        if lib.pgr_kernel_lanes() > 1:
            assert sorted(b[ID_ROW, : len(running)]) == running  # the running robots in the first lanes
        else:
            assert np.array_equal(b[ID_ROW], before[ID_ROW])
        for rid in range(n):
            col = out[name][:, rid]
            if rid in idle:
                assert np.array_equal(col, before[:, rid]), rid  # waiting, untouched
                continue
            alone = [np.full(8, before[k, rid]) for k in KERNEL_ROWS]  # in every lane of a vector, no reserve
            lib.pgr_batch_chunk(8, ctypes.byref(p), 48, 1, *alone, None)
            for j, k in enumerate(KERNEL_ROWS):
                assert alone[j][0] == col[k], (name, rid, k)
            assert col[6] == before[6, rid] + 48.0
    for k in EVENTS:
        assert np.array_equal(out["default"][k], out["portable"][k]), k
    for k in ROUNDED:
        np.testing.assert_allclose(out["default"][k], out["portable"][k], rtol=1e-7, atol=1e-9, err_msg=f"array {k}")


def _run_with_reserve(lib, p, starts, gains, base, lanes):
    """Every robot to its end (status 2, a stop, counts as one here), the first ``lanes`` in the kernel's lanes and
    the rest in the reserve, taken as lanes free up (lanes None: every robot in a lane of its own from the start,
    and no reserve, so no robot ever moves); the rows in the robots' order."""
    n = len(starts)
    fixed = lanes is None
    lanes = n if fixed else lanes
    a = lane_rows(15, n)
    a[:] = 0.0
    a[:3] = starts.T
    a[3], a[4] = gains
    if base is not None:
        a[13] = base
    a[14] = np.arange(n)  # the robot's id
    nready = np.zeros(1, dtype=np.int64)
    for _ in range(400):
        ready = np.flatnonzero(a[5, lanes:] == 0.0)[::-1] + lanes
        if not (a[5, :lanes] == 0.0).any() and len(ready) == 0:
            break
        ready = np.ascontiguousarray(ready, dtype=np.int64)
        nready[0] = len(ready)
        rows = [a[k].ctypes.data for k in range(14)]
        if fixed:
            lib.pgr_batch_chunk(n, ctypes.byref(p), 64, 1, *[a[k] for k in range(14)], None)
            continue
        lib.pgr_batch_chunk_refill_at(lanes, ctypes.addressof(p), 64, 1, *rows, None, a.ctypes.data, a.strides[0] // 8,
                                      15, ready.ctypes.data, nready.ctypes.data)  # fmt: skip
    return a[:14, np.argsort(a[14])]


@pytest.mark.parametrize("case", sorted(CASES))
def test_a_robot_s_bits_do_not_depend_on_the_lanes_and_the_reserve(builds, case):
    """A robot that waits in the reserve and comes into a lane mid-chunk, beside other vectors (3 or 5 of them: one
    runs alone), ends with the same numbers to the bit as when it runs from the start in lanes of its own."""
    model, term, sw, _ = CASES[case]
    p = kernel_params(model, G, 0.01, 700, term, sw)  # a time-out: every robot ends
    starts = _starts(11, 8 * 37 + 3, 2.0)
    rng = np.random.default_rng(6)
    gains = (rng.uniform(0.5, 2.0, len(starts)), rng.uniform(0.05, 0.2, len(starts)))
    base = rng.integers(0, 2, len(starts)).astype(float) if sw is not None else None
    lib = builds["default"]
    a = _run_with_reserve(lib, p, starts, gains, base, None)  # no reserve; 3 robots in run_tail's vector
    assert (a[5] != 0.0).all() and (a[5] == 1.0).sum() > 10
    for lanes in (8 * 3, 8 * 5):
        b = _run_with_reserve(lib, p, starts, gains, base, lanes)
        for k in range(14):
            assert np.array_equal(a[k], b[k]), (case, lanes, k, int(np.sum(a[k] != b[k])))
