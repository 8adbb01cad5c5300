"""``pgr compare``: PGR-O (the scenario's strategy and the complete strategy) beside the classical
posture laws on the scenario's ``[atlas]`` grid, with the Reeds-Shepp length as the yardstick."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pgr.app.cli._common import declared, use_agg
from pgr.library.resources import THREADS


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``pgr compare``."""
    cp = subparsers.add_parser(
        "compare",
        help="PGR-O beside the polar, graceful and Reeds-Shepp + pure pursuit controllers on an [atlas] grid",
        description="Run pgr-paper (the scenario's [switching] strategy), pgr-complete, polar (Aicardi et al. "
        "1995), graceful (Park and Kuipers 2011) and reeds-shepp-pursuit from every start of the scenario's "
        "[atlas] grid with the same robot, steering limit, horizon and tolerances. Writes DIR/summary.json "
        "(controllers: success_fraction, median/p95 time, median/p95 path length over the Reeds-Shepp length, "
        "median reversals, max steering, median final errors), DIR/compare.npz (per start) and two figures.",
    )
    cp.add_argument("scenario", help="scenario file (.toml) or the name of a shipped one")
    cp.add_argument("--out", required=True, metavar="DIR")
    cp.add_argument(
        "--threads",
        type=declared(THREADS),
        default=None,
        help=f"threads of the C engine ({THREADS.allowed}; default: all cores)",
    )
    cp.add_argument(
        "--controllers",
        default=None,
        metavar="A,B",
        help="a comma-separated subset (default: all five)",
    )
    cp.add_argument("--no-figures", action="store_true")
    cp.set_defaults(func=_cmd_compare)


def _cmd_compare(args: argparse.Namespace) -> int:
    import numpy as np

    from pgr.app.cli.atlas import _grid_of
    from pgr.app.config.scenario import load_scenario_or_builtin
    from pgr.app.writers.atomic import output_folder
    from pgr.app.writers.outputs import write_summary
    from pgr.library.errors import PgrError
    from pgr.library.geometry.pose import to_frame
    from pgr.studies.compare import CONTROLLERS, compare_controllers, controller_metrics, reeds_shepp_lengths

    sc = load_scenario_or_builtin(args.scenario)
    grid = _grid_of(sc)
    names = CONTROLLERS if args.controllers is None else tuple(c.strip() for c in args.controllers.split(","))
    bad = [c for c in names if c not in CONTROLLERS]
    if bad:
        raise PgrError(f"--controllers {','.join(bad)}: unknown (allowed: {', '.join(CONTROLLERS)})")
    with output_folder(args.out) as out:
        xs, ys, ts = grid.axes()
        starts = np.stack(np.meshgrid(xs, ys, ts, indexing="ij"), axis=-1).reshape(-1, 3)
        local = to_frame(starts, sc.goal)  # every controller drives to the origin of the goal's frame
        runs = compare_controllers(
            sc.spec.replace(goal=(0.0, 0.0, 0.0)),  # the starts are in the goal's frame already
            local,
            controllers=names,
            threads=args.threads,
            progress=lambda n: print(f"pgr compare: {n} on {len(starts):,} starts", file=sys.stderr),
        )
        yard = reeds_shepp_lengths(sc.model, local)
        summary = {
            "scenario": sc.name,
            "starts": int(len(starts)),
            "grid": {"x": list(grid.x), "y": list(grid.y), "theta": list(grid.theta)},
            "goal": list(sc.goal),
            "model": sc.model.to_dict(),
            "gains": sc.gains.to_dict(),
            "paper_strategy": sc.switching.strategy,
            "duration_s": sc.duration,
            "control_period_s": sc.control_period,
            "position_tolerance_m": sc.termination.position_tolerance,
            "heading_tolerance_rad": sc.termination.heading_tolerance,
            "yardstick": "Reeds-Shepp length (OMPL) with the car's minimum turning radius"
            if sc.model.min_turning_radius > 0
            else "straight-line distance (the robot turns on the spot)",
            "controllers": {n: controller_metrics(r, yard) for n, r in runs.items()},
        }
        np.savez_compressed(
            out / "compare.npz",
            starts=starts,
            yardstick=yard,
            **{
                f"{n}.{k}": getattr(r, k)
                for n, r in runs.items()
                for k in ("converged", "time", "path_length", "reversals")
            },
        )
        if not args.no_figures:
            use_agg()  # the CLI draws into files
            from pgr.app.plotting.compare import save_compare_figures

            save_compare_figures(
                runs,
                yard,
                grid.shape,
                xs,
                ys,
                out,
                f"{sc.name}: {len(starts):,} starts, {sc.duration:g} s, arrival within "
                f"{sc.termination.position_tolerance:g} m and {sc.termination.heading_tolerance:g} rad",
                f"{sc.name}: the same starts, the same steering limit",
            )
        write_summary(out / "summary.json", summary)
    out = Path(args.out)
    for n, m in summary["controllers"].items():
        t = m["median_time_s"]
        pr = m["median_path_ratio"]
        print(
            f"{n:>20}: {100 * m['success_fraction']:5.1f} % arrive, median time "
            f"{'-' if t is None else f'{t:.1f} s'}, median path ratio {'-' if pr is None else f'{pr:.2f}'}"
        )
    print(f"wrote {out}/")
    return 0
