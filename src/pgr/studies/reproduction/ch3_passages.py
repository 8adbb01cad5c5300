"""Chapter 3: PGR-S, PGR-A and the adjustable look-ahead on arcs, S-shapes and routes.

Tables 3.2-3.5 in both directions with a verdict against each finding of Section 3.3.5, the
fluctuation ranges beside the reported ones, the arc centre the text does not state (and a check
that the verdicts do not hinge on it), a multi-piece route, and car-like robots on passages. One
function per study, in the order of the report:

* :func:`table3_1_settings`: the default settings (Table 3.1) and the metrics;
* :func:`table3_2_coefficient_lambda`: Section 3.3.1, Table 3.2, Figs. 3.6-3.9;
* :func:`table3_3_frame_interval`: Section 3.3.2, the interval d_t, Table 3.3, Figs. 3.10-3.13;
* :func:`table3_4_input_disturbance`: Section 3.3.3, Table 3.4, Figs. 3.14-3.17;
* :func:`table3_5_s_shaped_passage`: Section 3.3.4, Table 3.5, Figs. 3.18, 3.19;
* :func:`unstated_arc_centre`: the verdicts of Table 3.2 for other arc centres and starts;
* :func:`route_of_lines_and_arcs`: beyond the dissertation, a route of five pieces;
* :func:`cars_on_passages`: beyond the dissertation, car-like robots (Chapter 4's model) on the arc.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from pgr.library.geometry.routes import Arc, Line, Route, s_shaped_passage
from pgr.library.laws.pgr_arc import PassageTracker
from pgr.library.laws.pgr_straight import PGRSParams
from pgr.library.models import Car, Unicycle
from pgr.library.simulation.passage import Disturbance, passage_metrics, simulate_passage
from pgr.studies.reproduction.study import Context, Figure, Row, Section, Study, section

__all__ = ["run", "ARC_CENTRE", "START", "S_SHAPE"]

#: The arc centre of Section 3.3 (not stated in the text): the start lies 1 m outside the arc.
ARC_CENTRE = (0.0, 4.0)
RADIUS = 4.0
START = (0.0, -1.0, -math.pi / 4)  # Table 3.1
GAMMA = math.pi / 4
#: The S-shape of Section 3.3.4 (not stated): o1 = (0, 4), o2 = (0, 12), r = 4, first arc from the
#: bottom of o1 counter-clockwise to p = (0, 8), then clockwise around o2 until the end of the run.
S_SHAPE = ((0.0, 4.0), (0.0, 12.0), -math.pi / 2)
TOL = 0.01  # m: "converged to the path" when |offset| stays below this over the last 10 s
METHODS = {"arc": "PGR-A", "lookahead": "improved PGR-A"}


def _run(
    method,
    lambda_=0.5,
    dt=0.1,
    direction="ccw",
    centre=ARC_CENTRE,
    start=START,
    disturbance=None,
    duration=40.0,
    model=None,
    route=None,
    convention="inside",
):
    route = route or Route((Arc(centre, RADIUS, direction, GAMMA, 2 * math.pi),))
    tr = PassageTracker(route, PGRSParams(lambda_=lambda_), method, dt, convention)
    r = simulate_passage(
        model or Unicycle(), tr, start, duration=duration, control_period=0.01, disturbance=disturbance
    )
    m = passage_metrics(r, convergence_tolerance=TOL)
    e = abs(r.extra["cross_track"])
    last = r.t >= r.t[-1] - 10.0
    m["last10_max"] = float(e[last].max())
    m["last10_range"] = float(np.ptp(r.extra["cross_track"][last])) if last.any() else 0.0
    return r, m, tr


def _stays_outside(m) -> bool:
    return (m["outside_fraction"] or 0) > 0.9 and not m["converged_to_path"]


def _fmt(m) -> str:
    return (
        f"{m['cross_track_rmse_m']:.3f} | {m['cross_track_max_m']:.3f} | {m['outward_mean_m']:+.3f} | "
        f"{m['last10_max']:.3f} | {'yes' if m['inside_walls'] else 'no'} | {m['u1_fluctuation']:.3f} | "
        f"{m['u2_fluctuation']:.3f} | {m['sign_changes']}"
    )


HEAD = (
    "| case | method | direction | RMS (m) | max (m) | mean d - r (m) | max, last 10 s (m) | inside walls | "
    "u1 range (m/s) | u2 range (rad/s) | path crossings |"
)
SEP = "|---|---|---|---|---|---|---|---|---|---|---|"


def run(ctx: Context, quick: bool) -> Section:
    """The section "Chapter 3", its studies in the order of the report."""
    return section(
        "Chapter 3: passage tracking, PGR-A and the adjustable look-ahead",
        [
            table3_1_settings(),
            table3_2_coefficient_lambda(),
            table3_3_frame_interval(),
            table3_4_input_disturbance(),
            table3_5_s_shaped_passage(),
            unstated_arc_centre(quick),
            route_of_lines_and_arcs(),
            cars_on_passages(),
        ],
    )


def _passage_figure(file: str, runs: list, tr: PassageTracker, title: str, **options) -> Figure:
    """The figure of ``runs`` (run, legend) on the route of ``tr`` with its walls."""
    route = tr.route
    return Figure(file, "passage", (runs, route, [tr.widths(p) for p in route.pieces], title), options)


def _both_directions(
    stem: str, keys, label: Callable, run_kwargs: Callable, title: str
) -> tuple[dict, list[str], list[Figure]]:
    """Both directions x both methods x ``keys``: the metrics by (direction, method, key), the table
    lines, and one figure per direction and method, ``figures/{stem}-{method}-{direction}.png``.
    ``label(key)`` names a case in the table and the legend; ``run_kwargs(key)`` are its arguments of
    :func:`_run`, made afresh for every run."""
    metrics = {}
    lines = []
    figures = []
    for direction in ("ccw", "cw"):
        for method in ("arc", "lookahead"):
            runs = []
            for key in keys:
                r, m, tr = _run(method, direction=direction, **run_kwargs(key))
                metrics[(direction, method, key)] = m
                runs.append((r, label(key)))
                lines.append(f"| {label(key)} | {METHODS[method]} | {direction} | {_fmt(m)} |")
            file = f"figures/{stem}-{method}-{direction}.png"
            figures.append(_passage_figure(file, runs, tr, f"{METHODS[method]}, {direction}, {title}"))
    return metrics, lines, figures


def _verdict(quantity: str, paper: str, ok: bool, ours: str | None = None) -> Row:
    """A row for a finding of Section 3.3.5: ours is yes/no unless given."""
    return Row(
        quantity, paper, ours if ours is not None else ("yes" if ok else "no"), "", "agrees" if ok else "differs"
    )


def table3_1_settings() -> Study:
    """Table 3.1's settings, the unstated arc centre we use, and what the tables report."""
    return Study.of(
        [
            "Settings (Table 3.1): r = 4 m, W1 = W2 = 2.5 m, a = 1, epsilon = 0.001, V_m = 1 m/s, c = c_m = 1, "
            "K_m = 1, gamma = pi/4, central angle 2 pi, start (0, -1, -pi/4), 40 s then u1 = u2 = 0; control period "
            f"10 ms. The arc centre is not in the text: we use c = {ARC_CENTRE}, which puts the start 1 m outside "
            "the arc (checked against other centres below). Metrics after the settling time of 5 s (the text reads "
            "its fluctuations after 5 s): RMS and max of the cross-track error, the mean of d - r (positive = "
            "outside the arc), the max over the last 10 s (converged to the path when below 1 cm), whether the "
            "robot stayed between the walls, the peak-to-peak range of u1 and u2, and how often the robot crossed "
            "the path (oscillation).",
            "",
        ]
    )


