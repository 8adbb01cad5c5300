"""The ``pgr`` command line.

Every error caused by bad input ends the command with exit code 2 and one line on stderr
(``pgr: error: ...``); no traceback.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from ..errors import PgrError

__all__ = ["main"]


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (exit code 2)."""

    def error(self, message: str):  # type: ignore[override]
        sys.stderr.write(f"pgr: error: {message} (see '{self.prog} --help')\n")
        raise SystemExit(2)


def _draw_run(result, title: str, u2_label: str, path, scenario) -> None:
    from ..plotting import save

    if scenario is not None and scenario.passage is not None:
        from ..plotting.passage import passage_figure

        tr = scenario.passage.tracker
        fig = passage_figure(
            [(result, f"{scenario.law}: {result.outcome}")],
            tr.route,
            [tr.widths(p) for p in tr.route.pieces],
            title,
            u2_label,
        )
    else:
        from ..plotting import trajectory_figure

        fig = trajectory_figure(result, title, u2_label=u2_label)
    save(fig, path)
    if getattr(result, "estimate", None) is not None:
        from ..plotting.slam import closed_loop_figure

        save(
            closed_loop_figure(result, f"{title}: {result.outcome} with EKF-SLAM in the loop"),
            Path(path).with_name("closed_loop.png"),
        )


def _figure_child(conn) -> None:
    """Child process of :class:`_FigureWorker`: import matplotlib, wait for a run, draw it."""
    try:
        import pgr.plotting  # noqa: F401  (the slow import, overlapped with the run)

        job = conn.recv()
        if job is None:
            return
        result, title, u2_label, path, scenario = job
        _draw_run(result, title, u2_label, path, scenario)
        conn.send("ok")
    except BaseException as exc:  # reported to the parent, which exits with a clear message
        conn.send(f"{type(exc).__name__}: {exc}")
    finally:
        conn.close()


class _FigureWorker:
    """Draw a run's figure in a forked process, so that importing matplotlib (about 1 s) overlaps
    the simulation and the CSV writing instead of following them. Where fork is not the safe
    default (not Linux) the figure is drawn in-process, after the run."""

    def __init__(self) -> None:
        self.proc = None
        if sys.platform.startswith("linux"):
            import multiprocessing as mp

            ctx = mp.get_context("fork")
            self.conn, child = ctx.Pipe()
            self.proc = ctx.Process(target=_figure_child, args=(child,), daemon=True)
            self.proc.start()
            child.close()

    def draw(self, result, title: str, u2_label: str, path: Path, scenario=None) -> None:
        if self.proc is None:
            _draw_run(result, title, u2_label, path, scenario)
        else:
            self.conn.send((result, title, u2_label, str(path), scenario))

    def finish(self) -> None:
        if self.proc is None:
            return
        try:
            msg = self.conn.recv()
        except EOFError:
            msg = "the figure process ended without a result"
        self.proc.join()
        self.proc = None
        if msg != "ok":
            raise PgrError(f"could not draw the figure: {msg}")

    def cancel(self) -> None:
        if self.proc is not None:
            try:
                self.conn.send(None)
            except OSError:  # pragma: no cover
                pass
            self.proc.join(timeout=5)
            if self.proc.is_alive():  # pragma: no cover
                self.proc.terminate()
            self.proc = None


def _cmd_run(args) -> int:
    from ..config.scenario import load_scenario, run_scenario
    from ..io.outputs import ensure_out_dir, run_summary, write_summary, write_trajectory_csv

    scenario = load_scenario(args.scenario)
    out = ensure_out_dir(args.out)
    worker = None if args.no_figure else _FigureWorker()
    try:
        t0 = time.perf_counter()
        result = run_scenario(scenario)
        wall = time.perf_counter() - t0
        if worker is not None:
            u2_label = "u2 [rad]" if scenario.model.kind == "car" else "u2 [rad/s]"
            worker.draw(result, scenario.name, u2_label, out / "trajectory.png", scenario)
        write_summary(out / "summary.json", run_summary(result, scenario, wall))
        write_trajectory_csv(out / "trajectory.csv", result)
        est = getattr(result, "estimate", None)
        if est is not None and est.scans.shape[0]:
            from ..io.outputs import write_scans

            write_scans(out / "scans.npz", est, scenario.estimation.laser)
        if worker is not None:
            worker.finish()
    finally:
        if worker is not None:
            worker.cancel()
    x, y, th = result.final_pose
    extra = ""
    if scenario.passage is not None:
        import json as _json

        s = _json.loads((out / "summary.json").read_text())
        extra = (
            f", cross-track RMS {s['cross_track_rmse_m']:.4f} m, max {s['cross_track_max_m']:.4f} m"
            f" after {s['settle_time_s']:g} s, inside walls: {s['inside_walls']}"
        )
    print(
        f"{scenario.name}: {result.outcome} at t = {result.time:.2f} s, final pose "
        f"({x:.4f} m, {y:.4f} m, {th:.4f} rad){extra}; wrote {out}/"
    )
    return 0


