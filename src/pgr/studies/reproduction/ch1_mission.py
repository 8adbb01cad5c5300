"""Section 1.1: the survey mission, with EKF-SLAM in the loop, and the same mission with a worse laser.

The application of Section 1.1 (Figs. 1.1-1.3), one function per study:

* :func:`survey_mission`: ``examples/landfill_survey.toml``, six monitoring pipes visited on the
  EKF-SLAM estimate, their goals anchored to the mapped pipes, with the tolerances, the goal table
  and a zoom on each final approach;
* :func:`survey_across_seeds_and_lasers`: the same mission over seeds, every surveyed position moved
  by up to 0.3 m (uniform in a disc), with the URG-04LX and with noisier, shorter-range lasers, and
  with the goals fixed in the map frame (the behaviour before anchoring) for comparison;
* :func:`ros2_export_note`: how a run folder becomes a ROS 2 bag and back.
"""

from __future__ import annotations

import copy
import math
import os
import time
import tomllib
from concurrent.futures import ProcessPoolExecutor

from pgr.studies.mission import run_mission, survey_errors
from pgr.studies.reproduction.study import Context, Figure, Row, Section, Study, section

__all__ = ["run", "LASERS", "SURVEY_ERROR", "ros2_export_note", "survey_across_seeds_and_lasers", "survey_mission"]

#: the survey error of the seeds study: every surveyed position moved by up to this (m)
SURVEY_ERROR = 0.3
#: the lasers of the seeds study: label, changes to the mission's [laser] table
LASERS = [
    ("URG-04LX (1 cm, 4 m)", {}),
    ("3 cm, 2.5 m", {"range_noise": 0.03, "range_noise_fraction": 0.03, "range_max": 2.5}),
    ("5 cm, 2 m", {"range_noise": 0.05, "range_noise_fraction": 0.05, "range_max": 2.0}),
]