def table3_2_coefficient_lambda() -> Study:
    """Section 3.3.1: lambda = 0.2, 0.5, 0.9 at d_t = 0.1 s (Table 3.2, Figs. 3.6-3.9)."""
    lams = (0.2, 0.5, 0.9)
    t32, lines, figures = _both_directions(
        "table3-2",
        lams,
        lambda lambda_: f"lambda = {lambda_}",
        lambda lambda_: {"lambda_": lambda_},
        "d_t = 0.1 s",
    )
    f1 = all(_stays_outside(t32[(d, "arc", lambda_)]) for d in ("ccw", "cw") for lambda_ in lams)
    best09 = all(t32[(d, "arc", 0.9)]["outward_mean_m"] < t32[(d, "arc", 0.2)]["outward_mean_m"] for d in ("ccw", "cw"))
    f2 = all(t32[(d, "lookahead", lambda_)]["converged_to_path"] for d in ("ccw", "cw") for lambda_ in lams)
    rows = [
        _verdict(
            "Table 3.2: PGR-A stays outside, does not converge (lambda 0.2, 0.5, 0.9; both directions)",
            "yes, best at 0.9",
            f1 and best09,
            f"{'yes' if f1 else 'no'}, {'best at 0.9' if best09 else 'not best at 0.9'}",
        ),
        _verdict("Table 3.2: improved PGR-A converges for lambda 0.2, 0.5, 0.9 (both directions)", "yes", f2),
    ]
    for lambda_, u1p, u2p in ((0.5, 0.04, 0.3), (0.9, 0.09, 0.5)):
        m = t32[("ccw", "lookahead", lambda_)]
        rows.append(
            Row(
                f"Improved PGR-A, lambda = {lambda_}: u1 / u2 range after 5 s",
                f"{u1p} m/s / {u2p} rad",
                f"{m['u1_fluctuation']:.3f} / {m['u2_fluctuation']:.2f}",
                f"{abs(m['u1_fluctuation'] - u1p):.3f} / {abs(m['u2_fluctuation'] - u2p):.2f}",
                "differs (see text)",
            )
        )
    body = [
        "### Table 3.2: the coefficient lambda (d_t = 0.1 s), Figs. 3.6-3.9",
        "",
        HEAD,
        SEP,
        *lines,
        "",
        "![](figures/table3-2-arc-ccw.png) ![](figures/table3-2-lookahead-ccw.png)",
        "![](figures/table3-2-arc-cw.png) ![](figures/table3-2-lookahead-cw.png)",
        "",
        "Fluctuations. Our improved PGR-A rides the arc within about 1 mm, where e^(-c_m y^2) = 1, so u1 = K_m "
        "V_m stays at 1 m/s: the text's 0.04-0.09 m/s range needs lateral excursions of centimetres that our "
        "run does not have. u2 is a saw-tooth with the period d_t: every time the frame is re-established the "
        "robot is put back on its x-axis, at y' ~ 0, where d phi_r / dy of (2-22) is singular and bounded only by "
        "epsilon; its range (about 0.6 rad/s around the steady 0.25 rad/s of a 4 m circle at 1 m/s) is set by "
        "epsilon and d_t rather than by lambda (0.21 rad/s with epsilon = 0.01). The text attributes its "
        'fluctuation to the same cause ("the local coordinate system changing constantly").',
        "",
    ]
    return Study.of(body, rows, figures)


