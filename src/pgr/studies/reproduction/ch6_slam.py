"""Section 6.3: EKF-SLAM on pipes, its closed loop with PGR-O (Fig. 6.11), and the real datasets.

One function per study, in the order of the report:

* :func:`fig6_11_closed_loop`: Section 6.3.2, PGR-O driven by the EKF-SLAM estimate (Fig. 6.11);
* :func:`closed_loop_from_stopping_starts`: the same loop from the starts of Figs. 5.3/5.4, each of
  which needs a switch;
* :func:`circle_features`: the laser's circle features of pipes (the extraction Section 6.3.2 cites,
  reference (34) of the list), detection and centre error;
* :func:`ekf_slam_consistency`: the pose NEES of the filter of Section 6.3.1 over Monte-Carlo runs;
* the real datasets, when they are found: :func:`datasets_missing` if not,
  :func:`victoria_park_whole_run` (skipped in quick mode) and :func:`mrclam_dataset6`.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from pgr.library.datasets.loaders import find_data_dir, load_mrclam, load_victoria_park, mrclam_robots
from pgr.library.estimation.features import evaluate_extractor
from pgr.library.estimation.laser import LaserParams, Site
from pgr.library.hybrid.rules import Termination
from pgr.library.hybrid.switching import SwitchingConfig
from pgr.library.laws.pgr_origin import PGROriginGains
from pgr.library.models import Car
from pgr.library.simulation.closed_loop import simulate_closed_loop
from pgr.library.simulation.estimators import EstimationSpec, EstimatorConfig
from pgr.library.simulation.settings import RunSpec
from pgr.library.simulation.single import simulate
from pgr.studies.consistency import simulate_landmark_run
from pgr.studies.dataset_runs import run_mrclam, run_mrclam_team, run_victoria_park
from pgr.studies.reproduction.study import Context, Figure, Output, Row, Section, Study, section

__all__ = [
    "run",
    "circle_features",
    "closed_loop_from_stopping_starts",
    "datasets_missing",
    "ekf_slam_consistency",
    "fig6_11_closed_loop",
    "mrclam_dataset6",
    "victoria_park_whole_run",
]

TITLE = "Section 6.3: EKF-SLAM, the closed loop and real data"

CAR = Car(0.256, math.pi / 6)
GAINS = PGROriginGains(2, 0.5, 0.1, 0.1)
#: the starts of Figs. 5.3/5.4 (outside D1 and D2): each stops on a singular surface without switching
STARTS = [
    (-4.0, 3.0, 5 * math.pi / 6),
    (-3.0, -2.0, -2.0),
    (-4.0, 1.0, 2.8),
    (-2.0, 3.5, 2.2),
    (3.0, 2.5, 0.6 - math.pi),
    (4.0, -2.0, -0.4 + math.pi),
    (2.5, -3.5, -0.9 + math.pi),
    (3.5, 1.0, 0.2 - math.pi),
]


def _site_for(paths: list[np.ndarray], seed: int = 7, clearance: float = 0.45) -> Site:
    """A field of 115 mm pipes on a jittered 1.6 m grid, none closer than ``clearance`` to a path."""
    rng = np.random.default_rng(seed)
    pts = []
    for gx in np.arange(-5.6, 5.7, 1.6):
        for gy in np.arange(-4.4, 4.5, 1.6):
            p = np.array([gx, gy]) + rng.uniform(-0.4, 0.4, 2)
            if np.hypot(*p) < 0.6:
                continue
            if all(np.min(np.hypot(q[:, 0] - p[0], q[:, 1] - p[1])) > clearance for q in paths):
                pts.append([p[0], p[1], 0.0575])
    return Site(pipes=pts)


def _nees_study(runs: int, steps: int) -> np.ndarray:
    """Pose NEES of the filter on a simulated unicycle with known association."""
    return np.array([simulate_landmark_run(seed, "known", steps)[0] for seed in range(runs)])


def run(ctx: Context, quick: bool) -> Section:
    """The section "Section 6.3", its studies in the order of the report; the real datasets are looked for
    in ``ctx.data_dir`` (:func:`pgr.library.datasets.loaders.find_data_dir`)."""
    studies = [
        fig6_11_closed_loop(ctx),
        closed_loop_from_stopping_starts(quick),
        circle_features(quick),
        ekf_slam_consistency(quick),
    ]
    data = find_data_dir(ctx.data_dir)
    if data is None:
        return section(TITLE, [*studies, datasets_missing()])
    if quick:
        studies.append(Study.of(["*Quick mode: Victoria Park is skipped and MRCLAM runs robot 1 only.*", ""]))
    studies.append(victoria_park_whole_run(data / "victoria_park", quick))
    studies.append(mrclam_dataset6(data / "mrclam" / "MRCLAM_Dataset6", quick))
    return section(TITLE, studies)


def fig6_11_closed_loop(ctx: Context) -> Study:
    """Fig. 6.11: the shipped scenario ``fig6-11-closed-loop``, PGR-O on the EKF-SLAM estimate."""
    sc = ctx.scenario("fig6-11-closed-loop")
    r = ctx.run_scenario(sc)
    m = r.estimate.metrics
    figure = Figure(
        "figures/fig6-11.png", "closed_loop", (r, "Fig. 6.11: PGR-O on the EKF-SLAM estimate, Fig. 5.5 start")
    )
    rows = [
        Row(
            "Fig. 6.11: closed loop PGR-O + EKF-SLAM reaches the goal",
            "yes (Section 6.6 experiments)",
            f"{r.outcome}, {r.event_counts.get('gain_switch', 0)} switch, true error "
            f"{m['final_true_position_error_m'] * 1e3:.1f} mm",
            "",
            "agrees" if r.outcome == "converged" else "differs",
        )
    ]
    body = [
        "### Fig. 6.11: PGR-O driven by the EKF-SLAM estimate",
        "",
        "`pgr run fig6-11-closed-loop` (shipped scenario): the car of Chapter 6 from the Fig. 5.5 start,"
        " ten 115 mm pipes, a URG-04LX (240 deg, 0.35 deg steps, 4 m, 1 cm noise) 0.2 m ahead of the rear"
        " axle, odometry noise 5 mm/s and 0.5 deg, unknown association (JCBB). The controller sees only"
        " the estimate; the stop on S1 is detected on the estimate and lambda2 is switched by (5-4).",
        "",
        f"- outcome **{r.outcome}** at t = {r.time:.1f} s after {r.event_counts.get('gain_switch', 0)} switch;"
        f" true final error {m['final_true_position_error_m'] * 1e3:.1f} mm and"
        f" {math.degrees(m['final_true_heading_error_rad']):.2f} deg (the run ends when the *estimate* is"
        " within 10 mm and 0.05 rad of the goal, so the true error is the tolerance plus the estimate's error);",
        f"- estimate error RMS {m['estimate_rmse_m'] * 1e3:.1f} mm, max {m['estimate_max_error_m'] * 1e3:.1f} mm;"
        f" map: {m['map_matched']} of {len(sc.estimation.site.pipes)} pipes, RMS error"
        f" {m['map_rmse_m'] * 1e3:.1f} mm, {m['map_spurious']} spurious.",
        "",
        "![Fig. 6.11](figures/fig6-11.png)",
        "",
    ]
    return Study.of(body, rows, [figure])


def closed_loop_from_stopping_starts(quick: bool) -> Study:
    """The starts of Figs. 5.3/5.4 (each stops without switching) with EKF-SLAM and lambda2 switching."""
    starts = STARTS[:4] if quick else STARTS
    sw = SwitchingConfig("lambda2", 0.03)
    term = Termination(0.01, 0.05)
    truth = [
        simulate(RunSpec(CAR, GAINS, duration=400, control_period=0.05, termination=term, switching=sw), s)
        for s in starts
    ]
    site = _site_for([np.column_stack([t.x, t.y]) for t in truth])
    spec = EstimationSpec(LaserParams(mount=(0.2, 0.0, 0.0)), site, EstimatorConfig(seed=2))
    tab = [
        "| start (m, m, rad) | truth in the loop | EKF-SLAM in the loop | switches | true final error (mm, deg) |"
        " estimate RMS (mm) | map: matched / spurious, RMS (mm) |",
        "|---|---|---|---|---|---|---|",
    ]
    n_ok = 0
    n_truth = sum(t.outcome == "converged" for t in truth)
    runs = []
    for s, tr in zip(starts, truth, strict=True):
        rr = simulate_closed_loop(
            RunSpec(CAR, GAINS, duration=400, control_period=0.05, termination=term, switching=sw), s, spec
        )
        runs.append(rr)
        mm = rr.estimate.metrics
        stalled = " (stalled within 50 mm)" if "stalled" in rr.message else ""
        n_ok += rr.outcome == "converged" and rr.event_counts.get("gain_switch", 0) >= 1
        tab.append(
            f"| ({s[0]:g}, {s[1]:g}, {s[2]:.2f}) | {tr.outcome}, {tr.event_counts.get('gain_switch', 0)} sw |"
            f" {rr.outcome}{stalled} | {rr.event_counts.get('gain_switch', 0)} |"
            f" {mm['final_true_position_error_m'] * 1e3:.1f}, {math.degrees(mm['final_true_heading_error_rad']):.2f} |"
            f" {mm['estimate_rmse_m'] * 1e3:.1f} | {mm['map_matched']} / {mm['map_spurious']},"
            f" {mm['map_rmse_m'] * 1e3:.1f} |"
        )
    figure = Figure("figures/closed-loop-starts.png", "closed_loop_starts", (starts, runs, site.pipes))
    rows = [
        Row(
            "Closed loop from starts that need a switch (Figs. 5.3/5.4 starts)",
            "(not studied)",
            f"{n_ok} of {len(starts)} switch and converge (truth in the loop: {n_truth})",
            "",
            "new",
        )
    ]
    body = [
        f"#### {len(starts)} starts that stop on a singular surface without switching",
        "",
        "A run also ends when the car stalls with its estimate within 50 mm of the goal (five times the 10 mm"
        " tolerance; near the goal u1 vanishes before a residual heading error does). The single-run simulator"
        " with the truth in the loop has no such rule: its 'stopped' can be such a stall close to the goal.",
        "",
        f"A site of {len(site.pipes)} pipes on a jittered 1.6 m grid (none within 0.45 m of a path),"
        " the same laser and filter, lambda2 switching with u1' = 30 mm/s.",
        "",
        *tab,
        "",
        "![closed loop starts](figures/closed-loop-starts.png)",
        "",
    ]
    return Study.of(body, rows, [figure])


def circle_features(quick: bool) -> Study:
    """Circle features of a 115 mm pipe from the laser: detection rate, centre error, false positives."""
    t0 = time.perf_counter()
    ev = evaluate_extractor(scans=60 if quick else 200, known_radius=None)
    evk = evaluate_extractor(scans=60 if quick else 200, known_radius=0.0575)
    figure = Figure("figures/circle-features.png", "circle_features", (ev, evk))
    fp = max(e["false_positives_per_scan"] for e in ev + evk)
    ftab = [
        "| noise (mm) | range (m) | detection | centre error, free radius (mm) | known radius (mm) |",
        "|---|---|---|---|---|",
    ]
    for e, k in zip(ev, evk, strict=True):
        ftab.append(
            f"| {e['noise_m'] * 1e3:g} | {e['range_m']:g} | {e['detection_rate']:.2f} | {e['centre_error_mm']:.1f} |"
            f" {k['centre_error_mm']:.1f} |"
        )
    rows = [
        Row("Circle features: false positives from walls and corners", "(not given)", f"{fp:.3f} per scan", "", "new")
    ]
    body = [
        "### Circle features from the laser (the method [34] cites)",
        "",
        "Segmentation at adaptive range jumps, the inscribed-angle-variance test (mean 90-140 deg, spread"
        " below 8.6 deg plus the spread the range noise alone explains), a Kasa + Gauss-Newton circle fit, the"
        " radius filter (30-120 mm), and two tests of an object standing in front (both neighbour beams"
        " farther or empty, and not at the range limit). Each scan: one pipe at the given range and a random"
        f" bearing, two walls meeting in a corner and a short L-shaped corner ({'60' if quick else '200'} scans"
        f" per cell; {time.perf_counter() - t0:.1f} s).",
        "",
        *ftab,
        "",
        f"False positives from the walls and corners: at most {fp:.3f} per scan in any cell. Refitting the"
        " centre with the known 57.5 mm radius halves the centre error at 1 m.",
        "",
        "![circle features](figures/circle-features.png)",
        "",
    ]
    return Study.of(body, rows, [figure])


def ekf_slam_consistency(quick: bool) -> Study:
    """The average pose NEES of the filter over Monte-Carlo runs with known association, and its 95 % band."""
    from scipy.stats import chi2

    runs, steps = (6, 600) if quick else (20, 1500)
    N = _nees_study(runs, steps)
    lo, hi = chi2.ppf([0.025, 0.975], 3 * runs) / runs
    mean_t = N.mean(axis=0)
    inside = float(np.mean((mean_t[100:] > lo) & (mean_t[100:] < hi)))
    figure = Figure("figures/nees.png", "nees", (np.arange(steps) * 0.05, mean_t, (lo, hi), runs))
    rows = [
        Row(
            "EKF-SLAM consistency: average pose NEES (3 expected)",
            "(not given)",
            f"{mean_t[100:].mean():.2f}; {100 * inside:.0f} % of steps in the 95 % band",
            "",
            "new",
        )
    ]
    body = [
        "### Consistency",
        "",
        f"{runs} Monte-Carlo runs of a unicycle among 25 landmarks (odometry noise 0.1 m/s and 0.05 rad/s,"
        " range-bearing noise 0.1 m and 0.01 rad, known association): the average pose NEES is"
        f" {mean_t[100:].mean():.2f} (3 for a consistent filter); {100 * inside:.0f} % of the steps lie in"
        f" the 95 % band [{lo:.2f}, {hi:.2f}].",
        "",
        "![NEES](figures/nees.png)",
        "",
    ]
    return Study.of(body, rows, [figure])


def datasets_missing() -> Study:
    """Where the real datasets should be, when they are not found."""
    return Study.of(
        [
            "### Real datasets",
            "",
            "Not found: pass `--data DIR` (a folder with `victoria_park/` and `mrclam/MRCLAM_Dataset6/`) or"
            " set `PGR_DATA_DIR`; see docs/data.md for where to obtain them.",
            "",
        ]
    )


def victoria_park_whole_run(vp: Path, quick: bool) -> Study | None:
    """Victoria Park (ACFR), the whole run, against GPS, and its outputs in ``slam-victoria-park/`` (those of
    ``pgr slam victoria-park``); ``None`` in quick mode or without the data."""
    if not (vp / "aa3_dr.mat").is_file() or quick:
        return None
    data_vp = load_victoria_park(vp)
    run_vp = run_victoria_park(data_vp)
    run_is = run_victoria_park(data_vp, backend="isam2") if _have_gtsam() else None
    figure = Figure("figures/victoria-park.png", "slam", (run_vp,), {"reference_label": "GPS"})
    output = Output("slam-victoria-park", "slam_outputs", (run_vp,))
    # the counts of the outputs' summary.json
    s = {
        "steps": int(run_vp.counts.get("predictions", 0)),
        "scans": int(run_vp.counts.get("scans", 0)),
        "landmarks": int(run_vp.landmarks.shape[0]),
    }
    mv = run_vp.metrics
    rows = [
        Row(
            "Victoria Park, whole run: path RMS error against GPS",
            "(not in the dissertation)",
            f"{mv['position_rmse_m']:.2f} m ({s['landmarks']} trees mapped)",
            f"dead reckoning {mv['dead_reckoning_rmse_m']:.1f} m",
            "new",
        )
    ]
    if run_is is not None:
        rows.append(
            Row(
                "Victoria Park, whole run, iSAM2: path RMS error against GPS",
                "(not in the dissertation)",
                f"{run_is.metrics['position_rmse_m']:.2f} m in {run_is.seconds:.0f} s",
                f"EKF {mv['position_rmse_m']:.2f} m in {run_vp.seconds:.0f} s",
                "new",
            )
        )
    body = [
        "### Victoria Park (ACFR): the whole run",
        "",
        "`pgr slam victoria-park DATA/victoria_park --out DIR`: the car model (6-10) with the laser offsets"
        " a = 3.78 m, b = 0.5 m and the encoder offset H = 0.76 m, the tree detections of the dataset"
        " (range, bearing; up to 30 m), unknown association by JCBB, new trees after two sightings.",
        "",
        f"- {s['steps']} filter steps ({run_vp.t.size} odometry records, {s['scans']} scans) in"
        f" **{run_vp.seconds:.1f} s**; {s['landmarks']} trees in the map;",
        f"- path RMS error against the {mv['gps_fixes']} GPS fixes **{mv['position_rmse_m']:.2f} m** (median"
        f" {mv['position_error_median_m']:.2f} m, 95th percentile {mv['position_error_p95_m']:.2f} m) after the"
        f" rigid fit ({mv['alignment_rotation_deg']:.2f} deg, translation"
        f" ({mv['alignment_translation_m'][0]:.2f}, {mv['alignment_translation_m'][1]:.2f}) m);"
        f' {mv["gps_jumps_rejected"]} GPS jumps (a fix 10 m from the median of its neighbours; info.txt: "the'
        f' gps unit was failing") are left out; over all fixes {mv["position_rmse_all_fixes_m"]:.2f} m; in the'
        f" start frame without a fit {mv['position_rmse_anchored_m']:.2f} m;",
        f"- dead reckoning, same model and fit: {mv['dead_reckoning_rmse_m']:.1f} m:"
        f" **{mv['improvement_over_dead_reckoning']:.0f} times** better with SLAM.",
        *(
            []
            if run_is is None
            else [
                f"- iSAM2 (`--backend isam2`, the same front end, every pose re-estimated with all readings; its"
                f" factors weighted by the noise their residuals show and the graph solved to its optimum after"
                f" the last reading, `VICTORIA_PARK_SMOOTHER`):"
                f" **{run_is.metrics['position_rmse_m']:.2f} m** under the same fit"
                f" ({run_is.metrics['position_rmse_online_m']:.2f} m for the estimate as it was available"
                f" online) in {run_is.seconds:.1f} s, against the EKF's {mv['position_rmse_m']:.2f} m in"
                f" {run_vp.seconds:.1f} s."
            ]
        ),
        "",
        "![Victoria Park](figures/victoria-park.png)",
        "",
    ]
    return Study.of(body, rows, [figure], [output])


def _have_gtsam() -> bool:
    try:
        import gtsam  # noqa: F401
    except ImportError:
        return False
    return True


def _cell(mode: str, r: object, key: str) -> str:
    """A cell of the side-by-side table: the metric to 3 decimals, "-" where the run did not happen or the
    metric has no meaning (the map of localisation, which holds the surveyed map)."""
    if key == "landmark_rmse_m" and mode == "localize":
        return "-"
    v = None if r is None else r.metrics.get(key)
    return "-" if v is None else f"{v:.3f}"


#: the MRCLAM runs of the side-by-side table: (mode, association)
MRCLAM_RUNS = (("slam", "known"), ("slam", "unknown"), ("localize", "known"))


def mrclam_dataset6(mr: Path, quick: bool) -> Study | None:
    """MRCLAM Dataset 6 (UTIAS): five robots (robot 1 in quick mode); SLAM with known and unknown association
    and localisation on the surveyed map, by the EKF and by iSAM2 side by side, beside dead reckoning, and the
    five robots in one iSAM2 (not in quick mode); ``None`` without the data."""
    if not (mr / "Barcodes.dat").is_file():
        return None
    smoother = _have_gtsam()
    backends = ("ekf", "isam2") if smoother else ("ekf",)
    robots = mrclam_robots(mr)[:1] if quick else mrclam_robots(mr)
    res, tab = _mrclam_side_by_side(mr, robots, backends, quick)
    figure = Figure(
        "figures/mrclam-robot1.png",
        "slam",
        (res[(1, "slam", "known", "ekf")],),
        {"reference_label": "Vicon", "aligned": False},
    )
    means = [
        "| run | EKF mean path (m) | iSAM2 mean path (m) |",
        "|---|---|---|",
    ]
    for mode, assoc in MRCLAM_RUNS:
        me, mi = _mean(res, mode, assoc, "ekf"), _mean(res, mode, assoc, "isam2")
        means.append(f"| {mode}, {assoc} | {me:.3f} | {'-' if mi is None else f'{mi:.3f}'} |")
    team_lines: list[str] = []
    team = None
    if smoother and not quick:
        team = run_mrclam_team(mr, robots)
        alone = {k: res[(k, "slam", "known", "isam2")].metrics["position_rmse_m"] for k in robots}
        team_lines = _team_lines(team, alone)
    body = [
        "### MRCLAM Dataset 6 (UTIAS): EKF and iSAM2 side by side, beside dead reckoning",
        "",
        "`pgr slam mrclam DATA/mrclam/MRCLAM_Dataset6 --robot K --association known|unknown [--mode localize]"
        " [--backend isam2] --out DIR`: the unicycle model on the logged (commanded) (v, omega), applied 0.2 s"
        " later at 0.92 of the speed and 0.97 of the turn rate, range-bearing readings of the 15 landmarks"
        " (readings of the other robots are skipped and counted), started at the Vicon pose (so the map frame"
        " is the ground-truth frame, no fit), errors against Vicon over the whole run; localisation holds the"
        " surveyed map. Settings chosen on Dataset 6 (`pgr.studies.dataset_runs`, `docs/performance.md`)."
        + (
            ""
            if smoother
            else " GTSAM is not installed here: the iSAM2 columns are empty (pip install '.[smoothing]')."
        ),
        "",
        *tab,
        "",
        *means,
        "",
        *team_lines,
        "![MRCLAM robot 1](figures/mrclam-robot1.png)",
        "",
    ]
    known = [r.metrics for (k, m, a, b), r in res.items() if (m, a, b) == ("slam", "known", "ekf")]
    unk = [r.metrics for (k, m, a, b), r in res.items() if (m, a, b) == ("slam", "unknown", "ekf")]
    rows = _mrclam_rows(known, unk)
    mi = _mean(res, "slam", "known", "isam2")
    team_mean = None if team is None else float(np.mean([r.metrics["position_rmse_m"] for r in team.runs]))
    if mi is not None:
        rows.append(
            Row(
                "MRCLAM Dataset 6, known association, iSAM2: path RMS error",
                "(not in the dissertation)",
                f"{mi:.2f} m mean" + ("" if team is None else f"; the robots in one smoother {team_mean:.2f} m"),
                f"EKF {_mean(res, 'slam', 'known', 'ekf'):.2f} m",
                "new",
            )
        )
    return Study.of(body, rows, [figure])


def _mrclam_side_by_side(mr: Path, robots: list[int], backends: tuple[str, ...], quick: bool) -> tuple[dict, list[str]]:
    """The runs of :data:`MRCLAM_RUNS` of each robot by each backend (in quick mode iSAM2 only for SLAM with
    known association), by (robot, mode, association, backend), and the lines of the side-by-side table."""
    tab = [
        "| robot | run | dead reckoning (m) | EKF path (m) | iSAM2 path (m) | EKF map (m) | iSAM2 map (m) |"
        " EKF heading (rad) | EKF s | iSAM2 s |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    res = {}
    for k in robots:
        d = load_mrclam(mr, k)
        for mode, assoc in MRCLAM_RUNS:
            for backend in backends:
                if quick and backend == "isam2" and (mode, assoc) != ("slam", "known"):
                    continue
                res[(k, mode, assoc, backend)] = run_mrclam(d, assoc, backend=backend, mode=mode)
            e, i = res[(k, mode, assoc, "ekf")], res.get((k, mode, assoc, "isam2"))

            cells = [_cell(mode, r, key) for key in ("position_rmse_m", "landmark_rmse_m") for r in (e, i)]
            tab.append(
                f"| {k} | {mode}, {assoc} | {e.metrics['dead_reckoning_rmse_m']:.3f} | {' | '.join(cells)} |"
                f" {_cell(mode, e, 'heading_rmse_rad')} | {e.seconds:.1f} |"
                f" {'-' if i is None else f'{i.seconds:.1f}'} |"
            )
    return res, tab


def _mean(res: dict, mode: str, assoc: str, backend: str, key: str = "position_rmse_m") -> float | None:
    """The mean of ``key`` over the robots' runs of (mode, association, backend) in ``res``; ``None`` if none ran."""
    v = [r.metrics[key] for (k, m, a, b), r in res.items() if (m, a, b) == (mode, assoc, backend)]
    return float(np.mean(v)) if v else None


def _team_lines(team: object, alone: dict[int, float]) -> list[str]:
    """The five robots in one smoother beside each robot's iSAM2 alone (path RMS errors ``alone`` by robot)."""
    return [
        "**The five robots in one smoother** (`pgr slam mrclam DATA/mrclam/MRCLAM_Dataset6 --robot all"
        " --backend isam2 --out DIR`): one iSAM2, one pose chain per robot from its own start pose, the"
        " landmarks shared, the readings fed in time order. A robot alone cannot observe the heading error"
        " its odometry made before its first landmark reading (the whole map turns with it); in the team"
        " the others' readings of the same landmarks observe it.",
        "",
        "| robot | iSAM2 alone (m) | iSAM2 team (m) |",
        "|---|---|---|",
        *[
            f"| {k} | {alone[k]:.3f} | {r.metrics['position_rmse_m']:.3f} |"
            for k, r in zip(team.robots, team.runs, strict=True)
        ],
        f"| mean | {np.mean(list(alone.values())):.3f} |"
        f" {np.mean([r.metrics['position_rmse_m'] for r in team.runs]):.3f} |",
        "",
        f"The team's map: landmark RMS {team.metrics['landmark_rmse_m']:.3f} m; {team.seconds:.1f} s for the"
        " five robots together.",
        "",
    ]


