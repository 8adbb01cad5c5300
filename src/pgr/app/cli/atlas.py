"""``pgr atlas``: PGR-O from every start of a scenario's ``[atlas]`` grid with the batch engine
(optionally on a Dask cluster), written as atlas.npz, summary.json and the outcome figures, with the
strategy and steering-limit comparisons on a coarse sub-grid.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

from pgr.app.cli._common import _progress_printer, declared, use_agg
from pgr.app.writers.summaries import switching_block
from pgr.library.errors import PgrError
from pgr.library.resources import CHUNK_STARTS, CONNECT_TIMEOUT, THREADS


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``pgr atlas``."""
    at = subparsers.add_parser(
        "atlas",
        help="simulate a grid of starts with the batch engine: outcome maps and fractions",
        description="Run PGR-O from every start of the scenario's [atlas] grid (x, y, theta = [min, max, count]) "
        "with the full hybrid behaviour (saturation, stops, switching) and write DIR/atlas.npz (per-start "
        "outcome, time, stops, switches, final pose, with the axes and parameters), DIR/summary.json and figures.",
    )
    at.add_argument("scenario", help="scenario file (.toml) or the name of a shipped one")
    at.add_argument("--out", required=True, metavar="DIR")
    at.add_argument(
        "--threads",
        type=declared(THREADS),
        default=None,
        help=f"threads of the C engine ({THREADS.allowed}; default: all cores)",
    )
    at.add_argument("--engine", choices=("auto", "c", "numpy"), default=None, help="overrides [atlas] engine")
    at.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="a Dask distributed scheduler (tcp://host:port): chunks of starts become tasks there",
    )
    at.add_argument(
        "--connect-timeout",
        type=declared(CONNECT_TIMEOUT),
        default=10.0,
        help=f"seconds to wait for the scheduler ({CONNECT_TIMEOUT.allowed})",
    )
    at.add_argument(
        "--chunk-starts",
        type=declared(CHUNK_STARTS),
        default=262_144,
        help=f"starts per chunk, memory per worker ({CHUNK_STARTS.allowed})",
    )
    at.add_argument("--progress", action="store_true", help="progress bar even when stderr is not a terminal")
    at.add_argument("--no-figures", action="store_true")
    at.add_argument("--no-compare", action="store_true", help="skip the strategy and steering-limit comparisons")
    at.set_defaults(func=_cmd_atlas)


def _cmd_atlas(args: argparse.Namespace) -> int:
    from pgr.app.config.scenario import load_scenario_or_builtin
    from pgr.app.writers.atomic import output_folder
    from pgr.app.writers.outputs import write_summary
    from pgr.studies.atlas import save_atlas

    if args.scheduler:
        from pgr.library.errors import require_extra

        require_extra("distributed", "cluster", "pgr atlas --scheduler")  # before any work
    sc = load_scenario_or_builtin(args.scenario)
    grid = _grid_of(sc)
    with output_folder(args.out) as out:
        executor = None
        if args.scheduler:
            from pgr.studies.cluster import DaskExecutor

            executor = DaskExecutor(args.scheduler, timeout=args.connect_timeout)
        atlas_of = _runner(sc, args.engine or sc.atlas.get("engine", "auto"), args.threads)
        prog = _progress_printer(args.progress or sys.stderr.isatty())
        try:
            atlas = atlas_of(
                sc.model, sc.switching, grid, chunk_starts=args.chunk_starts, progress=prog, executor=executor
            )
        finally:
            if executor is not None:
                executor.close()
        atlas.params = _params(sc, grid)
        save_atlas(out / "atlas.npz", atlas)
        summary = _summary(atlas, args)
        if not args.no_figures:
            _figures(sc, grid, atlas, atlas_of, out, summary, compare=not args.no_compare)
        write_summary(out / "summary.json", summary)
    out = Path(args.out)
    print(
        f"{sc.name}: {atlas.starts:,} starts, {100 * summary['converged_fraction']:.1f} % converge, "
        f"{100 * summary['stopped_fraction']:.1f} % stop, {atlas.seconds:.1f} s "
        f"({summary['robot_steps_per_second'] / 1e6:.1f} M robot-steps/s, {atlas.engine}); wrote {out}/"
    )
    return 0


def _grid_of(sc: Any) -> Any:
    """The scenario's ``[atlas]`` grid, checked (law, block, memory) before anything runs."""
    from pgr.studies.atlas import Grid, check_memory

    if sc.law != "pgr-origin":
        raise PgrError(f'{sc.source}: pgr atlas needs law = "pgr-origin"')
    if not sc.atlas or not all(k in sc.atlas for k in ("x", "y", "theta")):
        raise PgrError(f"{sc.source}: pgr atlas needs an [atlas] block with x, y and theta = [min, max, count]")
    a = sc.atlas
    grid = Grid(tuple(a["x"]), tuple(a["y"]), tuple(a["theta"]))
    check_memory(grid.size)
    return grid


def _runner(sc: Any, engine: str, threads: int | None) -> Callable[..., Any]:
    """``atlas_of(model, switching, grid, **extra)``: the scenario's run on a grid with another model
    or switching block."""
    from pgr.studies.atlas import run_atlas

    def atlas_of(model, switching, g, **extra):
        return run_atlas(sc.spec.replace(model=model, switching=switching), g, engine=engine, threads=threads, **extra)

    return atlas_of