def table3_3_frame_interval() -> Study:
    """Section 3.3.2: the frame interval d_t = 0.1, 0.5, 1 s at lambda = 0.5 (Table 3.3, Figs. 3.10-3.13)."""
    dts = (0.1, 0.5, 1.0)
    t33, lines, figures = _both_directions(
        "table3-3", dts, lambda dt: f"d_t = {dt} s", lambda dt: {"lambda_": 0.5, "dt": dt}, "lambda = 0.5"
    )
    f3a = all(
        t33[(d, "arc", 0.1)]["outward_mean_m"] < t33[(d, "arc", 1.0)]["outward_mean_m"]
        and not t33[(d, "arc", dt)]["converged_to_path"]
        for d in ("ccw", "cw")
        for dt in dts
    )
    f3b = all(t33[(d, "lookahead", 0.1)]["converged_to_path"] for d in ("ccw", "cw"))
    # oscillation: the offset keeps swinging (peak-to-peak over the last 10 s above the 1 cm tolerance)
    f3c = all(
        not t33[(d, "lookahead", 1.0)]["converged_to_path"] and t33[(d, "lookahead", 1.0)]["last10_range"] > TOL
        for d in ("ccw", "cw")
    )
    rows = [
        _verdict("Table 3.3: PGR-A improves as d_t shrinks, never converges", "yes", f3a),
        _verdict(
            "Table 3.3: improved PGR-A converges at d_t = 0.1 s, oscillates about the arc at 1 s",
            "yes",
            f3b and f3c,
            f"{'converges' if f3b else 'does not converge'} / {'oscillates' if f3c else 'does not oscillate'}",
        ),
    ]
    body = [
        "### Table 3.3: the frame interval d_t (lambda = 0.5), Figs. 3.10-3.13",
        "",
        HEAD,
        SEP,
        *lines,
        "",
        "At d_t = 1 s the frozen frame turns the path into a chain of straight pieces: the improved method's "
        "offset swings with the period d_t (peak-to-peak over the last 10 s: "
        + ", ".join(f"{d} {t33[(d, 'lookahead', 1.0)]['last10_range'] * 100:.1f} cm" for d in ("ccw", "cw"))
        + ") on the outside of the arc instead of settling, the fluctuation the text describes; u2 spikes at every "
        "re-establishment of the frame.",
        "",
        "![](figures/table3-3-arc-ccw.png) ![](figures/table3-3-lookahead-ccw.png)",
        "![](figures/table3-3-arc-cw.png) ![](figures/table3-3-lookahead-cw.png)",
        "",
    ]
    return Study.of(body, rows, figures)


