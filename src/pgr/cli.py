"""The ``pgr`` command line.

Every error caused by bad input ends the command with exit code 2 and one line on stderr
(``pgr: error: ...``); no traceback.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from .errors import PgrError

__all__ = ["main"]


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (exit code 2)."""

    def error(self, message: str):  # type: ignore[override]
        sys.stderr.write(f"pgr: error: {message} (see '{self.prog} --help')\n")
        raise SystemExit(2)


def _figure_child(conn) -> None:
    """Child process of :class:`_FigureWorker`: import matplotlib, wait for a run, draw it."""
    try:
        from .plotting import save, trajectory_figure

        job = conn.recv()
        if job is None:
            return
        result, title, u2_label, path = job
        save(trajectory_figure(result, title, u2_label=u2_label), path)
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

    def draw(self, result, title: str, u2_label: str, path: Path) -> None:
        if self.proc is None:
            from .plotting import save, trajectory_figure

            save(trajectory_figure(result, title, u2_label=u2_label), path)
        else:
            self.conn.send((result, title, u2_label, str(path)))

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
    from .io import ensure_out_dir, run_summary, write_summary, write_trajectory_csv
    from .scenarios import load_scenario, run_scenario

    scenario = load_scenario(args.scenario)
    out = ensure_out_dir(args.out)
    worker = None if args.no_figure else _FigureWorker()
    try:
        t0 = time.perf_counter()
        result = run_scenario(scenario)
        wall = time.perf_counter() - t0
        if worker is not None:
            u2_label = "u2 [rad]" if scenario.model.kind == "car" else "u2 [rad/s]"
            worker.draw(result, scenario.name, u2_label, out / "trajectory.png")
        write_summary(out / "summary.json", run_summary(result, scenario, wall))
        write_trajectory_csv(out / "trajectory.csv", result)
        if worker is not None:
            worker.finish()
    finally:
        if worker is not None:
            worker.cancel()
    x, y, th = result.final_pose
    print(
        f"{scenario.name}: {result.outcome} at t = {result.time:.2f} s, final pose "
        f"({x:.4f} m, {y:.4f} m, {th:.4f} rad); wrote {out}/"
    )
    return 0


def _cmd_scenarios(args) -> int:
    from .scenarios import builtin_scenario_path, builtin_scenarios, schema_table

    if args.action == "list":
        for name in builtin_scenarios():
            print(name)
    elif args.action == "keys":
        print(schema_table())
    else:
        if not args.name:
            raise PgrError(f"'pgr scenarios {args.action}' needs a scenario name")
        p = builtin_scenario_path(args.name)
        print(p if args.action == "path" else p.read_text(encoding="utf-8"), end="\n"
              if args.action == "path" else "")
    return 0


def _cmd_reproduce(args) -> int:
    from .reproduction import reproduce

    path = reproduce(args.out, quick=args.quick)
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
    from . import __version__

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

    rep = sub.add_parser(
        "reproduce",
        help="regenerate every study into a folder with one report",
        description="Run every study pgr implements (figures, tables of the dissertation's "
        "numbers beside ours with the deviation) and write DIR/report.md with its figures.",
    )
    rep.add_argument("out", metavar="DIR", help="output folder (created if needed)")
    rep.add_argument("--quick", action="store_true", help="smaller grids, for a fast look")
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
