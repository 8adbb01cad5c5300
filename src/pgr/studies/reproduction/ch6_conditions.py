"""Chapter 6, conditions 1-4 (Section 6.4) of the simulations (Section 6.5) and experiments (6.6).

Studies of the "Chapters 5-6" section (:func:`pgr.studies.reproduction.ch6_saturation.run`):

* :func:`conditions_a_simulation`: (a) restarts from the first singular points of Section 6.5 with
  the reported lambda2' (Figs. 6.12-6.15), and condition 2 with the x that satisfies (5-4);
* :func:`conditions_a_experiment`: the same from the stops of the experiments of Section 6.6
  (Figs. 6.16-6.19), and the region labels (I3-IV3, Section 6.4) at the stops;
* :func:`conditions_b_recovered_starts`: (b) the lost initial poses (Table 6.2) recovered by
  backward shooting (:mod:`pgr.studies.reproduction.initial_poses`), with full runs.
"""

from __future__ import annotations

import math

from pgr.library.analysis import region_of_centre, turning_circles
from pgr.library.hybrid.switching import SwitchingConfig, switch_gains
from pgr.library.laws.pgr_origin import PGROriginGains
from pgr.studies.reproduction.initial_poses import starts_reaching
from pgr.studies.reproduction.saturated_car import CAR, GAINS, U1P, mm, mm_xy, outcome_in_words, simulate_car
from pgr.studies.reproduction.study import Figure, Row, Study

__all__ = [
    "CONDITIONS_EXP",
    "CONDITIONS_SIM",
    "conditions_a_experiment",
    "conditions_a_simulation",
    "conditions_b_recovered_starts",
]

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


def x_from_5_4(y: float, th: float, lam2p: float, lambda1: float = 0.1, u1p: float = U1P) -> float:
    """Condition 2 (simulation) lost its x: recover it from (5-4) with the reported lambda2'."""
    return (-u1p - lam2p * y * math.sin(th)) / (lambda1 * math.cos(th))


def conditions_a_simulation() -> Study:
    """(a), Section 6.5: restarts from the reported first stops of the simulations."""
    table = _restart_table(CONDITIONS_SIM, "Simulation")
    p2 = (x_from_5_4(-0.3277, 2.21, 0.2416), -0.3277, 2.21)
    r2alt = simulate_car(PGROriginGains(2, 0.5, 0.1, 0.2416), p2)
    body = [
        "### Chapter 6, conditions 1-4 (a): restarts from the reported first singular points",
        "",
        "As NOTES.md advises, the fairest check of a restart: start at the reported first singular point with "
        "lambda1 = 0.1 and the reported lambda2' (the speed at the restart is then what those gains give, "
        "close to 20 mm/s), no further switching. The region column is that of the right minimum turning "
        "circle's centre at the stop, by (6-4), (6-5) and the definitions of Section 6.1.3.",
        "",
        "**Simulation (Section 6.5)**",
        "",
        table.text,
        f"Condition 2's x is lost in the text; the table uses the experiment's x. The x that makes the "
        f"reported lambda2' satisfy (5-4) exactly, {p2[0] * 1e3:.1f} mm, gives instead: {outcome_in_words(r2alt)} at "
        f"{mm(r2alt.final_pose)}.",
        "",
    ]
    return Study.of(body, table.rows, table.figures)


