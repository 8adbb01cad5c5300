"""``pgr analyze``: the analyses of Chapters 5-6 for a scenario's robot and gains, one function each:
``surfaces`` (S1, S2 and the starts that reach them), ``ftheta`` (F(theta) and its roots),
``regions`` (the region map of Fig. 6.8) and ``restart`` (will a restart from a stop reach the origin?).
"""

from __future__ import annotations

import argparse
import math
from dataclasses import replace
from pathlib import Path
from typing import Any

from pgr.app.cli._common import _car_with_limit, _Parser, declared, finite, use_agg
from pgr.library.errors import PgrError
from pgr.library.resources import EXTENT, SEED, SURFACE_STARTS
from pgr.library.simulation.settings import RunSpec


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``pgr analyze`` and its four analyses."""
    an = subparsers.add_parser(
        "analyze",
        help="singular surfaces, F(theta), the region map, restart predictions",
        description="Analyses of Chapters 5-6 for a scenario's robot and gains. Each writes a figure "
        "and machine-readable output (JSON/CSV) into --out; 'restart --json' prints one JSON object.",
    )
    asub = an.add_subparsers(dest="what", metavar="ANALYSIS", parser_class=_Parser, required=True)
    _register_surfaces(asub)
    _register_ftheta(asub)
    _register_regions(asub)
    _register_restart(asub)
    an.set_defaults(func=_cmd_analyze)


def _register_surfaces(asub: argparse._SubParsersAction) -> None:
    pa = asub.add_parser(
        "surfaces",
        help="S1, S2 in x-y-theta space with starts that reach them (Figs. 5.1, 5.2)",
        description="Draw S1 and S2 (5-1) and simulate random starts without switching: "
        "which stop on a surface. Writes surfaces.png, surfaces.json, starts.csv.",
    )
    pa.add_argument("scenario", help="scenario file (.toml) or the name of a shipped one")
    pa.add_argument("--out", required=True, metavar="DIR")
    pa.add_argument(
        "--extent", type=declared(EXTENT), default=5.0, help=f"half-width of the x-y square, m ({EXTENT.allowed})"
    )
    pa.add_argument(
        "--starts", type=declared(SURFACE_STARTS), default=200, help=f"random starts ({SURFACE_STARTS.allowed})"
    )
    pa.add_argument("--seed", type=declared(SEED), default=1)


def _register_ftheta(asub: argparse._SubParsersAction) -> None:
    pf = asub.add_parser(
        "ftheta",
        help="F(theta) (6-7) and its roots for a stop or a circle centre",
        description="F(theta) on the minimum turning circle at a stop (--at, with the gains "
        "the scenario's switching strategy gives there) or for a circle centre (--centre, with the "
        "scenario's gains). Writes ftheta.png, ftheta.json, ftheta.csv.",
    )
    pf.add_argument("scenario", help="scenario file (.toml) or the name of a shipped one")
    pf.add_argument("--out", required=True, metavar="DIR")
    pf.add_argument("--at", type=finite, nargs=3, metavar=("X", "Y", "THETA"))
    pf.add_argument("--centre", type=finite, nargs=2, metavar=("XC", "YC"))
    pf.add_argument("--side", choices=("right", "left"), default="right")
    pf.add_argument("--u1-before", choices=("negative", "positive", "auto"), default="auto")


def _register_regions(asub: argparse._SubParsersAction) -> None:
    pr = asub.add_parser(
        "regions",
        help="the region map I-IV of Fig. 6.8",
        description="Draw regions I-IV (with quadrants) of a minimum-turning-circle centre; "
        "--mark X Y THETA places the right-circle centre of a pose. Writes regions.png/json.",
    )
    pr.add_argument("scenario", help="scenario file (.toml) or the name of a shipped one")
    pr.add_argument("--out", required=True, metavar="DIR")
    pr.add_argument(
        "--mark",
        type=finite,
        nargs="+",
        metavar="X Y THETA",
        help="poses (three numbers each) whose right-circle centres to mark",
    )


def _register_restart(asub: argparse._SubParsersAction) -> None:
    ps = asub.add_parser(
        "restart",
        help="will a restart from this stop reach the origin?",
        description="Switch the gains at the stop as the scenario's [switching] strategy would "
        "(lambda2 if 'none'), then predict the restart from the roots of F(theta): region, roots, "
        "prediction and the gains used. --json prints one JSON object; --out also simulates the "
        "restart and writes restart.png and restart.json.",
    )
    ps.add_argument("scenario", help="scenario file (.toml) or the name of a shipped one")
    ps.add_argument("--at", type=finite, nargs=3, metavar=("X", "Y", "THETA"), required=True)
    ps.add_argument(
        "--u1-before",
        choices=("negative", "positive", "auto"),
        default="auto",
        help="sign of u1 before the stop (the restart speed has the other sign); auto: the first "
        "of negative, positive that gives a positive gain",
    )
    ps.add_argument("--json", action="store_true", help="print one JSON object")
    ps.add_argument("--out", metavar="DIR")


def _cmd_analyze(args: argparse.Namespace) -> int:
    from pgr.app.config.scenario import load_scenario_or_builtin
    from pgr.app.writers.atomic import output_folder
    from pgr.library.errors import PgrError

    _check_poses(args)
    scenario = load_scenario_or_builtin(args.scenario)
    if tuple(scenario.goal) != (0.0, 0.0, 0.0):
        raise PgrError(
            f"{scenario.source}: [run] goal = {list(scenario.goal)}: pgr analyze works in the goal's frame "
            "(the goal at the origin); remove [run] goal and give the poses relative to the goal"
        )
    analysis = {
        "surfaces": _analyze_surfaces,
        "ftheta": _analyze_ftheta,
        "regions": _analyze_regions,
        "restart": _analyze_restart,
    }[args.what]
    if not args.out:  # restart without --out only prints
        print(analysis(args, scenario, None))
        return 0
    with output_folder(args.out) as out:
        line = analysis(args, scenario, out)
    print(line)
    return 0


def _check_poses(args: argparse.Namespace) -> None:
    """--at, --mark (three numbers each) and --centre within the range of a pose given as input."""
    from pgr.library.geometry.pose import as_pose

    if getattr(args, "at", None) is not None:
        as_pose(args.at, "--at", bounded=True)
    if getattr(args, "centre", None) is not None:
        as_pose((*args.centre, 0.0), "--centre", bounded=True)
    marks = getattr(args, "mark", None) or []
    if len(marks) % 3:
        raise PgrError(f"--mark takes poses of three numbers X Y THETA, not {len(marks)} numbers")
    for i in range(0, len(marks), 3):
        as_pose(marks[i : i + 3], "--mark", bounded=True)


def _restart_analysis(scenario: Any, pose, u1_before: str) -> tuple[Any, Any, str, Any]:
    """Switch the gains at ``pose`` as the scenario's strategy would, then analyse the restart.

    Returns the analysis, the switching decision, the strategy used and the car.
    """
    from pgr.library.analysis import analyze_restart
    from pgr.library.hybrid.switching import switch_gains

    car = _car_with_limit(scenario)
    sw = scenario.switching
    strategy = sw.strategy if sw.strategy != "none" else "lambda2"
    cfg = replace(sw, strategy=strategy)
    signs = {"negative": [-1.0], "positive": [1.0], "auto": [-1.0, 1.0]}[u1_before]
    decision = None
    for sign in signs:
        decision = switch_gains(pose, scenario.gains, sign, cfg, car, scenario.termination.stop_speed)
        if decision.ok:
            break
    if decision is None or not decision.ok:
        raise PgrError(f"no restart possible at {tuple(pose)}: {decision.reason if decision else ''}")
    a = analyze_restart(pose, decision.gains, car, decision.restart_speed, stop_speed=scenario.termination.stop_speed)
    return a, decision, strategy, car


def _analyze_restart(args: argparse.Namespace, scenario: Any, out: Path | None) -> str:
    """``pgr analyze restart``: the prediction as JSON or one line; with --out also simulated and drawn."""
    import json

    from pgr.app.writers.outputs import json_ready, write_summary

    a, dec, strategy, car = _restart_analysis(scenario, args.at, args.u1_before)
    d = a.to_dict()
    d.update(
        {
            "strategy": strategy if scenario.switching.strategy != "none" else "lambda2 (scenario: none)",
            "switch_reason": dec.reason,
            "gains_before": {"lambda1": scenario.gains.lambda1, "lambda2": scenario.gains.lambda2},
            "min_turning_radius": car.min_turning_radius,
        }
    )
    if out is not None:
        use_agg()  # the CLI draws into files
        from pgr.app.plotting import save
        from pgr.app.plotting.analysis import restart_figure
        from pgr.library.simulation.single import simulate

        sim = simulate(
            RunSpec(
                car,
                dec.gains,
                duration=scenario.duration,
                control_period=scenario.control_period,
                termination=scenario.termination,
            ),
            args.at,
        )
        d["simulated_outcome"] = sim.outcome
        d["simulated_final_pose"] = list(sim.final_pose)
        write_summary(out / "restart.json", d)
        save(restart_figure(a, car.min_turning_radius, sim), out / "restart.png")
    if args.json or out is None:
        return json.dumps(json_ready(d))
    return f"region {a.region}: {a.prediction} ({a.reason}); wrote {args.out}/"


def _analyze_surfaces(args: argparse.Namespace, scenario: Any, out: Path) -> str:
    """``pgr analyze surfaces``: random starts without switching, which stop on S1 or S2."""
    import numpy as np

    use_agg()  # the CLI draws into files
    from pgr.app.plotting import save
    from pgr.app.plotting.analysis import surfaces_figure
    from pgr.app.writers.outputs import write_csv, write_summary
    from pgr.library.analysis import classify_pose
    from pgr.library.simulation.single import simulate

    rng = np.random.default_rng(args.seed)
    e = args.extent
    starts = np.column_stack(
        [
            rng.uniform(-e, e, args.starts),
            rng.uniform(-e, e, args.starts),
            rng.uniform(-math.pi, math.pi, args.starts),
        ]
    )
    law = scenario.controller()
    rows = []
    for s in starts:
        r = simulate(
            RunSpec(
                scenario.model,
                law.gains,
                duration=scenario.duration,
                control_period=scenario.control_period,
                termination=scenario.termination,
                law=law,
            ),
            s,
        )
        rows.append((*s, classify_pose(*s, scenario.gains), r.outcome, *r.final_pose))
    stopped = np.array([row[4] == "stopped" for row in rows])
    save(surfaces_figure(scenario.gains, e, starts, stopped, scenario.name), out / "surfaces.png")
    write_csv(out / "starts.csv", ("x", "y", "theta", "class", "outcome", "final_x", "final_y", "final_theta"), rows)
    counts: dict[str, dict[str, int]] = {}
    for row in rows:
        counts.setdefault(row[3], {}).setdefault(row[4], 0)
        counts[row[3]][row[4]] += 1
    write_summary(
        out / "surfaces.json",
        {
            "gains": {"lambda1": scenario.gains.lambda1, "lambda2": scenario.gains.lambda2},
            "S1": "theta = atan2(-lambda1 x, lambda2 y)",
            "S2": "theta = atan2(lambda1 x, -lambda2 y)",
            "starts": len(rows),
            "seed": args.seed,
            "extent_m": e,
            "outcomes_by_class": counts,
        },
    )
    return f"{len(rows)} starts: {int(stopped.sum())} stop on a singular surface; wrote {args.out}/"


def _analyze_ftheta(args: argparse.Namespace, scenario: Any, out: Path) -> str:
    """``pgr analyze ftheta``: F(theta) on a minimum turning circle, its roots, CSV, JSON and figure."""
    import numpy as np

    use_agg()  # the CLI draws into files
    from pgr.app.plotting import save
    from pgr.app.plotting.analysis import ftheta_figure
    from pgr.app.writers.outputs import write_csv, write_summary
    from pgr.library.analysis import (
        circle_singular_points,
        f_theta,
        f_theta_landmarks,
        region_of_centre,
        speed_on_circle,
        turning_circles,
    )

    car = _car_with_limit(scenario)
    R = car.min_turning_radius
    if (args.at is None) == (args.centre is None):
        raise PgrError("pgr analyze ftheta needs exactly one of --at X Y THETA or --centre XC YC")
    gains = scenario.gains
    if args.at is not None:
        a, dec, _, _ = _restart_analysis(scenario, args.at, args.u1_before)
        gains = dec.gains
        centre = a.right_centre if args.side == "right" else turning_circles(*args.at, R)[0]
    else:
        centre = tuple(args.centre)
    roots = circle_singular_points(centre, R, gains, args.side)
    th = np.linspace(-math.pi, math.pi, 3601)
    rows = zip(
        th,
        f_theta(th, centre, R, gains, args.side),
        speed_on_circle(th, centre, R, gains, args.side),
        strict=True,
    )
    write_csv(out / "ftheta.csv", ("theta", "F", "u1"), ([repr(float(v)) for v in r] for r in rows))
    d = {
        "centre": list(centre),
        "side": args.side,
        "region": region_of_centre(*centre, R),
        "min_turning_radius": R,
        "lambda1": gains.lambda1,
        "lambda2": gains.lambda2,
        "roots": roots,
        "roots_negative": [r for r in roots if r < 0],
        "roots_positive": [r for r in roots if r > 0],
    }
    if args.side == "right":
        d["landmarks"] = f_theta_landmarks(centre, R, gains)
    write_summary(out / "ftheta.json", d)
    save(ftheta_figure(centre, R, gains, roots, side=args.side), out / "ftheta.png")
    return f"{len(roots)} roots of F: {', '.join(f'{r:.4f}' for r in roots)} rad; wrote {args.out}/"


def _analyze_regions(args: argparse.Namespace, scenario: Any, out: Path) -> str:
    """``pgr analyze regions``: the regions I-IV of a circle centre, with the marked poses."""
    use_agg()  # the CLI draws into files
    from pgr.app.plotting import save
    from pgr.app.plotting.analysis import regions_figure
    from pgr.app.writers.outputs import write_summary
    from pgr.library.analysis import region_of_centre, turning_circles

    car = _car_with_limit(scenario)
    R = car.min_turning_radius
    marks = []
    for i in range(0, len(args.mark or []), 3):
        x, y, t = args.mark[i : i + 3]
        marks.append(turning_circles(x, y, t, R)[1] + (f"({x:g}, {y:g}, {t:g})",))
    save(regions_figure(R, marks), out / "regions.png")
    write_summary(
        out / "regions.json",
        {
            "min_turning_radius": R,
            "definition": {
                "I": "|x| > R and |y| > R",
                "II": "|x| < R and |y| > R",
                "III": "|x| > R and |y| < R",
                "IV": "|x| < R and |y| < R",
            },
            "marks": [
                {
                    "pose": list(args.mark[3 * i : 3 * i + 3]),
                    "right_centre": [m[0], m[1]],
                    "region": region_of_centre(m[0], m[1], R),
                }
                for i, m in enumerate(marks)
            ],
        },
    )
    return f"R = {R:.4f} m; wrote {args.out}/"