def table3_4_input_disturbance() -> Study:
    """Section 3.3.3: uniform noise on u1 and u2 (Table 3.4, Figs. 3.14-3.17)."""
    dists = {"(a) 0.2 rand - 0.1": (-0.1, 0.1), "(b) 0.5 rand - 0.25": (-0.25, 0.25)}
    t34, lines, figures = _both_directions(
        "table3-4",
        dists,
        lambda lab: lab,
        lambda lab: {"disturbance": Disturbance(dists[lab], dists[lab], 1)},
        "disturbance",
    )
    f4a = all(
        t34[(d, "arc", lab)]["outside_fraction"] > 0.9 and t34[(d, "arc", lab)]["inside_walls"]
        for d in ("ccw", "cw")
        for lab in dists
    )
    f4b = all(
        t34[(d, "lookahead", lab)]["cross_track_max_m"] < 0.1 and t34[(d, "lookahead", lab)]["inside_walls"]
        for d in ("ccw", "cw")
        for lab in dists
    )
    rows = [
        _verdict("Table 3.4: disturbance does not change PGR-A's trajectory (still outside, inside walls)", "yes", f4a),
        _verdict("Table 3.4: improved PGR-A still follows the arc (max offset < 0.1 m)", "yes", f4b),
    ]
    body = [
        "### Table 3.4: input disturbance (lambda = 0.5, d_t = 0.1 s, seed 1), Figs. 3.14-3.17",
        "",
        HEAD,
        SEP,
        *lines,
        "",
        "Disturbance: e1 ~ U[-0.1, 0.1] (a) or U[-0.25, 0.25] (b) added to u1 (m/s) and e2 from the same range to "
        "u2 (rad/s) at every 10 ms control period, seed 1. The fluctuation ranges now include the noise itself.",
        "",
        "![](figures/table3-4-arc-ccw.png) ![](figures/table3-4-lookahead-ccw.png)",
        "",
    ]
    return Study.of(body, rows, figures)


