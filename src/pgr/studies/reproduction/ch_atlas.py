"""Fig. 5.2 and the region findings of Chapter 6 at scale, with the batch engine.

One function per study, in the order of the report:

* :func:`fig5_2_convergence_atlas`: Fig. 5.2 (Section 5.1) over a grid of starts, without switching,
  with lambda2 switching (Section 5.2) and, on a coarser grid, with extended switching (Section 6.7);
* :func:`region_findings_at_scale`: every first stop of that grid, the region of its right
  minimum-turning-circle centre (Section 6.1.3, Fig. 6.8) and the outcome after one restart, against
  the summary of Section 6.7.
"""

from __future__ import annotations

import math

import numpy as np

from pgr.library.analysis import region_of_centre, turning_circles
from pgr.library.hybrid.switching import SwitchingConfig
from pgr.library.laws.pgr_origin import PGROriginGains
from pgr.library.models import Car
from pgr.library.simulation.batch import simulate_batch
from pgr.library.simulation.settings import RunSpec
from pgr.studies.atlas import Grid, run_atlas
from pgr.studies.reproduction.study import Context, Figure, Row, Section, Study, section

__all__ = ["run", "fig5_2_convergence_atlas", "region_findings_at_scale"]

CAR = Car(0.256, math.pi / 6)
G = PGROriginGains(2, 0.5, 0.1, 0.1)


def run(ctx: Context, quick: bool) -> Section:
    """The section "Fig. 5.2 and Chapter 6 at scale", its studies in the order of the report."""
    n_xy, n_th = (12, 12) if quick else (40, 36)
    grid = Grid((-5.0, 5.0, n_xy), (-5.0, 5.0, n_xy), (-math.pi, math.pi * (1 - 2 / n_th), n_th))
    return section(
        "Fig. 5.2 and Chapter 6 at scale: the convergence atlas",
        [fig5_2_convergence_atlas(quick, grid), region_findings_at_scale(grid)],
    )


def fig5_2_convergence_atlas(quick: bool, grid: Grid) -> Study:
    """Fig. 5.2 at scale: the outcome of every start of ``grid`` without and with lambda2 switching, and
    lambda2 against extended switching on a coarser grid."""
    res = {}
    for st in ("none", "lambda2"):
        res[st] = run_atlas(
            RunSpec(CAR, G, duration=200.0, control_period=0.01, switching=SwitchingConfig(st, 0.02, 5)), grid
        )
    # extended switching runs the restart analysis (Python) at every stop, and searches lambda1' where a second
    # stop is predicted: it gets a coarser grid, and lambda2 switching is run on the same grid for comparison
    n_c, n_tc = (8, 8) if quick else (20, 18)
    cgrid = Grid((-5.0, 5.0, n_c), (-5.0, 5.0, n_c), (-math.pi, math.pi * (1 - 2 / n_tc), n_tc))
    coarse = {
        st: run_atlas(
            RunSpec(CAR, G, duration=200.0, control_period=0.01, switching=SwitchingConfig(st, 0.02, 5)), cgrid
        )
        for st in ("lambda2", "extended")
    }
    n_xy, _, n_th = grid.shape
    rows = [
        Row(
            "Fig. 5.2 at scale: starts that reach the origin without switching",
            "(D1/D2 only)",
            f"{100 * res['none'].fraction(1):.1f} %",
            "",
            "",
        ),
        Row("... with lambda2 switching", "(all, Section 5.2)", f"{100 * res['lambda2'].fraction(1):.1f} %", "", ""),
        Row(
            f"... lambda2 / extended switching on {cgrid.size:,} starts",
            "(Section 6.7: extended fixes region III)",
            f"{100 * coarse['lambda2'].fraction(1):.1f} % / {100 * coarse['extended'].fraction(1):.1f} %",
            "",
            "",
        ),
    ]
    body = [
        f"The robot car of Chapter 6 (L = 256 mm, u2max = pi/6), lambda1 = lambda2 = 0.1, from a grid of {n_xy} x "
        f"{n_xy} positions in [-5, 5] m x [-5, 5] m and {n_th} headings ({grid.size:,} starts), 200 s, u1' = 20 mm/s, "
        "at most 5 switches, with the batch engine (`pgr atlas`).",
        "",
        "| strategy | converged | stopped | time-out | mean switches | seconds | robot-steps / s |",
        "|---|---|---|---|---|---|---|",
        *[
            f"| {k} | {100 * a.fraction(1):.1f} % | {100 * a.fraction(2):.1f} % | {100 * a.fraction(3):.1f} % | "
            f"{a.switches.mean():.2f} | {a.seconds:.1f} | {a.robot_steps / a.seconds / 1e6:.1f} M |"
            for k, a in list(res.items()) + [(f"{k}, {cgrid.size:,} starts", a) for k, a in coarse.items()]
        ],
        "",
        "Extended switching runs the restart analysis at every stop and searches lambda1' where a second stop is "
        "predicted (scalar Python, a few ms an analysis): it is compared with lambda2 switching on a coarser grid "
        f"of {n_c} x {n_c} x {n_tc} starts.",
        "",
        "![strategies](figures/atlas-strategies.png)",
        "",
        "![no switching](figures/atlas-none.png)",
        "![lambda2](figures/atlas-lambda2.png)",
        "![heading](figures/atlas-heading.png)",
        "",
        "Many runs end in a time-out rather than a stop: after a switch the robot restarts at 20 mm/s with a small "
        "lambda2' and needs more than 200 s, and runs oscillating about the y-axis (Chapter 2 section) converge "
        "slowly; the switching strategy turns stops into slow convergence, not always into arrival within the "
        "horizon.",
        "",
    ]
    return Study.of(body, rows, _atlas_figures(grid, res, coarse, cgrid))


