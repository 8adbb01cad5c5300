"""Section 1.1: the survey mission, with EKF-SLAM in the loop, and the same mission with a worse laser."""

from __future__ import annotations

import copy
import math
import time
import tomllib
from pathlib import Path

from ..mission.survey import mission_summary, parse_mission, run_mission
from ..plotting import save
from . import Row, Section

__all__ = ["run", "EXAMPLE"]

EXAMPLE = Path(__file__).resolve().parents[3] / "examples" / "landfill_survey.toml"


def _example_text() -> str:
    if EXAMPLE.is_file():
        return EXAMPLE.read_text()
    from importlib import resources

    return (resources.files("pgr") / "data" / "missions" / "landfill_survey.toml").read_text()


def _goal_table(s: dict) -> list[str]:
    rows = [
        "| goal | outcome | position error (mm) | heading error (deg) | time (s) | distance (m) | switches |",
        "|---|---|---|---|---|---|---|",
    ]
    for g in s["goals"]:
        pe = "" if math.isnan(g["position_error_m"]) else f"{g['position_error_m'] * 1e3:.1f}"
        he = "" if math.isnan(g["heading_error_rad"]) else f"{math.degrees(g['heading_error_rad']):.2f}"
        rows.append(
            f"| {g['name']} | {g['outcome']} | {pe} | {he} | {g['time_s']:.1f} | {g['distance_m']:.2f} |"
            f" {g['switches']} |"
        )
    return rows


