"""The survey mission: planning, refusals before driving, the run, failures, ROS 2 bags."""

from __future__ import annotations

import json
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from pgr.app.cli import main
from pgr.app.config.mission import parse_mission
from pgr.library.simulation.settings import RunSpec
from pgr.studies.mission import MissionError, plan_order
from support import ROOT

EXAMPLE = ROOT / "examples" / "landfill_survey.toml"


def _raw():
    return tomllib.loads(EXAMPLE.read_text())


def _raw_exact():
    """The example with every pipe surveyed exactly (surveyed = position)."""
    d = _raw()
    for p in d["pipes"]:
        p.pop("surveyed", None)
    return d


def test_plan_order_nearest_and_two_opt():
    pts = [(0.0, 1.0), (5.0, 0.0), (1.0, 0.0), (4.0, 1.0)]
    assert plan_order((0.0, 0.0), pts, "given") == [0, 1, 2, 3]
    nn = plan_order((0.0, 0.0), pts, "nearest")
    best = plan_order((0.0, 0.0), pts, "shortest")

    def length(o):
        p = [(0.0, 0.0)] + [pts[i] for i in o]
        return sum(math.dist(a, b) for a, b in zip(p, p[1:], strict=False))

    assert sorted(best) == [0, 1, 2, 3] and length(best) <= length(nn) + 1e-12


def test_goal_pose_puts_the_pipe_abeam_of_the_arm():
    m = parse_mission(_raw(), "m.toml")
    for tg in m.targets:
        gx, gy, gp = tg.goal(m.arm_offset)
        c, s = math.cos(gp), math.sin(gp)
        bx = c * (tg.position[0] - gx) + s * (tg.position[1] - gy)
        by = -s * (tg.position[0] - gx) + c * (tg.position[1] - gy)
        assert bx == pytest.approx(m.arm_offset) and by == pytest.approx(tg.standoff)


@pytest.mark.parametrize(
    "edit, match",
    [
        (lambda d: d["pipes"][0].update(standoff=0.08), "pipe G1: unreachable goal: the stand-off 0.08 m is too small"),
        (lambda d: d["pipes"][1].update(position=[6.95, 4.0], approach=3.1416), "pipe G2: its goal .* is beyond"),
        (lambda d: d["pipes"][2].update(position=[9.0, 0.0]), "pipe G3: its pipe .* is beyond the site"),
        (lambda d: d["site"].update(clutter=[[-3.13, 1.15]]), "pipe G1: the goal .* is inside the object"),
        (lambda d: d["mission"].update(start=[-3.0, 1.5, 0.0]), "the start pose .* overlaps"),
    ],
)
def test_impossible_missions_are_refused_before_driving(edit, match):
    d = _raw_exact()
    edit(d)
    with pytest.raises(MissionError, match=match):
        parse_mission(d, "m.toml")


