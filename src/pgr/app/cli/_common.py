"""What the ``pgr`` commands share: the argument parser with one-line errors, the figure worker that
overlaps importing matplotlib with a run, the progress bar on stderr and the steering-limit check.

Nothing here imports matplotlib, NumPy or the simulation at module level: ``pgr --help`` stays fast.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import re
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pgr.library.errors import ParameterError, PgrError

if TYPE_CHECKING:
    from pgr.library.models import Car
    from pgr.library.params import Param

#: what argparse takes for a negative number rather than an option: also exponent forms (-8.12e-2)
_NEGATIVE_NUMBER = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (exit code 2) that reads ``-8.12e-2`` as a number."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = _NEGATIVE_NUMBER

    def error(self, message: str):  # type: ignore[override]
        sys.stderr.write(f"pgr: error: {message} (see '{self.prog} --help')\n")
        raise SystemExit(2)


def finite(text: str) -> float:
    """An argparse type: a finite number (``nan`` and ``inf`` refused)."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return v


def declared(p: Param) -> Callable[[str], Any]:
    """An argparse type for the option declared by ``p``: the text read as its kind (an integer or a
    number) and checked against its range, so that the option and the function it feeds share one rule."""

    def convert(text: str) -> Any:
        try:
            v: Any = int(text) if p.kind == "integer" else float(text)
        except ValueError:
            kind = "an integer" if p.kind == "integer" else "a number"
            raise argparse.ArgumentTypeError(f"{p.key} = {text!r}: expected {kind} ({p.allowed})") from None
        try:
            return p.check(v)
        except ParameterError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None

    convert.__name__ = p.key  # argparse names the type in some messages
    return convert


def use_agg() -> None:
    """Choose matplotlib's Agg backend (files, no window): the CLI draws into files, whatever the user's
    default backend is. Called where the CLI draws, before pyplot draws anything; the library, the studies and
    the plotting modules choose no backend (a test session chooses Agg in ``tests/conftest.py``)."""
    import matplotlib

    matplotlib.use("Agg")


def _draw_run(result, title: str, path, scenario=None) -> None:
    """Draw a run into ``path`` (``trajectory.png``) as ``result.plot()`` draws a run of one robot
    (:func:`pgr.app.plotting.results.plot_simulation`, the plotter of the entry points ``pgr.plotters``), and a
    closed-loop run also as ``result.plot()`` draws it (:func:`pgr.app.plotting.results.plot_closed_loop`) into
    ``closed_loop.png``. A passage run's figure names the law of its ``scenario`` and draws the walls."""
    use_agg()
    from pgr.app.plotting import save
    from pgr.app.plotting.results import plot_closed_loop, plot_simulation
    from pgr.library.simulation.result import ClosedLoopResult

    options: dict[str, Any] = {}
    if scenario is not None and scenario.passage is not None:
        tr = scenario.passage.tracker
        options = {"label": f"{scenario.law}: {result.outcome}", "widths": [tr.widths(p) for p in tr.route.pieces]}
    save(plot_simulation(result, title, **options), path)
    if isinstance(result, ClosedLoopResult):
        save(
            plot_closed_loop(result, f"{title}: {result.outcome} with EKF-SLAM in the loop"),
            Path(path).with_name("closed_loop.png"),
        )


def _figure_child(conn, parent_end=None) -> None:
    """Child process of :class:`_FigureWorker`: import matplotlib, wait for a run, draw it. It closes
    its copy of the parent's end of the pipe, so that it sees the parent die (EOF) and ends too."""
    if parent_end is not None:
        parent_end.close()
    try:
        use_agg()
        import pgr.app.plotting.results  # noqa: F401  (the slow import, overlapped with the run)

        job = conn.recv()
        if job is None:
            return
        result, title, path, scenario = job
        _draw_run(result, title, path, scenario)
        conn.send("ok")
    except EOFError:  # the parent is gone
        return
    except BaseException as exc:  # reported to the parent, which exits with a clear message
        with contextlib.suppress(OSError):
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
            self.proc = ctx.Process(target=_figure_child, args=(child, self.conn), daemon=True)
            self.proc.start()
            child.close()

    def draw(self, result, title: str, path: Path, scenario=None) -> None:
        """Draw ``result`` into ``path`` (:func:`_draw_run`), in the worker when there is one."""
        if self.proc is None:
            _draw_run(result, title, path, scenario)
        else:
            self.conn.send((result, title, str(path), scenario))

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


def _progress_printer(enabled: bool) -> Callable[[int, int, float], None] | None:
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


def _car_with_limit(scenario: Any) -> Car:
    """The scenario's car, or a :class:`PgrError` when it is not a car with a steering limit."""
    from pgr.library.models import Car

    m = scenario.model
    if not isinstance(m, Car) or m.max_steer is None:
        raise PgrError(
            f'{scenario.source}: this analysis needs a car with a steering limit ([robot] model = "car" and max_steer)'
        )
    return m
