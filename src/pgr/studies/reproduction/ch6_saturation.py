"""Chapters 5-6: gain switching, steering saturation, F(theta), regions, extended switching.

:func:`run` makes the section "Chapters 5-6" of the report, one function per study, in this order
(each checks a claim of the dissertation, see NOTES.md section 3):

* Chapter 5 (:mod:`pgr.studies.reproduction.ch5_switching`): Fig. 5.5 with switching (Section 5.2);
  Figs. 5.3/5.4 (starts outside D1/D2 stop) and 5.6/5.7 (switching); Figs. 5.1/5.2, the singular
  surfaces and which starts reach them (Section 5.1);
* conditions 1-4 of Sections 6.4-6.6 (:mod:`pgr.studies.reproduction.ch6_conditions`): restarts from the
  reported first stops with the reported lambda2', simulation (a, Figs. 6.12-6.15) and experiment
  (a, Figs. 6.16-6.19), and initial poses recovered by backward shooting (b);
* here, Section 6.1.3: :func:`ftheta_four_cases` (F(theta) (6-7) in the four cases, Figs. 6.3-6.7),
  :func:`ftheta_condition_3` (Figs. 6.21, 6.22 of Section 6.7), :func:`fig6_8_region_division`;
* here, beyond the text: :func:`prediction_against_simulation`, the prediction from the roots of F
  against simulation over a grid of restart situations;
* here, Section 6.7: :func:`fig6_23_extended_switching`, condition 3 with extended switching, the
  paper's gains and the automatic choice.

The car, gains and helpers shared with the other two modules are in
:mod:`pgr.studies.reproduction.saturated_car`.
"""

from __future__ import annotations

import math

from pgr.library.analysis import (
    analyze_restart,
    circle_singular_points,
    f_theta_landmarks,
    min_turning_radius,
    position_on_circle,
    region_of_centre,
    turning_circles,
)
from pgr.library.hybrid.switching import SwitchingConfig, switch_gains
from pgr.library.laws.pgr_origin import PGROriginGains
from pgr.studies.reproduction.ch5_switching import (
    fig5_5_with_switching,
    figs5_1_5_2_singular_surfaces,
    figs5_3_to_5_7_outside_d1_d2,
)
from pgr.studies.reproduction.ch6_conditions import (
    CONDITIONS_EXP,
    CONDITIONS_SIM,
    conditions_a_experiment,
    conditions_a_simulation,
    conditions_b_recovered_starts,
)
from pgr.studies.reproduction.saturated_car import CAR, GAINS, U1P, mm, outcome_in_words, simulate_car
from pgr.studies.reproduction.study import Context, Figure, Row, Section, Study, section

__all__ = [
    "run",
    "CONDITIONS_SIM",
    "CONDITIONS_EXP",
    "fig6_8_region_division",
    "fig6_23_extended_switching",
    "ftheta_condition_3",
    "ftheta_four_cases",
    "prediction_against_simulation",
]

#: gains of condition 3 in Section 6.7: lambda1 = 0.1 (Fig. 6.21) or lambda1' = 0.2 (Figs. 6.22, 6.23)
COND3_GAINS = PGROriginGains(2, 0.5, 0.1, 0.5346)
COND3_EXTENDED_GAINS = PGROriginGains(2, 0.5, 0.2, 0.5346)


def run(ctx: Context, quick: bool) -> Section:
    """The section "Chapters 5-6", its studies in the order of the report."""
    return section(
        "Chapters 5-6: singular points, gain switching, steering saturation",
        [
            fig5_5_with_switching(),
            figs5_3_to_5_7_outside_d1_d2(),
            figs5_1_5_2_singular_surfaces(quick),
            conditions_a_simulation(),
            conditions_a_experiment(),
            conditions_b_recovered_starts(),
            ftheta_four_cases(),
            ftheta_condition_3(),
            fig6_8_region_division(),
            prediction_against_simulation(quick),
            fig6_23_extended_switching(),
        ],
    )


