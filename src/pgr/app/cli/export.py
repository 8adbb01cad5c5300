"""``pgr export``: a run folder (pgr run, pgr mission or pgr slam) as a ROS 2 bag in MCAP storage."""

from __future__ import annotations

import argparse


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``pgr export``."""
    ex = subparsers.add_parser(
        "export",
        help="export a run folder to a ROS 2 bag (MCAP) for Foxglove or ros2 bag play",
        description="Read the output folder of pgr run, pgr mission or pgr slam and write a ROS 2 bag in MCAP "
        "storage (zstd chunks, REP 105 frames map -> odom -> base_link -> laser): /odom, /odometry/filtered, "
        "/ground_truth, /dead_reckoning, /tf, /tf_static (transient-local), /scan, /cmd_vel (TwistStamped), "
        "/cmd_vel_unstamped, /ackermann_cmd, /landmarks. Needs the 'ros' extra (rosbags).",
    )
    ex.add_argument("run_dir", metavar="RUN_DIR")
    ex.add_argument("--out", required=True, metavar="BAG_DIR", help="the bag folder (must not exist)")
    ex.set_defaults(func=_cmd_export)


def _cmd_export(args: argparse.Namespace) -> int:
    from pgr.app.writers.atomic import output_folder
    from pgr.app.writers.rosbag import export_run
    from pgr.library.errors import require_extra

    require_extra("rosbags", "ros", "pgr export")  # before any work: one line without the extra

    with output_folder(args.out, replace=False, create=False) as bag:  # rosbag2 creates its folder
        counts = export_run(args.run_dir, bag)
    print(f"wrote {args.out} (MCAP): " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))
    return 0