def test_bad_mission_keys_are_clear_errors(tmp_path, capsys):
    d = _raw()
    d["pipes"][0]["standof"] = 0.3
    assert main(["mission", str(_write(d, tmp_path / "bad.toml")), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "did you mean 'standoff'" in err[0]
    d = _raw()
    d["pipes"][0]["standoff"] = 0.05
    assert main(["mission", str(_write(d, tmp_path / "bad2.toml")), "--out", str(tmp_path / "o2")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "refused before driving" in err[0]
    assert not (tmp_path / "o2").exists()  # nothing driven, nothing written


def _write(d, path: Path) -> Path:
    lines = []

    def val(v):
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, list):
            return "[" + ", ".join(val(x) for x in v) + "]"
        return repr(v)

    for k, v in d.items():
        if not isinstance(v, dict | list) or (isinstance(v, list) and not all(isinstance(x, dict) for x in v)):
            lines.append(f"{k} = {val(v)}")
    for k, v in d.items():
        if isinstance(v, dict):
            lines.append(f"[{k}]")
            lines += [f"{a} = {val(b)}" for a, b in v.items()]
        elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
            for x in v:
                lines.append(f"[[{k}]]")
                lines += [f"{a} = {val(b)}" for a, b in x.items()]
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.fixture(scope="module")
def mission_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("mission")
    code = main(["mission", str(EXAMPLE), "--out", str(out), "--no-animation"])
    return code, out


@pytest.mark.slow
def test_example_mission_completes_with_the_estimate_in_the_loop(mission_run):
    code, out = mission_run
    s = json.loads((out / "summary.json").read_text())
    assert code == 0 and s["success"] is True
    assert len(s["goals"]) == 6 and all(g["within_tolerance"] for g in s["goals"])
    for g in s["goals"]:
        assert g["position_error_m"] <= s["tolerances"]["accept_position_m"]
        assert g["heading_error_rad"] <= s["tolerances"]["accept_heading_rad"]
    assert s["stops"] >= 1  # the start stops on S1 first and is recovered by a manoeuvre
    assert sum(g["landmark"] >= 0 for g in s["goals"]) == 6  # every goal followed its mapped pipe
    assert s["estimate_rmse_m"] > 0.0 and s["map_matched"] == 14
    assert (out / "mission.png").stat().st_size > 50_000
    tr = (out / "trajectory.csv").read_text().splitlines()[0]
    assert "est_x" in tr and "odo_v" in tr


def test_a_failed_goal_is_reported_and_the_log_kept(tmp_path):
    d = _raw()
    d["mission"]["goal_timeout"] = 20.0
    code = main(["mission", str(_write(d, tmp_path / "m.toml")), "--out", str(tmp_path / "o"), "--no-figure"])
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert code == 1 and s["success"] is False
    assert s["failed_goal"]["outcome"] == "timeout" and "20 s" in s["failed_goal"]["reason"]
    assert [g["outcome"] for g in s["goals"]][1:] == ["not_attempted"] * 5
    assert (tmp_path / "o" / "trajectory.csv").stat().st_size > 1000


@pytest.mark.slow
def test_export_to_mcap_and_read_back(mission_run, tmp_path):
    from pgr.library.datasets.rosbag import read_bag

    _, out = mission_run
    bag = tmp_path / "bag"
    assert main(["export", str(out), "--out", str(bag)]) == 0
    assert list(bag.glob("*.mcap")) and (bag / "metadata.yaml").is_file()
    msgs = read_bag(bag)  # rosbags, which wrote it
    for topic in ("/odom", "/ground_truth", "/tf", "/tf_static", "/scan", "/cmd_vel", "/ackermann_cmd", "/landmarks"):
        assert topic in msgs, topic
    traj = np.loadtxt(out / "trajectory.csv", delimiter=",", skiprows=1)
    head = (out / "trajectory.csv").read_text().splitlines()[0].split(",")
    est = msgs["/odometry/filtered"][100][1]
    assert est.header.frame_id == "map" and est.child_frame_id == "base_link"
    assert est.pose.pose.position.x == pytest.approx(traj[100, head.index("est_x")])
    odom = msgs["/odom"][100][1]
    assert odom.header.frame_id == "odom" and odom.child_frame_id == "base_link"
    gt = msgs["/ground_truth"][100][1]
    assert gt.child_frame_id == "base_link_ground_truth"
    assert gt.pose.pose.position.y == pytest.approx(traj[100, head.index("y")])
    yaw = 2 * math.atan2(gt.pose.pose.orientation.z, gt.pose.pose.orientation.w)
    assert math.remainder(yaw - traj[100, head.index("theta")], 2 * math.pi) == pytest.approx(0.0, abs=1e-9)
    scan = msgs["/scan"][10][1]
    assert len(scan.ranges) == 683 and scan.range_max == pytest.approx(4.0)
    ack = msgs["/ackermann_cmd"][100][1]
    assert ack.drive.steering_angle == pytest.approx(traj[100, head.index("u2")], abs=1e-6)
    assert len(msgs["/landmarks"][-1][1].markers) == 14 + 1  # a DELETEALL, then the 14 pipes mapped
    assert main(["export", str(out), "--out", str(bag)]) == 2  # the bag folder exists
    # and read by an independent decoder (mcap + mcap-ros2-support), checked against the CSV files
    bagcheck = pytest.importorskip("bagcheck")
    bagcheck.check_trajectory_bag(bag, out, is_car=True, estimate=True, scans=True)
    assert sum(f.stat().st_size for f in bag.glob("*.mcap")) < 10e6  # zstd chunks (24 MB uncompressed)


@pytest.mark.slow
def test_slam_offline_on_the_bag(mission_run, tmp_path):
    _, out = mission_run
    bag = tmp_path / "bag"
    assert main(["export", str(out), "--out", str(bag)]) == 0
    assert main(["slam", "rosbag", str(bag), "--out", str(tmp_path / "s"), "--no-figure"]) == 0
    s = json.loads((tmp_path / "s" / "summary.json").read_text())
    assert s["landmarks"] >= 14 and s["position_rmse_m"] < 0.2


def test_export_of_a_plain_run(tmp_path):
    from pgr.app.config.scenario import builtin_scenario_path
    from pgr.library.datasets.rosbag import read_bag

    assert main(["run", str(builtin_scenario_path("fig2-4")), "--out", str(tmp_path / "r"), "--no-figure"]) == 0
    assert main(["export", str(tmp_path / "r"), "--out", str(tmp_path / "b")]) == 0
    msgs = read_bag(tmp_path / "b")
    assert "/odom" in msgs and "/ackermann_cmd" not in msgs and "/scan" not in msgs
    assert main(["export", str(tmp_path / "nothing"), "--out", str(tmp_path / "b2")]) == 2


def test_goals_csv_quotes_names_and_escapes_formulas(tmp_path):
    import csv

    d = _raw()
    d["mission"]["goal_timeout"] = 20.0
    d["pipes"][0]["name"] = '=HYPERLINK("http://x"),"a, b"'
    d["pipes"][1]["name"] = "-1+2"
    out = tmp_path / "o"
    assert main(["mission", str(_write(d, tmp_path / "m.toml")), "--out", str(out), "--no-figure"]) == 1
    with open(out / "goals.csv", newline="") as fh:
        rows = list(csv.reader(fh))
    assert rows[0][0] == "name" and all(len(r) == len(rows[0]) for r in rows)
    names = {r[0] for r in rows[1:]}
    assert "'" + d["pipes"][0]["name"] in names and "'-1+2" in names


def _small(d, names, tmp_path, **mission):
    """The example cut to the pipes ``names`` (visited in that order), with ``mission`` changes."""
    d["pipes"] = [p for p in d["pipes"] if p["name"] in names]
    d["pipes"].sort(key=lambda p: names.index(p["name"]))
    d["mission"].update(order="given", **mission)
    return _write(d, tmp_path / "m.toml")


@pytest.mark.slow
def test_a_pipe_that_is_not_there_fails_and_the_mission_goes_on(tmp_path):
    from pgr.library.simulation.goals import NOT_FOUND

    d = _raw()
    d["mission"]["start"] = [-4.2, 1.0, 0.0]
    g1 = next(p for p in d["pipes"] if p["name"] == "G1")
    g1["present"] = False  # listed in the survey, missing on the site
    path = _small(d, ["G1", "G2"], tmp_path, on_failure="continue")
    code = main(["mission", str(path), "--out", str(tmp_path / "o"), "--no-figure"])
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    g = {x["name"]: x for x in s["goals"]}
    assert code == 1 and g["G1"]["outcome"] == "not_found" and g["G1"]["reason"].startswith(NOT_FOUND)
    assert g["G1"]["landmark"] == -1
    assert g["G2"]["outcome"] == "reached" and g["G2"]["within_tolerance"] and g["G2"]["landmark"] >= 0
    assert s["failed_goal"]["name"] == "G1"


def test_a_mission_that_loses_its_map_stops_itself(tmp_path):
    d = _raw()
    d["estimator"]["feature_max_range"] = 0.01  # the laser's features are never used: dead reckoning
    path = _small(d, ["G1", "G2"], tmp_path, on_failure="continue", max_blind_time=3.0)
    code = main(["mission", str(path), "--out", str(tmp_path / "o"), "--no-figure"])
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert code == 1
    assert [g["outcome"] for g in s["goals"]] == ["lost", "not_attempted"]  # whatever on_failure says
    assert "no laser update for 3.1 s (max_blind_time 3 s)" in s["goals"][0]["reason"] and s["total_time_s"] < 4.0
    assert s["event_counts"].get("map_lost") == 1


def test_an_anchored_goal_follows_its_landmark_not_the_surveyed_position():
    from pgr.library.simulation.closed_loop import run_goals
    from pgr.studies.mission import run_mission

    d = _raw_exact()
    m = parse_mission(d, "m.toml")
    tg = m.targets[m.order[0]]
    wrong = (tg.position[0] + 0.25, tg.position[1] - 0.15)  # surveyed 0.29 m off
    from dataclasses import replace

    m = replace(m, targets=tuple(replace(t, surveyed=wrong) if t is tg else t for t in m.targets), order=m.order[:1])
    goals = m.goals()
    assert goals[0].pose != goals[0].true_pose and goals[0].anchor.surveyed == wrong
    # with the true pose and the true map the anchored goal is the goal beside the true pipe
    res = run_goals(
        RunSpec(
            m.model, m.gains, duration=400.0, control_period=0.05, termination=m.termination, switching=m.switching
        ),
        m.start,
        m.spec,
        goals,
        estimator="perfect",
    )
    g = res.goals[0]
    assert g.outcome == "reached" and g.landmark == 0 and g.position_error_m < 0.006
    assert g.driven_goal == pytest.approx(tg.goal(m.arm_offset))
    assert res.event_counts.get("anchored") == 1
    # fixed in the map frame, the same goal ends beside the surveyed position: 0.29 m off
    fixed = run_mission(replace(m, goal_anchor="map"), scan_record_every=0).goals[0]
    assert fixed.landmark == -1 and fixed.position_error_m > 0.2


def test_the_seeds_table_counts_missions_goals_and_failures():
    from pgr.studies.reproduction.ch1_mission import LASERS, _groups, _seeds_table

    def summary(laser, anchor, errs, outcome="reached"):
        goals = [
            {
                "position_error_m": e,
                "heading_error_rad": 0.01,
                "within_tolerance": e <= 0.02 and outcome == "reached",
                "outcome": outcome if i == 0 else "reached",
            }
            for i, e in enumerate(errs)
        ]
        return {
            "success": all(g["within_tolerance"] for g in goals),
            "goals": goals,
            "total_time_s": 400.0,
            "tolerances": {"accept_position_m": 0.02, "accept_heading_rad": 0.035},
            "study": {"laser": laser, "goal_anchor": anchor},
        }

    runs = [summary(LASERS[0][0], "pipe", [0.004, 0.006]), summary(LASERS[0][0], "pipe", [0.003, 0.010])]
    runs += [summary(LASERS[0][0], "map", [0.12, 0.05])]
    runs += [summary(lab, "pipe", [0.03, 0.01], "timeout") for lab, _ in LASERS[1:]]
    tab, rows = _seeds_table(_groups(runs), 2)
    assert "goals within 20 mm / 2.0 deg" in tab[0] and len(tab) == 2 + 4
    assert "| 2 | 2 | 4 of 4 | 5.8 | 10.0 |" in tab[2]
    assert "fixed in the map frame | 1 | 0 | 0 of 2 | 85.0 | 120.0 |" in tab[3]
    assert tab[4].endswith("| outside tolerance, timeout |")
    assert rows[0].ours.startswith("2 of 2 missions, 4 of 4 goals") and "worst 10.0 mm" in rows[0].deviation


def test_the_order_prefers_approaching_each_goal_along_its_heading():
    pts = [(1.0, 0.0), (2.0, 0.0)]
    assert plan_order((0.0, 0.0), pts, "shortest") == [0, 1]
    # the first point faces back west: reach the far one first, then come back along its heading
    assert plan_order((0.0, 0.0), pts, "shortest", [math.pi, 0.0]) == [1, 0]
    assert plan_order((0.0, 0.0), pts, "nearest", [math.pi, 0.0]) == [1, 0]
