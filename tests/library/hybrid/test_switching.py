import math

import pytest

from pgr import PGROriginGains, Unicycle, simulate
from pgr.app.config.scenario import builtin_scenario_path, load_scenario, run_scenario
from pgr.library.errors import ParameterError
from pgr.library.hybrid.switching import SwitchingConfig, switch_gains
from pgr.library.simulation.settings import RunSpec
from support import CAR

G = PGROriginGains(2, 0.5, 0.1, 0.1)
P1 = (-3.8443, 2.3832, 1.0181)


@pytest.mark.parametrize("strategy", ["lambda2", "lambda1"])
@pytest.mark.parametrize("sign_before", [-1.0, 1.0])
def test_switched_gains_give_the_restart_speed(strategy, sign_before):
    """(5-3), (5-4): u1 at the stop pose with the new gains is u1', opposite in sign to u1 before."""
    d = switch_gains(P1, G, sign_before, SwitchingConfig(strategy, 0.03), CAR)
    if not d.ok:
        assert "not a positive gain" in d.reason
        return
    x, y, th = P1
    u1 = -(d.gains.lambda1 * x * math.cos(th) + d.gains.lambda2 * y * math.sin(th))
    assert u1 == pytest.approx(-sign_before * 0.03, abs=1e-12)
    assert d.restart_speed == pytest.approx(-sign_before * 0.03)
    changed = "lambda2" if strategy == "lambda2" else "lambda1"
    kept = "lambda1" if strategy == "lambda2" else "lambda2"
    assert getattr(d.gains, kept) == getattr(G, kept) and getattr(d.gains, changed) != getattr(G, changed)


def test_lambda2_on_s1_is_lambda2_minus_restart_over_y_sin():
    # on S1, (5-4) reduces to lambda2' = lambda2 - u1' / (y sin theta)
    x, y = -3.8345, 2.3999
    th = math.atan2(-G.lambda1 * x, G.lambda2 * y)
    d = switch_gains((x, y, th), G, -1.0, SwitchingConfig("lambda2", 0.03), CAR)
    assert d.gains.lambda2 == pytest.approx(G.lambda2 - 0.03 / (y * math.sin(th)))


def test_infeasible_switch_is_reported():
    d = switch_gains((-1.0, 0.0, 0.5), G, -1.0, SwitchingConfig("lambda2", 0.02), CAR)  # y sin = 0
    assert not d.ok and "lambda2'" in d.reason


def test_fig_5_5_with_switching_converges():
    sc = load_scenario(builtin_scenario_path("fig5-5-switching"))
    r = run_scenario(sc)
    assert r.outcome == "converged"
    kinds = [e.type for e in r.events]
    assert kinds[:2] == ["singular_stop", "gain_switch"]
    sw = r.events_of("gain_switch")[0]
    assert sw.data["u1_restart"] == pytest.approx(0.03)
    assert 0.06 < sw.data["lambda2"] < 0.1
    assert r.final_gains["lambda2"] == sw.data["lambda2"]


def test_max_switches_zero_means_stop():
    r = simulate(
        RunSpec(CAR, G, duration=60, control_period=0.01, switching=SwitchingConfig("lambda2", 0.03, max_switches=0)),
        (-4.0, 3.0, 5 * math.pi / 6),
    )
    assert r.outcome == "stopped" and "maximum" in r.message


def test_extended_raises_lambda1_where_lambda2_alone_stops_again():
    p = (-1.5753, -0.0812, 1.71)  # condition 3, experiment
    d2 = switch_gains(p, G, -1.0, SwitchingConfig("lambda2", 0.02), CAR)
    de = switch_gains(p, G, -1.0, SwitchingConfig("extended", 0.02), CAR)
    assert de.gains.lambda1 > G.lambda1 and "extended" in de.reason
    r2 = simulate(RunSpec(CAR, d2.gains, duration=200, control_period=0.01), p)
    re = simulate(RunSpec(CAR, de.gains, duration=200, control_period=0.01), p)
    assert r2.outcome == "stopped" and re.outcome == "converged"


def test_switching_on_a_unicycle_or_unsaturated_car_is_plain_lambda2():
    d = switch_gains(P1, G, -1.0, SwitchingConfig("extended", 0.03), Unicycle())
    assert d.ok and d.gains.lambda1 == G.lambda1


@pytest.mark.parametrize(
    "kw",
    [
        dict(strategy="lambda3"),
        dict(restart_speed=0.0),
        dict(restart_speed=-0.1),
        dict(max_switches=-1),
        dict(max_switches=1.5),
        dict(extended_max_factor=1.0),
    ],
)
def test_config_is_validated(kw):
    with pytest.raises(ParameterError):
        SwitchingConfig(**kw)
