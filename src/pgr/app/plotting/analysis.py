"""Figures of the singular-point analysis: Figs. 5.1/5.2, 6.3-6.8, 6.21/6.22 and restarts."""

from __future__ import annotations

import math
from collections.abc import Sequence

import matplotlib.pyplot as plt
import numpy as np

from pgr.app.plotting import labels
from pgr.library.analysis import RestartAnalysis, f_theta, position_on_circle, region_of_centre
from pgr.library.laws.pgr_origin import PGROriginGains

__all__ = ["surfaces_figure", "ftheta_figure", "regions_figure", "restart_figure"]


def _surface_grid(gains: PGROriginGains, extent: float, n: int = 121):
    xs = np.linspace(-extent, extent, n)
    X, Y = np.meshgrid(xs, xs)
    S1 = np.arctan2(-gains.lambda1 * X, gains.lambda2 * Y)
    S2 = np.arctan2(gains.lambda1 * X, -gains.lambda2 * Y)
    return X, Y, S1, S2


def _mask_wrap(Z):
    """Hide the cells where the heading wraps from pi to -pi (not a real edge of the surface)."""
    Z = Z.copy()
    jump = np.zeros_like(Z, dtype=bool)
    jump[:, 1:] |= np.abs(np.diff(Z, axis=1)) > math.pi
    jump[1:, :] |= np.abs(np.diff(Z, axis=0)) > math.pi
    Z[jump] = np.nan
    return Z


def surfaces_figure(
    gains: PGROriginGains,
    extent: float,
    starts: np.ndarray | None = None,
    stopped: np.ndarray | None = None,
    title: str = "",
):
    """Fig. 5.1 (S1, S2 in x-y-theta space) with starts that do / do not reach them (Fig. 5.2)."""
    X, Y, S1, S2 = _surface_grid(gains, extent, 61)
    fig = plt.figure(figsize=(13, 5.6))
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    ax.plot_surface(X, Y, _mask_wrap(S1), color="tab:red", alpha=0.45, linewidth=0, rstride=1, cstride=1)
    ax.plot_surface(X, Y, _mask_wrap(S2), color="tab:blue", alpha=0.45, linewidth=0, rstride=1, cstride=1)
    if starts is not None and stopped is not None:
        ok = ~stopped
        ax.scatter(starts[ok, 0], starts[ok, 1], starts[ok, 2], c="tab:green", s=10, label="converges")
        ax.scatter(
            starts[stopped, 0],
            starts[stopped, 1],
            starts[stopped, 2],
            c="black",
            s=10,
            marker="x",
            label="stops on S1/S2",
        )
        ax.legend(loc="upper left", fontsize=8)
    ax.set_xlabel(labels.position("x"))
    ax.set_ylabel(labels.position("y"))
    ax.set_zlabel(labels.HEADING)
    ax.set_zlim(-math.pi, math.pi)
    ax.set_title("S1 (red) and S2 (blue): u1 = 0 (5-1)")
    ax.view_init(elev=22, azim=-60)
    # a top view: the heading of S1 as a colour map, D1/D2 explained by text
    a2 = fig.add_subplot(1, 2, 2)
    Xf, Yf, S1f, _ = _surface_grid(gains, extent, 241)
    im = a2.pcolormesh(Xf, Yf, S1f, cmap="twilight", shading="auto", vmin=-math.pi, vmax=math.pi)
    fig.colorbar(im, ax=a2, label="heading theta on S1 (rad) (S2 = S1 - pi)")
    if starts is not None and stopped is not None:
        a2.scatter(starts[~stopped, 0], starts[~stopped, 1], c="tab:green", s=8, label="converges")
        a2.scatter(starts[stopped, 0], starts[stopped, 1], c="black", s=10, marker="x", label="stops")
        a2.legend(loc="upper right", fontsize=8)
    a2.axvline(0, color="white", lw=1)
    a2.set_aspect("equal")
    a2.set_xlabel(labels.position("x"))
    a2.set_ylabel(labels.position("y"))
    a2.set_title(
        f"{labels.gain('lambda1')} = {gains.lambda1:g}, {labels.gain('lambda2')} = {gains.lambda2:g}", fontsize=9
    )
    if title:
        fig.suptitle(title)
    fig.subplots_adjust(left=0.02, right=0.96, wspace=0.15)
    return fig


def ftheta_figure(
    centre,
    R: float,
    gains: PGROriginGains,
    roots: Sequence[float],
    title: str = "",
    side: str = "right",
    clip: float | None = None,
):
    """F(theta) (6-7) on (-pi, pi) with F1, F2, the roots (singular points) and the poles."""
    th = np.linspace(-math.pi, math.pi, 8001)
    k = 1.0 if side == "right" else -1.0
    F = f_theta(th, centre, R, gains, side)
    with np.errstate(divide="ignore", invalid="ignore"):
        F1 = gains.lambda1 * (centre[0] / np.sin(th) - k * R)
        F2 = gains.lambda2 * (centre[1] / np.cos(th) + k * R)
    finite = np.abs(F[np.isfinite(F)])
    clip = clip or max(4 * float(np.median(finite)), 1e-3)

    def _cut(v):
        v = np.where(np.abs(v) > clip, np.nan, v)
        return v

    fig, ax = plt.subplots(figsize=(8.5, 4.6))
    ax.plot(th, _cut(F1), "--", color="tab:orange", lw=1, label="F1 = lambda1 (x_r csc - R)")
    ax.plot(th, _cut(F2), "--", color="tab:purple", lw=1, label="F2 = lambda2 (y_r sec + R)")
    ax.plot(th, _cut(F), color="tab:blue", lw=2, label="F = F1 + F2")
    ax.axhline(0, color="black", lw=0.8)
    for p in (-math.pi / 2, 0, math.pi / 2):
        ax.axvline(p, color="grey", lw=0.6, ls=":")
    ax.plot(list(roots), [0] * len(roots), "o", color="tab:red", ms=8, label=f"singular points ({len(roots)})")
    ax.set_xlim(-math.pi, math.pi)
    ax.set_ylim(-clip, clip)
    ax.set_xticks([-math.pi, -math.pi / 2, 0, math.pi / 2, math.pi])
    ax.set_xticklabels(["-pi", "-pi/2", "0", "pi/2", "pi"])
    ax.set_xlabel(labels.HEADING)
    ax.set_ylabel("F(theta) (1/s)")
    region = region_of_centre(centre[0], centre[1], R)
    ax.set_title(title or f"{side} circle centre ({centre[0]:.3f}, {centre[1]:.3f}) m, region {region}")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    return fig