def _cmd_scenarios(args) -> int:
    from ..config.scenario import builtin_scenario_path, builtin_scenarios, schema_table

    if args.action == "list":
        for name in builtin_scenarios():
            print(name)
    elif args.action == "keys":
        print(schema_table())
    else:
        if not args.name:
            raise PgrError(f"'pgr scenarios {args.action}' needs a scenario name")
        p = builtin_scenario_path(args.name)
        print(p if args.action == "path" else p.read_text(encoding="utf-8"), end="\n" if args.action == "path" else "")
    return 0


def _car_with_limit(scenario):
    from ..models import Car

    m = scenario.model
    if not isinstance(m, Car) or m.max_steer is None:
        raise PgrError(
            f'{scenario.source}: this analysis needs a car with a steering limit ([robot] model = "car" and max_steer)'
        )
    return m


def _restart_analysis(scenario, pose, u1_before: str):
    """Switch the gains at ``pose`` as the scenario's strategy would, then analyse the restart."""
    from ..analysis import analyze_restart
    from ..hybrid.switching import SwitchingConfig, switch_gains

    car = _car_with_limit(scenario)
    sw = scenario.switching
    strategy = sw.strategy if sw.strategy != "none" else "lambda2"
    cfg = SwitchingConfig(strategy, sw.restart_speed, sw.max_switches, sw.extended_max_factor, sw.max_gain_ratio)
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