def table3_5_s_shaped_passage() -> Study:
    """Section 3.3.4: the S-shaped passage, lambda = 0.35, 50 s (Table 3.5, Figs. 3.18, 3.19)."""
    route_s = s_shaped_passage(S_SHAPE[0], S_SHAPE[1], S_SHAPE[2], central_angle2=2 * math.pi)
    runs = []
    t35 = {}
    for method in ("arc", "lookahead"):
        r, m, tr = _run(method, lambda_=0.35, duration=50.0, route=route_s, convention="left")
        sw = r.events_of("piece_switch")
        t35[method] = (m, sw[0].t if sw else None)
        runs.append((r, METHODS[method]))
    figure = _passage_figure(
        "figures/table3-5.png", runs, tr, "Table 3.5: S-shaped passage, lambda = 0.35, d_t = 0.1 s, 50 s"
    )
    f5 = t35["lookahead"][0]["cross_track_max_m"] < 0.05 and (t35["arc"][0]["outward_mean_m"] or 0) > 0.05
    rows = [_verdict("Table 3.5: S-shape followed by the improved method only", "yes", f5)]
    body = [
        "### Table 3.5: the S-shaped passage, Fig. 3.19",
        "",
        f"Not stated in the text: o1 = {S_SHAPE[0]}, o2 = {S_SHAPE[1]}, r1 = r2 = 4 m; the robot starts at the "
        "start of Table 3.1, follows o1 counter-clockwise from its bottom to p = (0, 8), the midpoint of the "
        "centres (3-15), (3-16), then o2 clockwise for the rest of the 50 s.",
        "",
        "| method | RMS (m) | max (m) | mean d - r (m) | switch to o2 at (s) |",
        "|---|---|---|---|---|",
        *[
            f"| {METHODS[k]} | {m['cross_track_rmse_m']:.3f} | {m['cross_track_max_m']:.3f} | "
            f"{m['outward_mean_m']:+.3f} "
            f"| {ts:.2f} |"
            for k, (m, ts) in t35.items()
        ],
        "",
        "![](figures/table3-5.png)",
        "",
        "As in the text, u2 jumps once at the switch for the improved method; PGR-A runs outside both arcs.",
        "",
    ]
    return Study.of(body, rows, [figure])


def unstated_arc_centre(quick: bool) -> Study:
    """The verdicts of Table 3.2 for other arc centres and starts than the ones we chose."""
    centres = [(0.0, 4.0), (0.0, 3.0), (0.0, 5.0), (2.0, 4.0), (-2.83, -3.83)]
    starts = [START, (1.0, -2.0, 0.0)]
    if quick:
        centres, starts = centres[:3], starts[:1]
    hold = total = 0
    bad = []
    for c in centres:
        for s in starts:
            for d in ("ccw", "cw"):
                _, ma, _ = _run("arc", centre=c, start=s, direction=d)
                _, ml, _ = _run("lookahead", centre=c, start=s, direction=d)
                ok = _stays_outside(ma) and ml["converged_to_path"]
                total += 1
                hold += ok
                if not ok:
                    bad.append((c, s, d, ma, ml))
    rows = [
        Row(
            "Verdicts of Table 3.2 for other centres and starts",
            "(centre not stated)",
            f"hold in {hold} of {total}",
            "",
            "agrees" if hold == total else "see text",
        )
    ]
    body = [
        "### The unstated arc centre",
        "",
        f"Centres {centres}, starts {starts}, both directions, lambda = 0.5, d_t = 0.1 s: the two verdicts of "
        f"Table 3.2 (PGR-A stays outside without converging; the look-ahead converges) hold in {hold} of {total} "
        "cases.",
        "",
    ]
    for c, s, d, ma, ml in bad:
        body.append(
            f"- centre {c}, start {s}, {d}: PGR-A outside fraction {ma['outside_fraction']:.2f}, "
            f"look-ahead max over the last 10 s {ml['last10_max']:.3f} m"
        )
    body.append("")
    return Study.of(body, rows)


