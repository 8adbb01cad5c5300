import math

import pytest

from pgr.app.config.scenario import (
    builtin_scenario_path,
    builtin_scenarios,
    load_scenario,
    parse_scenario,
    schema_table,
)
from pgr.library.errors import ScenarioError

BASE = """
name = "t"
[robot]
model = "car"
wheelbase = 0.256
max_steer = 0.5236
[controller]
law = "pgr-origin"
n = 2
lambda = 0.1
lambda1 = 0.1
lambda2 = 0.1
[run]
start = [-0.7, 0.3, 3.141592653589793]
duration = 300.0
control_period = 0.01
"""


def write(tmp_path, text, name="s.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_issue_example_parses(tmp_path):
    sc = load_scenario(write(tmp_path, BASE))
    assert sc.model.wheelbase == 0.256 and sc.model.max_steer == 0.5236
    assert sc.gains.lambda_ == 0.1 and sc.start == (-0.7, 0.3, math.pi)
    assert sc.termination.stop_speed == 1e-3


def test_all_shipped_scenarios_load():
    names = builtin_scenarios()
    assert {"fig2-4", "fig5-5", "fig2-2-state1"} <= set(names)
    for n in names:
        load_scenario(builtin_scenario_path(n))


def test_integers_are_accepted_for_numbers(tmp_path):
    sc = load_scenario(write(tmp_path, BASE.replace("duration = 300.0", "duration = 300")))
    assert sc.duration == 300.0


def test_unicycle_without_wheelbase(tmp_path):
    text = BASE.replace('model = "car"\nwheelbase = 0.256\nmax_steer = 0.5236', 'model = "unicycle"')
    assert load_scenario(write(tmp_path, text)).model.kind == "unicycle"


def test_car_without_max_steer_has_no_saturation(tmp_path):
    sc = load_scenario(write(tmp_path, BASE.replace("max_steer = 0.5236\n", "")))
    assert sc.model.max_steer is None


def err(tmp_path, text) -> str:
    with pytest.raises(ScenarioError) as exc:
        load_scenario(write(tmp_path, text))
    msg = str(exc.value)
    assert "s.toml" in msg  # names the file
    assert "\n" not in msg
    return msg


@pytest.mark.parametrize(
    "old, new, expected",
    [
        ("lambda1 = 0.1", "lamda1 = 0.1", "unknown key 'lamda1' in [controller] (did you mean 'lambda1'?)"),
        ("[run]", "[runn]", "unknown key 'runn' (did you mean 'run'?)"),
        ('name = "t"', 'nmae = "t"', "did you mean 'name'?"),
        ("lambda = 0.1", "lambda = -0.1", "[controller] lambda = -0.1: out of range (allowed: 0 < lambda"),
        ("lambda1 = 0.1", "lambda1 = 0", "[controller] lambda1 = 0: out of range"),
        ("lambda2 = 0.1", "lambda2 = 0.0", "[controller] lambda2 = 0.0: out of range"),
        ("n = 2", "n = 1", "[controller] n = 1: out of range (allowed: 1 < n <= 100)"),
        ("n = 2", 'n = "two"', "[controller] n = 'two': wrong type (expected a number)"),
        (
            "wheelbase = 0.256",
            "wheelbase = 0",
            "[robot] wheelbase = 0: out of range (allowed: 0.001 <= wheelbase <= 1000)",
        ),
        (
            "max_steer = 0.5236",
            "max_steer = 1.6",
            "[robot] max_steer = 1.6: out of range (allowed: 0 < max_steer < pi/2)",
        ),
        ("max_steer = 0.5236", "max_steer = 0", "max_steer = 0: out of range"),
        ("start = [-0.7, 0.3, 3.141592653589793]", "start = [-0.7, nan, 0]", "[run] start"),
        ("start = [-0.7, 0.3, 3.141592653589793]", "start = [-0.7, inf, 0]", "must be finite"),
        ("start = [-0.7, 0.3, 3.141592653589793]", "start = [1, 2]", "expected [x, y, theta]"),
        ("control_period = 0.01", "control_period = 0", "[run] control_period = 0: out of range"),
        ("control_period = 0.01", "control_period = 400.0", "control_period <= duration"),
        ("duration = 300.0", "duration = -1.0", "[run] duration = -1.0: out of range"),
        ('model = "car"', 'model = "truck"', "[robot] model = 'truck': unknown value"),
        ('law = "pgr-origin"', 'law = "pgr-orgin"', "did you mean 'pgr-origin'?"),
        ("lambda = 0.1\n", "", "missing key [controller] lambda"),
        ("wheelbase = 0.256\n", "", "missing key [robot] wheelbase"),
        ("duration = 300.0", "duration = true", "wrong type"),
    ],
)
def test_bad_values_are_named_with_range(tmp_path, old, new, expected):
    assert old in BASE
    assert expected in err(tmp_path, BASE.replace(old, new, 1))


def test_car_keys_on_a_unicycle_are_rejected(tmp_path):
    msg = err(tmp_path, BASE.replace('model = "car"', 'model = "unicycle"'))
    assert 'wheelbase is only for model = "car"' in msg


def test_missing_table(tmp_path):
    i = BASE.index("[run]")
    assert "missing table [run]" in err(tmp_path, BASE[:i])


def test_not_toml_and_unreadable(tmp_path):
    assert "not valid TOML" in err(tmp_path, "this is = = not toml")
    with pytest.raises(ScenarioError, match="no such file"):
        load_scenario(tmp_path / "missing.toml")
    with pytest.raises(ScenarioError, match="is a directory"):
        load_scenario(tmp_path)
    p = tmp_path / "bin.toml"
    p.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(ScenarioError, match="not a text file"):
        load_scenario(p)


def test_switching_block_defaults_and_checks(tmp_path):
    sc = load_scenario(write(tmp_path, BASE + "[switching]\nstop_speed = 0.002\n"))
    assert sc.termination.stop_speed == 0.002 and sc.switching.strategy == "none"
    assert "stop_speed = -1" in err(tmp_path, BASE + "[switching]\nstop_speed = -1\n")
    sc = load_scenario(
        write(tmp_path, BASE + '[switching]\nstrategy = "extended"\nrestart_speed = 0.03\nmax_switches = 2\n')
    )
    assert (sc.switching.strategy, sc.switching.restart_speed, sc.switching.max_switches) == ("extended", 0.03, 2)


@pytest.mark.parametrize(
    "block, expected",
    [
        ("restart_speed = 0", "[switching] restart_speed = 0: out of range (allowed: 0 < restart_speed"),
        ("restart_speed = -0.02", "[switching] restart_speed = -0.02: out of range"),
        ('strategy = "lambda3"', "[switching] strategy = 'lambda3': unknown value (did you mean 'lambda2'?)"),
        ("max_switches = -1", "[switching] max_switches = -1: out of range (allowed: 0 <= max_switches"),
        ("max_switches = 1.5", "[switching] max_switches = 1.5: wrong type (expected an integer)"),
        ("restart_sped = 0.1", "unknown key 'restart_sped' in [switching] (did you mean 'restart_speed'?)"),
    ],
)
def test_bad_switching_blocks(tmp_path, block, expected):
    assert expected in err(tmp_path, BASE + "[switching]\n" + block + "\n")


def test_parse_from_dict_and_schema_table():
    import tomllib

    sc = parse_scenario(tomllib.loads(BASE))
    assert sc.name == "t"
    table = schema_table()
    for key in ("robot.model", "controller.lambda1", "run.control_period", "switching.stop_speed"):
        assert f"`{key}`" in table


def test_unknown_builtin_suggests():
    with pytest.raises(ScenarioError, match="did you mean 'fig2-4'"):
        builtin_scenario_path("fig2-44")


ARC = """
[robot]
model = "unicycle"
[controller]
law = "pgr-arc-lookahead"
lambda = 0.5
[path]
type = "arc"
center = [0.0, 4.0]
radius = 4.0
direction = "ccw"
[run]
start = [0.0, -1.0, -0.785]
duration = 10.0
control_period = 0.01
"""

ROUTE = ARC.replace(
    '[path]\ntype = "arc"\ncenter = [0.0, 4.0]\nradius = 4.0\ndirection = "ccw"\n',
    '[path]\ntype = "route"\n[[path.pieces]]\ntype = "line"\nstart = [0.0, 0.0]\nend = [5.0, 0.0]\n'
    '[[path.pieces]]\ntype = "arc"\ncenter = [5.0, 3.0]\nradius = 3.0\ndirection = "ccw"\ngamma = -1.5707963267948966\n'
    "central_angle = 1.5\n",
)


def test_passage_scenarios_parse_with_table_3_1_defaults(tmp_path):
    sc = load_scenario(write(tmp_path, ARC))
    p = sc.passage.tracker.params
    assert (p.W1, p.W2, p.a, p.epsilon, p.V_m, p.c, p.c_m, p.K_m, p.lambda_) == (
        2.5,
        2.5,
        1.0,
        0.001,
        1.0,
        1.0,
        1.0,
        1.0,
        0.5,
    )
    assert sc.passage.tracker.frame_interval == 0.1 and sc.gains is None
    assert len(load_scenario(write(tmp_path, ROUTE, "r.toml")).passage.tracker.route.pieces) == 2


@pytest.mark.parametrize(
    "old, new, expected",
    [
        ("lambda = 0.5", "lambda = 0.5\nW1 = 4.0", "below the arc radius 4 m (W1 < r)"),
        ("lambda = 0.5", "lambda = 0.5\nW2 = 0", "[controller] W2 = 0: out of range"),
        ("radius = 4.0", "radius = -4.0", "[path] radius = -4.0: out of range"),
        ("lambda = 0.5", "lambda = 0.5\nframe_interval = 0", "frame_interval = 0: out of range"),
        ("lambda = 0.5", "lambda = 0.5\nframe_interval = 0.005", "frame_interval >= control_period"),
        ('direction = "ccw"', 'direction = "clockwise"', "[path] direction = 'clockwise': unknown value"),
        ("lambda = 0.5", "lambda = 0.5\nn = 2", '[controller] n is only for law = "pgr-origin"'),
        ('type = "arc"', 'type = "circle"', "[path] type = 'circle': unknown value"),
        ('[path]\ntype = "arc"', '[path]\ntype = "line"', 'is not a key of type = "line"'),
        ("[run]", '[switching]\nstrategy = "lambda2"\n[run]', '[switching] is only for law = "pgr-origin"'),
        ("[run]", "[disturbance]\nu1 = [0.1, -0.1]\n[run]", "low is above high"),
    ],
)
def test_bad_passage_scenarios(tmp_path, old, new, expected):
    assert old in ARC
    assert expected in err(tmp_path, ARC.replace(old, new, 1))


def test_bad_routes(tmp_path):
    assert "unknown piece type (did you mean 'arc'?)" in err(
        tmp_path, ROUTE.replace('type = "arc"\ncenter', 'type = "arcc"\ncenter')
    )
    assert "pieces must join" in err(tmp_path, ROUTE.replace("center = [5.0, 3.0]", "center = [6.0, 3.0]"))
    assert "missing key [path.pieces[2]] radius" in err(tmp_path, ROUTE.replace("radius = 3.0\n", ""))
    assert "unknown key 'lenght' in [path.pieces[1]]" in err(
        tmp_path, ROUTE.replace("end = [5.0, 0.0]", "end = [5.0, 0.0]\nlenght = 5")
    )


def test_path_on_pgr_origin_is_rejected(tmp_path):
    assert "[path] is only for the passage laws" in err(tmp_path, BASE + '[path]\ntype = "arc"\n')


def test_max_gain_ratio_of_a_scenario_reaches_the_run():
    """`pgr run` once ignored [switching] max_gain_ratio (a scenario with 3 ran with 100). Condition 3's
    switch needs lambda2' = 5.8 x lambda2: refused at 3, made at the default 100."""
    import tomllib

    from pgr.app.config.scenario import run_scenario

    raw = tomllib.loads(builtin_scenario_path("fig6-condition3").read_text())
    raw["run"]["duration"] = 60.0
    made = run_scenario(parse_scenario(raw, "c3.toml"))
    raw["switching"]["max_gain_ratio"] = 3.0
    sc = parse_scenario(raw, "c3.toml")
    assert sc.switching.max_gain_ratio == 3.0
    refused = run_scenario(sc)
    assert made.event_counts.get("gain_switch", 0) >= 1
    assert refused.outcome == "stopped" and "at most 3 x lambda2" in refused.message


def test_declared_integers_refuse_inf_and_nan_with_a_clear_error():
    from pgr import SwitchingConfig
    from pgr.library.errors import ParameterError

    for v in (math.inf, math.nan, 2.5):
        with pytest.raises(ParameterError, match="max_switches"):
            SwitchingConfig(max_switches=v)


def test_a_restart_slower_than_the_stop_speed_is_refused_in_a_file(tmp_path):
    text = BASE + '[switching]\nstrategy = "lambda2"\nrestart_speed = 0.0005\n'
    assert "restart_speed > stop_speed" in err(tmp_path, text)


def test_a_document_that_is_not_a_table_is_a_clear_error():
    with pytest.raises(ScenarioError, match="document of tables"):
        parse_scenario([1, 2], "x.toml")
