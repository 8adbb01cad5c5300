"""``pgr run``: simulate one scenario file and write summary.json, trajectory.csv and the figures."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from pgr.app.cli._common import _FigureWorker


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``pgr run``."""
    r = subparsers.add_parser(
        "run",
        help="simulate one scenario file",
        description="Simulate one scenario (TOML) and write summary.json, trajectory.csv and "
        "trajectory.png into the output folder. 'pgr scenarios keys' lists the scenario keys.",
    )
    r.add_argument(
        "scenario", metavar="SCENARIO", help="scenario file (.toml) or the name of a shipped one (pgr scenarios list)"
    )
    r.add_argument("--out", required=True, metavar="DIR", help="output folder (created if needed)")
    r.add_argument("--no-figure", action="store_true", help="skip trajectory.png")
    r.set_defaults(func=_cmd_run)


def _cmd_run(args: argparse.Namespace) -> int:
    from pgr.app.config.scenario import load_scenario_or_builtin, run_scenario
    from pgr.app.writers.atomic import output_folder
    from pgr.app.writers.outputs import write_summary, write_trajectory_csv
    from pgr.app.writers.summaries import run_summary

    scenario = load_scenario_or_builtin(args.scenario)
    with output_folder(args.out) as out:
        worker = None if args.no_figure else _FigureWorker()
        try:
            t0 = time.perf_counter()
            result = run_scenario(scenario)
            wall = time.perf_counter() - t0
            if worker is not None:
                worker.draw(result, scenario.name, out / "trajectory.png", scenario)
            summary = run_summary(result, scenario, wall)
            write_summary(out / "summary.json", summary)
            write_trajectory_csv(out / "trajectory.csv", result)
            est = getattr(result, "estimate", None)
            if est is not None and est.scans.shape[0]:
                from pgr.app.writers.outputs import write_scans

                write_scans(out / "scans.npz", est, scenario.estimation.laser)
            if worker is not None:
                worker.finish()
        finally:
            if worker is not None:
                worker.cancel()
    out = Path(args.out)
    x, y, th = result.final_pose
    extra = ""
    if scenario.passage is not None:
        s = summary
        extra = (
            f", cross-track RMS {s['cross_track_rmse_m']:.4f} m, max {s['cross_track_max_m']:.4f} m"
            f" after {s['settle_time_s']:g} s, inside walls: {s['inside_walls']}"
        )
    print(
        f"{scenario.name}: {result.outcome} at t = {result.time:.2f} s, final pose "
        f"({x:.4f} m, {y:.4f} m, {th:.4f} rad){extra}; wrote {out}/"
    )
    return 0
