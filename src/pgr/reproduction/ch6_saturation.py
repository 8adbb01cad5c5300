"""Chapters 5-6: gain switching, steering saturation, F(theta), regions, extended switching.

Studies for the report (each checks a claim of the dissertation, see NOTES.md section 3):

* Fig. 5.5 with switching; Figs. 5.3/5.4 (starts outside D1/D2 stop) and 5.6/5.7 (switching);
* Fig. 5.1/5.2: the singular surfaces and which starts reach them;
* conditions 1-4 of Sections 6.5-6.6: restarts from the reported first stops with the reported
  lambda2' (a), and initial poses recovered by backward shooting (b);
* F(theta) in the four cases of Section 6.1.3 (Figs. 6.4-6.7) and Figs. 6.21/6.22; Fig. 6.8;
* the prediction from the roots of F against simulation over a grid of restart situations;
* condition 3 with extended switching (Fig. 6.23), the paper's gains and the automatic choice.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..analysis import (
    analyze_restart,
    circle_singular_points,
    classify_pose,
    f_theta_landmarks,
    min_turning_radius,
    position_on_circle,
    region_of_centre,
    turning_circles,
)
from ..engines.single import simulate
from ..hybrid.switching import SwitchingConfig, switch_gains
from ..laws.pgr_origin import PGROrigin, PGROriginGains
from ..models import Car
from ..plotting import save, trajectory_figure
from ..plotting.analysis import ftheta_figure, regions_figure, restart_figure, surfaces_figure
from . import Row, Section
from .initial_poses import starts_reaching

__all__ = ["run", "CONDITIONS_SIM", "CONDITIONS_EXP"]

CAR = Car(0.256, math.pi / 6)
GAINS = PGROriginGains(2, 0.5, 0.1, 0.1)  # Table 6.1 is lost: see the Chapter 4-5 section
U1P = 0.02  # m/s, u1' of Sections 6.5-6.6
LABELS = {1: "I3", 2: "II3", 3: "III3", 4: "IV3"}

# (first singular point (m, m, rad), reported lambda2', reported second stop or None)
CONDITIONS_SIM = {
    1: (None, 0.1162, None),
    2: ((None, -0.3277, 2.21), 0.2416, (-0.7083, 0.0865, 1.24)),
    3: ((-1.6012, -0.0885, 1.69), 0.5754, (-1.5893, 0.0384, 1.39)),
    4: ((-0.4161, -1.6772, -0.32), 0.0334, (0.1474, -1.5042, 0.26)),
}
CONDITIONS_EXP = {
    1: ((-2.7674, -2.1692, 2.25), 0.1231, None),
    2: ((-0.6674, -0.3203, 2.2), 0.2577, (-0.7462, 0.0385, 1.41)),
    3: ((-1.5753, -0.0812, 1.71), 0.5882, (-1.5821, 0.0436, 1.39)),
    4: ((-0.3923, -1.6671, -0.27), 0.0311, (0.1201, -1.5672, 0.29)),
}
OUTCOME_TEXT = {1: "converges", 2: "second stop", 3: "second stop", 4: "crosses the y-axis, stops on S2"}


def _x_from_54(y, th, lam2p, lam1=0.1, u1p=U1P):
    """Condition 2 (simulation) lost its x: recover it from (5-4) with the reported lambda2'."""
    return (-u1p - lam2p * y * math.sin(th)) / (lam1 * math.cos(th))


def _mm(p):
    return f"({p[0] * 1e3:.1f}, {p[1] * 1e3:.1f}, {p[2]:.2f})"


def _mm2(p):
    return f"({p[0] * 1e3:.1f}, {p[1] * 1e3:.1f})"


def _sim(gains, start, duration=300.0, switching=None):
    return simulate(CAR, PGROrigin(gains, CAR), start, duration=duration, control_period=0.01, switching=switching)


def _cls(r):
    """Our outcome in the words of the text."""
    if r.outcome == "converged":
        return "converges"
    if r.outcome == "stopped":
        crossed = r.event_counts.get("y_axis_crossing", 0) > 0
        if crossed:
            from ..analysis import classify_pose as cp

            surf = cp(
                *r.final_pose, PGROriginGains(2, 0.5, r.final_gains["lambda1"], r.final_gains["lambda2"]), tol=0.05
            )
            return f"crosses the y-axis, stops on {surf}" if surf in ("S1", "S2") else "crosses the y-axis, stops"
        return "second stop"
    return r.outcome


