"""The laws by name (pgr.library.laws.registry): one signature, and every law through the same rules.

PGR-O runs through the laws' batch (pgr.library.simulation.law_batch) and through its own batch engine
(pgr.library.simulation.batch, NumPy) from the same starts: the same outcomes, times and final poses, so the
rules the classical laws run through are the ones PGR-O runs through.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pgr.library.errors import PgrError
from pgr.library.hybrid.rules import Termination
from pgr.library.laws.pgr_origin import CHAPTER6_GAINS, PGROriginGains
from pgr.library.laws.registry import LAWS, law
from pgr.library.models import CHAPTER6_CAR, Unicycle
from pgr.library.simulation.batch import simulate_batch
from pgr.library.simulation.law_batch import simulate_law_batch
from pgr.library.simulation.settings import RunSpec


def test_the_registry_names_the_four_laws_and_suggests_the_nearest():
    assert list(LAWS) == ["pgr-origin", "polar", "graceful", "pursuit"]
    with pytest.raises(PgrError, match="did you mean 'polar'"):
        law("polr")
    for lw in LAWS.values():
        assert lw.check_params(None).__class__ is lw.params
        with pytest.raises(PgrError, match=lw.params.__name__):
            lw.check_params(object())


@pytest.mark.parametrize("name", list(LAWS))
def test_one_signature_on_floats_and_arrays(name):
    lw, model = law(name), CHAPTER6_CAR
    params = lw.check_params(None)
    poses = np.array([[-1.0, 0.5, 0.3], [2.0, -1.0, 2.5], [0.0, 1.0, 0.0]])
    memory = lw.start(model, params, poses)
    step = lw.step(model, params, poses[:, 0], poses[:, 1], poses[:, 2], np.zeros(3), memory)
    assert all(np.all(np.isfinite(np.broadcast_to(v, 3))) for v in (step.u1, step.u2, step.rho))
    if lw.restart is None:  # a memoryless law: one robot as a float gives its row of the array
        one = lw.step(model, params, -1.0, 0.5, 0.3, 0.0, None)
        assert (one.u1, one.u2) == (step.u1[0], step.u2[0])


@pytest.mark.parametrize(
    "model, gains",
    [(CHAPTER6_CAR, CHAPTER6_GAINS), (Unicycle(), PGROriginGains(2, 4, 2, 1))],
    ids=["car", "unicycle"],
)
def test_pgr_origin_through_the_laws_batch_is_the_batch_engine(model, gains):
    rng = np.random.default_rng(3)
    starts = rng.uniform([-3, -3, -math.pi], [3, 3, math.pi], (40, 3))
    term = Termination()
    a = simulate_law_batch("pgr-origin", model, starts, duration=40.0, control_period=0.01, termination=term,
                           params=gains)  # fmt: skip
    b = simulate_batch(RunSpec(model, gains, 40.0, 0.01, term), starts, engine="numpy")
    assert len(set(a.outcome_names())) > 1, a.message  # some converge, the others stop or time out
    assert np.array_equal(a.outcome, b.outcome)
    assert np.array_equal(a.time, b.time)
    np.testing.assert_allclose(a.final_pose, b.final_pose, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.path_length, b.path_length, rtol=1e-12)
    assert np.array_equal(a.reversals, b.reversals)