def _cmd_analyze(args) -> int:
    import json
    import math

    from ..config.scenario import load_scenario
    from ..io.outputs import ensure_out_dir, json_ready, write_summary

    scenario = load_scenario(args.scenario)
    what = args.what
    if what == "restart":
        a, dec, strategy, car = _restart_analysis(scenario, args.at, args.u1_before)
        d = a.to_dict()
        d.update(
            {
                "strategy": strategy if scenario.switching.strategy != "none" else "lambda2 (scenario: none)",
                "switch_reason": dec.reason,
                "gains_before": {"lambda1": scenario.gains.lam1, "lambda2": scenario.gains.lam2},
                "min_turning_radius": car.min_turning_radius,
            }
        )
        if args.out:
            from ..engines.single import simulate
            from ..laws.pgr_origin import PGROrigin
            from ..plotting import save
            from ..plotting.analysis import restart_figure

            out = ensure_out_dir(args.out)
            sim = simulate(
                car,
                PGROrigin(dec.gains, car),
                args.at,
                duration=scenario.duration,
                control_period=scenario.control_period,
                termination=scenario.termination,
            )
            d["simulated_outcome"] = sim.outcome
            d["simulated_final_pose"] = list(sim.final_pose)
            write_summary(out / "restart.json", d)
            save(restart_figure(a, car.min_turning_radius, sim), out / "restart.png")
        if args.json or not args.out:
            print(json.dumps(json_ready(d)))
        else:
            print(f"region {a.region}: {a.prediction} ({a.reason}); wrote {args.out}/")
        return 0
    out = ensure_out_dir(args.out)
    from ..plotting import save

    if what == "surfaces":
        import numpy as np

        from ..analysis import classify_pose
        from ..engines.single import simulate
        from ..plotting.analysis import surfaces_figure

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
                scenario.model,
                law,
                s,
                duration=scenario.duration,
                control_period=scenario.control_period,
                termination=scenario.termination,
            )
            rows.append((*s, classify_pose(*s, scenario.gains), r.outcome, *r.final_pose))
        stopped = np.array([row[4] == "stopped" for row in rows])
        save(surfaces_figure(scenario.gains, e, starts, stopped, scenario.name), out / "surfaces.png")
        with open(out / "starts.csv", "w", encoding="utf-8") as fh:
            fh.write("x,y,theta,class,outcome,final_x,final_y,final_theta\n")
            for row in rows:
                fh.write(",".join(str(v) for v in row) + "\n")
        counts: dict[str, dict[str, int]] = {}
        for row in rows:
            counts.setdefault(row[3], {}).setdefault(row[4], 0)
            counts[row[3]][row[4]] += 1
        write_summary(
            out / "surfaces.json",
            {
                "gains": {"lambda1": scenario.gains.lam1, "lambda2": scenario.gains.lam2},
                "S1": "theta = atan2(-lambda1 x, lambda2 y)",
                "S2": "theta = atan2(lambda1 x, -lambda2 y)",
                "starts": len(rows),
                "seed": args.seed,
                "extent_m": e,
                "outcomes_by_class": counts,
            },
        )
        print(f"{len(rows)} starts: {int(stopped.sum())} stop on a singular surface; wrote {out}/")
        return 0
    car = _car_with_limit(scenario)
    R = car.min_turning_radius
    if what == "ftheta":
        import numpy as np

        from ..analysis import (
            circle_singular_points,
            f_theta,
            f_theta_landmarks,
            region_of_centre,
            speed_on_circle,
            turning_circles,
        )
        from ..plotting.analysis import ftheta_figure

        if (args.at is None) == (args.centre is None):
            raise PgrError("pgr analyze ftheta needs exactly one of --at X Y THETA or --centre XC YC")
        gains = scenario.gains
        if args.at is not None:
            a, dec, strategy, _ = _restart_analysis(scenario, args.at, args.u1_before)
            gains = dec.gains
            centre = a.right_centre if args.side == "right" else turning_circles(*args.at, R)[0]
        else:
            centre = tuple(args.centre)
        roots = circle_singular_points(centre, R, gains, args.side)
        th = np.linspace(-math.pi, math.pi, 3601)
        with open(out / "ftheta.csv", "w", encoding="utf-8") as fh:
            fh.write("theta,F,u1\n")
            for t_, f_, u_ in zip(
                th,
                f_theta(th, centre, R, gains, args.side),
                speed_on_circle(th, centre, R, gains, args.side),
                strict=True,
            ):
                fh.write(f"{t_!r},{f_!r},{u_!r}\n")
        d = {
            "centre": list(centre),
            "side": args.side,
            "region": region_of_centre(*centre, R),
            "min_turning_radius": R,
            "lambda1": gains.lam1,
            "lambda2": gains.lam2,
            "roots": roots,
            "roots_negative": [r for r in roots if r < 0],
            "roots_positive": [r for r in roots if r > 0],
        }
        if args.side == "right":
            d["landmarks"] = f_theta_landmarks(centre, R, gains)
        write_summary(out / "ftheta.json", d)
        save(ftheta_figure(centre, R, gains, roots, side=args.side), out / "ftheta.png")
        print(f"{len(roots)} roots of F: {', '.join(f'{r:.4f}' for r in roots)} rad; wrote {out}/")
        return 0
    if what == "regions":
        from ..analysis import region_of_centre, turning_circles
        from ..plotting.analysis import regions_figure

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
        print(f"R = {R:.4f} m; wrote {out}/")
        return 0
    raise AssertionError(what)  # pragma: no cover


def _progress_printer(enabled: bool):
    """A one-line progress bar with the time left, on stderr (when it is a terminal, or when asked)."""
    if not enabled:
        return None

    def show(done: int, total: int, elapsed: float) -> None:
        frac = done / max(total, 1)
        left = elapsed * (1 - frac) / frac if frac > 0 else float("nan")
        bar = "#" * int(30 * frac)
        end = "\n" if done >= total else ""
        sys.stderr.write(
            f"\r[{bar:<30}] {100 * frac:5.1f} %  {done:,}/{total:,} starts  "
            f"{elapsed:6.1f} s, about {left:6.1f} s left{end}"
        )
        sys.stderr.flush()

    return show