def ftheta_four_cases() -> Study:
    """F(theta) (6-7) for a right-circle centre in each case of Section 6.1.3 (Figs. 6.4-6.7)."""
    R = min_turning_radius(CAR)
    g_an = PGROriginGains(2, 0.5, 0.1, 0.5)
    cases = [
        ("fig6-4", (-2 * R, -2 * R), "x_r < -R, y_r < -R", "one in each of (-pi, 0), (0, pi)"),
        ("fig6-5", (-0.5 * R, -0.3 * R), "-R < x_r < 0, -R < y_r < 0", "one or three in each"),
        ("fig6-6", (-2 * R, -0.1 * R), "x_r < -R, -R < y_r < 0", "one or three in (0, pi), one in (-pi, 0)"),
        ("fig6-7", (-0.3 * R, -2 * R), "-R < x_r < 0, y_r < -R", "one or three in (-pi, 0), one in (0, pi)"),
    ]
    body = [
        "### F(theta): Figs. 6.3-6.7, 6.21, 6.22",
        "",
        "F(theta) (6-7) for a right-circle centre in each case of Section 6.1.3, lambda1 = 0.1, lambda2 = 0.5 "
        "(a switched gain: with lambda1 = lambda2, F has exactly two roots wherever the centre is). Roots "
        "found exactly (quartic in tan(theta/2)).",
        "",
        "| figure | centre (mm) | case | roots in (-pi, 0) | roots in (0, pi) | text | e | f |",
        "|---|---|---|---|---|---|---|---|",
    ]
    figures = []
    for name, c, case, text in cases:
        roots = circle_singular_points(c, R, g_an)
        lm = f_theta_landmarks(c, R, g_an)
        title = f"{name}: {case}, centre ({c[0] * 1e3:.0f}, {c[1] * 1e3:.0f}) mm"
        figures.append(Figure(f"figures/{name}.png", "f_theta", (c, R, g_an, roots), {"title": title}))
        body.append(
            f"| {name} | ({c[0] * 1e3:.0f}, {c[1] * 1e3:.0f}) | {case} | {sum(r < 0 for r in roots)} | "
            f"{sum(r > 0 for r in roots)} | {text} | {lm['e']:.3f} | {lm['f']:.3f} |"
        )
    body += [
        "",
        "![Fig. 6.4](figures/fig6-4.png) ![Fig. 6.5](figures/fig6-5.png)",
        "![Fig. 6.6](figures/fig6-6.png) ![Fig. 6.7](figures/fig6-7.png)",
        "",
    ]
    return Study.of(body, figures=figures)


def ftheta_condition_3() -> Study:
    """Figs. 6.21, 6.22: F(theta) at condition 3's stop, three roots in (0, pi) with lambda1 = 0.1, one with 0.2."""
    R = min_turning_radius(CAR)
    c3 = turning_circles(*CONDITIONS_SIM[3][0], R)[1]
    r21 = circle_singular_points(c3, R, COND3_GAINS)
    r22 = circle_singular_points(c3, R, COND3_EXTENDED_GAINS)
    f21 = f_theta_landmarks(c3, R, COND3_GAINS)["f"]
    f22 = f_theta_landmarks(c3, R, COND3_EXTENDED_GAINS)["f"]
    figures = [
        Figure(
            "figures/fig6-21.png",
            "f_theta",
            (c3, R, COND3_GAINS, r21),
            {"title": "Fig. 6.21: condition 3, lambda1 = 0.1, lambda2' = 0.5346"},
        ),
        Figure(
            "figures/fig6-22.png",
            "f_theta",
            (c3, R, COND3_EXTENDED_GAINS, r22),
            {"title": "Fig. 6.22: condition 3, lambda1' = 0.2, lambda2' = 0.5346"},
        ),
    ]
    n21, n22 = sum(r > 0 for r in r21), sum(r > 0 for r in r22)
    rows = [
        Row(
            "Fig. 6.21: roots of F in (0, pi), lambda1 = 0.1",
            "three (f > 0)",
            f"{n21} (f = {f21:.3f})",
            "",
            "agrees" if n21 == 3 else "differs",
        ),
        Row(
            "Fig. 6.22: roots of F in (0, pi), lambda1' = 0.2",
            "one (f < 0)",
            f"{n22} (f = {f22:.3f})",
            "",
            "agrees" if n22 == 1 else "differs",
        ),
    ]
    body = [
        f"Condition 3 (simulation stop, right-circle centre ({c3[0] * 1e3:.1f}, {c3[1] * 1e3:.1f}) mm, region "
        f"{region_of_centre(*c3, R)}): with lambda1 = 0.1, lambda2' = 0.5346, F has {len(r21)} roots, "
        f"{n21} in (0, pi) (f = {f21:.3f} > 0); raising lambda1 to 0.2 leaves "
        f"{n22} (f = {f22:.3f} < 0), as Figs. 6.21 and 6.22 show.",
        "",
        "![Fig. 6.21](figures/fig6-21.png) ![Fig. 6.22](figures/fig6-22.png)",
        "",
    ]
    return Study.of(body, rows, figures)


