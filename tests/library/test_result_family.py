"""The result family (pgr.library.results): every result type has success, message, outcome, to_dict() and a
plot() that hands off to the plotting layer, whose plotters the entry points ``pgr.plotters`` name."""

from __future__ import annotations

import importlib
import json
import pkgutil
import subprocess
import sys

import numpy as np
import pytest

import pgr
from pgr.library.results import PLOTTERS, Result, _plotters
from pgr.library.simulation.goals import GoalResult
from support import CAR

#: a goal's record is drawn with the closed-loop run it belongs to
NOT_DRAWN = {GoalResult}


def _all_results() -> set[type]:
    for tier in ("pgr.library", "pgr.studies"):
        pkg = importlib.import_module(tier)
        for m in pkgutil.walk_packages(pkg.__path__, tier + "."):
            importlib.import_module(m.name)
    found, todo = set(), [Result]
    while todo:
        for sub in todo.pop().__subclasses__():
            found.add(sub)
            todo.append(sub)
    return found


def test_every_result_has_a_plotter_in_the_plotting_layer():
    plotters = _plotters()
    assert plotters, f"no entry points {PLOTTERS}: pip install -e ."
    assert all(ep.value.startswith("pgr.app.plotting.") for ep in plotters.values())
    missing = [
        cls.__name__
        for cls in _all_results() - NOT_DRAWN
        if not any(c.__name__ in plotters for c in cls.__mro__ if c is not Result)
    ]
    assert not missing, f"results without a plotter: {missing} (pyproject.toml, [project.entry-points.'{PLOTTERS}'])"
    assert all(callable(ep.load()) for ep in plotters.values())


def test_a_result_is_json_ready_and_says_whether_it_succeeded():
    car = CAR
    spec = pgr.RunSpec(car, pgr.PGROriginGains(2, 0.5, 0.1, 0.1), 30.0, 0.01)
    r = pgr.simulate(spec, (-1.0, 1.0, 0.2))
    d = r.to_dict()
    json.dumps(d, allow_nan=False)
    assert d["success"] is r.success and d["outcome"] == str(r.outcome) and d["message"] == r.message
    assert "t" not in d and len(r.to_dict(arrays=True)["t"]) == len(r.t)
    assert set(r.arrays()) >= {"t", "x", "y", "theta", "u1", "u2"}
    b = pgr.simulate_batch(spec, np.array([[-1.0, 1.0, 0.2], [0.0, 0.0, 0.0]]), engine="numpy")
    assert b.success.tolist() == [r.success, True] and "2 starts" in b.message
    json.dumps(b.to_dict(arrays=True), allow_nan=False)


def test_plot_imports_matplotlib_only_when_called():
    code = (
        "import sys, math, pgr\n"
        "spec = pgr.RunSpec(pgr.Car(0.256, math.pi / 6), pgr.PGROriginGains(2, 0.5, 0.1, 0.1), 5.0, 0.01)\n"
        "r = pgr.simulate(spec, (-1.0, 1.0, 0.2))\n"
        "assert 'matplotlib' not in sys.modules\n"
        "import matplotlib; matplotlib.use('Agg')\n"
        "fig = r.plot(title='a run')\n"
        "print(type(fig).__name__, len(fig.axes))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split()[0] == "Figure" and int(out.split()[1]) == 3


def test_a_result_without_a_plotter_says_so_in_one_line():
    class Orphan(Result):
        @property
        def success(self) -> bool:
            return True

    with pytest.raises(pgr.PgrError, match="no plotter for a Orphan"):
        Orphan().plot()