def conditions_a_experiment() -> Study:
    """(a), Section 6.6: restarts from the reported first stops of the experiments; the region labels."""
    table = _restart_table(CONDITIONS_EXP, "Experiment")
    body = [
        "**Experiment (Section 6.6)**",
        "",
        table.text,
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
    return Study.of(body, table.rows, table.figures)


def _restart_table(conds: dict, label: str) -> Study:
    """Each condition restarted from its first stop with its lambda2': the table, its rows, one figure."""
    body = [
        "| condition | first stop (mm, mm, rad) | region at the stop (ours / text) | lambda2' by (5-4) / "
        "reported | our outcome | text | our second stop | text's | distance (mm) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    rows: list[Row] = []
    R = CAR.min_turning_radius
    panels = []
    for c, (p, lam2p, second) in conds.items():
        if p is None:
            body.append(f"| {c} | not in the text | | - / {lam2p} | | {OUTCOME_TEXT[c]} | | | |")
            continue
        note = ""
        if p[0] is None:
            p = (CONDITIONS_EXP[c][0][0], p[1], p[2])
            note = " (x lost: the experiment's)"
        d54 = switch_gains(p, GAINS, -1.0, SwitchingConfig("lambda2", U1P), CAR)
        r = simulate_car(PGROriginGains(2, 0.5, 0.1, lam2p), p)
        ours = outcome_in_words(r)
        reg = region_of_centre(*turning_circles(*p, R)[1], R)
        dist = ""
        if second is not None and r.outcome == "stopped":
            dd = math.hypot(r.final_pose[0] - second[0], r.final_pose[1] - second[1])
            dist = f"{dd * 1e3:.1f}"
            rows.append(
                Row(
                    f"{label} condition {c}: second stop (mm)",
                    mm_xy(second),
                    mm_xy(r.final_pose),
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
            f"| {c} | {mm(p)}{note} | {reg} / {LABELS[c]} | {d54.gains.lambda2:.4f} / {lam2p} | {ours} | "
            f"{OUTCOME_TEXT[c]} | {mm(r.final_pose) if r.outcome == 'stopped' else '-'} | "
            f"{mm(second) if second else '-'} | {dist} |"
        )
        panels.append((f"condition {c} ({LABELS[c]}), lambda2' = {lam2p}", p, second, r, ours))
    name = f"figures/fig6-conditions-{label.lower()}.png"
    title = (
        f"{label}: restart from the reported first singular point with the reported lambda2' "
        f"(lambda1 = 0.1, u2max = pi/6)"
    )
    body += ["", f"![{label}]({name})", ""]
    return Study.of(body, rows, [Figure(name, "condition_restarts", (panels, title))])


def conditions_b_recovered_starts() -> Study:
    """(b): starts that reach each reported first stop, found by backward shooting, and their full runs."""
    targets = {
        1: CONDITIONS_EXP[1][0],
        2: (x_from_5_4(-0.3277, 2.21, 0.2416), -0.3277, 2.21),
        3: CONDITIONS_SIM[3][0],
        4: CONDITIONS_SIM[4][0],
    }
    rows: list[Row] = []
    body = [
        "### Chapter 6, conditions 1-4 (b): recovering the lost initial poses (Table 6.2)",
        "",
        "Parameters (Table 6.1 is lost): L = 256 mm, u2max = pi/6, n = 2, lambda = 0.5, lambda1 = lambda2 = "
        "0.1, u1' = 20 mm/s, control period 10 ms, stop at |u1| < 1 mm/s. Starts are found by backward "
        "shooting from the reported first stop (`pgr.studies.reproduction.initial_poses.starts_reaching`: the "
        "closed loop integrated backward from just off the singular surface at the reported position; each "
        "candidate checked by a forward run), with |theta0| <= pi and at least 0.3 m from the stop. Condition 1 "
        "uses the experiment's stop (the simulation's is not in the text).",
        "",
        "| condition | recovered start (mm, mm, rad) | region at the start (ours / text) | first stop | "
        "distance (mm) | full run with lambda2 switching | lambda2' |",
        "|---|---|---|---|---|---|---|",
    ]
    for c, tgt in targets.items():
        cands = [k for k in starts_reaching(tgt, CAR, GAINS) if k.outcome == "stopped"]
        if not cands:
            body.append(f"| {c} | none found | | | | | |")
            continue
        lab = [k for k in cands if k.start_region == LABELS[c]]
        best = (lab or cands)[0]
        full = simulate_car(GAINS, best.start, switching=SwitchingConfig("lambda2", U1P, max_switches=1))
        swe = full.events_of("gain_switch")
        lam2s = f"{swe[0].data['lambda2']:.4f}" if swe else "-"
        body.append(
            f"| {c} | {mm(best.start)} | {best.start_region} / {LABELS[c]} | {mm(best.stop)} | "
            f"{best.position_error * 1e3:.1f} | {outcome_in_words(full)} | {lam2s} |"
        )
        rows.append(
            Row(
                f"Condition {c}: first stop from the recovered start (mm)",
                mm_xy(tgt),
                mm_xy(best.stop),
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
    return Study.of(body, rows)