def _cmd_atlas(args) -> int:
    import math

    import numpy as np

    from ..batch.atlas import Grid, run_atlas, save_atlas
    from ..config.scenario import load_scenario
    from ..hybrid.switching import SwitchingConfig
    from ..io.outputs import ensure_out_dir, write_summary
    from ..models import Car

    sc = load_scenario(args.scenario)
    if sc.law != "pgr-origin":
        raise PgrError(f'{sc.source}: pgr atlas needs law = "pgr-origin"')
    if not sc.atlas or not all(k in sc.atlas for k in ("x", "y", "theta")):
        raise PgrError(f"{sc.source}: pgr atlas needs an [atlas] block with x, y and theta = [min, max, count]")
    a = sc.atlas
    grid = Grid(tuple(a["x"]), tuple(a["y"]), tuple(a["theta"]))
    from ..batch.atlas import check_memory

    check_memory(grid.size)
    executor = None
    if args.scheduler:
        from ..batch.cluster import DaskExecutor

        executor = DaskExecutor(args.scheduler, timeout=args.connect_timeout)
    out = ensure_out_dir(args.out)
    engine = args.engine or a.get("engine", "auto")
    prog = _progress_printer(args.progress or sys.stderr.isatty())

    def atlas_of(model, switching, g, **extra):
        """The scenario's run on grid ``g`` with another model or switching block."""
        return run_atlas(
            model,
            sc.gains,
            g,
            duration=sc.duration,
            control_period=sc.control_period,
            termination=sc.termination,
            switching=switching,
            engine=engine,
            threads=args.threads,
            **extra,
        )

    try:
        atlas = atlas_of(sc.model, sc.switching, grid, chunk_starts=args.chunk_starts, progress=prog, executor=executor)
    finally:
        if executor is not None:
            executor.close()
    m = sc.model
    atlas.params = {
        "scenario": sc.source,
        "name": sc.name,
        "robot": {"model": m.kind, **({"wheelbase": m.wheelbase, "max_steer": m.max_steer} if m.kind == "car" else {})},
        "gains": {"n": sc.gains.n, "lambda": sc.gains.lam, "lambda1": sc.gains.lam1, "lambda2": sc.gains.lam2},
        "switching": {
            "strategy": sc.switching.strategy,
            "restart_speed": sc.switching.restart_speed,
            "max_switches": sc.switching.max_switches,
        },
        "duration": sc.duration,
        "control_period": sc.control_period,
        "grid": {"x": list(grid.x), "y": list(grid.y), "theta": list(grid.theta)},
    }
    save_atlas(out / "atlas.npz", atlas)
    xs, ys, ts = grid.axes()
    summary = {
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
    if not args.no_figures:
        from ..plotting import save
        from ..plotting.atlas import comparison_figure, fraction_vs_heading, outcome_maps

        lab = f"{sc.switching.strategy} switching" if sc.switching.strategy != "none" else "no switching"
        save(
            outcome_maps(
                atlas.outcome,
                xs,
                ys,
                ts,
                sc.gains.lam1,
                sc.gains.lam2,
                a.get("headings", 4),
                f"{sc.name}: outcome by start ({lab}, {grid.size:,} starts)",
            ),
            out / "outcome_maps.png",
        )
        series = {lab: np.mean(atlas.outcome == 1, axis=(0, 1))}
        compare = []
        if not args.no_compare and isinstance(m, Car):
            # strategies and steering limits on a coarse sub-grid (at most 24 points an axis)
            sub = tuple(
                np.unique(np.linspace(0, len(v) - 1, min(len(v), 24)).round().astype(int)) for v in (xs, ys, ts)
            )
            cg = Grid(
                (xs[sub[0]][0], xs[sub[0]][-1], len(sub[0])),
                (ys[sub[1]][0], ys[sub[1]][-1], len(sub[1])),
                (ts[sub[2]][0], ts[sub[2]][-1], len(sub[2])),
            )
            cts = cg.axes()[2]
            strat = []
            for st in ("none", "lambda2", "extended"):
                cfg = SwitchingConfig(
                    st,
                    sc.switching.restart_speed,
                    sc.switching.max_switches,
                    sc.switching.extended_max_factor,
                    sc.switching.max_gain_ratio,
                )
                r = atlas_of(m, cfg, cg)
                strat.append((st, r.fraction(1), r.fraction(2), r.fraction(3)))
                series[f"{st} (coarse grid)"] = np.interp(ts, cts, np.mean(r.outcome == 1, axis=(0, 1)))
            steer = []
            from ..models import Car as _Car

            for lim in (math.pi / 6, math.pi / 4, math.pi / 3, None):
                car = _Car(m.wheelbase, lim)
                r = atlas_of(car, sc.switching, cg)
                name = "no limit" if lim is None else f"u2max = {lim:.3f}"
                steer.append((name, r.fraction(1), r.fraction(2), r.fraction(3)))
            save(comparison_figure(strat, f"strategies, {cg.size:,} starts"), out / "compare_strategies.png")
            save(
                comparison_figure(steer, f"steering limits ({sc.switching.strategy}), {cg.size:,} starts"),
                out / "compare_steering.png",
            )
            compare = {
                "grid": {"x": list(cg.x), "y": list(cg.y), "theta": list(cg.theta)},
                "strategies": [
                    dict(zip(("strategy", "converged", "stopped", "timeout"), r, strict=True)) for r in strat
                ],
                "steering": [dict(zip(("limit", "converged", "stopped", "timeout"), r, strict=True)) for r in steer],
            }
            summary["comparison"] = compare
        save(
            fraction_vs_heading(ts, series, f"{sc.name}: converged fraction against heading"),
            out / "fraction_vs_heading.png",
        )
    write_summary(out / "summary.json", summary)
    print(
        f"{sc.name}: {atlas.starts:,} starts, {100 * summary['converged_fraction']:.1f} % converge, "
        f"{100 * summary['stopped_fraction']:.1f} % stop, {atlas.seconds:.1f} s "
        f"({summary['robot_steps_per_second'] / 1e6:.1f} M robot-steps/s, {atlas.engine}); wrote {out}/"
    )
    return 0


def _cmd_bench(args) -> int:
    import json

    from ..batch.bench import run_bench

    res = run_bench(starts=args.starts, horizon=args.horizon, threads=args.threads)
    if args.json:
        print(json.dumps(res))
    else:
        print(f"machine: {res['machine']}")
        for k in ("engine", "numpy", "single"):
            print(f"{k:>8}: {res[k] / 1e6:10.2f} M robot-steps/s")
        print(f"engine / numpy: {res['ratio_engine_numpy']:.1f}x; engine / single: {res['ratio_engine_single']:.0f}x")
    return 0


def _cmd_slam(args) -> int:
    from ..estimation.datasets import load_mrclam, load_victoria_park
    from ..estimation.runs import run_mrclam, run_victoria_park
    from ..io.outputs import ensure_out_dir
    from ..io.slam_outputs import write_slam_outputs

    out = ensure_out_dir(args.out)
    if args.dataset == "victoria-park":
        run = run_victoria_park(load_victoria_park(args.data_dir))
        label = "GPS"
    else:
        run = run_mrclam(load_mrclam(args.data_dir, args.robot), association=args.association)
        label = "Vicon ground truth"
    s = write_slam_outputs(run, out)
    if not args.no_figure:
        from ..plotting.slam import slam_figure

        slam_figure(run, out / "slam.png", reference_label=label)
    line = (
        f"{run.dataset}: position RMS error {s['position_rmse_m']:.3f} m (dead reckoning "
        f"{s['dead_reckoning_rmse_m']:.3f} m), {s['landmarks']} landmarks, {s['steps']} steps in {s['seconds']:.1f} s"
    )
    if "landmark_rmse_m" in s:
        line += f"; landmark RMS error {s['landmark_rmse_m']:.3f} m"
    print(line)
    print(f"wrote {out / 'summary.json'}")
    return 0


def _cmd_mission(args) -> int:
    from ..io.outputs import ensure_out_dir, write_scans, write_summary, write_trajectory_csv
    from ..mission.survey import load_mission, mission_summary, run_mission

    mission = load_mission(args.mission)  # refuses impossible goals before driving
    out = ensure_out_dir(args.out)
    t0 = time.perf_counter()
    res = run_mission(mission)
    wall = time.perf_counter() - t0
    summary = mission_summary(mission, res, wall)
    write_summary(out / "summary.json", summary)
    write_trajectory_csv(out / "trajectory.csv", res)
    write_scans(out / "scans.npz", res.estimate, mission.spec.laser)
    with open(out / "goals.csv", "w") as f:
        f.write("name,outcome,within_tolerance,position_error_m,heading_error_rad,time_s,distance_m,stops,switches\n")
        for g in summary["goals"]:
            f.write(
                f"{g['name']},{g['outcome']},{g['within_tolerance']},{g['position_error_m']:.6f},"
                f"{g['heading_error_rad']:.6f},{g['time_s']:.3f},{g['distance_m']:.3f},{g['stops']},{g['switches']}\n"
            )
    if not args.no_figure:
        from ..plotting import save
        from ..plotting.mission import mission_animation, mission_figure

        save(mission_figure(mission, res, summary), out / "mission.png")
        if not args.no_animation:
            mission_animation(mission, res, out / "mission.gif", frames=args.frames)
    worst = max(g["position_error_m"] for g in summary["goals"])
    line = (
        f"{mission.name}: {'success' if summary['success'] else 'FAILED'}; {len(summary['goals'])} goals, "
        f"{summary['total_time_s']:.1f} s, worst true error {worst * 1e3:.1f} mm"
    )
    if summary["failed_goal"]:
        fg = summary["failed_goal"]
        line += f"; {fg['name']} {fg['outcome']}: {fg['reason']}"
    print(line)
    print(f"wrote {out}/")
    return 0 if summary["success"] else 1


def _cmd_export(args) -> int:
    from ..io.rosbag import export_run

    counts = export_run(args.run_dir, args.out)
    print(f"wrote {args.out} (MCAP): " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))
    return 0


