"""Atlas figures: x-y outcome maps at chosen headings with the singular surfaces, the converged
fraction against heading, and comparisons of strategies and steering limits."""

from __future__ import annotations

import math

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import ListedColormap

from pgr.app.plotting import labels

__all__ = ["outcome_maps", "fraction_vs_heading", "comparison_figure"]

_CMAP = ListedColormap(["white", "#4daf4a", "#e41a1c", "#999999"])  # -, converged, stopped, timeout


def outcome_maps(
    outcome, xs, ys, ts, lambda1: float, lambda2: float, headings: int = 4, title: str = "", goal=(0.0, 0.0, 0.0)
):
    """x-y maps of the outcome at ``headings`` start headings of the grid (map frame), with S1/S2 at that
    heading: the line through the goal where lambda1 x cos(theta) + lambda2 y sin(theta) = 0 in the
    goal's frame."""
    gx, gy, gphi = goal
    idx = np.unique(np.linspace(0, len(ts) - 1, min(headings, len(ts))).round().astype(int))
    cols = min(len(idx), 4)
    rows = int(math.ceil(len(idx) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(3.6 * cols + 0.6, 3.5 * rows + 0.6), squeeze=False)
    for ax, k in zip(axes.flat, idx, strict=False):
        ax.pcolormesh(xs, ys, outcome[:, :, k].T, cmap=_CMAP, vmin=0, vmax=3, shading="nearest")
        th = ts[k]
        # S1/S2 at this heading: lambda1 x cos + lambda2 y sin = 0 in the goal's frame (heading th - gphi),
        # a line through the goal along (lambda2 sin, -lambda1 cos) there, turned into the map frame
        tl = th - gphi
        du, dv = lambda2 * math.sin(tl), -lambda1 * math.cos(tl)
        dx, dy = math.cos(gphi) * du - math.sin(gphi) * dv, math.sin(gphi) * du + math.cos(gphi) * dv
        norm = math.hypot(dx, dy) or 1.0
        reach = 2.0 * max(abs(xs[0] - gx), abs(xs[-1] - gx), abs(ys[0] - gy), abs(ys[-1] - gy), 1e-9)
        t = np.array([-reach, reach]) / norm
        ax.plot(gx + t * dx, gy + t * dy, "k--", lw=1)
        ax.set_xlim(xs[0], xs[-1])
        ax.set_ylim(ys[0], ys[-1])
        ax.set_aspect("equal")
        ax.set_title(f"theta = {th:.2f} rad: {100 * np.mean(outcome[:, :, k] == 1):.0f} % converge", fontsize=9)
        ax.plot(gx, gy, "k+", ms=10)
        if gphi != 0.0 or gx != 0.0 or gy != 0.0:
            span = max(xs[-1] - xs[0], ys[-1] - ys[0], 1e-9)
            ax.annotate(
                "",
                xy=(gx + 0.12 * span * math.cos(gphi), gy + 0.12 * span * math.sin(gphi)),
                xytext=(gx, gy),
                arrowprops=dict(arrowstyle="-|>", color="k", lw=1.5),
            )
        ax.set_xlabel(labels.start_position("x"), fontsize=8)
        ax.set_ylabel(labels.start_position("y"), fontsize=8)
    for ax in list(axes.flat)[len(idx) :]:
        ax.set_axis_off()
    handles = [plt.Rectangle((0, 0), 1, 1, color=c) for c in ("#4daf4a", "#e41a1c", "#999999")]
    fig.legend(
        handles + [plt.Line2D([], [], color="k", ls="--")],
        ["converged", "stopped", "time-out", "S1 / S2 at that heading (+: the goal)"],
        loc="lower center",
        ncol=4,
        fontsize=9,
        frameon=False,
    )
    fig.suptitle(title, fontsize=10)
    fig.tight_layout(rect=(0, 0.1, 1, 0.95))
    return fig


def fraction_vs_heading(ts, series: dict[str, np.ndarray], title: str = ""):
    """Converged fraction of the x-y grid against the start heading, one line per label."""
    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    for label, frac in series.items():
        ax.plot(ts, 100 * frac, marker=".", label=label)
    ax.set_xlabel(labels.START_HEADING)
    ax.set_ylabel("converged (% of the x-y grid)")
    ax.set_ylim(-2, 102)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    return fig


def comparison_figure(rows: list[tuple[str, float, float, float]], title: str = ""):
    """Stacked bars: converged / stopped / time-out fractions for each configuration."""
    fig, ax = plt.subplots(figsize=(1.6 * len(rows) + 2.5, 4.2))
    labels = [r[0] for r in rows]
    c, s, t = (np.array([r[i] for r in rows]) * 100 for i in (1, 2, 3))
    ax.bar(labels, c, color="#4daf4a", label="converged")
    ax.bar(labels, s, bottom=c, color="#e41a1c", label="stopped")
    ax.bar(labels, t, bottom=c + s, color="#999999", label="time-out")
    for i, v in enumerate(c):
        ax.text(i, v / 2, f"{v:.1f} %", ha="center", va="center", fontsize=9)
    ax.set_ylabel("% of starts")
    ax.set_ylim(0, 100)
    ax.legend(fontsize=8, loc="upper right")
    ax.set_title(title, fontsize=10)
    plt.setp(ax.get_xticklabels(), rotation=15, ha="right", fontsize=8)
    fig.tight_layout()
    return fig
