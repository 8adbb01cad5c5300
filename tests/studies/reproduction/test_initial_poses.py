import math

import pytest

from pgr import PGROriginGains
from pgr.app.config.scenario import builtin_scenario_path, load_scenario, run_scenario
from pgr.studies.reproduction.initial_poses import starts_reaching
from support import CAR

G = PGROriginGains(2, 0.5, 0.1, 0.1)


def test_backward_shooting_finds_starts_that_stop_at_the_target():
    target = (-1.6012, -0.0885, 1.69)  # condition 3, first singular point (simulation)
    cands = starts_reaching(target, CAR, G, perturbations=(0.02,), backward_time=10.0)
    stopped = [c for c in cands if c.outcome == "stopped"]
    assert stopped
    best = stopped[0]
    assert best.position_error < 0.005
    assert abs(best.start[2]) <= math.pi
    assert math.hypot(best.start[0] - target[0], best.start[1] - target[1]) >= 0.3


@pytest.mark.parametrize(
    "c, target",
    [(1, (-2.7674, -2.1692)), (2, (-0.7299, -0.3277)), (3, (-1.6012, -0.0885)), (4, (-0.4161, -1.6772))],
)
def test_shipped_condition_scenarios_reach_the_reported_first_stop(c, target):
    r = run_scenario(load_scenario(builtin_scenario_path(f"fig6-condition{c}")))
    first = r.events_of("singular_stop")[0]
    assert math.hypot(first.pose[0] - target[0], first.pose[1] - target[1]) < 0.01
    assert r.events_of("gain_switch")
