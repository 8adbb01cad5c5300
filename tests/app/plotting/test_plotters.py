"""The plotters of the results of many starts draw a figure: a batch, a law's batch, a controller of a
comparison and an atlas (``result.plot()``)."""

from __future__ import annotations

import math

import matplotlib.pyplot as plt
import numpy as np
import pytest

import pgr
from pgr.library.simulation.law_batch import simulate_law_batch
from pgr.studies.atlas import Grid, run_atlas
from pgr.studies.compare import compare_controllers
from support import CAR

SPEC = pgr.RunSpec(CAR, pgr.PGROriginGains(2, 0.5, 0.1, 0.1), 20.0, 0.02, goal=(1.0, 0.5, 0.3))
STARTS = np.random.default_rng(2).uniform([-3, -3, -math.pi], [3, 3, math.pi], (40, 3))


@pytest.mark.parametrize(
    "make",
    [
        lambda: pgr.simulate_batch(SPEC, STARTS, engine="numpy"),
        lambda: simulate_law_batch("graceful", CAR, STARTS, duration=20.0, control_period=0.05),
        lambda: compare_controllers(SPEC.replace(goal=(0.0, 0.0, 0.0)), STARTS, controllers=("polar",))["polar"],
        lambda: run_atlas(SPEC, Grid((-2, 2, 4), (-2, 2, 4), (-1, 1, 2)), engine="numpy"),
    ],
    ids=["batch", "law-batch", "compare", "atlas"],
)
def test_many_starts_draw(make, tmp_path):
    r = make()
    fig = r.plot()
    assert r.message and fig.axes and fig.get_suptitle()
    fig.savefig(tmp_path / "f.png")
    assert (tmp_path / "f.png").stat().st_size > 10_000
    plt.close(fig)
