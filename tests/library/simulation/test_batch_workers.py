"""The batch engine's workers: a robot's result does not depend on the worker, the lanes it ran in or
the robots that came and went beside it (lanes refilled from the queue, compacted once it is empty),
and a small batch runs on one thread."""

import numpy as np
import pytest

from pgr import PGROriginGains, Unicycle
from pgr.library.hybrid.switching import SwitchingConfig
from pgr.library.simulation.batch import MIN_STARTS_PER_THREAD, simulate_batch
from pgr.library.simulation.settings import RunSpec
from support import CAR, random_starts

G = PGROriginGains(2, 0.5, 0.1, 0.1)


def _starts(n, seed):
    return random_starts(n, seed, 3.0)


@pytest.mark.parametrize("strategy, engine", [("lambda2", "auto"), ("complete", "auto"), ("lambda2", "numpy")])
def test_two_workers_with_refilled_lanes_give_the_one_thread_result(strategy, engine):
    n = 2 * MIN_STARTS_PER_THREAD + 37 if engine != "numpy" else 2 * MIN_STARTS_PER_THREAD
    S = _starts(n, 11)
    spec = RunSpec(CAR, G, 12.0 if engine != "numpy" else 4.0, 0.01, switching=SwitchingConfig(strategy, 0.02))
    one = simulate_batch(spec, S, threads=1, engine=engine)
    prof: dict = {}
    two = simulate_batch(spec, S, threads=2, lanes=96, profile=prof, engine=engine)  # many refills
    assert len(prof["workers"]) == 2 and prof["lanes"] == 96
    assert all(w["cpu_seconds"] >= 0 and w["seconds"] > 0 for w in prof["workers"])
    # robots end at different samples, or take different manoeuvres
    assert len(set(one.outcome.tolist())) >= 2 or len(set(one.manoeuvres.tolist())) >= 2
    for k in ("outcome", "stops", "switches", "crossings", "reversals", "manoeuvres"):
        assert np.array_equal(getattr(one, k), getattr(two, k)), k
    assert one.steps == two.steps and np.array_equal(one.time, two.time)
    assert np.abs(one.final_pose - two.final_pose).max() < 1e-9
    assert np.abs(one.path_length - two.path_length).max() < 1e-9
    assert np.array_equal(np.isnan(one.first_stop), np.isnan(two.first_stop))


def test_a_small_batch_runs_on_one_thread():
    prof: dict = {}
    b = simulate_batch(RunSpec(CAR, G, duration=5.0, control_period=0.01), _starts(5, 2), threads=2, profile=prof)
    assert len(prof["workers"]) == 1 and len(b.outcome) == 5
    empty = simulate_batch(RunSpec(CAR, G, duration=5.0, control_period=0.01), np.zeros((0, 3)), threads=2)
    assert len(empty.outcome) == 0 and empty.steps == 0


@pytest.mark.parametrize("strategy, model", [("lambda2", "car"), ("complete", "car"), ("lambda2", "two-wheeled")])
def test_the_reserve_changes_no_result(monkeypatch, strategy, model):
    """Robots that take a lane inside the kernel (from the worker's reserve: new starts, robots restarted after a
    stop, robots back from a manoeuvre) give, to the bit, the results of a run without a reserve."""
    import pgr.library.simulation.batch as E

    if not E.kernel_available():
        pytest.skip("needs the C kernel")
    S = _starts(900, 5)
    kw = dict(engine="c", threads=1, lanes=64, chunk=96)
    robot, gains = (CAR, G) if model == "car" else (Unicycle(), PGROriginGains(2, 1.0, 1.0, 0.5))
    spec = RunSpec(robot, gains, 8.0, 0.01, switching=SwitchingConfig(strategy, 0.02))
    with_reserve = simulate_batch(spec, S, **kw)
    monkeypatch.setattr(E, "RESERVE", 0.0)
    without = simulate_batch(spec, S, **kw)
    # robots end at different clocks (many lanes refilled), or take different manoeuvres; the car stops
    assert len(set(without.outcome.tolist())) >= 2 or len(set(without.manoeuvres.tolist())) >= 2
    assert model != "car" or without.stops.sum() > 20
    for k in ("outcome", "stops", "switches", "crossings", "reversals", "manoeuvres", "time", "final_pose",
              "path_length", "peak_steer", "final_lambda1", "final_lambda2"):  # fmt: skip
        assert np.array_equal(getattr(with_reserve, k), getattr(without, k)), k
    assert with_reserve.steps == without.steps
    assert np.array_equal(with_reserve.first_stop, without.first_stop, equal_nan=True)


@pytest.mark.parametrize(
    "key, value, why",
    [("chunk", 0, "allowed: 1 <= chunk"), ("chunk", 2.5, "expected an integer"), ("lanes", 0, "allowed: 1 <= lanes")],
)
def test_a_bad_chunk_or_lane_count_is_a_clear_error(key, value, why):
    """chunk = 0 ran forever before; now a bad value names the key and what is allowed."""
    from pgr.library.errors import PgrError

    with pytest.raises(PgrError, match=rf"{key} = {value}: .*{why}"):
        simulate_batch(RunSpec(CAR, G, 1.0, 0.01), _starts(3, 1), **{key: value})


@pytest.mark.parametrize("strategy", ["lambda2", "complete"])
def test_a_worker_whose_kernel_runs_on_every_thread_gives_the_one_thread_result(monkeypatch, strategy):
    """The last worker still driving robots, once every start is handed out, runs its kernel (and the manoeuvres)
    on every thread of the batch: its blocks of lanes shared out by OpenMP, the reserve taken by both threads at
    once. Forced here from the first chunk on (for both workers), on enough robots for several blocks a worker:
    every result is the one-thread result."""
    import pgr.library.simulation.batch as E

    S = _starts(3 * 4096 + 5, 13)
    spec = RunSpec(CAR, G, 8.0, 0.01, switching=SwitchingConfig(strategy, 0.02))
    one = simulate_batch(spec, S, threads=1)
    monkeypatch.setattr(E._Run, "alone", lambda self: self.threads > 1)
    prof: dict = {}
    two = simulate_batch(spec, S, threads=2, profile=prof)
    assert len(prof["workers"]) == 2
    assert one.stops.sum() > 0 and (len(set(one.outcome.tolist())) >= 2 or one.manoeuvres.sum() > 0)
    for k in ("outcome", "stops", "switches", "crossings", "reversals", "manoeuvres", "time"):
        assert np.array_equal(getattr(one, k), getattr(two, k)), k
    for k in ("final_pose", "path_length", "peak_steer", "final_lambda1", "final_lambda2"):
        assert np.array_equal(getattr(one, k), getattr(two, k)), k
    assert np.array_equal(np.isnan(one.first_stop), np.isnan(two.first_stop))


def test_only_the_last_worker_with_every_start_handed_out_is_alone():
    from dataclasses import MISSING, fields

    from pgr.library.simulation.batch import _Queue, _Run

    def run(workers, running, left):
        q = _Queue(10, 2)
        q.next = 10 - left
        required = {f.name: None for f in fields(_Run) if f.default is MISSING and f.default_factory is MISSING}
        return _Run(**{**required, "queue": q}, threads=2, workers=workers, running=running)

    assert run(2, 1, 0).alone()
    assert not run(2, 2, 0).alone()  # the other worker still drives robots
    assert not run(2, 1, 3).alone()  # starts left to hand out
    assert not run(1, 1, 0).alone()  # a batch that started one worker (too few starts for two) keeps to one thread
