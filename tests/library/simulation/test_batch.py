"""The batch engine against the single-run simulator: one semantics.

Stated tolerance: the same outcome, the same number of gain switches and a final position within
1e-9 m of :func:`pgr.simulate`, for every start (measured: within 3e-15 m).
"""

import math

import numpy as np
import pytest

from pgr import Car, PGROriginGains, Unicycle, simulate
from pgr.library.errors import PgrError
from pgr.library.hybrid.switching import SwitchingConfig
from pgr.library.simulation.batch import OUTCOME_CODES, kernel_available, simulate_batch
from pgr.library.simulation.kernel import load_kernel
from pgr.library.simulation.settings import RunSpec
from pgr.studies.atlas import Grid, check_memory, load_atlas, run_atlas, save_atlas
from support import CAR, random_starts

G = PGROriginGains(2, 0.5, 0.1, 0.1)
TOL = 1e-9


def _starts(n, seed, span=5.0):
    return random_starts(n, seed, span)


def _compare(model, gains, starts, sw, duration, engine="auto"):
    b = simulate_batch(
        RunSpec(model, gains, duration=duration, control_period=0.01, switching=sw), starts, engine=engine
    )
    names = b.outcome_names()
    for i, s in enumerate(starts):
        r = simulate(
            RunSpec(
                model, gains, duration=duration, control_period=0.01, switching=sw if sw.strategy != "none" else None
            ),
            s,
        )
        assert r.outcome == names[i], (i, s, r.outcome, names[i])
        assert r.event_counts.get("gain_switch", 0) == b.switches[i]
        assert r.event_counts.get("y_axis_crossing", 0) == b.crossings[i]
        assert math.hypot(r.final_pose[0] - b.final_pose[i, 0], r.final_pose[1] - b.final_pose[i, 1]) < TOL
        assert abs(r.time - b.time[i]) < 1e-9
    return b


# a few thousand varied starts in all: 4 x 600 (car, no switching / lambda2 / extended) + 300 (lambda1)
# + 400 unicycle or unsaturated car
@pytest.mark.slow
@pytest.mark.parametrize(
    "seed, strategy, n",
    [(1, "none", 600), (2, "lambda2", 600), (3, "lambda2", 600), (4, "extended", 600), (9, "lambda1", 300)],
)
def test_engine_matches_single_run_car(seed, strategy, n):
    b = _compare(CAR, G, _starts(n, seed), SwitchingConfig(strategy, 0.02), 60.0)
    assert len(set(b.outcome.tolist())) >= 2  # the sample is varied: several outcomes


@pytest.mark.slow
def test_engine_matches_single_run_unicycle_and_unsaturated_car():
    _compare(Unicycle(), PGROriginGains(2, 4, 2, 1), _starts(200, 5, 2.0), SwitchingConfig(), 20.0)
    _compare(Car(0.256), G, _starts(200, 6), SwitchingConfig("lambda2", 0.02), 30.0)


def test_numpy_engine_equals_c_engine():
    if not kernel_available()[0]:
        pytest.skip("no C compiler here: only the NumPy engine")
    S = _starts(800, 7)
    sw = SwitchingConfig("lambda2", 0.02)
    a = simulate_batch(RunSpec(CAR, G, duration=60, control_period=0.01, switching=sw), S, engine="c")
    b = simulate_batch(RunSpec(CAR, G, duration=60, control_period=0.01, switching=sw), S, engine="numpy")
    assert a.engine == "c" and b.engine == "numpy"
    assert np.array_equal(a.outcome, b.outcome) and np.array_equal(a.switches, b.switches)
    assert np.abs(a.final_pose - b.final_pose).max() < 1e-9