def run(out: Path, quick: bool) -> Section:
    from ..plotting.mission import mission_animation, mission_figure

    fig_dir = out / "figures"
    raw = tomllib.loads(_example_text())
    t0 = time.perf_counter()
    m = parse_mission(raw, "examples/landfill_survey.toml")
    res = run_mission(m)
    s = mission_summary(m, res, time.perf_counter() - t0)
    save(mission_figure(m, res, s), fig_dir / "mission.png")
    if not quick:
        mission_animation(m, res, fig_dir / "mission.gif", frames=90)
    # the same mission with worse lasers, over several noise seeds (one run is one draw of the drift)
    seeds = (1,) if quick else (1, 2, 3)
    lasers = [
        ("URG-04LX (1 cm, 4 m)", {}),
        ("3 cm, 2.5 m", {"range_noise": 0.03, "range_noise_fraction": 0.03, "range_max": 2.5}),
        ("5 cm, 2 m", {"range_noise": 0.05, "range_noise_fraction": 0.05, "range_max": 2.0}),
    ]
    study = []
    for label, change in lasers:
        for seed in seeds:
            d = copy.deepcopy(raw)
            d["laser"].update(change)
            d["estimator"]["seed"] = seed
            mw = parse_mission(d, f"landfill_survey ({label}, seed {seed})")
            rw = run_mission(mw, scan_record_every=0)
            study.append((label, seed, mw, rw, mission_summary(mw, rw)))
    worst_label = lasers[-1][0]
    _, _, mw, rw, sw = next(x for x in study if x[0] == worst_label)
    ok = "success" if sw["success"] else "failed"
    save(mission_figure(mw, rw, sw, f"laser {worst_label}: {ok}"), fig_dir / "mission-worse-laser.png")
    ltab = [
        "| laser | seed | success | goals within tolerance | worst goal error (mm) | mean goal error (mm) |"
        " estimate RMS (mm) | map RMS (mm) | map matched / spurious |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    agg: dict[str, list[float]] = {}
    for label, seed, _mw, _rw, ss in study:
        errs = [g["position_error_m"] for g in ss["goals"] if not math.isnan(g["position_error_m"])]
        mean_e = sum(errs) / len(errs) if errs else math.nan
        agg.setdefault(label, []).append(mean_e)
        ltab.append(
            f"| {label} | {seed} | {'yes' if ss['success'] else 'no'} |"
            f" {sum(g['within_tolerance'] for g in ss['goals'])} of {len(ss['goals'])} |"
            f" {ss['max_position_error_m'] * 1e3:.0f} | {mean_e * 1e3:.0f} | {ss['estimate_rmse_m'] * 1e3:.0f} |"
            f" {ss['map_rmse_m'] * 1e3:.0f} | {ss['map_matched']} / {ss['map_spurious']} |"
        )
    means = {k: sum(v) / len(v) for k, v in agg.items()}
    mean_text = ", ".join(f"{k}: {v * 1e3:.0f} mm" for k, v in means.items())
    rows = [
        Row(
            "Survey mission: every pipe reached with the estimate in the loop",
            "(Section 1.1: the purpose)",
            f"{'yes' if s['success'] else 'no'}: {sum(g['within_tolerance'] for g in s['goals'])} of {len(s['goals'])} "
            f"within {s['tolerances']['accept_position_m'] * 1e3:.0f} mm / "
            f"{math.degrees(s['tolerances']['accept_heading_rad']):.1f} deg",
            f"worst {s['max_position_error_m'] * 1e3:.0f} mm",
            "new",
        ),
        Row("... mean goal error against the laser", "", mean_text, f"{len(seeds)} seed(s) each", "new"),
    ]
    body = [
        "`pgr mission examples/landfill_survey.toml --out DIR`: the robot car of Chapter 6 visits six monitoring"
        " pipes (orange) among eight other posts and along a fence, and stops at each with the pipe 0.35 m to its"
        " left, abeam of the arm (0.128 m ahead of the rear axle), heading along the pipe's approach. PGR-O runs"
        " in each goal's frame with the steering limit, singular stops and extended switching, on the EKF-SLAM"
        " estimate only (URG-04LX, unknown association); the order is planned (nearest neighbour + 2-opt):"
        f" {' -> '.join(s['order'])}.",
        "",
        f"- **{'success' if s['success'] else 'FAILED'}** in {s['total_time_s']:.0f} s of driving"
        f" ({s['distance_m']:.1f} m; {res.t.size} control samples, {s['counts']['scans']} scans, wall time"
        f" {s['wall_seconds']:.0f} s). The start is the Fig. 5.5 situation relative to G1: the car stops on S1"
        f" first and is restarted by switching ({s['switches']} switch).",
        f"- Tolerances: the controller ends an approach when its *estimate* is within"
        f" {s['tolerances']['controller_position_m'] * 1e3:.0f} mm and"
        f" {s['tolerances']['controller_heading_rad']:.2f} rad, or when the car stalls within"
        f" {m.capture_radius * 1e3:.0f} mm (near the goal u1 = -lambda1 x cos(theta) - lambda2 y sin(theta)"
        " vanishes before a residual heading error does, and a car cannot turn on the spot); a goal is *reached*"
        f" when the *true* pose is within {s['tolerances']['accept_position_m'] * 1e3:.0f} mm and"
        f" {math.degrees(s['tolerances']['accept_heading_rad']):.1f} deg.",
        f"- Map: {s['map_matched']} of 14 objects, RMS {s['map_rmse_m'] * 1e3:.0f} mm, {s['map_spurious']} spurious;"
        f" estimate error RMS {s['estimate_rmse_m'] * 1e3:.0f} mm.",
        "",
        *_goal_table(s),
        "",
        "The true errors grow along the tour: EKF-SLAM is relative, and the map drifts with the robot (every new"
        " pipe is placed from a pose that has already drifted). The filter knows it (its 1-sigma position"
        " uncertainty grows to several centimetres), and the drift, not the controller, sets the tolerance a pure"
        " SLAM survey can promise. Surveyed pipe positions (a prior map) would remove it.",
        "",
        "![mission](figures/mission.png)",
        "",
        *(["![mission animation](figures/mission.gif)", ""] if not quick else []),
        "#### The same mission with worse lasers",
        "",
        f"Range noise and range of the laser changed, everything else equal, {len(seeds)} noise seed(s) each"
        " (one run is one draw of the drift, so a single run can mislead):",
        "",
        *ltab,
        "",
        f"Mean goal error: {mean_text}.",
        "",
        "![worse laser](figures/mission-worse-laser.png)",
        "",
        "`pgr export DIR --out BAG` writes any run folder as a ROS 2 bag in MCAP storage (Foxglove, `ros2 bag"
        " play`): /odom, /ground_truth, /tf, /tf_static, /scan, /cmd_vel, /ackermann_cmd, /landmarks; `pgr slam"
        " rosbag BAG --out DIR` runs pgr's EKF-SLAM offline on a bag of LaserScan and Odometry messages.",
    ]
    return Section("Section 1.1: the survey mission", "\n".join(body), rows)
