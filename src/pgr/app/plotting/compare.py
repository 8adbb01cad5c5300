"""Figures of ``pgr compare``: the success maps side by side and the distributions of the time to
the goal and of the path ratio (path length / Reeds-Shepp length)."""

from __future__ import annotations

import math

import matplotlib.pyplot as plt
import numpy as np

from pgr.app.plotting import labels

__all__ = [
    "compare_distributions_figure",
    "compare_success_figure",
    "distributions",
    "save_compare_figures",
    "success_maps",
]

_COLOURS = {
    "pgr-paper": "#377eb8",
    "pgr-complete": "#4daf4a",
    "polar": "#ff7f00",
    "graceful": "#984ea3",
    "reeds-shepp-pursuit": "#a65628",
}


def success_maps(success: dict[str, np.ndarray], xs, ys, title: str = ""):
    """One x-y map per controller: the share of the start headings that arrive, at each start position
    (``success[name]`` has shape (nx, ny, ntheta))."""
    names = list(success)
    cols = min(len(names), 5)
    rows = int(math.ceil(len(names) / cols))
    fig, axes = plt.subplots(
        rows, cols, figsize=(2.9 * cols + 1.4, 2.9 * rows + 0.9), squeeze=False, layout="constrained"
    )
    mesh = None
    for j, (ax, name) in enumerate(zip(axes.flat, names, strict=False)):
        frac = success[name].mean(axis=2)
        mesh = ax.pcolormesh(xs, ys, frac.T, cmap="RdYlGn", vmin=0.0, vmax=1.0, shading="nearest")
        ax.set_aspect("equal")
        ax.plot(0, 0, "k+", ms=10)
        ax.set_title(f"{name}\n{100 * success[name].mean():.1f} % arrive", fontsize=10)
        ax.set_xlabel(labels.start_position("x"))
        if j % cols == 0:
            ax.set_ylabel(labels.start_position("y"))
    for ax in list(axes.flat)[len(names) :]:
        ax.set_axis_off()
    if mesh is not None:
        cb = fig.colorbar(mesh, ax=axes.ravel().tolist(), shrink=0.9, pad=0.01)
        cb.set_label("share of start headings that arrive")
    fig.suptitle(title, fontsize=11)
    return fig


def distributions(times: dict[str, tuple], ratios: dict[str, tuple], title: str = ""):
    """Empirical distribution functions of the time to the goal and of the path ratio over the starts
    that arrive, as shares of all starts (a curve ends at the controller's success fraction):
    ``times[name] = (values of the starts that arrive, number of starts)``, ratios likewise."""
    fig, (a, b) = plt.subplots(1, 2, figsize=(12, 4.6))
    for name, t in times.items():
        n_all = max(t[1], 1)
        ok = np.sort(t[0])
        if len(ok):
            a.step(ok, np.arange(1, len(ok) + 1) / n_all, where="post", color=_COLOURS.get(name), label=name)
    for name, r in ratios.items():
        n_all = max(r[1], 1)
        ok = np.sort(r[0])
        if len(ok):
            b.step(ok, np.arange(1, len(ok) + 1) / n_all, where="post", color=_COLOURS.get(name), label=name)
    a.set_xlabel("time to the goal (s)")
    a.set_ylabel("share of all starts arrived")
    a.set_title("time to the goal")
    b.set_xscale("log")
    from matplotlib.ticker import FixedLocator, NullFormatter, ScalarFormatter

    b.xaxis.set_major_locator(FixedLocator([1, 1.1, 1.25, 1.5, 2, 3, 4, 6, 10]))
    b.xaxis.set_major_formatter(ScalarFormatter())
    b.xaxis.set_minor_formatter(NullFormatter())
    b.set_xlabel("path length / Reeds-Shepp length (1 = the shortest path)")
    b.set_ylabel("share of all starts arrived")
    b.set_title("how far from the shortest path")
    for ax in (a, b):
        ax.set_ylim(0, 1.02)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=9, loc="lower right")
    fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    return fig


def compare_success_figure(runs: dict, shape, xs, ys, title: str = ""):
    """The success maps of the runs of :func:`pgr.studies.compare.compare_controllers` on a grid of ``shape``
    (nx, ny, ntheta) with axes ``xs``, ``ys`` (:func:`success_maps`)."""
    return success_maps({k: r.converged.reshape(shape) for k, r in runs.items()}, xs, ys, title)


def compare_distributions_figure(runs: dict, yardstick: np.ndarray, title: str = ""):
    """The distributions of the time to the goal and of the path ratio (the path length over ``yardstick``, the
    Reeds-Shepp length from each start) of the runs of :func:`pgr.studies.compare.compare_controllers`
    (:func:`distributions`)."""
    n = len(yardstick)
    some = yardstick > 1e-9  # a start at the goal has no path ratio
    ratio = {k: (r.path_length[r.converged & some] / yardstick[r.converged & some], n) for k, r in runs.items()}
    return distributions({k: (r.time[r.converged], n) for k, r in runs.items()}, ratio, title)


def save_compare_figures(
    runs: dict, yardstick: np.ndarray, shape, xs, ys, out_dir, maps_title: str, title: str
) -> None:
    """``compare-success.png`` and ``compare-distributions.png`` into ``out_dir`` for the runs of
    :func:`pgr.studies.compare.compare_controllers` on a grid of ``shape`` with axes ``xs``, ``ys``."""
    from pathlib import Path

    from pgr.app.plotting import save

    save(compare_success_figure(runs, shape, xs, ys, maps_title), Path(out_dir) / "compare-success.png")
    save(compare_distributions_figure(runs, yardstick, title), Path(out_dir) / "compare-distributions.png")