def _goal_table(s: dict) -> list[str]:
    rows = [
        "| goal | outcome | position error (mm) | heading error (deg) | time (s) | distance (m) | stops |"
        " manoeuvres / switches | anchored to landmark |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for g in s["goals"]:
        pe = "" if math.isnan(g["position_error_m"]) else f"{g['position_error_m'] * 1e3:.1f}"
        he = "" if math.isnan(g["heading_error_rad"]) else f"{math.degrees(g['heading_error_rad']):.2f}"
        lm = "-" if g["landmark"] < 0 else str(g["landmark"])
        rows.append(
            f"| {g['name']} | {g['outcome']} | {pe} | {he} | {g['time_s']:.1f} | {g['distance_m']:.2f} |"
            f" {g['stops']} | {g.get('manoeuvres', 0)} / {g['switches']} | {lm} |"
        )
    return rows


def run(ctx: Context, quick: bool) -> Section:
    """The section "Section 1.1", its studies in the order of the report."""
    raw = tomllib.loads(ctx.example_mission())
    return section(
        "Section 1.1: the survey mission",
        [survey_mission(ctx, quick, raw), survey_across_seeds_and_lasers(ctx, quick, raw), ros2_export_note()],
    )


def survey_mission(ctx: Context, quick: bool, raw: dict) -> Study:
    """The survey mission of ``raw`` (the example's TOML) with EKF-SLAM in the loop."""
    t0 = time.perf_counter()
    m = ctx.mission(raw, "examples/landfill_survey.toml")
    res = run_mission(m)
    s = ctx.mission_summary(m, res, time.perf_counter() - t0)
    figures = [
        Figure("figures/mission.png", "mission", (m, res, s)),
        Figure("figures/mission-approaches.png", "mission_approaches", (m, res, s)),
    ]
    if not quick:
        figures.append(Figure("figures/mission.gif", "mission_animation", (m, res), {"frames": 90}))
    surveyed_off = [math.dist(tg.position, tg.surveyed) for tg in m.targets]
    rows = [
        Row(
            "Survey mission: every pipe reached with the estimate in the loop",
            "(Section 1.1: the purpose)",
            f"{'yes' if s['success'] else 'no'}: {sum(g['within_tolerance'] for g in s['goals'])} of {len(s['goals'])} "
            f"within {s['tolerances']['accept_position_m'] * 1e3:.0f} mm / "
            f"{math.degrees(s['tolerances']['accept_heading_rad']):.1f} deg",
            f"worst {s['max_position_error_m'] * 1e3:.1f} mm, {math.degrees(s['max_heading_error_rad']):.2f} deg",
            "new",
        )
    ]
    body = [
        "`pgr mission examples/landfill_survey.toml --out DIR`: the robot car of Chapter 6 visits six monitoring"
        " pipes (orange) among eight other posts and along a fence, and stops at each with the pipe 0.35 m to its"
        " left, abeam of the arm (0.128 m ahead of the rear axle), heading along the pipe's approach. PGR-O runs"
        " in each goal's frame with the steering limit and the complete strategy (a stall is resolved by a"
        " Reeds-Shepp manoeuvre), on the EKF-SLAM estimate only (URG-04LX, unknown association); the order is"
        f" planned (nearest neighbour + 2-opt) from the surveyed positions: {' -> '.join(s['order'])}.",
        "",
        "**Goals anchored to the pipes.** The robot is told where each pipe is (`surveyed`: in the example"
        f" {min(surveyed_off) * 1e3:.0f}-{max(surveyed_off) * 1e3:.0f} mm from the true pipe, as an old survey or a"
        " hand-held GPS would be). It plans from those positions; once the laser has mapped a landmark within"
        f" {m.search_radius:g} m of a pipe's surveyed position, that goal follows the landmark's EKF-SLAM estimate."
        " The map drifts along the tour (every new pipe is placed from a pose that has already drifted), but the"
        " robot and the pipe beside it drift together: the laser measures the pipe a metre away to about a"
        " centimetre, and the goal is defined by the pipe, not by the map frame.",
        "",
        f"- **{'success' if s['success'] else 'FAILED'}** in {s['total_time_s']:.0f} s of driving"
        f" ({s['distance_m']:.1f} m; {res.t.size} control samples, {s['counts']['scans']} scans, wall time"
        f" {s['wall_seconds']:.0f} s). The start is the Fig. 5.5 situation relative to G1: the car stops on S1"
        f" first and is restarted by a manoeuvre ({s['stops']} stalls in all).",
        f"- Tolerances: the controller ends an approach when its *estimate* is within"
        f" {s['tolerances']['controller_position_m'] * 1e3:.0f} mm and"
        f" {s['tolerances']['controller_heading_rad']:.3f} rad of the goal it follows; a goal is *reached*"
        f" when the *true* pose is within {s['tolerances']['accept_position_m'] * 1e3:.0f} mm and"
        f" {math.degrees(s['tolerances']['accept_heading_rad']):.1f} deg of the goal built from the true pipe.",
        f"- Map: {s['map_matched']} of 14 objects, RMS {s['map_rmse_m'] * 1e3:.0f} mm, {s['map_spurious']} spurious;"
        f" estimate error RMS {s['estimate_rmse_m'] * 1e3:.0f} mm (the map-frame errors the anchoring makes"
        " irrelevant to the survey).",
        "",
        *_goal_table(s),
        "",
        "![mission](figures/mission.png)",
        "",
        "The end of each approach (top: the pipe, its surveyed position, the pipe estimate the goal followed;"
        " bottom: the arm point at the millimetre scale):",
        "",
        "![final approaches](figures/mission-approaches.png)",
        "",
        *(["![mission animation](figures/mission.gif)", ""] if not quick else []),
    ]
    return Study.of(body, rows, figures)


def _seed_mission(ctx: Context, raw: dict, label: str, change: dict, seed: int, anchor: str) -> tuple:
    """The example mission of the seeds study: ``raw`` with the laser ``change``, the noise ``seed``,
    the surveyed positions moved by :func:`pgr.studies.mission.survey_errors` (seed 1000 + ``seed``),
    the goals ``anchor``-ed, every goal tried. Returns (mission, survey errors)."""
    d = copy.deepcopy(raw)
    d["laser"].update(change)
    d["estimator"]["seed"] = seed
    d["mission"]["goal_anchor"] = anchor
    d["mission"]["on_failure"] = "continue"  # every goal tried: the goal statistics count all six
    err = survey_errors(len(d["pipes"]), SURVEY_ERROR, 1000 + seed)
    for p, e in zip(d["pipes"], err, strict=True):
        p["surveyed"] = [p["position"][0] + float(e[0]), p["position"][1] + float(e[1])]
    return ctx.mission(d, f"landfill_survey ({label}, seed {seed}, goals {anchor})"), err


def _seed_run(job: tuple) -> dict:
    """One mission of the seeds study (a process-pool job, the context included): returns its summary."""
    ctx, raw, label, change, seed, anchor = job
    m, err = _seed_mission(ctx, raw, label, change, seed, anchor)
    t0 = time.perf_counter()
    r = run_mission(m, scan_record_every=0)
    s = ctx.mission_summary(m, r, time.perf_counter() - t0)
    s["study"] = {"laser": label, "seed": seed, "goal_anchor": anchor, "survey_error_m": err.tolist()}
    return s


def _stats(runs: list[dict]) -> dict:
    goals = [g for s in runs for g in s["goals"]]
    pe = [g["position_error_m"] for g in goals if not math.isnan(g["position_error_m"])]
    he = [g["heading_error_rad"] for g in goals if not math.isnan(g["heading_error_rad"])]
    return {
        "missions": len(runs),
        "successes": sum(s["success"] for s in runs),
        "goals": len(goals),
        "within": sum(g["within_tolerance"] for g in goals),
        "mean_mm": 1e3 * sum(pe) / len(pe) if pe else math.nan,
        "worst_mm": 1e3 * max(pe) if pe else math.nan,
        "mean_deg": math.degrees(sum(he) / len(he)) if he else math.nan,
        "worst_deg": math.degrees(max(he)) if he else math.nan,
        "time_s": sum(s["total_time_s"] for s in runs) / len(runs),
        "failures": sorted(
            {
                g["outcome"] if g["outcome"] != "reached" else "outside tolerance"
                for g in goals
                if not g["within_tolerance"]
            }
        ),
    }


def _groups(runs: list[dict]) -> dict[tuple[str, str], list[dict]]:
    groups: dict[tuple[str, str], list[dict]] = {}
    for s in runs:
        groups.setdefault((s["study"]["laser"], s["study"]["goal_anchor"]), []).append(s)
    return groups


def _seeds_table(groups: dict[tuple[str, str], list[dict]], n_seeds: int) -> tuple[list[str], list[Row]]:
    """The seeds study's table (one line per laser and goal kind) and its rows of the summary."""
    tol = next(iter(groups.values()))[0]["tolerances"]
    within = f"{tol['accept_position_m'] * 1e3:.0f} mm / {math.degrees(tol['accept_heading_rad']):.1f} deg"
    tab = [
        f"| laser | goals | missions | missions successful | goals within {within} | mean error (mm) |"
        " worst error (mm) | mean heading error (deg) | worst heading error (deg) | mean mission time (s) |"
        " failures |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    order = {lab: i for i, (lab, _) in enumerate(LASERS)}
    for (label, anchor), rs in sorted(groups.items(), key=lambda kv: (order.get(kv[0][0], 99), kv[0][1] != "pipe")):
        st = _stats(rs)
        tab.append(
            f"| {label} | {'anchored to the pipe' if anchor == 'pipe' else 'fixed in the map frame'} |"
            f" {st['missions']} | {st['successes']} | {st['within']} of {st['goals']} | {st['mean_mm']:.1f} |"
            f" {st['worst_mm']:.1f} | {st['mean_deg']:.2f} | {st['worst_deg']:.2f} | {st['time_s']:.0f} |"
            f" {', '.join(st['failures']) or '-'} |"
        )
    urg = _stats(groups[(LASERS[0][0], "pipe")])
    rows = [
        Row(
            f"... over {n_seeds} seeds, surveyed positions off by up to {SURVEY_ERROR * 1e3:.0f} mm (URG-04LX)",
            "(no survey error in the dissertation)",
            f"{urg['successes']} of {urg['missions']} missions, {urg['within']} of {urg['goals']} goals"
            f" within {within}",
            f"mean {urg['mean_mm']:.1f} mm, worst {urg['worst_mm']:.1f} mm / {urg['worst_deg']:.2f} deg",
            "new",
        )
    ]
    for label, _ in LASERS[1:]:
        if (label, "pipe") not in groups:
            continue
        st = _stats(groups[(label, "pipe")])
        rows.append(
            Row(
                f"... with a laser of {label}",
                "",
                f"{st['successes']} of {st['missions']} missions, {st['within']} of {st['goals']} goals",
                f"mean {st['mean_mm']:.1f} mm, worst {st['worst_mm']:.1f} mm / {st['worst_deg']:.2f} deg",
                "new",
            )
        )
    return tab, rows


def _worse_laser_figure(ctx: Context, raw: dict, groups: dict) -> Figure:
    """The worst run of the worst laser, run again, with the zoom on each approach."""
    worst_label, change = LASERS[-1]
    ws = max(groups[(worst_label, "pipe")], key=lambda s: s["max_position_error_m"])
    seed = ws["study"]["seed"]
    mw, _ = _seed_mission(ctx, raw, worst_label, change, seed, "pipe")
    rw = run_mission(mw, scan_record_every=0)
    sw = ctx.mission_summary(mw, rw)
    title = f"laser {worst_label}, seed {seed} (its worst run): the end of each approach"
    return Figure("figures/mission-worse-laser.png", "mission_approaches", (mw, rw, sw, title))


def survey_across_seeds_and_lasers(ctx: Context, quick: bool, raw: dict) -> Study:
    """The mission over seeds with surveyed positions off by up to :data:`SURVEY_ERROR`, with the
    lasers of :data:`LASERS`, and with the goals fixed in the map frame for comparison; the runs are
    independent and go to a process pool (deterministic: each run is seeded)."""
    seeds = (1,) if quick else tuple(range(1, 11))
    fixed_seeds = () if quick else seeds[:3]
    jobs = [(ctx, raw, label, change, seed, "pipe") for label, change in LASERS for seed in seeds]
    jobs += [(ctx, raw, LASERS[0][0], LASERS[0][1], seed, "map") for seed in fixed_seeds]
    workers = max(1, min(len(jobs), os.cpu_count() or 1))
    with ProcessPoolExecutor(max_workers=workers) as pool:
        runs = list(pool.map(_seed_run, jobs))
    groups = _groups(runs)
    tab, rows = _seeds_table(groups, len(seeds))
    # the worst run of the worst laser again, for the zoom on each approach
    figures = [] if quick else [_worse_laser_figure(ctx, raw, groups)]
    body = [
        "#### Across seeds, survey errors and lasers",
        "",
        f"The example mission over {len(seeds)} seeds (odometry and laser noise), every surveyed position moved by"
        f" up to {SURVEY_ERROR * 1e3:.0f} mm (seeded, uniform in a disc; seed 1000 + the noise seed), with the"
        " URG-04LX and with two worse lasers (range noise and range changed, everything else equal). The goals"
        ' fixed in the map frame (`goal_anchor = "map"`: the behaviour before anchoring, at the surveyed'
        f" positions) are run on {len(fixed_seeds) or 'none (--quick)'} of the seeds for comparison."
        " Every goal is tried"
        ' (`on_failure = "continue"`), so the goal counts cover all six goals of each mission. `pgr reproduce`'
        " runs these"
        f" {len(jobs)} missions in a pool of {workers} processes.",
        "",
        *tab,
        "",
        "With fixed goals the robot stops beside where the pipe was said to be, so the survey error passes"
        " straight into the result; anchored, the error is the controller's tolerance plus the laser's relative"
        " precision plus the map's rotation (which turns the goal about the pipe by the heading error).",
        "",
        *(["![worse laser](figures/mission-worse-laser.png)", ""] if not quick else []),
    ]
    return Study.of(body, rows, figures)


def ros2_export_note() -> Study:
    """The bridge to ROS 2: ``pgr export`` writes a run as a bag, ``pgr slam rosbag`` reads one."""
    return Study(
        "`pgr export DIR --out BAG` writes any run folder as a ROS 2 bag in MCAP storage (Foxglove, `ros2 bag"
        " play`): /odom, /ground_truth, /tf, /tf_static, /scan, /cmd_vel, /ackermann_cmd, /landmarks; `pgr slam"
        " rosbag BAG --out DIR` runs pgr's EKF-SLAM offline on a bag of LaserScan and Odometry messages."
    )