def test_the_kernel_s_plain_step_misses_no_rule_at_its_edges():
    """The C kernel decides before the arc that a pair of vectors takes the plain step (batch.c: pgr_maybe), bounding
    the crossing of x = 0 by |x| <= |u1| h (1 + 1e-6) + 1e-150 and taking the goal's tolerance with a margin. Starts
    on and next to the y-axis (x = 0, 1e-300, 1e-160, 1e-12 m, and about one step's travel), and next to the circle of
    the position tolerance, meet the rules there: the C engine counts every crossing, reversal, stop and switch of the
    NumPy engine (the same rules evaluated every sample) and ends every robot at the same sample. A bound too small
    (0.9 |u1| h) fails here; the margins themselves rest on the argument in batch.c. Starts exactly on the circle
    (|(x, y)| = 0.01 m) too with explicit vectors, whose |(x, y)|^2 rounds as the rules round it (batch.c:
    pgr_norm2; the portable build's vectorised loop may fuse a product into the sum, and converge such a start a
    sample earlier)."""
    if not kernel_available()[0]:
        pytest.skip("no C compiler here: only the NumPy engine")
    tol = 0.01  # Termination's position tolerance
    xs = [0.0, 1e-300, 1e-160, 1e-12, 1e-4, 0.002, 0.005, 0.0075]
    axis = [
        (sx * x, y, th) for x in xs for sx in (1, -1) for y in (-2.0, -0.3, 0.4, 1.5) for th in (-2.5, -0.2, 1.0, 3.1)
    ]
    radii = [tol * (1 - 1e-12), tol * (1 + 1e-12), tol * 1.001] + (
        [tol] if load_kernel().pgr_kernel_lanes() > 1 else []
    )
    ring = [
        (r * math.cos(a), r * math.sin(a), th)
        for r in radii
        for a in np.linspace(-3.0, 3.0, 13)
        for th in (-0.01, 0.0, 0.02, 1.5)
    ]
    S = np.array(axis + ring)
    sw = SwitchingConfig("lambda2", 0.02)
    a = simulate_batch(RunSpec(CAR, G, duration=20, control_period=0.01, switching=sw), S, engine="c")
    b = simulate_batch(RunSpec(CAR, G, duration=20, control_period=0.01, switching=sw), S, engine="numpy")
    for k in ("outcome", "crossings", "reversals", "stops", "switches", "time"):
        assert np.array_equal(getattr(a, k), getattr(b, k)), (k, np.flatnonzero(getattr(a, k) != getattr(b, k))[:5])
    assert np.abs(a.final_pose - b.final_pose).max() < 1e-9
    assert a.crossings.sum() > 100 and len(set(a.outcome.tolist())) >= 2  # the starts do meet the rules


def test_result_fields_and_fractions():
    b = simulate_batch(RunSpec(CAR, G, duration=30, control_period=0.01), _starts(100, 8))
    assert set(np.unique(b.outcome)) <= set(OUTCOME_CODES)
    assert math.isclose(sum(b.fraction(k) for k in ("converged", "stopped", "timeout")), 1.0)
    assert b.final_pose.shape == (100, 3) and b.steps == int(round(b.time.sum() / 0.01))


@pytest.mark.parametrize(
    "starts, kw, match",
    [
        (np.zeros((3, 2)), {}, "shape"),
        (np.full((2, 3), np.nan), {}, "finite"),
        (np.zeros((2, 3)), {"engine": "gpu"}, "engine"),
        (np.zeros((2, 3)), {"control_period": 0.0}, "control_period"),
    ],
)
def test_bad_batch_input(starts, kw, match):
    with pytest.raises(PgrError, match=match):
        spec = RunSpec(CAR, G, 1.0, kw.pop("control_period", 0.01))
        simulate_batch(spec, starts, **kw)


@pytest.mark.parametrize(
    "axes, match",
    [
        (((0, 1, 0), (0, 1, 2), (0, 1, 2)), "count"),
        (((1, 0, 3), (0, 1, 2), (0, 1, 2)), "inverted"),
        (((1, 1, 3), (0, 1, 2), (0, 1, 2)), "zero resolution"),
    ],
)
def test_bad_grids(axes, match):
    with pytest.raises(PgrError, match=match):
        Grid(*axes)


def test_a_grid_too_large_for_memory_is_refused_with_its_size():
    with pytest.raises(PgrError, match=r"GiB"):
        check_memory(10**13)


def test_atlas_roundtrip_and_chunking(tmp_path):
    grid = Grid((-3, 3, 7), (-3, 3, 6), (-3, 3, 5))
    a = run_atlas(
        RunSpec(CAR, G, duration=30, control_period=0.01, switching=SwitchingConfig("lambda2", 0.02)),
        grid,
        chunk_starts=37,
    )
    b = run_atlas(RunSpec(CAR, G, duration=30, control_period=0.01, switching=SwitchingConfig("lambda2", 0.02)), grid)
    assert a.outcome.shape == (7, 6, 5) and np.array_equal(a.outcome, b.outcome)
    assert np.allclose(a.final_pose, b.final_pose)
    a.params = {"k": 1}
    save_atlas(tmp_path / "a.npz", a)
    d = load_atlas(tmp_path / "a.npz")
    assert np.array_equal(d["outcome"], a.outcome) and d["params"] == {"k": 1} and len(d["theta"]) == 5
    assert d["outcome_codes"][1] == "converged"
    # the grid is laid out x, y, theta: a start's result is where its axes say
    xs, ys, ts = grid.axes()
    r = simulate(
        RunSpec(CAR, G, duration=30, control_period=0.01, switching=SwitchingConfig("lambda2", 0.02)),
        (xs[2], ys[4], ts[1]),
    )
    assert OUTCOME_CODES[int(a.outcome[2, 4, 1])] == r.outcome


