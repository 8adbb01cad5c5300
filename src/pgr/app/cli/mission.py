"""``pgr mission``: check and drive a survey mission (every pipe in turn, EKF-SLAM in the loop) and
write summary.json, goals.csv, trajectory.csv, scans.npz, mission.png, mission-approaches.png and
mission.gif.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from pgr.app.cli._common import declared, use_agg
from pgr.library.resources import FRAMES

#: the columns of goals.csv
GOALS_COLUMNS = (
    "name",
    "outcome",
    "within_tolerance",
    "position_error_m",
    "heading_error_rad",
    "time_s",
    "distance_m",
    "stops",
    "switches",
    "landmark",
)


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``pgr mission``."""
    mi = subparsers.add_parser(
        "mission",
        help="drive a survey mission: every pipe in turn, localised by EKF-SLAM",
        description="Check the mission (impossible goals are refused before driving), drive it, and write "
        "summary.json, goals.csv, trajectory.csv, scans.npz, mission.png, mission-approaches.png and mission.gif. "
        "Exit code 1 when a "
        "goal is not reached within the mission's tolerances.",
    )
    mi.add_argument(
        "mission", metavar="MISSION", help="mission file (.toml) or the name of a shipped one (pgr scenarios list)"
    )
    mi.add_argument("--out", required=True, metavar="DIR")
    mi.add_argument("--no-figure", action="store_true", help="skip mission.png, mission-approaches.png and mission.gif")
    mi.add_argument("--no-animation", action="store_true", help="skip mission.gif")
    mi.add_argument("--frames", type=declared(FRAMES), default=120, help=f"frames of mission.gif ({FRAMES.allowed})")
    mi.set_defaults(func=_cmd_mission)


def _cmd_mission(args: argparse.Namespace) -> int:
    """Exit code 0 on success, 1 when a goal is not reached within the tolerances."""
    from pgr.app.config import shipped
    from pgr.app.config.mission import load_mission
    from pgr.app.writers.atomic import output_folder
    from pgr.app.writers.outputs import write_csv, write_scans, write_summary, write_trajectory_csv
    from pgr.app.writers.summaries import mission_summary
    from pgr.studies.mission import run_mission

    mission = load_mission(shipped.resolve(args.mission, "mission"))  # refuses impossible goals before driving
    with output_folder(args.out) as out:
        t0 = time.perf_counter()
        res = run_mission(mission)
        wall = time.perf_counter() - t0
        summary = mission_summary(mission, res, wall)
        write_summary(out / "summary.json", summary)
        write_trajectory_csv(out / "trajectory.csv", res)
        write_scans(out / "scans.npz", res.estimate, mission.spec.laser)
        write_csv(
            out / "goals.csv",
            GOALS_COLUMNS,
            [
                (
                    g["name"],
                    g["outcome"],
                    g["within_tolerance"],
                    f"{g['position_error_m']:.6f}",
                    f"{g['heading_error_rad']:.6f}",
                    f"{g['time_s']:.3f}",
                    f"{g['distance_m']:.3f}",
                    g["stops"],
                    g["switches"],
                    g["landmark"],
                )
                for g in summary["goals"]
            ],
        )
        if not args.no_figure:
            use_agg()  # the CLI draws into files
            from pgr.app.plotting import save
            from pgr.app.plotting.mission import mission_animation, mission_approaches, mission_figure

            save(mission_figure(mission, res, summary), out / "mission.png")
            save(mission_approaches(mission, res, summary), out / "mission-approaches.png")
            if not args.no_animation:
                mission_animation(mission, res, out / "mission.gif", frames=args.frames)
    out = Path(args.out)
    worst = max(g["position_error_m"] for g in summary["goals"])
    n = len(summary["goals"])
    line = (
        f"{mission.name}: {'success' if summary['success'] else 'FAILED'}; {n} goal{'s' if n != 1 else ''}, "
        f"{summary['total_time_s']:.1f} s, worst true error {worst * 1e3:.1f} mm"
    )
    if summary["failed_goal"]:
        fg = summary["failed_goal"]
        line += f"; {fg['name']} {fg['outcome']}: {fg['reason']}"
    print(line)
    print(f"wrote {out}/")
    return 0 if summary["success"] else 1