def _params(sc: Any, grid: Any) -> dict[str, Any]:
    """The parameters stored with the atlas (``params`` in atlas.npz, also in summary.json)."""
    m = sc.model
    return {
        "scenario": sc.source,
        "name": sc.name,
        "robot": m.to_dict(),
        "gains": sc.gains.to_dict(),
        "switching": switching_block(sc.switching, sc.termination),
        "duration": sc.duration,
        "control_period": sc.control_period,
        "goal": list(sc.goal),
        "grid": {"x": list(grid.x), "y": list(grid.y), "theta": list(grid.theta)},
    }


def _summary(atlas: Any, args: argparse.Namespace) -> dict[str, Any]:
    """summary.json without the comparison (added by :func:`_figures`)."""
    return {
        "starts": atlas.starts,
        "converged_fraction": atlas.fraction(1),
        "stopped_fraction": atlas.fraction(2),
        "timeout_fraction": atlas.fraction(3),
        "seconds": atlas.seconds,
        "robot_steps": atlas.robot_steps,
        "robot_steps_per_second": atlas.robot_steps / atlas.seconds if atlas.seconds > 0 else None,
        "engine": atlas.engine,
        "threads": args.threads,
        "scheduler": args.scheduler,
        "mean_switches": float(atlas.switches.mean()) if atlas.starts else 0.0,
        **atlas.params,
    }


def _figures(
    sc: Any, grid: Any, atlas: Any, atlas_of: Callable[..., Any], out: Path, summary: dict, compare: bool
) -> None:
    """Outcome maps, the converged fraction against heading and (for a car, with ``compare``) the
    comparisons, whose numbers go into ``summary["comparison"]``."""
    import numpy as np

    use_agg()  # the CLI draws into files
    from pgr.app.plotting import save
    from pgr.app.plotting.atlas import fraction_vs_heading, outcome_maps
    from pgr.library.models import Car

    xs, ys, ts = grid.axes()
    lab = f"{sc.switching.strategy} switching" if sc.switching.strategy != "none" else "no switching"
    save(
        outcome_maps(
            atlas.outcome,
            xs,
            ys,
            ts,
            sc.gains.lambda1,
            sc.gains.lambda2,
            sc.atlas.get("headings", 4),
            f"{sc.name}: outcome by start ({lab}, {grid.size:,} starts)",
            goal=sc.goal,
        ),
        out / "outcome_maps.png",
    )
    series = {lab: np.mean(atlas.outcome == 1, axis=(0, 1))}
    if compare and isinstance(sc.model, Car):
        summary["comparison"] = _comparisons(sc, atlas_of, (xs, ys, ts), series, out)
    save(
        fraction_vs_heading(ts, series, f"{sc.name}: converged fraction against heading"),
        out / "fraction_vs_heading.png",
    )


def _comparisons(sc: Any, atlas_of: Callable[..., Any], axes: tuple, series: dict, out: Path) -> dict[str, Any]:
    """Strategies and steering limits on a coarse sub-grid (at most 24 points an axis): two figures,
    a curve each strategy in ``series``, and the numbers returned."""
    import numpy as np

    use_agg()  # the CLI draws into files
    from pgr.app.plotting import save
    from pgr.app.plotting.atlas import comparison_figure
    from pgr.library.models import Car
    from pgr.studies.atlas import Grid

    m = sc.model
    xs, ys, ts = axes
    sub = tuple(np.unique(np.linspace(0, len(v) - 1, min(len(v), 24)).round().astype(int)) for v in (xs, ys, ts))
    cg = Grid(
        (xs[sub[0]][0], xs[sub[0]][-1], len(sub[0])),
        (ys[sub[1]][0], ys[sub[1]][-1], len(sub[1])),
        (ts[sub[2]][0], ts[sub[2]][-1], len(sub[2])),
    )
    cts = cg.axes()[2]
    strat = []
    for st in ("none", "lambda2", "extended", "complete"):
        cfg = replace(sc.switching, strategy=st)
        r = atlas_of(m, cfg, cg)
        strat.append((st, r.fraction(1), r.fraction(2), r.fraction(3)))
        series[f"{st} (coarse grid)"] = np.interp(ts, cts, np.mean(r.outcome == 1, axis=(0, 1)))
    steer = []
    for lim in (math.pi / 6, math.pi / 4, math.pi / 3, None):
        r = atlas_of(Car(m.wheelbase, lim), sc.switching, cg)
        name = "no limit" if lim is None else f"u2max = {lim:.3f}"
        steer.append((name, r.fraction(1), r.fraction(2), r.fraction(3)))
    save(comparison_figure(strat, f"strategies, {cg.size:,} starts"), out / "compare_strategies.png")
    save(
        comparison_figure(steer, f"steering limits ({sc.switching.strategy}), {cg.size:,} starts"),
        out / "compare_steering.png",
    )
    return {
        "grid": {"x": list(cg.x), "y": list(cg.y), "theta": list(cg.theta)},
        "strategies": [dict(zip(("strategy", "converged", "stopped", "timeout"), r, strict=True)) for r in strat],
        "steering": [dict(zip(("limit", "converged", "stopped", "timeout"), r, strict=True)) for r in steer],
    }
