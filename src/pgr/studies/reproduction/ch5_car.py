"""Chapters 4-5: the car-like PGR-O and its singular stop (Fig. 5.5), one function per study.

* :func:`fig5_5_singular_stop`: the shipped scenario ``fig5-5``, the stop on S1 (5-1) against the
  paper's P1 (Section 5.2, Fig. 5.5);
* :func:`calibration_of_unstated_gains`: the stop against the unstated lambda1 and lambda;
* :func:`stop_sensitivity`: the stop against the control period and the stop threshold.
"""

from __future__ import annotations

import math
from typing import Any

from pgr.library.analysis import singular_surfaces
from pgr.library.hybrid.rules import Termination
from pgr.library.laws.pgr_origin import PGROriginGains
from pgr.library.simulation.settings import RunSpec
from pgr.library.simulation.single import simulate
from pgr.studies.reproduction.study import Context, Figure, Row, Section, Study, section

__all__ = ["run", "PAPER_P1"]

#: Fig. 5.5's stop point P1 on S1, in metres and radians.
PAPER_P1 = (-3.8345, 2.3999, 1.1)


def _stop(car, gains, start, h=0.01, stop_speed=1e-3):
    r = simulate(
        RunSpec(car, gains, duration=300.0, control_period=h, termination=Termination(stop_speed=stop_speed)), start
    )
    return r


def run(ctx: Context, quick: bool) -> Section:
    """The section "Chapters 4-5", its studies in the order of the report."""
    sc = ctx.scenario("fig5-5")
    return section(
        "Chapters 4-5: PGR-O for the car-like robot, the singular stop",
        [fig5_5_singular_stop(ctx, sc), calibration_of_unstated_gains(sc, quick), stop_sensitivity(sc)],
    )


def fig5_5_singular_stop(ctx: Context, sc: Any) -> Study:
    """Fig. 5.5: the car backs up with the steering saturated and stalls on S1; the stop against P1."""
    r = ctx.run_scenario(sc)
    x, y, th = r.final_pose
    d = math.hypot(x - PAPER_P1[0], y - PAPER_P1[1])
    figure = Figure(
        "figures/fig5-5.png",
        "trajectory",
        (r, "Fig. 5.5: car, L = 256 mm, u2max = pi/6, from (-4000 mm, 3000 mm, 5pi/6)"),
        {
            "kind": "car",
            "steer_limit": math.pi / 6,
            "length_unit": "mm",
            "annotate": [(PAPER_P1[0], PAPER_P1[1], "paper's P1")],
        },
    )
    s1_theta = singular_surfaces(x, y, sc.gains)[0]
    rows = [
        Row(
            "Fig. 5.5: stop point P1 on S1 (mm)",
            "(-3834.5, 2399.9)",
            f"({x * 1e3:.1f}, {y * 1e3:.1f})",
            f"{d * 1e3:.1f} mm",
            "agrees (< 50 mm)" if d < 0.05 else "differs",
        ),
        Row("Fig. 5.5: heading at P1 (rad)", "1.1", f"{th:.3f}", f"{abs(th - 1.1):.3f} rad", "see text"),
    ]
    body = [
        "### Fig. 5.5: the car stalls on S1",
        "",
        f"Scenario `fig5-5`: L = 0.256 m, u2max = pi/6, start (-4 m, 3 m, 5 pi/6), lambda2 = 0.1 "
        "(stated). Unstated and chosen: n = 2, lambda1 = 0.1 (Chapter 6 and Fig. 5.1 use "
        "lambda1 = lambda2 = 0.1), lambda = 0.5. The robot backs up with the steering saturated at "
        f"+u2max from the first sample on; u1 decays towards 0 and the run stops at t = {r.time:.2f} s "
        f"at ({x * 1e3:.1f} mm, {y * 1e3:.1f} mm, {th:.3f} rad), {d * 1e3:.1f} mm from the paper's "
        "P1. A stop is |u1| < 1 mm/s and |theta'| < 0.01 rad/s away from the goal.",
        "",
        f"On S1 (5-1), theta = atan(-lambda1 x / (lambda2 y)); at our stop that is {s1_theta:.3f} "
        "rad. The paper's P1 heading of 1.1 rad lies on S1 only if lambda1/lambda2 = "
        f"{math.tan(1.1) * PAPER_P1[1] / -PAPER_P1[0]:.3f}, so with lambda1 = lambda2 a heading "
        "of about 1.01-1.02 rad at the stop is what the law implies; the heading deviation is "
        "a consequence of lambda1 = lambda2, not of the simulator.",
        "",
        "![Fig. 5.5](figures/fig5-5.png)",
        "",
    ]
    return Study.of(body, rows, [figure])


def calibration_of_unstated_gains(sc: Any, quick: bool) -> Study:
    """The distance of the stop from P1 over the unstated lambda1 and lambda (n = 2, lambda2 = 0.1)."""
    lam_grid = (0.1, 0.2, 0.3, 0.5, 1.0, 2.0)
    lam1_grid = (0.08, 0.09, 0.1, 0.11, 0.12, 0.123, 0.13)
    if quick:
        lam_grid, lam1_grid = (0.1, 0.5, 1.0), (0.1, 0.11, 0.123)
    calib = []
    for lambda1 in lam1_grid:
        for lambda_ in lam_grid:
            rr = _stop(sc.model, PGROriginGains(2, lambda_, lambda1, 0.1), sc.start)
            px, py, pth = rr.final_pose
            calib.append((lambda1, lambda_, rr.outcome, px, py, pth, math.hypot(px - PAPER_P1[0], py - PAPER_P1[1])))
    best = min(calib, key=lambda c: c[6])
    body = [
        "**Calibration of the unstated gains** (n = 2, lambda2 = 0.1): distance of the stop from the paper's P1.",
        "",
        "| lambda1 | lambda | outcome | stop x (mm) | stop y (mm) | stop theta (rad) | distance to P1 (mm) |",
        "|---|---|---|---|---|---|---|",
    ]
    for lambda1, lambda_, oc, px, py, pth, dd in calib:
        body.append(f"| {lambda1} | {lambda_} | {oc} | {px * 1e3:.1f} | {py * 1e3:.1f} | {pth:.3f} | {dd * 1e3:.1f} |")
    body += [
        "",
        f"Best fit: lambda1 = {best[0]}, lambda = {best[1]} ({best[6] * 1e3:.1f} mm). For lambda "
        "above about 0.4 the steering command exceeds u2max throughout and the stop no longer "
        "depends on lambda. lambda1 = 0.123 matches the heading (1.1 rad) as well. We keep "
        "lambda1 = lambda2 = 0.1 in the shipped scenario because the dissertation uses those values "
        "elsewhere and the position already agrees within the 50 mm the reported rounding and "
        "experiment allow.",
        "",
    ]
    return Study.of(body)


def stop_sensitivity(sc: Any) -> Study:
    """The stop of the shipped scenario against the control period h and the stop threshold."""
    sens = []
    for h in (0.02, 0.01, 0.005):
        for ss in (1e-2, 1e-3, 1e-4):
            rr = _stop(sc.model, sc.gains, sc.start, h=h, stop_speed=ss)
            px, py, pth = rr.final_pose
            sens.append((h, ss, rr.outcome, px, py, pth, rr.time))
    body = [
        "**Sensitivity of the stop to the control period and the stop threshold** (shipped gains):",
        "",
        "| h (s) | stop_speed (m/s) | outcome | x (mm) | y (mm) | theta (rad) | t (s) |",
        "|---|---|---|---|---|---|---|",
    ]
    for h, ss, oc, px, py, pth, tt in sens:
        body.append(f"| {h} | {ss:g} | {oc} | {px * 1e3:.1f} | {py * 1e3:.1f} | {pth:.4f} | {tt:.2f} |")
    body.append("")
    return Study.of(body)
