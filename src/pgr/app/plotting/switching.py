"""Figures of the gain switching studies of Chapters 5-6: starts that stop without switching and converge
with it (Figs. 5.3-5.7), restarts from the conditions' first stops (Figs. 6.12-6.19), the restart
prediction against simulation, and extended switching (Fig. 6.23).

Each function takes the runs a study made (:mod:`pgr.studies.reproduction`) and returns a
``matplotlib.figure.Figure``. Symbols: u1' the speed at a restart, lambda1', lambda2' the switched gains
of (5-4) and Section 6.7, R the minimum turning radius.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import matplotlib.pyplot as plt

from pgr.app.plotting import labels

__all__ = ["condition_restarts_figure", "extended_switching_figure", "restart_agreement_figure", "starts_figure"]


def _without_and_with_switching(ax, s, r0, r1, c: str) -> None:
    """One start of Figs. 5.3-5.7: the run with switching in colour ``c``, without in grey, its stop at X."""
    ax.plot(r1.x, r1.y, color=c, lw=1.4)
    ax.plot(r0.x, r0.y, color="black", lw=2.5, alpha=0.5)
    ax.plot(*r0.final_pose[:2], "X", color="tab:red", ms=9)
    ax.plot(s[0], s[1], "s", color=c, ms=7)
    ax.annotate(
        "",
        xy=(s[0] + 0.4 * math.cos(s[2]), s[1] + 0.4 * math.sin(s[2])),
        xytext=s[:2],
        arrowprops=dict(arrowstyle="-|>", color=c),
    )


def starts_figure(panels: Sequence[tuple[str, Sequence[tuple]]]):
    """Figs. 5.3, 5.4, 5.6, 5.7: one panel per class of starts (``(name, [(start, run without switching, run
    with switching), ...])``, e.g. "outside D1"): the runs with switching in colour, those without in grey
    ending at their stop (X)."""
    fig, axes = plt.subplots(1, len(panels), figsize=(13, 6), squeeze=False)
    for ax, (cls, runs) in zip(axes[0], panels, strict=True):
        for i, (s, r0, r1) in enumerate(runs):
            _without_and_with_switching(ax, s, r0, r1, f"C{i}")
        ax.plot(0, 0, "+", color="black", ms=14, mew=2)
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, alpha=0.3)
        ax.set_xlabel(labels.position("x"))
        ax.set_title(f"starts {cls}: grey = no switching (stops at X), colour = with switching", fontsize=10)
    axes[0][0].set_ylabel(labels.position("y"))
    fig.tight_layout()
    return fig


def _restart_panel(ax, title: str, p, second, r, ours: str) -> None:
    """One condition's panel: our restart from the first stop ``p``, the reported first and ``second`` stops,
    the goal."""
    ax.plot(r.x * 1e3, r.y * 1e3, color="tab:blue", lw=1.5, label=f"ours: {ours}")
    ax.plot(p[0] * 1e3, p[1] * 1e3, "X", color="black", ms=9, label="first stop (text)")
    if second:
        ax.plot(second[0] * 1e3, second[1] * 1e3, "s", mfc="none", color="tab:red", ms=10, label="second stop (text)")
    ax.plot(r.x[-1] * 1e3, r.y[-1] * 1e3, "*", color="tab:blue", ms=12)
    ax.plot(0, 0, "+", color="black", ms=12, mew=2)
    ax.axvline(0, color="grey", lw=0.6, ls=":")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(title, fontsize=10)
    ax.set_xlabel("x [mm]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="best")


def condition_restarts_figure(panels: Sequence[tuple], title: str = ""):
    """Figs. 6.12-6.19: one panel per condition, ``(panel title, first stop, reported second stop or None,
    our run, our outcome in words)``, in millimetres."""
    fig, axes = plt.subplots(1, len(panels), figsize=(4.3 * len(panels), 4.6), squeeze=False)
    for ax, panel in zip(axes[0], panels, strict=True):
        _restart_panel(ax, *panel)
    axes[0][0].set_ylabel("y [mm]")
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def restart_agreement_figure(situations: Sequence[tuple[tuple[float, float], str, bool]], R: float):
    """The restart prediction against simulation: each situation ``(right-circle centre, prediction,
    agrees)`` drawn around its centre (a circle: predicted to converge, a square: a second stop; filled red:
    the simulation disagrees), with the lines x, y = +-R of the region division."""
    fig, ax = plt.subplots(figsize=(7.5, 7))
    slot: dict[tuple[float, float], int] = {}
    off = 0.12 * R
    for c, prediction, ok in situations:
        i = slot.get(c, 0)
        slot[c] = i + 1
        dx, dy = ((-off, -off), (off, -off), (-off, off), (off, off))[i % 4]
        ax.plot(
            c[0] + dx,
            c[1] + dy,
            "o" if prediction == "converges" else "s",
            color="tab:green" if ok else "tab:red",
            mfc="none" if ok else "tab:red",
            ms=6,
        )
    for v in (-R, R):
        ax.axvline(v, color="black", lw=0.8)
        ax.axhline(v, color="black", lw=0.8)
    ax.set_aspect("equal")
    ax.set_xlabel("right-circle centre x (m)")
    ax.set_ylabel("right-circle centre y (m)")
    agree = sum(ok for *_, ok in situations)
    ax.set_title(
        f"prediction vs simulation: {agree}/{len(situations)} agree\n(circle: predicted to converge, square: second "
        "stop; filled red = disagreement;\nthe situations of one centre are drawn around it)",
        fontsize=10,
    )
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    return fig


def extended_switching_figure(restarts: dict[str, tuple], paper_run, paper_extended_run):
    """Fig. 6.23: restarts from condition 3's stops, ``restarts[where] = (lambda2 decision, its run, extended
    decision, its run)``, lambda2 switching only against extended switching; beside the simulation stop the
    text's runs with lambda1 = 0.1 (``paper_run``) and lambda1' = 0.2 (``paper_extended_run``)."""
    fig, axes = plt.subplots(1, 2, figsize=(13, 5.5))
    for ax, (lab, (d2, r2, de, re)) in zip(axes, restarts.items(), strict=True):
        for r_, col, lw, txt in (
            (r2, "tab:red", 4.0, f"lambda2 by (5-4) only ({d2.gains.lambda2:.4f}): {r2.outcome}"),
            (
                re,
                "tab:green",
                1.6,
                f"automatic extended: lambda1' = {de.gains.lambda1:.3f}, "
                f"lambda2' = {de.gains.lambda2:.4f}: {re.outcome}",
            ),
        ):
            ax.plot(r_.x * 1e3, r_.y * 1e3, color=col, lw=lw, alpha=0.6 if lw > 2 else 1.0, label=txt)
            ax.plot(r_.x[-1] * 1e3, r_.y[-1] * 1e3, "*", color=col, ms=13)
        if lab == "simulation stop":
            ax.plot(
                paper_run.x * 1e3,
                paper_run.y * 1e3,
                ":",
                color="black",
                lw=2,
                label=f"text's lambda1 = 0.1, lambda2' = 0.5346: {paper_run.outcome}",
            )
            ax.plot(paper_run.x[-1] * 1e3, paper_run.y[-1] * 1e3, "X", color="black", ms=10)
            ax.plot(
                paper_extended_run.x * 1e3,
                paper_extended_run.y * 1e3,
                "--",
                color="tab:blue",
                label=f"text's lambda1' = 0.2, lambda2' = 0.5346: {paper_extended_run.outcome}",
            )
        ax.plot(0, 0, "+", color="black", ms=12, mew=2)
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, alpha=0.3)
        ax.set_xlabel("x [mm]")
        ax.set_title(f"condition 3, restart from the {lab}", fontsize=10)
        ax.legend(fontsize=8, loc="best")
    axes[0].set_ylabel("y [mm]")
    fig.tight_layout()
    return fig