def _mrclam_rows(known: list[dict], unk: list[dict]) -> list[Row]:
    """The comparison rows of MRCLAM: mean errors, and how often SLAM beats dead reckoning."""
    better_known = sum(m_["position_rmse_m"] < m_["dead_reckoning_rmse_m"] for m_ in known)
    better_unk = sum(m_["position_rmse_m"] < m_["dead_reckoning_rmse_m"] for m_ in unk)
    return [
        Row(
            f"MRCLAM Dataset 6, known association: path RMS error ({len(known)} robot{'s' if len(known) != 1 else ''})",
            "(not in the dissertation)",
            f"{np.mean([m_['position_rmse_m'] for m_ in known]):.2f} m mean; landmarks"
            f" {np.mean([m_['landmark_rmse_m'] for m_ in known]):.2f} m",
            f"dead reckoning {np.mean([m_['dead_reckoning_rmse_m'] for m_ in known]):.2f} m",
            f"better than dead reckoning for {better_known} of {len(known)}",
        ),
        Row(
            f"MRCLAM Dataset 6, unknown association: path RMS error ({len(unk)} robot{'s' if len(unk) != 1 else ''})",
            "(not in the dissertation)",
            f"{np.mean([m_['position_rmse_m'] for m_ in unk]):.2f} m mean",
            "",
            f"better than dead reckoning for {better_unk} of {len(unk)}",
        ),
    ]
