"""A newcomer's path (issue 15, item 3): shipped scenarios and missions by name, one-line descriptions,
``[run] goal`` in every engine, the JSON Schema of a scenario file, the figures' words."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import tomllib

import numpy as np
import pytest

import pgr
from pgr import PGROrigin, PGROriginGains, SwitchingConfig, simulate
from pgr.app.cli import main
from pgr.app.config import shipped
from pgr.app.config.scenario import json_schema, parse_scenario
from pgr.library.errors import PgrError, ScenarioError
from pgr.library.geometry.pose import from_frame, to_frame
from pgr.library.simulation.batch import simulate_batch
from pgr.library.simulation.settings import RunSpec
from support import CAR

GAINS = PGROriginGains(n=2, lambda_=0.5, lambda1=0.1, lambda2=0.1)


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "pgr.app.cli", *args], capture_output=True, text=True, timeout=120)


def scenario_text(goal=None, law="pgr-origin", extra=""):
    ctl = (
        'law = "pgr-origin"\nn = 2\nlambda = 0.5\nlambda1 = 0.1\nlambda2 = 0.1'
        if law == "pgr-origin"
        else 'law = "pgr-straight"\nlambda = 0.5'
    )
    g = f"goal = {list(goal)}\n" if goal is not None else ""
    return (
        '[robot]\nmodel = "car"\nwheelbase = 0.256\nmax_steer = 0.5235987755982988\n'
        f"[controller]\n{ctl}\n"
        f"[run]\nstart = [-1.0, 0.6, 0.3]\n{g}duration = 60.0\ncontrol_period = 0.02\n{extra}"
    )


# -- by name ------------------------------------------------------------------------------------------


def test_run_takes_a_shipped_name_and_a_path_still_works(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["run", "fig2-4", "--out", "a", "--no-figure"]) == 0
    assert main(["run", "fig2_4", "--out", "b", "--no-figure"]) == 0  # - and _ are the same letter in a name
    assert main(["run", str(shipped.path_of("fig2-4")), "--out", "c", "--no-figure"]) == 0
    s = [json.loads((tmp_path / d / "summary.json").read_text()) for d in "abc"]
    assert s[0]["final_pose"] == s[1]["final_pose"] == s[2]["final_pose"]
    # a file of that name wins over the shipped scenario
    (tmp_path / "fig2-4").write_text(scenario_text())
    assert main(["run", "fig2-4", "--out", "d", "--no-figure"]) == 0
    assert json.loads((tmp_path / "d" / "summary.json").read_text())["start"] == [-1.0, 0.6, 0.3]


def test_a_name_that_is_neither_is_one_line_with_the_nearest_names(tmp_path):
    r = run_cli("run", "fig5-5x", "--out", str(tmp_path / "o"))
    assert r.returncode == 2 and "Traceback" not in r.stderr
    (line,) = r.stderr.strip().splitlines()
    assert "no scenario 'fig5-5x': not a file and not a shipped scenario" in line
    assert "did you mean 'fig5-5'" in line and "(pgr scenarios list)" in line
    r = run_cli("mission", "landfil_survey", "--out", str(tmp_path / "m"))
    assert r.returncode == 2 and "did you mean 'landfill_survey'" in r.stderr
    assert not (tmp_path / "o").exists() and not (tmp_path / "m").exists()


def test_scenarios_list_describes_every_scenario_and_mission(capsys):
    assert main(["scenarios", "list"]) == 0
    lines = capsys.readouterr().out.splitlines()
    for kind in ("scenario", "mission"):
        for name in shipped.names(kind):
            (row,) = [r for r in lines if r.split() and r.split()[0] == name]
            desc = row.split(None, 1)[1]
            assert len(desc) > 20 and len(row) <= 120, row
    assert shipped.names("mission") == ["landfill_survey"]
    assert any(r.startswith("missions") for r in lines) and any(r.startswith("scenarios") for r in lines)


def test_description_from_the_key_or_the_first_comment(tmp_path):
    p = tmp_path / "a.toml"
    p.write_text("# A robot that parks.\n[robot]\nmodel = 'car'\n")
    assert shipped.describe(p) == "A robot that parks."
    p.write_text('description = "From the key."\n# a comment\n')
    assert shipped.describe(p) == "From the key."
    assert shipped.summary_line("Fig. 5.5: a car stalls. Then more.") == "Fig. 5.5: a car stalls."
    assert len(shipped.summary_line("word " * 50, 40)) <= 40


def test_scenarios_path_finds_a_mission_and_mission_runs_by_name(tmp_path, capsys):
    assert main(["scenarios", "path", "landfill_survey"]) == 0
    p = capsys.readouterr().out.strip()
    assert p.endswith("landfill_survey.toml") and tomllib.loads(open(p).read())["pipes"]
    assert shipped.resolve("landfill_survey", "mission") == shipped.resolve("landfill-survey.toml", "mission")
    with pytest.raises(ScenarioError, match="did you mean 'landfill_survey'"):
        shipped.path_of("landfill", ("scenario", "mission"))


# -- [run] goal ---------------------------------------------------------------------------------------


def test_goal_key_is_parsed_and_checked(tmp_path):
    sc = parse_scenario(tomllib.loads(scenario_text((1.0, 2.0, 0.5))), "g.toml")
    assert sc.goal == (1.0, 2.0, 0.5)
    assert parse_scenario(tomllib.loads(scenario_text()), "o.toml").goal == (0.0, 0.0, 0.0)
    with pytest.raises(ScenarioError, match=r"\[run\] goal = \[1.0, 2.0\]: wrong type"):
        parse_scenario(tomllib.loads(scenario_text((1.0, 2.0))), "g.toml")
    with pytest.raises(ScenarioError, match="out of range"):
        parse_scenario(tomllib.loads(scenario_text((2e6, 0.0, 0.0))), "g.toml")
    with pytest.raises(ScenarioError, match=r'\[run\] goal is only for law = "pgr-origin"'):
        parse_scenario(tomllib.loads(scenario_text((1.0, 2.0, 0.5), law="pgr-straight")), "g.toml")


def test_a_run_to_a_goal_is_the_run_to_the_origin_seen_from_the_goal():
    """PGR-O in the goal's frame: the kinematics do not care where the frame is, so a start S to the goal
    G is the start to_frame(S, G) to the origin, moved by G (to rounding)."""
    law = PGROrigin(CAR, GAINS)
    goal, start = (1.5, -2.0, 2.2), (-1.0, 0.6, 0.3)
    sw = SwitchingConfig("lambda2", 0.02)
    a = simulate(RunSpec(CAR, law.gains, duration=60.0, control_period=0.02, switching=sw, goal=goal), start)
    b = simulate(RunSpec(CAR, law.gains, duration=60.0, control_period=0.02, switching=sw), to_frame(start, goal))
    assert a.outcome == b.outcome and len(a.t) == len(b.t)
    np.testing.assert_allclose(to_frame(a.final_pose, goal), b.final_pose, atol=1e-9)


def test_run_to_a_goal_writes_it_and_measures_the_errors_against_it(tmp_path):
    goal = (1.0, 2.0, 0.5)
    p = tmp_path / "g.toml"
    p.write_text(scenario_text(goal, extra='[switching]\nstrategy = "complete"\n').replace("60.0", "300.0"))
    assert main(["run", str(p), "--out", str(tmp_path / "o")]) == 0
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert s["goal"] == list(goal) and s["outcome"] == "converged"
    x, y, th = s["final_pose"]
    assert math.hypot(x - 1.0, y - 2.0) == pytest.approx(s["final_position_error_m"], abs=1e-12)
    assert s["final_position_error_m"] <= 0.01 + 1e-9 and s["final_heading_error_rad"] <= 0.05
    assert math.hypot(x, y) > 2.0  # the origin is not the goal


@pytest.mark.parametrize("engine", ["numpy", "c"])
def test_the_batch_engine_drives_to_the_goal_as_the_regulator_does(engine):
    from pgr.library.simulation.kernel import kernel_available

    if engine == "c" and not kernel_available():
        pytest.skip("no C compiler")
    goal = (2.0, 1.0, math.pi / 2)
    starts = np.array([[0.0, 0.0, 0.0], [-1.0, 3.0, 2.0], [4.0, -1.0, -1.0], [2.5, 2.5, 3.0]])
    sw = SwitchingConfig("lambda2", 0.02)
    b = simulate_batch(
        RunSpec(CAR, GAINS, duration=80.0, control_period=0.02, switching=sw, goal=goal), starts, engine=engine
    )
    law = PGROrigin(CAR, GAINS)
    for i, s in enumerate(starts):
        r = simulate(RunSpec(CAR, law.gains, duration=80.0, control_period=0.02, switching=sw, goal=goal), tuple(s))
        assert b.outcome_names()[i] == r.outcome, i
        np.testing.assert_allclose(b.final_pose[i], r.final_pose, atol=1e-6)
        assert b.time[i] == pytest.approx(r.time, abs=1e-9)


def test_to_frame_takes_one_pose_or_an_array_with_the_same_numbers():
    rng = np.random.default_rng(3)
    poses = rng.uniform(-5, 5, (50, 3))
    frame = (1.0, -2.0, 0.7)
    arr = to_frame(poses, frame)
    assert arr.shape == (50, 3)
    for p, q in zip(poses, arr, strict=True):
        assert tuple(q) == to_frame(tuple(float(v) for v in p), frame)
    np.testing.assert_allclose(from_frame(arr, frame), poses, atol=1e-12)
    assert to_frame((1.0, 2.0, 3.0), (0.0, 0.0, 0.0)) == (1.0, 2.0, 3.0)


def test_atlas_with_a_goal_reports_it_and_ends_at_it(tmp_path):
    extra = '[switching]\nstrategy = "lambda2"\n[atlas]\nx = [0.0, 4.0, 3]\ny = [-1.0, 3.0, 3]\ntheta = [0.0, 1.5, 2]\n'
    p = tmp_path / "a.toml"
    p.write_text(scenario_text((2.0, 1.0, 1.5708), extra=extra))
    assert main(["atlas", str(p), "--out", str(tmp_path / "o"), "--no-compare", "--no-figures"]) == 0
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert s["goal"] == [2.0, 1.0, 1.5708]
    z = np.load(tmp_path / "o" / "atlas.npz")
    ok = z["final_pose"][z["outcome"] == 1]
    assert len(ok) >= 3
    assert np.all(np.hypot(ok[:, 0] - 2.0, ok[:, 1] - 1.0) < 0.0101)


def test_the_scenario_s_regulator_takes_the_goal_of_the_file(tmp_path):
    p = tmp_path / "g.toml"
    p.write_text(scenario_text((1.0, 2.0, 0.5)))
    assert pgr.load_scenario(p).regulator().goal == (1.0, 2.0, 0.5)
    assert pgr.load_scenario(p).regulator(goal=(0.0, 0.0, 0.0)).goal == (0.0, 0.0, 0.0)


def test_analyze_refuses_a_goal_in_one_line(tmp_path):
    p = tmp_path / "g.toml"
    p.write_text(scenario_text((1.0, 2.0, 0.5)))
    r = run_cli("analyze", "restart", str(p), "--at", "-1.5", "-0.1", "1.7", "--json")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    assert "[run] goal" in r.stderr and "goal's frame" in r.stderr


# -- the JSON Schema ----------------------------------------------------------------------------------


def _validator():
    jsonschema = pytest.importorskip("jsonschema")
    schema = json_schema()
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema)


def test_shipped_scenarios_pass_the_schema():
    v = _validator()
    for name in shipped.names("scenario"):
        data = tomllib.loads(shipped.path_of(name).read_text())
        errors = [e.message for e in v.iter_errors(data)]
        assert not errors, (name, errors)


@pytest.mark.parametrize(
    "change",
    [
        ("controller", "lambda1", -1.0),  # exclusive minimum 0
        ("controller", "lambda1", 0.0),
        ("robot", "max_steer", math.pi / 2),  # exclusive maximum
        ("run", "duration", 2e7),  # maximum
        ("run", "goal", [1.0, 2.0]),  # a pose is three numbers
        ("run", "goal", [0.0, 0.0, 2e4]),  # heading out of range
        ("switching", "strategy", "lamda2"),  # enum
        ("switching", "max_switches", 1.5),  # integer
        ("controller", "lamda1", 0.1),  # no other key
        ("robot", "model", "unicycle"),  # then wheelbase and max_steer are not allowed
        ("controller", "law", "pgr-straight"),  # then n, lambda1, lambda2 are not allowed
    ],
)
def test_what_the_parser_refuses_the_schema_refuses(change):
    v = _validator()
    data = tomllib.loads(shipped.path_of("fig5-5").read_text())
    table, key, value = change
    data.setdefault(table, {})[key] = value
    with pytest.raises(PgrError):
        parse_scenario(data, "x.toml")
    assert list(v.iter_errors(data)), change


def test_the_schema_has_the_declared_ranges_defaults_and_descriptions(capsys):
    assert main(["scenarios", "schema"]) == 0
    schema = json.loads(capsys.readouterr().out)
    assert schema["$schema"] == "https://json-schema.org/draft/2020-12/schema"
    assert schema["additionalProperties"] is False and set(schema["required"]) == {"robot", "controller", "run"}
    run = schema["properties"]["run"]
    assert run["additionalProperties"] is False and set(run["required"]) == {"start", "duration", "control_period"}
    goal = run["properties"]["goal"]
    assert goal["default"] == [0.0, 0.0, 0.0] and "goal pose" in goal["description"]
    assert run["properties"]["duration"] == {
        "type": "number",
        "exclusiveMinimum": 0.0,
        "maximum": 1e7,
        "description": run["properties"]["duration"]["description"],
    }
    steer = schema["properties"]["robot"]["properties"]["max_steer"]
    assert steer["exclusiveMaximum"] == pytest.approx(math.pi / 2)
    sw = schema["properties"]["switching"]["properties"]["strategy"]
    assert sw["enum"] == ["none", "lambda2", "lambda1", "extended", "complete"] and sw["default"] == "none"


# -- the figures' words -------------------------------------------------------------------------------


def test_trajectory_figure_says_speed_and_steering_and_draws_the_goal_and_the_limit():
    from pgr.app.plotting import trajectory_figure

    goal = (1.0, 2.0, 0.5)
    r = simulate(RunSpec(CAR, GAINS, duration=30.0, control_period=0.02, goal=goal), (-1.0, 0.6, 0.3))
    fig = trajectory_figure(r, "t", goal=goal, steer_limit=CAR.max_steer, kind="car")
    path_ax, speed_ax, steer_ax = fig.axes
    assert path_ax.get_xlabel() == "position x (m)" and speed_ax.get_ylabel() == "speed u1 (m/s)"
    assert steer_ax.get_ylabel() == "steering angle u2 (rad)" and steer_ax.get_xlabel() == "time t (s)"
    limits = [ln for ln in steer_ax.get_lines() if ln.get_linestyle() == "--"]
    assert sorted(round(ln.get_ydata()[0], 6) for ln in limits) == [round(-CAR.max_steer, 6), round(CAR.max_steer, 6)]
    assert any("steering limit" in t.get_text() for t in steer_ax.get_legend().get_texts())
    (outline,) = [ln for ln in path_ax.get_lines() if ln.get_label() == "goal pose"]
    xs, ys = outline.get_xdata(), outline.get_ydata()
    assert math.hypot(np.mean(xs[:4]) - goal[0], np.mean(ys[:4]) - goal[1]) < 0.2  # around the goal
    # the outline's long side lies along the goal heading
    assert math.atan2(ys[1] - ys[0], xs[1] - xs[0]) == pytest.approx(goal[2])
    import matplotlib.pyplot as plt

    plt.close(fig)


CLOSED_LOOP = """
[robot]
model = "car"
wheelbase = 0.256
max_steer = 0.5235987755982988
[controller]
law = "pgr-origin"
n = 2
lambda = 0.5
lambda1 = 0.1
lambda2 = 0.1
[switching]
strategy = "lambda2"
[run]
start = [0.0, 0.0, 0.0]
goal = GOAL
duration = 60.0
control_period = 0.05
[laser]
scan_period = 0.2
[site]
pipes = [[0.5, 1.2], [1.5, -1.0], [2.5, 1.0], [3.0, -0.5]]
[estimator]
seed = 1
"""


def test_the_closed_loop_drives_to_the_goal_on_the_estimate():
    from pgr.app.config.scenario import run_scenario
    from pgr.app.writers.summaries import run_summary

    sc = parse_scenario(tomllib.loads(CLOSED_LOOP.replace("GOAL", "[1.5, 0.3, 0.0]")), "cl.toml")
    r = run_scenario(sc)
    s = run_summary(r, sc)
    assert s["goal"] == [1.5, 0.3, 0.0] and s["outcome"] == "converged"
    x, y, _ = r.final_pose
    assert math.hypot(x - 1.5, y - 0.3) == pytest.approx(s["final_true_position_error_m"], abs=1e-9)
    assert s["final_true_position_error_m"] < 0.03
    with pytest.raises(ScenarioError, match=r"\[run\] goal = \[2.5, 1.0, 0.0\] is inside pipe 3"):
        parse_scenario(tomllib.loads(CLOSED_LOOP.replace("GOAL", "[2.5, 1.0, 0.0]")), "cl.toml")
