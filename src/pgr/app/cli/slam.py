"""``pgr slam``: pgr's EKF-SLAM, or the iSAM2 smoother (``--backend isam2``), offline on a real dataset
(``victoria-park``, ``mrclam``) or on a ROS 2 bag (``rosbag``), written as summary.json, path.csv,
map.csv and slam.png.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from pgr.app.cli._common import _Parser, use_agg

_BACKEND_HELP = (
    "ekf: pgr's EKF-SLAM (the default); isam2: every pose and reading smoothed incrementally by iSAM2 "
    "(GTSAM: the 'smoothing' extra, pip install 'pgr-regulator[smoothing]'), robust (Cauchy) range-bearing factors"
)


def _robot(text: str) -> int | str:
    """An argparse type: a robot number, or ``all`` (every robot of the dataset, in one smoother)."""
    if text == "all":
        return text
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a robot number or 'all'") from None


def _add_backend(p: argparse.ArgumentParser) -> None:
    p.add_argument("--backend", choices=("ekf", "isam2"), default="ekf", help=_BACKEND_HELP)


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``pgr slam`` with its datasets victoria-park, mrclam and rosbag."""
    sl = subparsers.add_parser(
        "slam",
        help="EKF-SLAM or iSAM2 smoothing on a real dataset (Victoria Park, MRCLAM) or a ROS 2 bag",
        description="Run pgr's EKF-SLAM (or, with --backend isam2, the iSAM2 smoother) over a dataset folder "
        "as shipped and write summary.json, path.csv, map.csv and slam.png. The data are not part of pgr: "
        "pass their folder.",
    )
    ssub = sl.add_subparsers(dest="dataset", metavar="DATASET", parser_class=_Parser, required=True)
    vp = ssub.add_parser("victoria-park", help="the ACFR Victoria Park run (car-like, tree detections)")
    vp.add_argument("data_dir", metavar="DATA_DIR", help="folder with aa3_dr.mat, aa3_gpsx.mat, detections/")
    vp.add_argument("--out", required=True, metavar="DIR")
    vp.add_argument("--no-figure", action="store_true")
    _add_backend(vp)
    vp.set_defaults(func=_cmd_slam)
    mr = ssub.add_parser("mrclam", help="one robot of an UTIAS MRCLAM dataset (unicycle, 15 landmarks)")
    mr.add_argument("data_dir", metavar="DATA_DIR", help="an MRCLAM_Dataset folder (Robot*_*.dat, Barcodes.dat)")
    mr.add_argument(
        "--robot",
        type=_robot,
        required=True,
        metavar="K",
        help="robot number (1-5 in Dataset 6), or 'all': every robot in one iSAM2 with the landmarks shared "
        "(--backend isam2, known association, slam; one folder robotK/ per robot and a summary.json of the team)",
    )
    mr.add_argument(
        "--association",
        choices=("known", "unknown"),
        default="known",
        help="known: landmark identities from the barcodes; unknown: JCBB on the measurements",
    )
    mr.add_argument(
        "--mode",
        choices=("slam", "localize"),
        default="slam",
        help="slam: map and path (the default); localize: the surveyed map (Landmark_Groundtruth.dat) given, "
        "only the pose estimated",
    )
    mr.add_argument("--out", required=True, metavar="DIR")
    mr.add_argument("--no-figure", action="store_true")
    _add_backend(mr)
    mr.set_defaults(func=_cmd_slam)
    rb = ssub.add_parser("rosbag", help="a ROS 2 bag with sensor_msgs/LaserScan and nav_msgs/Odometry")
    rb.add_argument("bag", metavar="BAG_DIR")
    rb.add_argument("--out", required=True, metavar="DIR")
    rb.add_argument("--scan-topic", default="/scan")
    rb.add_argument("--odom-topic", default="/odom")
    rb.add_argument("--no-figure", action="store_true")
    _add_backend(rb)
    rb.set_defaults(func=_cmd_slam_rosbag)


def _draw(run, path: Path) -> None:
    """``slam.png``: the run against its reference (:func:`pgr.app.plotting.slam.slam_figure`, what
    ``run.plot()`` draws)."""
    use_agg()
    from pgr.app.plotting.slam import slam_figure

    slam_figure(run, path)