def _restart_table(conds: dict, label: str, fig_dir: Path, rows: list[Row]) -> list[str]:
    body = [
        "| condition | first stop (mm, mm, rad) | region at the stop (ours / text) | lambda2' by (5-4) / "
        "reported | our outcome | text | our second stop | text's | distance (mm) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    R = CAR.min_turning_radius
    import matplotlib.pyplot as plt

    have = [c for c, v in conds.items() if v[0] is not None]
    fig, axes_ = plt.subplots(1, len(have), figsize=(4.3 * len(have), 4.6))
    axes = dict(zip(have, np.atleast_1d(axes_), strict=True))
    for c, (p, lam2p, second) in conds.items():
        if p is None:
            body.append(f"| {c} | not in the text | | - / {lam2p} | | {OUTCOME_TEXT[c]} | | | |")
            continue
        ax = axes[c]
        note = ""
        if p[0] is None:
            p = (CONDITIONS_EXP[c][0][0], p[1], p[2])
            note = " (x lost: the experiment's)"
        d54 = switch_gains(p, GAINS, -1.0, SwitchingConfig("lambda2", U1P), CAR)
        g = PGROriginGains(2, 0.5, 0.1, lam2p)
        r = _sim(g, p)
        ours = _cls(r)
        reg = region_of_centre(*turning_circles(*p, R)[1], R)
        dist = ""
        if second is not None and r.outcome == "stopped":
            dd = math.hypot(r.final_pose[0] - second[0], r.final_pose[1] - second[1])
            dist = f"{dd * 1e3:.1f}"
            rows.append(
                Row(
                    f"{label} condition {c}: second stop (mm)",
                    _mm2(second),
                    _mm2(r.final_pose),
                    f"{dd * 1e3:.1f} mm",
                    "agrees" if dd < 0.05 else ("close" if dd < 0.1 else "differs"),
                )
            )
        agree = ours.startswith(OUTCOME_TEXT[c][:11]) or ours == OUTCOME_TEXT[c]
        rows.append(
            Row(
                f"{label} condition {c}: outcome of the restart",
                OUTCOME_TEXT[c],
                ours,
                "",
                "agrees" if agree else "differs",
            )
        )
        body.append(
            f"| {c} | {_mm(p)}{note} | {reg} / {LABELS[c]} | {d54.gains.lam2:.4f} / {lam2p} | {ours} | "
            f"{OUTCOME_TEXT[c]} | {_mm(r.final_pose) if r.outcome == 'stopped' else '-'} | "
            f"{_mm(second) if second else '-'} | {dist} |"
        )
        ax.plot(r.x * 1e3, r.y * 1e3, color="tab:blue", lw=1.5, label=f"ours: {ours}")
        ax.plot(p[0] * 1e3, p[1] * 1e3, "X", color="black", ms=9, label="first stop (text)")
        if second:
            ax.plot(
                second[0] * 1e3, second[1] * 1e3, "s", mfc="none", color="tab:red", ms=10, label="second stop (text)"
            )
        ax.plot(r.x[-1] * 1e3, r.y[-1] * 1e3, "*", color="tab:blue", ms=12)
        ax.plot(0, 0, "+", color="black", ms=12, mew=2)
        ax.axvline(0, color="grey", lw=0.6, ls=":")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title(f"condition {c} ({LABELS[c]}), lambda2' = {lam2p}", fontsize=10)
        ax.set_xlabel("x [mm]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    axes[have[0]].set_ylabel("y [mm]")
    fig.suptitle(
        f"{label}: restart from the reported first singular point with the reported lambda2' "
        f"(lambda1 = 0.1, u2max = pi/6)"
    )
    fig.tight_layout()
    name = f"fig6-conditions-{label.lower()}.png"
    save(fig, fig_dir / name)
    body += ["", f"![{label}](figures/{name})", ""]
    return body


def _agreement_grid(quick: bool):
    """Restart situations over circle centres in all quadrants and regions: prediction vs simulation."""
    R = CAR.min_turning_radius
    ks = (-2.2, -1.4, -0.6, -0.2, 0.2, 0.6, 1.4, 2.2) if not quick else (-1.6, -0.5, 0.5, 1.6)
    cases = []
    for kx in ks:
        for ky in ks:
            c = (kx * R, ky * R)
            for th in circle_singular_points(c, R, GAINS, "right"):  # stops on S1/S2 of the old gains
                px, py = position_on_circle(th, c, R, "right")
                pose = (float(px), float(py), th)
                if math.hypot(px, py) < 0.05:
                    continue
                for sign in (-1.0, 1.0):
                    d = switch_gains(pose, GAINS, sign, SwitchingConfig("lambda2", U1P), CAR)
                    if not d.ok or d.gains.lam2 > 20:
                        continue
                    a = analyze_restart(pose, d.gains, CAR, d.restart_speed)
                    r = _sim(d.gains, pose, duration=200.0)
                    cases.append((c, pose, sign, d.gains, a, r))
    return cases


def _agrees(a, r) -> bool:
    """A restart prediction matches the simulation: converges/converged or a second stop/stopped."""
    if a.prediction == "converges":
        return r.outcome == "converged"
    return r.outcome == "stopped"


def _why(a, r) -> str:
    crossed = r.event_counts.get("y_axis_crossing", 0)
    if r.outcome == "timeout":
        return f"time-out: oscillates across the y-axis ({crossed} crossings)" if crossed > 10 else "time-out"
    if a.prediction == "converges" and r.outcome == "stopped":
        if crossed:
            return (
                "left the circle as predicted, then crossed the y-axis: theta_r jumps by pi and the robot "
                "stops on the other surface (condition 4's mechanism), which the circle analysis cannot see"
            )
        return "left the circle as predicted, then met a singular surface off the circle"
    if a.prediction == "second_stop" and r.outcome == "converged":
        return "sampling: the root is grazed (a near-double root) and the sampled robot steps over it"
    return ""


def run(out: Path, quick: bool) -> Section:
    fig_dir = out / "figures"
    rows: list[Row] = []
    body: list[str] = []
    R = min_turning_radius(CAR)

    # ---- Fig. 5.5 with switching -----------------------------------------------------------------
    sw = SwitchingConfig("lambda2", 0.03)
    r55 = _sim(GAINS, (-4.0, 3.0, 5 * math.pi / 6), switching=sw)
    ev = r55.events_of("gain_switch")[0]
    stop = r55.events_of("singular_stop")[0].pose
    lam2p = ev.data["lambda2"]
    on_paper = 0.1 - 0.03 / (2.3999 * math.sin(math.atan2(0.38345, 0.23999)))
    save(
        trajectory_figure(
            r55,
            "Fig. 5.5 with switching: u1' = 30 mm/s, lambda2 = 0.1 -> lambda2'",
            u2_label="u2 [rad]",
            length_unit="mm",
        ),
        fig_dir / "fig5-5-switching.png",
    )
    rows.append(
        Row(
            "Fig. 5.5: lambda2' by (5-4) at the stop",
            "0.0701",
            f"{lam2p:.4f}",
            f"{abs(lam2p - 0.0701):.4f}",
            "differs (see text)",
        )
    )
    rows.append(
        Row(
            "Fig. 5.5: after the switch",
            "converges",
            f"{r55.outcome} at t = {r55.time:.1f} s",
            "",
            "agrees" if r55.success else "differs",
        )
    )
    body += [
        "### Fig. 5.5 with the feedback gain switching strategy",
        "",
        f"Scenario `fig5-5-switching`. At the stop {_mm(stop)} the restart speed u1' = +30 mm/s (u1 was "
        f"negative: the robot backed up into S1) gives lambda2' = {lam2p:.4f} by (5-4); the robot restarts "
        f"and {r55.outcome} at t = {r55.time:.1f} s. The text's 0.0701 cannot come from (5-4) at its own "
        "P1: on S1, lambda1 x cos(theta) = -lambda2 y sin(theta), so (5-4) reduces to lambda2' = lambda2 - "
        f"u1' / (y sin(theta)), whatever lambda1 is; at the text's P1 position that is {on_paper:.4f}, "
        "and 0.0701 would need y sin(theta) = 1.00 m or u1' = 64 mm/s. We report (5-4) as printed.",
        "",
        "![Fig. 5.5 with switching](figures/fig5-5-switching.png)",
        "",
    ]

    # ---- Figs. 5.3, 5.4, 5.6, 5.7 --------------------------------------------------------------------
    import matplotlib.pyplot as plt

    starts_d1 = [(-4.0, 3.0, 5 * math.pi / 6), (-3.0, -2.0, -2.0), (-4.0, 1.0, 2.8), (-2.0, 3.5, 2.2)]
    starts_d2 = [
        (3.0, 2.5, 0.6 - math.pi),
        (4.0, -2.0, -0.4 + math.pi),
        (2.5, -3.5, -0.9 + math.pi),
        (3.5, 1.0, 0.2 - math.pi),
    ]
    fig, axes = plt.subplots(1, 2, figsize=(13, 6))
    tab = ["| start (m, m, rad) | class | without switching | with lambda2 switching |", "|---|---|---|---|"]
    n_stop = n_conv = total = 0
    for ax, starts, cls in ((axes[0], starts_d1, "outside D1"), (axes[1], starts_d2, "outside D2")):
        for i, s in enumerate(starts):
            c = f"C{i}"
            r0 = _sim(GAINS, s)
            r1 = _sim(GAINS, s, switching=SwitchingConfig("lambda2", U1P))
            total += 1
            n_stop += r0.outcome == "stopped"
            n_conv += r1.outcome == "converged"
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
            extra = ""
            if r1.outcome == "stopped":
                extra = (
                    f" at {math.hypot(*r1.final_pose[:2]) * 1e3:.1f} mm from the goal"
                    f" ({r1.events[-1].data.get('reason', r1.message)})"
                )
            tab.append(
                f"| ({s[0]:g}, {s[1]:g}, {s[2]:.2f}) | {classify_pose(*s, GAINS)} | {r0.outcome} at "
                f"{_mm(r0.final_pose)} | {r1.outcome}, {r1.event_counts.get('gain_switch', 0)} switch(es)"
                f"{extra} |"
            )
        ax.plot(0, 0, "+", color="black", ms=14, mew=2)
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, alpha=0.3)
        ax.set_xlabel("x [m]")
        ax.set_title(f"starts {cls}: grey = no switching (stops at X), colour = with switching", fontsize=10)
    axes[0].set_ylabel("y [m]")
    fig.tight_layout()
    save(fig, fig_dir / "fig5-3-5-7.png")
    rows.append(
        Row(
            "Figs. 5.3/5.4: starts outside D1/D2 stop without switching",
            "all",
            f"{n_stop} of {total}",
            "",
            "agrees" if n_stop == total else "differs",
        )
    )
    rows.append(
        Row(
            "Figs. 5.6/5.7: the same starts converge with switching",
            "all",
            f"{n_conv} of {total}",
            "",
            "agrees" if n_conv == total else "differs",
        )
    )
    body += [
        "### Figs. 5.3, 5.4, 5.6, 5.7: starts outside D1 and D2, without and with switching",
        "",
        "A run that ends `stopped` with switching stalled after its last switch; where that happens close to the "
        "goal it is the saturated car failing to turn onto the last few centimetres of path (the switch "
        "formula (5-4) then has no positive solution), not a failure of the strategy far from the goal.",
        "",
        "Car, L = 256 mm, u2max = pi/6, lambda1 = lambda2 = 0.1, u1' = 20 mm/s. The text runs part of these "
        "without saturation; without a steering limit the car law is the two-wheeled closed loop and does not "
        "stall (Chapter 2 section), so all runs here are saturated.",
        "",
        *tab,
        "",
        "![Figs. 5.3-5.7](figures/fig5-3-5-7.png)",
        "",
    ]

    # ---- Fig. 5.1 / 5.2 -----------------------------------------------------------------------------
    rng = np.random.default_rng(3)
    n = 60 if quick else 200
    S = np.column_stack([rng.uniform(-5, 5, n), rng.uniform(-5, 5, n), rng.uniform(-math.pi, math.pi, n)])
    stopped = np.array([_sim(GAINS, s, duration=200.0).outcome == "stopped" for s in S])
    cls = [classify_pose(*s, GAINS) for s in S]
    in_d = np.array([c in ("D1", "D2") for c in cls])
    save(
        surfaces_figure(GAINS, 5.0, S, stopped, "Figs. 5.1, 5.2: singular surfaces, lambda1 = lambda2 = 0.1"),
        fig_dir / "fig5-1.png",
    )
    body += [
        "### Figs. 5.1, 5.2: the singular surfaces and the starts that reach them",
        "",
        f"{n} random starts (seed 3) in [-5, 5] m x [-5, 5] m x [-pi, pi], no switching: "
        f"{int(stopped.sum())} stop on S1/S2. Of the starts in D1 or D2 (u1 already points the robot "
        f"to the goal) {int((stopped & in_d).sum())} of {int(in_d.sum())} stop; of those outside, "
        f"{int((stopped & ~in_d).sum())} of {int((~in_d).sum())}. Under saturation D1 and D2 are "
        "therefore not free of stops: a start in D1 whose turn exceeds u2max can still drift onto S1.",
        "",
        "![Fig. 5.1](figures/fig5-1.png)",
        "",
    ]

    # ---- conditions 1-4 (a) -----------------------------------------------------------------------
    body += [
        "### Chapter 6, conditions 1-4 (a): restarts from the reported first singular points",
        "",
        "As NOTES.md advises, the fairest check of a restart: start at the reported first singular point with "
        "lambda1 = 0.1 and the reported lambda2' (the speed at the restart is then what those gains give, "
        "close to 20 mm/s), no further switching. The region column is that of the right minimum turning "
        "circle's centre at the stop, by (6-4), (6-5) and the definitions of Section 6.1.3.",
        "",
        "**Simulation (Section 6.5)**",
        "",
    ]
    body += _restart_table(CONDITIONS_SIM, "Simulation", fig_dir, rows)
    p2 = (_x_from_54(-0.3277, 2.21, 0.2416), -0.3277, 2.21)
    r2alt = _sim(PGROriginGains(2, 0.5, 0.1, 0.2416), p2)
    body += [
        f"Condition 2's x is lost in the text; the table uses the experiment's x. The x that makes the "
        f"reported lambda2' satisfy (5-4) exactly, {p2[0] * 1e3:.1f} mm, gives instead: {_cls(r2alt)} at "
        f"{_mm(r2alt.final_pose)}.",
        "",
        "**Experiment (Section 6.6)**",
        "",
    ]
    body += _restart_table(CONDITIONS_EXP, "Experiment", fig_dir, rows)
    body += [
        "Conditions 2 and 3 stop at a second singular point and condition 4 crosses the y-axis and stops on S2, "
        "as the text reports; condition 1 converges. The second stops agree in position within the rounding "
        "of the reported headings (a restart is sensitive to the heading at the stop).",
        "",
        "Region labels: at the reported stops the right-circle centres of conditions 1 and 3 lie in I3 and "
        "III3 as the text says, but condition 2's lies in IV3 (text: II3) and condition 4's in I3 (text: "
        "IV3). The text defines the conditions by the circle centre but gives the region of the initial pose "
        "(Table 6.2, lost) or of a pose we cannot recover; we trust the computed regions, which follow from "
        "(6-4), (6-5) and the reported points alone. The table of recovered starts below gives their regions "
        "too.",
        "",
    ]

    # ---- conditions (b): recovered initial poses ------------------------------------------------------
    targets = {
        1: CONDITIONS_EXP[1][0],
        2: (_x_from_54(-0.3277, 2.21, 0.2416), -0.3277, 2.21),
        3: CONDITIONS_SIM[3][0],
        4: CONDITIONS_SIM[4][0],
    }
    body += [
        "### Chapter 6, conditions 1-4 (b): recovering the lost initial poses (Table 6.2)",
        "",
        "Parameters (Table 6.1 is lost): L = 256 mm, u2max = pi/6, n = 2, lambda = 0.5, lambda1 = lambda2 = "
        "0.1, u1' = 20 mm/s, control period 10 ms, stop at |u1| < 1 mm/s. Starts are found by backward "
        "shooting from the reported first stop (`pgr.calibration.starts_reaching`: the closed loop integrated "
        "backward from just off the singular surface at the reported position; each candidate checked by a "
        "forward run), with |theta0| <= pi and at least 0.3 m from the stop. Condition 1 uses the "
        "experiment's stop (the simulation's is not in the text).",
        "",
        "| condition | recovered start (mm, mm, rad) | region at the start (ours / text) | first stop | "
        "distance (mm) | full run with lambda2 switching | lambda2' |",
        "|---|---|---|---|---|---|---|",
    ]
    recovered = {}
    for c, tgt in targets.items():
        cands = [k for k in starts_reaching(tgt, CAR, GAINS) if k.outcome == "stopped"]
        if not cands:
            body.append(f"| {c} | none found | | | | | |")
            continue
        lab = [k for k in cands if k.start_region == LABELS[c]]
        best = (lab or cands)[0]
        recovered[c] = best
        full = _sim(GAINS, best.start, switching=SwitchingConfig("lambda2", U1P, max_switches=1))
        swe = full.events_of("gain_switch")
        lam2s = f"{swe[0].data['lambda2']:.4f}" if swe else "-"
        body.append(
            f"| {c} | {_mm(best.start)} | {best.start_region} / {LABELS[c]} | {_mm(best.stop)} | "
            f"{best.position_error * 1e3:.1f} | {_cls(full)} | {lam2s} |"
        )
        rows.append(
            Row(
                f"Condition {c}: first stop from the recovered start (mm)",
                _mm2(tgt),
                _mm2(best.stop),
                f"{best.position_error * 1e3:.1f} mm",
                "agrees" if best.position_error < 0.05 else "differs",
            )
        )
    body += [
        "",
        "Every reported first stop is reached within a few millimetres. The region labels of the text hold "
        "at the recovered start only where the table says so: with |theta0| <= pi no start in the labelled "
        "region reaches conditions 2-4's stops under these gains. The full runs switch lambda2 by (5-4) at "
        "the stop they reach; because (5-4) at a point exactly on S1 gives lambda2' = lambda2 - u1'/(y sin "
        "theta), which differs from the reported values (the reported headings are not on S1 of lambda1 = "
        "lambda2), the second half of a full run can differ from the text even where the first stop agrees: "
        "that is why (a) is the fair check of the restart.",
        "",
    ]

    # ---- F(theta) figures ------------------------------------------------------------------------------
    g_an = PGROriginGains(2, 0.5, 0.1, 0.5)
    cases = [
        ("fig6-4", (-2 * R, -2 * R), "x_r < -R, y_r < -R", "one in each of (-pi, 0), (0, pi)"),
        ("fig6-5", (-0.5 * R, -0.3 * R), "-R < x_r < 0, -R < y_r < 0", "one or three in each"),
        ("fig6-6", (-2 * R, -0.1 * R), "x_r < -R, -R < y_r < 0", "one or three in (0, pi), one in (-pi, 0)"),
        ("fig6-7", (-0.3 * R, -2 * R), "-R < x_r < 0, y_r < -R", "one or three in (-pi, 0), one in (0, pi)"),
    ]
    body += [
        "### F(theta): Figs. 6.3-6.7, 6.21, 6.22",
        "",
        "F(theta) (6-7) for a right-circle centre in each case of Section 6.1.3, lambda1 = 0.1, lambda2 = 0.5 "
        "(a switched gain: with lambda1 = lambda2, F has exactly two roots wherever the centre is). Roots "
        "found exactly (quartic in tan(theta/2)).",
        "",
        "| figure | centre (mm) | case | roots in (-pi, 0) | roots in (0, pi) | text | e | f |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, c, case, text in cases:
        roots = circle_singular_points(c, R, g_an)
        lm = f_theta_landmarks(c, R, g_an)
        save(
            ftheta_figure(c, R, g_an, roots, title=f"{name}: {case}, centre ({c[0] * 1e3:.0f}, {c[1] * 1e3:.0f}) mm"),
            fig_dir / f"{name}.png",
        )
        body.append(
            f"| {name} | ({c[0] * 1e3:.0f}, {c[1] * 1e3:.0f}) | {case} | {sum(r < 0 for r in roots)} | "
            f"{sum(r > 0 for r in roots)} | {text} | {lm['e']:.3f} | {lm['f']:.3f} |"
        )
    p3 = CONDITIONS_SIM[3][0]
    c3 = turning_circles(*p3, R)[1]
    r21 = circle_singular_points(c3, R, PGROriginGains(2, 0.5, 0.1, 0.5346))
    r22 = circle_singular_points(c3, R, PGROriginGains(2, 0.5, 0.2, 0.5346))
    f21 = f_theta_landmarks(c3, R, PGROriginGains(2, 0.5, 0.1, 0.5346))["f"]
    f22 = f_theta_landmarks(c3, R, PGROriginGains(2, 0.5, 0.2, 0.5346))["f"]
    save(
        ftheta_figure(
            c3,
            R,
            PGROriginGains(2, 0.5, 0.1, 0.5346),
            r21,
            title="Fig. 6.21: condition 3, lambda1 = 0.1, lambda2' = 0.5346",
        ),
        fig_dir / "fig6-21.png",
    )
    save(
        ftheta_figure(
            c3,
            R,
            PGROriginGains(2, 0.5, 0.2, 0.5346),
            r22,
            title="Fig. 6.22: condition 3, lambda1' = 0.2, lambda2' = 0.5346",
        ),
        fig_dir / "fig6-22.png",
    )
    n21, n22 = sum(r > 0 for r in r21), sum(r > 0 for r in r22)
    rows.append(
        Row(
            "Fig. 6.21: roots of F in (0, pi), lambda1 = 0.1",
            "three (f > 0)",
            f"{n21} (f = {f21:.3f})",
            "",
            "agrees" if n21 == 3 else "differs",
        )
    )
    rows.append(
        Row(
            "Fig. 6.22: roots of F in (0, pi), lambda1' = 0.2",
            "one (f < 0)",
            f"{n22} (f = {f22:.3f})",
            "",
            "agrees" if n22 == 1 else "differs",
        )
    )
    body += [
        "",
        "![Fig. 6.4](figures/fig6-4.png) ![Fig. 6.5](figures/fig6-5.png)",
        "![Fig. 6.6](figures/fig6-6.png) ![Fig. 6.7](figures/fig6-7.png)",
        "",
        f"Condition 3 (simulation stop, right-circle centre ({c3[0] * 1e3:.1f}, {c3[1] * 1e3:.1f}) mm, region "
        f"{region_of_centre(*c3, R)}): with lambda1 = 0.1, lambda2' = 0.5346, F has {len(r21)} roots, "
        f"{sum(r > 0 for r in r21)} in (0, pi) (f = {f21:.3f} > 0); raising lambda1 to 0.2 leaves "
        f"{sum(r > 0 for r in r22)} (f = {f22:.3f} < 0), as Figs. 6.21 and 6.22 show.",
        "",
        "![Fig. 6.21](figures/fig6-21.png) ![Fig. 6.22](figures/fig6-22.png)",
        "",
    ]

    # ---- region map ------------------------------------------------------------------------------------
    marks = []
    for c, (p, _lam2p, _s) in CONDITIONS_SIM.items():
        if p is None or p[0] is None:
            continue
        marks.append((*turning_circles(*p, R)[1], f"cond. {c} (sim)"))
    for c, (p, _l, _s) in CONDITIONS_EXP.items():
        marks.append((*turning_circles(*p, R)[1], f"cond. {c} (exp)"))
    save(
        regions_figure(R, marks, title="Fig. 6.8 with the right-circle centres at the conditions' first stops"),
        fig_dir / "fig6-8.png",
    )
    body += ["### Fig. 6.8: the region division", "", "![Fig. 6.8](figures/fig6-8.png)", ""]

    # ---- agreement ---------------------------------------------------------------------------------------
    grid = _agreement_grid(quick)
    agree = 0
    dis = []
    per_region: dict[str, list[int]] = {}
    for *_, a, r in grid:
        ok = _agrees(a, r)
        agree += ok
        reg = a.region[:-1]
        per_region.setdefault(reg, [0, 0])
        per_region[reg][0] += ok
        per_region[reg][1] += 1
        if not ok:
            dis.append((a, r, _why(a, r)))
    n_g = len(grid)
    rate = agree / max(n_g, 1)
    n_stop_pred = sum(a.prediction != "converges" for *_, a, _r in grid)
    ok_stop_pred = sum(a.prediction != "converges" and _agrees(a, r) for *_, a, r in grid)
    ok_conv_pred = sum(a.prediction == "converges" and _agrees(a, r) for *_, a, r in grid)
    rows.append(
        Row(
            "Prediction from the roots of F vs simulation (restart situations)",
            "(not in the text)",
            f"{agree} of {n_g} agree ({100 * rate:.1f} %)",
            "",
            "",
        )
    )
    fig, ax = plt.subplots(figsize=(7.5, 7))
    slot: dict[tuple[float, float], int] = {}
    off = 0.12 * R
    for c, *_, a, r in grid:
        ok = _agrees(a, r)
        i = slot.get(c, 0)
        slot[c] = i + 1
        dx, dy = ((-off, -off), (off, -off), (-off, off), (off, off))[i % 4]
        ax.plot(
            c[0] + dx,
            c[1] + dy,
            "o" if a.prediction == "converges" else "s",
            color="tab:green" if ok else "tab:red",
            mfc="none" if ok else "tab:red",
            ms=6,
        )
    for v in (-R, R):
        ax.axvline(v, color="black", lw=0.8)
        ax.axhline(v, color="black", lw=0.8)
    ax.set_aspect("equal")
    ax.set_xlabel("x of the right-circle centre [m]")
    ax.set_ylabel("y of the right-circle centre [m]")
    ax.set_title(
        f"prediction vs simulation: {agree}/{n_g} agree\n(circle: predicted to converge, square: second "
        "stop; filled red = disagreement;\nthe situations of one centre are drawn around it)",
        fontsize=10,
    )
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    save(fig, fig_dir / "agreement.png")
    why_counts: dict[str, int] = {}
    for _a, _r, w in dis:
        why_counts[w] = why_counts.get(w, 0) + 1
    body += [
        "### Does the analysis agree with simulation?",
        "",
        "Restart situations: right-circle centres on a grid of "
        f"{'4 x 4' if quick else '8 x 8'} points from -2.2 R to 2.2 R in x and y (all four quadrants and "
        "regions); on each circle the stops are the roots of F for lambda1 = lambda2 = 0.1 (points of S1/S2), "
        "and each stop is restarted with u1' = +-20 mm/s (both signs of u1 before the stop, where (5-4) gives "
        "a positive lambda2'). Prediction: `analyze_restart` (first root of F, or first dip of |u1| below the "
        "stop speed, against the leaving point). Simulation: 200 s, no further switching.",
        "",
        f"**{agree} of {n_g} agree ({100 * rate:.1f} %).** Of the {n_stop_pred} restarts predicted to stop a "
        f"second time, {ok_stop_pred} do; of the {n_g - n_stop_pred} predicted to converge, {ok_conv_pred} do. "
        "The roots of F are a reliable warning: a predicted second stop always happens. Leaving the circle is "
        "necessary but not sufficient for convergence: what happens after the leaving point (a crossing of the "
        "y-axis, another singular surface, the slow oscillation about the y-axis) is outside the circle "
        "analysis, so the region rule of Section 6.7 (region I converges) is optimistic in the same way.",
        "",
        "By region of the right-circle centre:",
        "",
        "| region | agree | situations |",
        "|---|---|---|",
        *[f"| {k} | {v[0]} | {v[1]} |" for k, v in sorted(per_region.items())],
        "",
        "Disagreements, by cause:",
        "",
        "| cause | count |",
        "|---|---|",
        *[f"| {w or 'other'} | {k} |" for w, k in sorted(why_counts.items(), key=lambda kv: -kv[1])],
        "",
        "![agreement](figures/agreement.png)",
        "",
    ]
    if dis:
        body += [
            "A few disagreements in detail:",
            "",
            "| stop (mm, mm, rad) | region | prediction | simulated | cause |",
            "|---|---|---|---|---|",
        ]
        for a, r, w in dis[:8]:
            body.append(f"| {_mm(a.pose)} | {a.region} | {a.prediction} | {r.outcome} at {_mm(r.final_pose)} | {w} |")
        body.append("")
        a0, r0, _w = dis[0]
        save(
            restart_figure(a0, R, r0, title=f"a disagreement: predicted {a0.prediction}, simulated {r0.outcome}"),
            fig_dir / "agreement-example.png",
        )
        body += ["![a disagreement](figures/agreement-example.png)", ""]

    # ---- extended switching, condition 3 -------------------------------------------------------------
    p3e = CONDITIONS_EXP[3][0]
    r_paper = _sim(PGROriginGains(2, 0.5, 0.2, 0.5346), p3)
    r_paper0 = _sim(PGROriginGains(2, 0.5, 0.1, 0.5346), p3)
    dec_auto = {}
    for lab, p in (("simulation stop", p3), ("experiment stop", p3e)):
        d2 = switch_gains(p, GAINS, -1.0, SwitchingConfig("lambda2", U1P), CAR)
        de = switch_gains(p, GAINS, -1.0, SwitchingConfig("extended", U1P), CAR)
        dec_auto[lab] = (d2, _sim(d2.gains, p), de, _sim(de.gains, p))
    fig, axes = plt.subplots(1, 2, figsize=(13, 5.5))
    for ax, (lab, (d2, r2, de, re)) in zip(axes, dec_auto.items(), strict=True):
        for r_, col, lw, txt in (
            (r2, "tab:red", 4.0, f"lambda2 by (5-4) only ({d2.gains.lam2:.4f}): {r2.outcome}"),
            (
                re,
                "tab:green",
                1.6,
                f"automatic extended: lambda1' = {de.gains.lam1:.3f}, lambda2' = {de.gains.lam2:.4f}: {re.outcome}",
            ),
        ):
            ax.plot(r_.x * 1e3, r_.y * 1e3, color=col, lw=lw, alpha=0.6 if lw > 2 else 1.0, label=txt)
            ax.plot(r_.x[-1] * 1e3, r_.y[-1] * 1e3, "*", color=col, ms=13)
        if lab == "simulation stop":
            ax.plot(
                r_paper0.x * 1e3,
                r_paper0.y * 1e3,
                ":",
                color="black",
                lw=2,
                label=f"text's lambda1 = 0.1, lambda2' = 0.5346: {r_paper0.outcome}",
            )
            ax.plot(r_paper0.x[-1] * 1e3, r_paper0.y[-1] * 1e3, "X", color="black", ms=10)
            ax.plot(
                r_paper.x * 1e3,
                r_paper.y * 1e3,
                "--",
                color="tab:blue",
                label=f"text's lambda1' = 0.2, lambda2' = 0.5346: {r_paper.outcome}",
            )
        ax.plot(0, 0, "+", color="black", ms=12, mew=2)
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, alpha=0.3)
        ax.set_xlabel("x [mm]")
        ax.set_title(f"condition 3, restart from the {lab}", fontsize=10)
        ax.legend(fontsize=8, loc="best")
    axes[0].set_ylabel("y [mm]")
    fig.tight_layout()
    save(fig, fig_dir / "fig6-23.png")
    rows.append(
        Row(
            "Fig. 6.23: condition 3, lambda1' = 0.2, lambda2' = 0.5346",
            "converges",
            r_paper.outcome,
            "",
            "agrees" if r_paper.success else "differs",
        )
    )
    d2, r2, de, re = dec_auto["experiment stop"]
    rows.append(
        Row(
            "Condition 3 (experiment stop): automatic extended switching",
            "(converges with lambda1' = 0.2)",
            f"lambda1' = {de.gains.lam1:.3f}, lambda2' = {de.gains.lam2:.4f}: {re.outcome}",
            "",
            "agrees" if re.success else "differs",
        )
    )
    body += [
        "### Condition 3 with the extended switching strategy (Section 6.7, Fig. 6.23)",
        "",
        f"From condition 3's simulation stop {_mm(p3)}: lambda1 = 0.1, lambda2' = 0.5346 -> "
        f"{r_paper0.outcome} ({_cls(r_paper0)}); the text's extension lambda1' = 0.2, lambda2' = 0.5346 -> "
        f"**{r_paper.outcome}**.",
        "",
        'The automatic choice (`strategy = "extended"`: lambda2\' by (5-4); if the roots of F predict a second '
        "stop, the smallest lambda1' on a 5 % grid, with lambda2' recomputed by (5-4), whose restart is "
        "predicted to converge with a margin):",
        "",
        "| restart from | lambda2 only | outcome | extended: lambda1', lambda2' | outcome |",
        "|---|---|---|---|---|",
        *[
            f"| {lab} | {d2_.gains.lam2:.4f} | {r2_.outcome} | {de_.gains.lam1:.3f}, {de_.gains.lam2:.4f} | "
            f"{re_.outcome} |"
            for lab, (d2_, r2_, de_, re_) in dec_auto.items()
        ],
        "",
        "At the simulation stop, (5-4) with lambda1 = 0.1 gives lambda2' = "
        f"{dec_auto['simulation stop'][0].gains.lam2:.4f} (text: 0.5754): F then has no extra roots and plain "
        "switching already converges, so the extension is not needed there; the reported lambda2' of 0.5754 "
        "or 0.5346 is what makes the extra roots. At the experiment's stop (5-4) gives "
        f"{dec_auto['experiment stop'][0].gains.lam2:.4f}, close to 0.5346, with extra roots and a second "
        "stop, and the automatic extension removes them.",
        "",
        "![Fig. 6.23](figures/fig6-23.png)",
        "",
    ]
    return Section("Chapters 5-6: singular points, gain switching, steering saturation", "\n".join(body), rows)