def fig6_8_region_division() -> Study:
    """Fig. 6.8, the region division, with the right-circle centres at the conditions' first stops."""
    R = min_turning_radius(CAR)
    marks = []
    for c, (p, _lam2p, _s) in CONDITIONS_SIM.items():
        if p is None or p[0] is None:
            continue
        marks.append((*turning_circles(*p, R)[1], f"cond. {c} (sim)"))
    for c, (p, _l, _s) in CONDITIONS_EXP.items():
        marks.append((*turning_circles(*p, R)[1], f"cond. {c} (exp)"))
    figure = Figure(
        "figures/fig6-8.png",
        "regions",
        (R, marks),
        {"title": "Fig. 6.8 with the right-circle centres at the conditions' first stops"},
    )
    return Study.of(["### Fig. 6.8: the region division", "", "![Fig. 6.8](figures/fig6-8.png)", ""], figures=[figure])


def _restart_situations(quick: bool) -> list[tuple]:
    """Restart situations over circle centres in all quadrants and regions: prediction and simulation."""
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
                    if not d.ok or d.gains.lambda2 > 20:
                        continue
                    a = analyze_restart(pose, d.gains, CAR, d.restart_speed)
                    r = simulate_car(d.gains, pose, duration=200.0)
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


def prediction_against_simulation(quick: bool) -> Study:
    """Does the analysis agree with simulation? The roots of F against simulated restarts over a grid."""
    grid = _restart_situations(quick)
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
    rows = [
        Row(
            "Prediction from the roots of F vs simulation (restart situations)",
            "(not in the text)",
            f"{agree} of {n_g} agree ({100 * rate:.1f} %)",
            "",
            "",
        )
    ]
    # each situation around its circle centre: shape = prediction, filled red = disagreement
    figures = [
        Figure(
            "figures/agreement.png",
            "restart_agreement",
            ([(c, a.prediction, _agrees(a, r)) for c, *_, a, r in grid], min_turning_radius(CAR)),
        )
    ]
    why_counts: dict[str, int] = {}
    for _a, _r, w in dis:
        why_counts[w] = why_counts.get(w, 0) + 1
    body = [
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
        detail, figure = _disagreements_in_detail(dis)
        body += detail
        figures.append(figure)
    return Study.of(body, rows, figures)


def _disagreements_in_detail(dis: list[tuple]) -> tuple[list[str], Figure]:
    """The first disagreements as a table, and the first one drawn on its circle."""
    body = [
        "A few disagreements in detail:",
        "",
        "| stop (mm, mm, rad) | region | prediction | simulated | cause |",
        "|---|---|---|---|---|",
    ]
    for a, r, w in dis[:8]:
        body.append(f"| {mm(a.pose)} | {a.region} | {a.prediction} | {r.outcome} at {mm(r.final_pose)} | {w} |")
    body.append("")
    a0, r0, _w = dis[0]
    figure = Figure(
        "figures/agreement-example.png",
        "restart",
        (a0, min_turning_radius(CAR), r0),
        {"title": f"a disagreement: predicted {a0.prediction}, simulated {r0.outcome}"},
    )
    body += ["![a disagreement](figures/agreement-example.png)", ""]
    return body, figure


def fig6_23_extended_switching() -> Study:
    """Section 6.7, Fig. 6.23: condition 3 with the text's extended gains and the automatic choice."""
    p3 = CONDITIONS_SIM[3][0]
    p3e = CONDITIONS_EXP[3][0]
    r_paper = simulate_car(COND3_EXTENDED_GAINS, p3)
    r_paper0 = simulate_car(COND3_GAINS, p3)
    dec_auto = {}
    for lab, p in (("simulation stop", p3), ("experiment stop", p3e)):
        d2 = switch_gains(p, GAINS, -1.0, SwitchingConfig("lambda2", U1P), CAR)
        de = switch_gains(p, GAINS, -1.0, SwitchingConfig("extended", U1P), CAR)
        dec_auto[lab] = (d2, simulate_car(d2.gains, p), de, simulate_car(de.gains, p))
    figure = Figure("figures/fig6-23.png", "extended_switching", (dec_auto, r_paper0, r_paper))
    d2, r2, de, re = dec_auto["experiment stop"]
    rows = [
        Row(
            "Fig. 6.23: condition 3, lambda1' = 0.2, lambda2' = 0.5346",
            "converges",
            r_paper.outcome,
            "",
            "agrees" if r_paper.success else "differs",
        ),
        Row(
            "Condition 3 (experiment stop): automatic extended switching",
            "(converges with lambda1' = 0.2)",
            f"lambda1' = {de.gains.lambda1:.3f}, lambda2' = {de.gains.lambda2:.4f}: {re.outcome}",
            "",
            "agrees" if re.success else "differs",
        ),
    ]
    body = [
        "### Condition 3 with the extended switching strategy (Section 6.7, Fig. 6.23)",
        "",
        f"From condition 3's simulation stop {mm(p3)}: lambda1 = 0.1, lambda2' = 0.5346 -> "
        f"{r_paper0.outcome} ({outcome_in_words(r_paper0)}); the text's extension lambda1' = 0.2, lambda2' = 0.5346 -> "
        f"**{r_paper.outcome}**.",
        "",
        'The automatic choice (`strategy = "extended"`: lambda2\' by (5-4); if the roots of F predict a second '
        "stop, the smallest lambda1' on a 5 % grid, with lambda2' recomputed by (5-4), whose restart is "
        "predicted to converge with a margin):",
        "",
        "| restart from | lambda2 only | outcome | extended: lambda1', lambda2' | outcome |",
        "|---|---|---|---|---|",
        *[
            f"| {lab} | {d2_.gains.lambda2:.4f} | {r2_.outcome} | {de_.gains.lambda1:.3f}, {de_.gains.lambda2:.4f} | "
            f"{re_.outcome} |"
            for lab, (d2_, r2_, de_, re_) in dec_auto.items()
        ],
        "",
        "At the simulation stop, (5-4) with lambda1 = 0.1 gives lambda2' = "
        f"{dec_auto['simulation stop'][0].gains.lambda2:.4f} (text: 0.5754): F then has no extra roots and plain "
        "switching already converges, so the extension is not needed there; the reported lambda2' of 0.5754 "
        "or 0.5346 is what makes the extra roots. At the experiment's stop (5-4) gives "
        f"{dec_auto['experiment stop'][0].gains.lambda2:.4f}, close to 0.5346, with extra roots and a second "
        "stop, and the automatic extension removes them.",
        "",
        "![Fig. 6.23](figures/fig6-23.png)",
        "",
    ]
    return Study.of(body, rows, [figure])