def _cmd_slam_rosbag(args) -> int:
    from ..io.outputs import ensure_out_dir
    from ..io.rosbag import slam_from_bag
    from ..io.slam_outputs import write_slam_outputs

    run = slam_from_bag(args.bag, args.scan_topic, args.odom_topic)
    out = ensure_out_dir(args.out)
    s = write_slam_outputs(run, out)
    if not args.no_figure:
        from ..plotting.slam import slam_figure

        slam_figure(run, out / "slam.png", reference_label=run.metrics["reference"])
    print(
        f"rosbag: position RMS error {s['position_rmse_m']:.3f} m against {run.metrics['reference']} "
        f"(dead reckoning {s['dead_reckoning_rmse_m']:.3f} m), {s['landmarks']} landmarks; wrote {out}/"
    )
    return 0


def _cmd_reproduce(args) -> int:
    from ..reproduction import reproduce

    path = reproduce(args.out, quick=args.quick, data_dir=args.data)
    print(f"wrote {path}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="pgr",
        description=(
            "Path-generating Regulator (PGR) controllers for nonholonomic mobile robots: "
            "run scenarios, analyse them and reproduce the studies of Dai (2015)."
        ),
    )
    from .. import __version__

    p.add_argument("--version", action="version", version=f"pgr {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    r = sub.add_parser(
        "run",
        help="simulate one scenario file",
        description="Simulate one scenario (TOML) and write summary.json, trajectory.csv and "
        "trajectory.png into the output folder. 'pgr scenarios keys' lists the scenario keys.",
    )
    r.add_argument("scenario", help="scenario file (.toml); 'pgr scenarios path NAME' gives a shipped one")
    r.add_argument("--out", required=True, metavar="DIR", help="output folder (created if needed)")
    r.add_argument("--no-figure", action="store_true", help="skip trajectory.png")
    r.set_defaults(func=_cmd_run)

    s = sub.add_parser(
        "scenarios",
        help="list, show or locate the shipped scenarios, or list the scenario keys",
        description="Shipped scenarios reproduce the dissertation's figures. "
        "'list' names them, 'show NAME' prints one, 'path NAME' prints its file path, "
        "'keys' prints every scenario key with its type, range and meaning.",
    )
    s.add_argument("action", choices=("list", "show", "path", "keys"))
    s.add_argument("name", nargs="?", help="scenario name for show/path (e.g. fig2-4)")
    s.set_defaults(func=_cmd_scenarios)

    an = sub.add_parser(
        "analyze",
        help="singular surfaces, F(theta), the region map, restart predictions",
        description="Analyses of Chapters 5-6 for a scenario's robot and gains. Each writes a figure "
        "and machine-readable output (JSON/CSV) into --out; 'restart --json' prints one JSON object.",
    )
    asub = an.add_subparsers(dest="what", metavar="ANALYSIS", parser_class=_Parser, required=True)
    pa = asub.add_parser(
        "surfaces",
        help="S1, S2 in x-y-theta space with starts that reach them (Figs. 5.1, 5.2)",
        description="Draw S1 and S2 (5-1) and simulate random starts without switching: "
        "which stop on a surface. Writes surfaces.png, surfaces.json, starts.csv.",
    )
    pa.add_argument("scenario")
    pa.add_argument("--out", required=True, metavar="DIR")
    pa.add_argument("--extent", type=float, default=5.0, help="half-width of the x-y square (m)")
    pa.add_argument("--starts", type=int, default=200, help="number of random starts")
    pa.add_argument("--seed", type=int, default=1)
    pf = asub.add_parser(
        "ftheta",
        help="F(theta) (6-7) and its roots for a stop or a circle centre",
        description="F(theta) on the minimum turning circle at a stop (--at, with the gains "
        "the scenario's switching strategy gives there) or for a circle centre (--centre, with the "
        "scenario's gains). Writes ftheta.png, ftheta.json, ftheta.csv.",
    )
    pf.add_argument("scenario")
    pf.add_argument("--out", required=True, metavar="DIR")
    pf.add_argument("--at", type=float, nargs=3, metavar=("X", "Y", "THETA"))
    pf.add_argument("--centre", type=float, nargs=2, metavar=("XC", "YC"))
    pf.add_argument("--side", choices=("right", "left"), default="right")
    pf.add_argument("--u1-before", choices=("negative", "positive", "auto"), default="auto")
    pr = asub.add_parser(
        "regions",
        help="the region map I-IV of Fig. 6.8",
        description="Draw regions I-IV (with quadrants) of a minimum-turning-circle centre; "
        "--mark X Y THETA places the right-circle centre of a pose. Writes regions.png/json.",
    )
    pr.add_argument("scenario")
    pr.add_argument("--out", required=True, metavar="DIR")
    pr.add_argument(
        "--mark",
        type=float,
        nargs="+",
        metavar="X Y THETA",
        help="poses (three numbers each) whose right-circle centres to mark",
    )
    ps = asub.add_parser(
        "restart",
        help="will a restart from this stop reach the origin?",
        description="Switch the gains at the stop as the scenario's [switching] strategy would "
        "(lambda2 if 'none'), then predict the restart from the roots of F(theta): region, roots, "
        "prediction and the gains used. --json prints one JSON object; --out also simulates the "
        "restart and writes restart.png and restart.json.",
    )
    ps.add_argument("scenario")
    ps.add_argument("--at", type=float, nargs=3, metavar=("X", "Y", "THETA"), required=True)
    ps.add_argument(
        "--u1-before",
        choices=("negative", "positive", "auto"),
        default="auto",
        help="sign of u1 before the stop (the restart speed has the other sign); auto: the first "
        "of negative, positive that gives a positive gain",
    )
    ps.add_argument("--json", action="store_true", help="print one JSON object")
    ps.add_argument("--out", metavar="DIR")
    an.set_defaults(func=_cmd_analyze)

    at = sub.add_parser(
        "atlas",
        help="simulate a grid of starts with the batch engine: outcome maps and fractions",
        description="Run PGR-O from every start of the scenario's [atlas] grid (x, y, theta = [min, max, count]) "
        "with the full hybrid behaviour (saturation, stops, switching) and write DIR/atlas.npz (per-start "
        "outcome, time, stops, switches, final pose, with the axes and parameters), DIR/summary.json and figures.",
    )
    at.add_argument("scenario")
    at.add_argument("--out", required=True, metavar="DIR")
    at.add_argument("--threads", type=int, default=None, help="threads of the C engine (default: all cores)")
    at.add_argument("--engine", choices=("auto", "c", "numpy"), default=None, help="overrides [atlas] engine")
    at.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="a Dask distributed scheduler (tcp://host:port): chunks of starts become tasks there",
    )
    at.add_argument("--connect-timeout", type=float, default=10.0, help="seconds to wait for the scheduler")
    at.add_argument("--chunk-starts", type=int, default=262_144, help="starts per chunk (memory per worker)")
    at.add_argument("--progress", action="store_true", help="progress bar even when stderr is not a terminal")
    at.add_argument("--no-figures", action="store_true")
    at.add_argument("--no-compare", action="store_true", help="skip the strategy and steering-limit comparisons")
    at.set_defaults(func=_cmd_atlas)

    be = sub.add_parser(
        "bench",
        help="robot-steps per second of the batch engine, plain NumPy and the single-run simulator",
        description="Measure, in one run on the same starts, the robot-steps per second of the batch engine (full "
        "hybrid behaviour), a plain NumPy-vectorised car-like PGR-O step with saturation (one thread, no events) "
        "and the single-run simulator.",
    )
    be.add_argument("--json", action="store_true", help="print one JSON object")
    be.add_argument("--starts", type=int, default=200_000)
    be.add_argument("--horizon", type=float, default=20.0, help="seconds simulated per start")
    be.add_argument("--threads", type=int, default=None)
    be.set_defaults(func=_cmd_bench)

    sl = sub.add_parser(
        "slam",
        help="EKF-SLAM on a real dataset (Victoria Park, MRCLAM) or a ROS 2 bag",
        description="Run pgr's EKF-SLAM over a dataset folder as shipped and write summary.json, "
        "path.csv, map.csv and slam.png. The data are not part of pgr: pass their folder.",
    )
    ssub = sl.add_subparsers(dest="dataset", metavar="DATASET", parser_class=_Parser, required=True)
    vp = ssub.add_parser("victoria-park", help="the ACFR Victoria Park run (car-like, tree detections)")
    vp.add_argument("data_dir", metavar="DATA_DIR", help="folder with aa3_dr.mat, aa3_gpsx.mat, detections/")
    vp.add_argument("--out", required=True, metavar="DIR")
    vp.add_argument("--no-figure", action="store_true")
    vp.set_defaults(func=_cmd_slam)
    mr = ssub.add_parser("mrclam", help="one robot of an UTIAS MRCLAM dataset (unicycle, 15 landmarks)")
    mr.add_argument("data_dir", metavar="DATA_DIR", help="an MRCLAM_Dataset folder (Robot*_*.dat, Barcodes.dat)")
    mr.add_argument("--robot", type=int, required=True, metavar="K", help="robot number (1-5 in Dataset 6)")
    mr.add_argument(
        "--association",
        choices=("known", "unknown"),
        default="known",
        help="known: landmark identities from the barcodes; unknown: JCBB on the measurements",
    )
    mr.add_argument("--out", required=True, metavar="DIR")
    mr.add_argument("--no-figure", action="store_true")
    mr.set_defaults(func=_cmd_slam)
    rb = ssub.add_parser("rosbag", help="a ROS 2 bag with sensor_msgs/LaserScan and nav_msgs/Odometry")
    rb.add_argument("bag", metavar="BAG_DIR")
    rb.add_argument("--out", required=True, metavar="DIR")
    rb.add_argument("--scan-topic", default="/scan")
    rb.add_argument("--odom-topic", default="/odom")
    rb.add_argument("--no-figure", action="store_true")
    rb.set_defaults(func=_cmd_slam_rosbag)
    mi = sub.add_parser(
        "mission",
        help="drive a survey mission: every pipe in turn, localised by EKF-SLAM",
        description="Check the mission (impossible goals are refused before driving), drive it, and write "
        "summary.json, goals.csv, trajectory.csv, scans.npz, mission.png and mission.gif. Exit code 1 when a "
        "goal is not reached within the mission's tolerances.",
    )
    mi.add_argument("mission", metavar="MISSION.toml")
    mi.add_argument("--out", required=True, metavar="DIR")
    mi.add_argument("--no-figure", action="store_true", help="skip mission.png and mission.gif")
    mi.add_argument("--no-animation", action="store_true", help="skip mission.gif")
    mi.add_argument("--frames", type=int, default=120, help="frames of mission.gif")
    mi.set_defaults(func=_cmd_mission)
    ex = sub.add_parser(
        "export",
        help="export a run folder to a ROS 2 bag (MCAP) for Foxglove or ros2 bag play",
        description="Read the output folder of pgr run, pgr mission or pgr slam and write a ROS 2 bag in MCAP "
        "storage: /odom, /ground_truth, /tf, /tf_static, /scan, /cmd_vel, /ackermann_cmd, /landmarks.",
    )
    ex.add_argument("run_dir", metavar="RUN_DIR")
    ex.add_argument("--out", required=True, metavar="BAG_DIR", help="the bag folder (must not exist)")
    ex.set_defaults(func=_cmd_export)

    rep = sub.add_parser(
        "reproduce",
        help="regenerate every study into a folder with one report",
        description="Run every study pgr implements (figures, tables of the dissertation's "
        "numbers beside ours with the deviation) and write DIR/report.md with its figures.",
    )
    rep.add_argument("out", metavar="DIR", help="output folder (created if needed)")
    rep.add_argument("--quick", action="store_true", help="smaller grids, for a fast look")
    rep.add_argument(
        "--data",
        metavar="DIR",
        default=None,
        help="folder of the real datasets (victoria_park/, mrclam/); default: $PGR_DATA_DIR or ../shared/data",
    )
    rep.set_defaults(func=_cmd_reproduce)
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except PgrError as exc:
        msg = str(exc).replace("\n", " ")
        sys.stderr.write(f"pgr: error: {msg}\n")
        return 2
    except KeyboardInterrupt:  # pragma: no cover
        sys.stderr.write("pgr: interrupted\n")
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