def regions_figure(
    R: float, marks: Sequence[tuple[float, float, str]] = (), extent: float | None = None, title: str = ""
):
    """Fig. 6.8: regions I-IV of a minimum-turning-circle centre, with quadrants as subscripts."""
    extent = extent or 3.0 * R
    for xm, ym, *_ in marks:
        extent = max(extent, 1.15 * abs(xm), 1.15 * abs(ym))
    fig, ax = plt.subplots(figsize=(6.8, 6.8))
    colors = {"I": "#d9f0d3", "II": "#fde0c5", "III": "#c6dbef", "IV": "#f2c6c6"}
    xs = np.linspace(-extent, extent, 401)
    X, Y = np.meshgrid(xs, xs)
    code = np.where(np.abs(X) > R, 1, 0) + np.where(np.abs(Y) > R, 2, 0)  # 3: I, 2: II, 1: III, 0: IV
    from matplotlib.colors import ListedColormap

    ax.pcolormesh(
        X,
        Y,
        code,
        cmap=ListedColormap([colors["IV"], colors["III"], colors["II"], colors["I"]]),
        shading="auto",
        vmin=-0.5,
        vmax=3.5,
    )
    for v in (-R, R):
        ax.axvline(v, color="black", lw=1)
        ax.axhline(v, color="black", lw=1)
    ax.axvline(0, color="black", lw=0.6, ls="--")
    ax.axhline(0, color="black", lw=0.6, ls="--")
    for sx in (-1, 1):
        for sy in (-1, 1):
            for cx, cy in (
                (0.5 * R, 0.5 * R),
                ((R + extent) / 2, 0.5 * R),
                (0.5 * R, (R + extent) / 2),
                ((R + extent) / 2, (R + extent) / 2),
            ):
                lab = region_of_centre(sx * cx, sy * cy, R)
                ax.text(sx * cx, sy * cy, lab[:-1] + "$_" + lab[-1] + "$", ha="center", va="center", fontsize=13)
    for xm, ym, text in marks:
        ax.plot(xm, ym, "k*", ms=12)
        below = "(sim)" in text
        ax.annotate(text, (xm, ym), textcoords="offset points", xytext=(6, -14 if below else 6), fontsize=9)
    ax.set_xlim(-extent, extent)
    ax.set_ylim(-extent, extent)
    ax.set_aspect("equal")
    ax.set_xlabel("circle centre x (m)")
    ax.set_ylabel("circle centre y (m)")
    ax.set_title(title or f"Region division (Fig. 6.8), R = {R * 1000:.1f} mm")
    fig.tight_layout()
    return fig


def restart_figure(a: RestartAnalysis, R: float, sim=None, title: str = ""):
    """The restart: stop pose, the circle driven, the roots on it, the predicted end, the simulation."""
    fig, ax = plt.subplots(figsize=(7.2, 6.4))
    th = np.linspace(-math.pi, math.pi, 721)
    cx, cy = position_on_circle(th, a.centre, R, a.side)
    ax.plot(cx, cy, color="grey", lw=1, label=f"{a.side} minimum turning circle")
    rx, ry = position_on_circle(np.array(a.roots), a.centre, R, a.side)
    ax.plot(rx, ry, "o", color="tab:red", ms=7, mfc="none", label=f"roots of F ({len(a.roots)})")
    x0, y0, t0 = a.pose
    ax.plot(x0, y0, "X", color="black", ms=10, label="stop / restart")
    L = 0.3 * R
    ax.annotate(
        "",
        xy=(x0 + L * math.cos(t0), y0 + L * math.sin(t0)),
        xytext=(x0, y0),
        arrowprops=dict(arrowstyle="-|>", color="black"),
    )
    if a.second_stop_pose:
        ax.plot(a.second_stop_pose[0], a.second_stop_pose[1], "s", color="tab:red", ms=9, label="predicted second stop")
    if a.leave_pose:
        ax.plot(a.leave_pose[0], a.leave_pose[1], "D", color="tab:green", ms=8, label="predicted leaving point P2")
    if sim is not None:
        ax.plot(sim.x, sim.y, color="tab:blue", lw=1.5, label=f"simulated restart: {sim.outcome}")
        ax.plot(sim.x[-1], sim.y[-1], "*", color="tab:blue", ms=12)
    ax.plot(a.centre[0], a.centre[1], "+", color="grey", ms=10)
    ax.plot(0, 0, "+", color="black", ms=14, mew=2)
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.set_xlabel(labels.position("x"))
    ax.set_ylabel(labels.position("y"))
    ax.legend(fontsize=8, loc="best")
    ax.set_title(title or f"restart prediction: {a.prediction} (region {a.region})", fontsize=10)
    fig.tight_layout()
    return fig