def _cmd_slam(args: argparse.Namespace) -> int:
    """``pgr slam victoria-park`` and ``pgr slam mrclam``."""
    from pgr.app.writers.atomic import output_folder
    from pgr.app.writers.slam_outputs import write_slam_outputs
    from pgr.library.datasets.loaders import load_mrclam, load_victoria_park
    from pgr.studies.dataset_runs import run_mrclam, run_victoria_park

    if args.backend == "isam2":
        from pgr.library.estimation.smoothing import require_gtsam

        require_gtsam()  # before reading anything: one line if GTSAM is missing
    if args.dataset == "mrclam" and args.robot == "all":
        return _cmd_slam_team(args)
    with output_folder(args.out) as out:
        if args.dataset == "victoria-park":
            run = run_victoria_park(load_victoria_park(args.data_dir), backend=args.backend)
        else:
            run = run_mrclam(
                load_mrclam(args.data_dir, args.robot),
                association=args.association,
                backend=args.backend,
                mode=args.mode,
            )
        s = write_slam_outputs(run, out)
        if not args.no_figure:
            _draw(run, out / "slam.png")
    out = Path(args.out)
    line = (
        f"{run.dataset} ({run.backend}): position RMS error {s['position_rmse_m']:.3f} m (dead reckoning "
        f"{s['dead_reckoning_rmse_m']:.3f} m), {s['landmarks']} landmarks, {s['steps']} steps in {s['seconds']:.1f} s"
    )
    if "landmark_rmse_m" in s and s.get("mode") != "localize":  # localisation holds the surveyed map
        line += f"; landmark RMS error {s['landmark_rmse_m']:.3f} m"
    print(line)
    print(f"wrote {out / 'summary.json'}")
    return 0


def _cmd_slam_team(args: argparse.Namespace) -> int:
    """``pgr slam mrclam DIR --robot all``: every robot of the dataset in one smoother."""
    from pgr.app.writers.atomic import output_folder
    from pgr.app.writers.outputs import write_summary
    from pgr.app.writers.slam_outputs import write_slam_outputs
    from pgr.library.datasets.loaders import load_mrclam, mrclam_robots
    from pgr.library.errors import ParameterError
    from pgr.studies.dataset_runs import run_mrclam_team

    if args.backend != "isam2" or args.association != "known" or args.mode != "slam":
        raise ParameterError(
            "--robot",
            "all",
            "with --backend isam2 --association known --mode slam (the team is one iSAM2 with the landmarks shared)",
        )
    data = [load_mrclam(args.data_dir, k) for k in (mrclam_robots(args.data_dir) or [1])]  # none: its one line
    with output_folder(args.out) as out:
        team = run_mrclam_team(data)
        per = []
        for k, run in zip(team.robots, team.runs, strict=True):
            sub = out / f"robot{k}"
            sub.mkdir()
            s = write_slam_outputs(run, sub)
            if not args.no_figure:
                _draw(run, sub / "slam.png")
            per.append({"robot": k, "folder": sub.name, **s})
        write_summary(
            out / "summary.json", {"dataset": "mrclam-team-known", "backend": "isam2", **team.metrics, "per_robot": per}
        )
    m = team.metrics
    print(
        "mrclam team (isam2): position RMS error "
        + ", ".join(f"robot {k} {v:.3f} m" for k, v in zip(m["robots"], m["position_rmse_m"], strict=True))
        + f" (mean {m['position_rmse_mean_m']:.3f} m); landmark RMS error {m['landmark_rmse_m']:.3f} m"
        + f"; {m['seconds']:.1f} s"
    )
    print(f"wrote {Path(args.out) / 'summary.json'}")
    return 0


def _cmd_slam_rosbag(args: argparse.Namespace) -> int:
    """``pgr slam rosbag``."""
    from pgr.app.writers.atomic import output_folder
    from pgr.library.errors import require_extra

    require_extra("rosbags", "ros", "pgr slam rosbag")  # before any work: one line without the extra
    from pgr.app.writers.slam_outputs import write_slam_outputs
    from pgr.studies.dataset_runs import slam_from_bag

    if args.backend == "isam2":
        from pgr.library.estimation.smoothing import require_gtsam

        require_gtsam()
    with output_folder(args.out) as out:
        run = slam_from_bag(args.bag, args.scan_topic, args.odom_topic, backend=args.backend)
        s = write_slam_outputs(run, out)
        if not args.no_figure:
            _draw(run, out / "slam.png")
    out = Path(args.out)
    print(
        f"rosbag ({run.backend}): position RMS error {s['position_rmse_m']:.3f} m against {run.metrics['reference']} "
        f"(dead reckoning {s['dead_reckoning_rmse_m']:.3f} m), {s['landmarks']} landmarks; wrote {out}/"
    )
    return 0
