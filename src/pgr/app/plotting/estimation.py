"""Figures of the EKF-SLAM studies of Section 6.3: the closed loop from several starts, the laser's circle
features of pipes, and the filter's consistency (NEES).

Each function takes what a study computed (:mod:`pgr.studies.reproduction.ch6_slam`) and returns a
``matplotlib.figure.Figure``. NEES: the normalised estimation error squared, (x - x_hat)' P^-1 (x - x_hat),
3 on average for a consistent filter of a pose (x, y, phi).
"""

from __future__ import annotations

from collections.abc import Sequence

import matplotlib.pyplot as plt
import numpy as np

__all__ = ["circle_features_figure", "closed_loop_starts_figure", "nees_figure"]


def closed_loop_starts_figure(starts: Sequence, runs: Sequence, pipes: Sequence):
    """Truth (solid) and estimate (dashed) of each closed-loop run from its start, its gain switches (x) and
    the ``pipes`` (x, y, radius) of the site."""
    fig, ax = plt.subplots(figsize=(9, 7.5))
    for i, (s, rr) in enumerate(zip(starts, runs, strict=True)):
        c = f"C{i}"
        ax.plot(rr.x, rr.y, color=c, lw=1.2)
        ax.plot(rr.extra["est_x"], rr.extra["est_y"], "--", color=c, lw=0.8)
        for e in rr.events:
            if e.type == "gain_switch":
                ax.plot(e.pose[0], e.pose[1], "x", color="tab:red", ms=8)
        ax.plot(s[0], s[1], "s", color=c, ms=6)
    for px, py, pr in pipes:
        ax.add_patch(plt.Circle((px, py), max(pr, 0.06), color="#444444"))
    ax.plot(0, 0, "*", color="#ff7f00", ms=14)
    ax.set_aspect("equal")
    ax.grid(alpha=0.3)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(
        f"{len(starts)} starts of Figs. 5.3/5.4 with EKF-SLAM in the loop: solid = truth, dashed = estimate,"
        " x = gain switch, dots = pipes",
        fontsize=9,
    )
    fig.tight_layout()
    return fig


def circle_features_figure(free: list[dict], known: list[dict]):
    """Detection rate and centre error against range, per noise level, with the circle's radius fitted
    (``free``) and known (``known``): the cells of :func:`pgr.library.estimation.features.evaluate_extractor`."""
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.3))
    for ci, sigma in enumerate(sorted({e["noise_m"] for e in free})):
        a = [e for e in free if e["noise_m"] == sigma]
        b = [e for e in known if e["noise_m"] == sigma]
        rr_ = [e["range_m"] for e in a]
        c = f"C{ci}"
        axes[0].plot(rr_, [e["detection_rate"] for e in a], "o-", color=c, label=f"noise {sigma * 1e3:g} mm")
        axes[1].plot(rr_, [e["centre_error_mm"] for e in a], "o-", color=c, label=f"{sigma * 1e3:g} mm, free radius")
        axes[1].plot(rr_, [e["centre_error_mm"] for e in b], "s--", color=c, label=f"{sigma * 1e3:g} mm, known radius")
    axes[0].set_xlabel("range to the pipe (m)")
    axes[0].set_ylabel("detection rate (of visible pipes)")
    axes[0].set_ylim(0, 1.05)
    axes[0].legend(fontsize=8)
    axes[1].set_xlabel("range to the pipe (m)")
    axes[1].set_ylabel("mean centre error (mm)")
    axes[1].legend(fontsize=7, ncol=2)
    for a_ in axes:
        a_.grid(alpha=0.3)
    fig.suptitle("Circle features of a 115 mm pipe, URG-04LX geometry, walls and corners as clutter", fontsize=10)
    fig.tight_layout()
    return fig


def nees_figure(t: np.ndarray, mean_nees: np.ndarray, band: tuple[float, float], runs: int):
    """The average pose NEES over ``runs`` Monte-Carlo runs against time ``t``, with the expected 3 and the
    95 % ``band`` (lower, upper) of the average."""
    lo, hi = band
    fig, ax = plt.subplots(figsize=(9, 3.6))
    ax.plot(t, mean_nees, lw=0.8, label=f"average pose NEES over {runs} runs")
    ax.axhline(3, color="k", lw=0.8)
    ax.axhspan(lo, hi, color="#4daf4a", alpha=0.2, label="95 % band")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("NEES")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig
