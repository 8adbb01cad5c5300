"""Chapter 5: singular stops of the saturated car and the feedback gain switching strategy.

The first studies of the "Chapters 5-6" section (:func:`pgr.studies.reproduction.ch6_saturation.run`),
on the car of :mod:`pgr.studies.reproduction.saturated_car`:

* :func:`fig5_5_with_switching`: Fig. 5.5 with lambda2 switched by (5-4) at the stop (Section 5.2);
* :func:`figs5_3_to_5_7_outside_d1_d2`: starts outside D1 and D2 stop without switching (Figs. 5.3,
  5.4 of Section 5.1) and converge with it (Figs. 5.6, 5.7 of Section 5.2);
* :func:`figs5_1_5_2_singular_surfaces`: the singular surfaces S1, S2 (5-1), (5-2) and which random
  starts reach them (Figs. 5.1, 5.2 of Section 5.1).
"""

from __future__ import annotations

import math

import numpy as np

from pgr.library.analysis import classify_pose
from pgr.library.hybrid.switching import SwitchingConfig
from pgr.studies.reproduction.saturated_car import GAINS, U1P, mm, simulate_car
from pgr.studies.reproduction.study import Figure, Row, Study

__all__ = ["fig5_5_with_switching", "figs5_1_5_2_singular_surfaces", "figs5_3_to_5_7_outside_d1_d2"]

#: starts outside D1 (Figs. 5.3, 5.6) and outside D2 (Figs. 5.4, 5.7)
STARTS_OUTSIDE_D1 = [(-4.0, 3.0, 5 * math.pi / 6), (-3.0, -2.0, -2.0), (-4.0, 1.0, 2.8), (-2.0, 3.5, 2.2)]
STARTS_OUTSIDE_D2 = [
    (3.0, 2.5, 0.6 - math.pi),
    (4.0, -2.0, -0.4 + math.pi),
    (2.5, -3.5, -0.9 + math.pi),
    (3.5, 1.0, 0.2 - math.pi),
]


def fig5_5_with_switching() -> Study:
    """Fig. 5.5's start with lambda2 switching (u1' = 30 mm/s): lambda2' by (5-4) and the outcome."""
    r55 = simulate_car(GAINS, (-4.0, 3.0, 5 * math.pi / 6), switching=SwitchingConfig("lambda2", 0.03))
    ev = r55.events_of("gain_switch")[0]
    stop = r55.events_of("singular_stop")[0].pose
    lam2p = ev.data["lambda2"]
    on_paper = 0.1 - 0.03 / (2.3999 * math.sin(math.atan2(0.38345, 0.23999)))
    figure = Figure(
        "figures/fig5-5-switching.png",
        "trajectory",
        (r55, "Fig. 5.5 with switching: u1' = 30 mm/s, lambda2 = 0.1 -> lambda2'"),
        {"kind": "car", "steer_limit": math.pi / 6, "length_unit": "mm"},
    )
    rows = [
        Row(
            "Fig. 5.5: lambda2' by (5-4) at the stop",
            "0.0701",
            f"{lam2p:.4f}",
            f"{abs(lam2p - 0.0701):.4f}",
            "differs (see text)",
        ),
        Row(
            "Fig. 5.5: after the switch",
            "converges",
            f"{r55.outcome} at t = {r55.time:.1f} s",
            "",
            "agrees" if r55.success else "differs",
        ),
    ]
    body = [
        "### Fig. 5.5 with the feedback gain switching strategy",
        "",
        f"Scenario `fig5-5-switching`. At the stop {mm(stop)} the restart speed u1' = +30 mm/s (u1 was "
        f"negative: the robot backed up into S1) gives lambda2' = {lam2p:.4f} by (5-4); the robot restarts "
        f"and {r55.outcome} at t = {r55.time:.1f} s. The text's 0.0701 cannot come from (5-4) at its own "
        "P1: on S1, lambda1 x cos(theta) = -lambda2 y sin(theta), so (5-4) reduces to lambda2' = lambda2 - "
        f"u1' / (y sin(theta)), whatever lambda1 is; at the text's P1 position that is {on_paper:.4f}, "
        "and 0.0701 would need y sin(theta) = 1.00 m or u1' = 64 mm/s. We report (5-4) as printed.",
        "",
        "![Fig. 5.5 with switching](figures/fig5-5-switching.png)",
        "",
    ]
    return Study.of(body, rows, [figure])


def figs5_3_to_5_7_outside_d1_d2() -> Study:
    """Starts outside D1/D2 without switching (Figs. 5.3, 5.4) and with lambda2 switching (Figs. 5.6, 5.7)."""
    tab = ["| start (m, m, rad) | class | without switching | with lambda2 switching |", "|---|---|---|---|"]
    n_stop = n_conv = total = 0
    panels = []
    for starts, cls in ((STARTS_OUTSIDE_D1, "outside D1"), (STARTS_OUTSIDE_D2, "outside D2")):
        runs = []
        for s in starts:
            r0 = simulate_car(GAINS, s)
            r1 = simulate_car(GAINS, s, switching=SwitchingConfig("lambda2", U1P))
            total += 1
            n_stop += r0.outcome == "stopped"
            n_conv += r1.outcome == "converged"
            runs.append((s, r0, r1))
            extra = ""
            if r1.outcome == "stopped":
                extra = (
                    f" at {math.hypot(*r1.final_pose[:2]) * 1e3:.1f} mm from the goal"
                    f" ({r1.events[-1].data.get('reason', r1.message)})"
                )
            tab.append(
                f"| ({s[0]:g}, {s[1]:g}, {s[2]:.2f}) | {classify_pose(*s, GAINS)} | {r0.outcome} at "
                f"{mm(r0.final_pose)} | {r1.outcome}, {r1.event_counts.get('gain_switch', 0)} switch(es)"
                f"{extra} |"
            )
        panels.append((cls, runs))
    figure = Figure("figures/fig5-3-5-7.png", "starts_outside_d1_d2", (panels,))
    rows = [
        Row(
            "Figs. 5.3/5.4: starts outside D1/D2 stop without switching",
            "all",
            f"{n_stop} of {total}",
            "",
            "agrees" if n_stop == total else "differs",
        ),
        Row(
            "Figs. 5.6/5.7: the same starts converge with switching",
            "all",
            f"{n_conv} of {total}",
            "",
            "agrees" if n_conv == total else "differs",
        ),
    ]
    body = [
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
    return Study.of(body, rows, [figure])


def figs5_1_5_2_singular_surfaces(quick: bool) -> Study:
    """Random starts without switching: which stop on S1/S2, inside and outside D1/D2 (Figs. 5.1, 5.2)."""
    rng = np.random.default_rng(3)
    n = 60 if quick else 200
    S = np.column_stack([rng.uniform(-5, 5, n), rng.uniform(-5, 5, n), rng.uniform(-math.pi, math.pi, n)])
    stopped = np.array([simulate_car(GAINS, s, duration=200.0).outcome == "stopped" for s in S])
    cls = [classify_pose(*s, GAINS) for s in S]
    in_d = np.array([c in ("D1", "D2") for c in cls])
    figure = Figure(
        "figures/fig5-1.png",
        "singular_surfaces",
        (GAINS, 5.0, S, stopped, "Figs. 5.1, 5.2: singular surfaces, lambda1 = lambda2 = 0.1"),
    )
    body = [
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
    return Study.of(body, figures=[figure])