def route_of_lines_and_arcs() -> Study:
    """Beyond the dissertation: a route of lines and ccw and cw arcs, handed from piece to piece."""
    route = Route(
        (
            Line((0, 0), (10, 0)),
            Arc((10, 5), 5, "ccw", -math.pi / 2, math.pi / 2),
            Line((15, 5), (15, 15)),
            Arc((20, 15), 5, "cw", math.pi, math.pi / 2),
            Line((20, 20), (30, 20)),
        )
    )
    rr = {}
    for method in ("lookahead", "arc"):
        r, m, tr = _run(method, route=route, convention="left", start=(0.0, -0.5, 0.2), duration=60.0)
        rr[method] = (r, m)
    figure = _passage_figure(
        "figures/route.png",
        [(rr[k][0], f"{METHODS[k]}: {rr[k][0].outcome}") for k in rr],
        tr,
        "A route of five pieces: lines, ccw and cw arcs",
    )
    ml = rr["lookahead"][1]
    bound = 0.05
    rows = [
        Row(
            "Route of 5 pieces (lines, ccw, cw arcs), improved PGR-A: max offset after 5 s",
            "(beyond the text)",
            f"{ml['cross_track_max_m']:.4f} m ({rr['lookahead'][0].outcome})",
            f"bound {bound} m",
            "within" if ml["cross_track_max_m"] < bound else "exceeds",
        )
    ]
    body = [
        "### Beyond the dissertation: a route of lines and arcs",
        "",
        "Line (0, 0)-(10, 0); arc ccw, centre (10, 5), r = 5 m, a quarter turn; line (15, 5)-(15, 15); arc cw, centre "
        "(20, 15), r = 5 m, a quarter turn; line (20, 20)-(30, 20). W1 (left) = W2 (right) = 2.5 m, lambda = 0.5, "
        "start (0, -0.5, 0.2). The robot is handed to the next piece when its progress reaches the piece's end; "
        f"the run ends when the route is completed. Stated bound: {bound} m after 5 s.",
        "",
        "| method | outcome | time (s) | RMS (m) | max (m) | inside walls |",
        "|---|---|---|---|---|---|",
        *[
            f"| {METHODS[k]} | {r.outcome} | {r.time:.1f} | {m['cross_track_rmse_m']:.4f} | "
            f"{m['cross_track_max_m']:.4f} | "
            f"{m['inside_walls']} |"
            for k, (r, m) in rr.items()
        ],
        "",
        "![](figures/route.png)",
        "",
    ]
    return Study.of(body, rows, [figure])


def cars_on_passages() -> Study:
    """Beyond the dissertation: car-like robots with u2max = pi/6 on the arc of Table 3.2, improved PGR-A."""
    body = [
        "### Beyond the dissertation: car-like robots on passages",
        "",
        "The law's turn rate omega becomes the steering angle atan(L omega / u1), clipped at u2max = pi/6. The arc "
        "of Table 3.2 (r = 4 m), improved PGR-A, lambda = 0.5, for wheelbases giving minimum turning radii below "
        "and above r:",
        "",
        "| L (m) | R = L / tan(u2max) (m) | R / r | RMS (m) | max (m) | inside walls | converged |",
        "|---|---|---|---|---|---|---|",
    ]
    car_runs = []
    for L in (0.256, 1.0, 2.0, 2.5):
        car = Car(L, math.pi / 6)
        r, m, tr = _run("lookahead", model=car)
        car_runs.append((r, f"L = {L} m, R = {car.min_turning_radius:.2f} m"))
        body.append(
            f"| {L} | {car.min_turning_radius:.2f} | {car.min_turning_radius / RADIUS:.2f} | "
            f"{m['cross_track_rmse_m']:.3f} | {m['cross_track_max_m']:.3f} | {m['inside_walls']} | "
            f"{m['converged_to_path']} |"
        )
    figure = _passage_figure(
        "figures/cars-on-arc.png", car_runs, tr, "Car-like robots, improved PGR-A, r = 4 m", kind="car"
    )
    body += [
        "",
        "The robot car of Chapter 6 (L = 0.256 m, R = 0.44 m) follows the arc like the two-wheeled robot. Saturation "
        "breaks the method as R approaches r: the steady turn already needs the curvature 1/r, and the corrections "
        "on top of it need more. At R = 0.43 r the approach overshoots (0.4 m) but stays in the passage; at "
        "R = 0.87 r the car cannot turn onto the arc from the start, leaves the passage and only then settles; "
        "at R > r it cannot follow the arc at all.",
        "",
        "![](figures/cars-on-arc.png)",
        "",
    ]
    return Study.of(body, figures=[figure])
