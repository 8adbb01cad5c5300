"""Section 1.1: the survey mission, with EKF-SLAM in the loop, and the same mission with a worse laser.

The application of Section 1.1 (Figs. 1.1-1.3), one function per study:

* :func:`survey_mission`: ``examples/landfill_survey.toml``, six monitoring pipes visited on the
  EKF-SLAM estimate, with the tolerances and the goal table;
* :func:`survey_with_worse_lasers`: the same mission with noisier, shorter-range lasers over noise
  seeds;
* :func:`ros2_export_note`: how a run folder becomes a ROS 2 bag and back.
"""

from __future__ import annotations

import copy
import math
import time
import tomllib
from pathlib import Path

from ..config.mission import parse_mission
from ..io.summaries import mission_summary
from ..mission.survey import run_mission
from ..plotting import save
from . import Row, Section, Study, section

__all__ = ["run", "EXAMPLE"]

EXAMPLE = Path(__file__).resolve().parents[3] / "examples" / "landfill_survey.toml"
#: the lasers of the worse-laser study: label, changes to the mission's [laser] table
LASERS = [
    ("URG-04LX (1 cm, 4 m)", {}),
    ("3 cm, 2.5 m", {"range_noise": 0.03, "range_noise_fraction": 0.03, "range_max": 2.5}),
    ("5 cm, 2 m", {"range_noise": 0.05, "range_noise_fraction": 0.05, "range_max": 2.0}),
]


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
    fig_dir = out / "figures"
    raw = tomllib.loads(_example_text())
    return section(
        "Section 1.1: the survey mission",
        [survey_mission(fig_dir, quick, raw), survey_with_worse_lasers(fig_dir, quick, raw), ros2_export_note()],
    )


def survey_mission(fig_dir: Path, quick: bool, raw: dict) -> Study:
    """The survey mission of ``raw`` (the example's TOML) with EKF-SLAM in the loop."""
    from ..plotting.mission import mission_animation, mission_figure

    t0 = time.perf_counter()
    m = parse_mission(raw, "examples/landfill_survey.toml")
    res = run_mission(m)
    s = mission_summary(m, res, time.perf_counter() - t0)
    save(mission_figure(m, res, s), fig_dir / "mission.png")
    if not quick:
        mission_animation(m, res, fig_dir / "mission.gif", frames=90)
    rows = [
        Row(
            "Survey mission: every pipe reached with the estimate in the loop",
            "(Section 1.1: the purpose)",
            f"{'yes' if s['success'] else 'no'}: {sum(g['within_tolerance'] for g in s['goals'])} of {len(s['goals'])} "
            f"within {s['tolerances']['accept_position_m'] * 1e3:.0f} mm / "
            f"{math.degrees(s['tolerances']['accept_heading_rad']):.1f} deg",
            f"worst {s['max_position_error_m'] * 1e3:.0f} mm",
            "new",
        )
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
    ]
    return Study.of(body, rows)


def survey_with_worse_lasers(fig_dir: Path, quick: bool, raw: dict) -> Study:
    """The same mission with the lasers of :data:`LASERS`, over several noise seeds (one run is one
    draw of the drift)."""
    from ..plotting.mission import mission_figure

    seeds = (1,) if quick else (1, 2, 3)
    study = []
    for label, change in LASERS:
        for seed in seeds:
            d = copy.deepcopy(raw)
            d["laser"].update(change)
            d["estimator"]["seed"] = seed
            mw = parse_mission(d, f"landfill_survey ({label}, seed {seed})")
            rw = run_mission(mw, scan_record_every=0)
            study.append((label, seed, mw, rw, mission_summary(mw, rw)))
    worst_label = LASERS[-1][0]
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
    rows = [Row("... mean goal error against the laser", "", mean_text, f"{len(seeds)} seed(s) each", "new")]
    body = [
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
    ]
    return Study.of(body, rows)


def ros2_export_note() -> Study:
    """The bridge to ROS 2: ``pgr export`` writes a run as a bag, ``pgr slam rosbag`` reads one."""
    return Study(
        "`pgr export DIR --out BAG` writes any run folder as a ROS 2 bag in MCAP storage (Foxglove, `ros2 bag"
        " play`): /odom, /ground_truth, /tf, /tf_static, /scan, /cmd_vel, /ackermann_cmd, /landmarks; `pgr slam"
        " rosbag BAG --out DIR` runs pgr's EKF-SLAM offline on a bag of LaserScan and Odometry messages."
    )