def _atlas_figures(grid: Grid, res: dict, coarse: dict, cgrid: Grid) -> list[Figure]:
    """The strategies compared, the outcome maps without and with lambda2 switching, and the converged
    fraction against the start heading."""
    xs, ys, ts = grid.axes()
    rows_cmp = [(k, a.fraction(1), a.fraction(2), a.fraction(3)) for k, a in res.items()]
    rows_cmp += [
        (f"{k} ({cgrid.size:,} starts)", a.fraction(1), a.fraction(2), a.fraction(3)) for k, a in coarse.items()
    ]
    return [
        Figure(
            "figures/atlas-strategies.png",
            "atlas_strategies",
            (rows_cmp, f"robot car, u2max = pi/6, {grid.size:,} starts, 200 s"),
        ),
        Figure(
            "figures/atlas-none.png",
            "outcome_maps",
            (
                res["none"].outcome,
                xs,
                ys,
                ts,
                G.lambda1,
                G.lambda2,
                4,
                "Fig. 5.2 at scale: no switching (red: stops on S1/S2)",
            ),
        ),
        Figure(
            "figures/atlas-lambda2.png",
            "outcome_maps",
            (res["lambda2"].outcome, xs, ys, ts, G.lambda1, G.lambda2, 4, "with lambda2 switching"),
        ),
        Figure(
            "figures/atlas-heading.png",
            "fraction_vs_heading",
            (
                ts,
                {k: np.mean(a.outcome == 1, axis=(0, 1)) for k, a in res.items()},
                "converged fraction against the start heading",
            ),
        ),
    ]


def region_findings_at_scale(grid: Grid) -> Study:
    """Every start of ``grid`` that stops once, restarted by one lambda2 switch: the outcome by the region
    of the first stop's right-circle centre (6-4), (6-5)."""
    xs, ys, ts = grid.axes()
    starts = np.stack(np.meshgrid(xs, ys, ts, indexing="ij"), axis=-1).reshape(-1, 3)
    b = simulate_batch(
        RunSpec(CAR, G, duration=200.0, control_period=0.01, switching=SwitchingConfig("lambda2", 0.02, 1)), starts
    )
    stopped_once = np.isfinite(b.first_stop[:, 0])
    R = CAR.min_turning_radius
    per: dict[str, list[int]] = {}
    for pose, oc, nst in zip(b.first_stop[stopped_once], b.outcome[stopped_once], b.stops[stopped_once], strict=True):
        reg = region_of_centre(*turning_circles(*pose, R)[1], R)[:-1]
        c = per.setdefault(reg, [0, 0, 0, 0, 0])
        c[0] += 1
        c[1] += oc == 1
        c[2] += (oc == 2) & (nst >= 2)  # a second singular stop
        c[3] += oc == 3
        c[4] += (oc == 2) & (nst == 1)  # the switch was refused (no positive gain within the ratio)
    rows = []
    if "I" in per and per["I"][0]:
        rows.append(
            Row(
                "Region I: restarts that stop a second time",
                "none (converges)",
                f"{100 * per['I'][2] / per['I'][0]:.1f} %",
                "",
                "see text",
            )
        )
    body = [
        "**The region findings of Chapter 6 at scale.** Every start that stops once is restarted by one lambda2 "
        "switch; the first stop's right minimum-turning-circle centre gives its region (6-4), (6-5):",
        "",
        "| region | first stops | converge after the restart | stop a second time | time-out | switch refused |",
        "|---|---|---|---|---|---|",
        *[
            f"| {k} | {v[0]} | {100 * v[1] / max(v[0], 1):.1f} % | {100 * v[2] / max(v[0], 1):.1f} % | "
            f"{100 * v[3] / max(v[0], 1):.1f} % | {100 * v[4] / max(v[0], 1):.1f} % |"
            for k, v in sorted(per.items())
        ],
        "",
        "The text's summary (Section 6.7): from region I the restart converges; from II, III and IV it might stop at "
        "a second singular point. The table shows how often each happens over the whole start space.",
        "",
    ]
    return Study.of(body, rows)