def test_atlas_on_a_local_dask_cluster_equals_the_local_run():
    distributed = pytest.importorskip("distributed")
    from pgr.studies.cluster import DaskExecutor

    grid = Grid((-3, 3, 6), (-3, 3, 6), (-3, 3, 4))
    local = run_atlas(
        RunSpec(CAR, G, duration=20, control_period=0.01, switching=SwitchingConfig("lambda2", 0.02)), grid
    )
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as lc:
        ex = DaskExecutor(lc.scheduler_address)
        try:
            remote = run_atlas(
                RunSpec(CAR, G, duration=20, control_period=0.01, switching=SwitchingConfig("lambda2", 0.02)),
                grid,
                chunk_starts=40,
                executor=ex,
            )
        finally:
            ex.close()
    assert np.array_equal(local.outcome, remote.outcome)
    assert np.array_equal(local.final_pose, remote.final_pose)


def test_unreachable_scheduler_is_a_clear_error_after_a_bounded_wait():
    pytest.importorskip("distributed")
    import time

    from pgr.studies.cluster import DaskExecutor

    t0 = time.perf_counter()
    with pytest.raises(PgrError, match="cannot reach the Dask scheduler"):
        DaskExecutor("tcp://127.0.0.1:9", timeout=2.0)
    assert time.perf_counter() - t0 < 30


def test_without_a_compiler_the_numpy_engine_runs(tmp_path):
    """No C compiler (CC=/bin/false, empty cache): engine 'auto' falls back to NumPy with the reason."""
    import os
    import subprocess
    import sys

    code = (
        "import math, numpy as np\n"
        "from pgr import Car, PGROriginGains, RunSpec\n"
        "from pgr.library.simulation.batch import kernel_available, simulate_batch\n"
        "ok, why = kernel_available()\n"
        "spec = RunSpec(Car(0.256, math.pi / 6), PGROriginGains(2, 0.5, 0.1, 0.1), duration=20, control_period=0.01)\n"
        "b = simulate_batch(spec, np.array([[-4.0, 3.0, 2.6]]))\n"
        "print(ok, b.engine, b.outcome_names()[0])\n"
        "print(why)\n"
    )
    env = dict(os.environ, CC="/bin/false", PGR_CACHE_DIR=str(tmp_path))
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    first = r.stdout.splitlines()[0].split()
    assert first == ["False", "numpy", "stopped"], r.stdout + r.stderr
    assert "did not compile" in r.stdout


def test_switches_cannot_compound_into_a_runaway():
    """Three lambda2 switches of about 13 x each once took lambda2 from 0.1 to 1362 and the car to
    1e204 m in 20 s (NaN by 200 s). Each new gain is now also capped at max_gain_ratio x the first."""
    car = CAR
    g = PGROriginGains(2, 0.5, 0.1, 0.1)
    S = np.array([[-2.15432075, -0.42847853, -3.04387608], [4.02698238, 0.23251065, -2.13611621]])
    sw = SwitchingConfig("lambda2", 0.02)
    b = simulate_batch(RunSpec(car, g, duration=200.0, control_period=0.01, switching=sw), S)
    assert np.isfinite(b.final_pose).all() and (b.final_lambda2 <= 100 * g.lambda2 + 1e-12).all()
    for s, out in zip(S, b.outcome, strict=True):
        r = simulate(RunSpec(car, g, duration=200.0, control_period=0.01, switching=sw), tuple(s))
        assert np.isfinite(r.final_pose).all() and r.final_gains["lambda2"] <= 100 * g.lambda2 + 1e-12
        assert {"converged": 1, "stopped": 2, "timeout": 3}[r.outcome] == out


@pytest.mark.skipif(not kernel_available(), reason="needs the C kernel")
@pytest.mark.parametrize("threads", [1, 2])
def test_a_robot_gives_the_same_bits_in_any_lane(threads):
    """Copies of one start end bit for bit alike wherever they run: in a whole vector, in the robots past
    the last whole vector, alone, on either worker (before the kernel ran those in gcc's scalar remainder
    loop, with other sin and atan: 45 of 50 random starts differed in the last bits between lanes)."""
    sw = SwitchingConfig("lambda2", 0.02)
    for s in _starts(6, 11):
        alone = simulate_batch(RunSpec(CAR, G, duration=3.0, control_period=0.01, switching=sw), s[None, :], engine="c")
        many = simulate_batch(
            RunSpec(CAR, G, duration=3.0, control_period=0.01, switching=sw),
            np.tile(s, (2 * 1024 + 13, 1)),
            engine="c",
            threads=threads,
        )
        for name in ("final_pose", "path_length", "peak_steer", "time", "crossings", "switches"):
            a, m = getattr(alone, name), getattr(many, name)
            assert np.array_equal(m, np.broadcast_to(a, m.shape)), (name, s)
