"""Beyond the dissertation: reaching every goal, with the complete strategy, beside the classical laws.

One function per study, in the order of the report:

* :func:`car_atlases`: the Chapter 6 car from the 57,600-start atlas and the standard
  100 x 100 x 72 atlas, 300 s: the paper's strategies against the complete strategy, every start
  that does not arrive listed with its reason, the distributions of the time to the goal, the path
  length, the reversals, the peak steering and the path ratio to the Reeds-Shepp length;
* :func:`two_wheeled_starts`: the two-wheeled robot at the Fig. 2.2 and Fig. 2.4 gains, 10,000 random
  starts, 300 s;
* :func:`classical_laws`: ``pgr compare`` on a grid: PGR-O beside the polar, graceful and
  Reeds-Shepp + pure pursuit controllers.
"""

from __future__ import annotations

import math

import numpy as np

from pgr.library.hybrid.switching import SwitchingConfig
from pgr.library.laws.pgr_origin import PGROriginGains
from pgr.library.models import Car, Unicycle
from pgr.library.simulation.batch import simulate_batch
from pgr.library.simulation.settings import RunSpec
from pgr.studies.compare import CONTROLLERS, compare_controllers, controller_metrics, reeds_shepp_lengths
from pgr.studies.reproduction.study import Context, Figure, Row, Section, Study, section

__all__ = ["run", "car_atlases", "two_wheeled_starts", "classical_laws"]

CAR = Car(0.256, math.pi / 6)
G = PGROriginGains(2, 0.5, 0.1, 0.1)
H = 0.01
DURATION = 300.0


def run(ctx: Context, quick: bool) -> Section:
    """The section "Beyond the dissertation", its studies in the order of the report."""
    return section(
        "Beyond the dissertation: reaching every goal",
        [car_atlases(quick), two_wheeled_starts(quick), classical_laws(quick)],
    )


def _grid(n_xy: int, n_th: int, span: float = 5.0) -> np.ndarray:
    xs = np.linspace(-span, span, n_xy)
    ts = np.linspace(-math.pi, math.pi * (1 - 2 / n_th), n_th)
    return np.stack(np.meshgrid(xs, xs, ts, indexing="ij"), axis=-1).reshape(-1, 3)


def _pct(a: np.ndarray) -> str:
    return f"{100 * float(np.mean(a)):.3f} %"


def _failures(starts: np.ndarray, b: object, limit: int = 20) -> list[str]:
    """Every start that does not arrive, with its reason (at most ``limit`` lines, then a count)."""
    names = b.outcome_names()
    bad = np.flatnonzero(names != "converged")
    lines = []
    for i in bad[:limit]:
        x, y, th = starts[i]
        why = {
            "stopped": f"stalled after {b.manoeuvres[i]} manoeuvres (the maximum)",
            "timeout": f"time-out after {b.time[i]:.0f} s ({b.manoeuvres[i]} manoeuvres)",
        }.get(names[i], names[i])
        fx, fy, fth = b.final_pose[i]
        lines.append(
            f"- start ({x:.3f}, {y:.3f}, {th:.3f}): {why}; ends {1e3 * math.hypot(fx, fy):.0f} mm and "
            f"{abs(math.remainder(fth, 2 * math.pi)):.3f} rad from the goal"
        )
    if len(bad) > limit:
        lines.append(f"- ... and {len(bad) - limit} more")
    return lines or ["- none: every start arrives."]


def _dist_row(label: str, a: np.ndarray, unit: str, fmt: str = ".1f") -> str:
    q = np.quantile(a, [0.05, 0.5, 0.95]) if len(a) else [math.nan] * 3
    return (
        f"| {label} | {q[0]:{fmt}} | {q[1]:{fmt}} | {q[2]:{fmt}} | {np.max(a) if len(a) else math.nan:{fmt}} | {unit} |"
    )


def car_atlases(quick: bool) -> Study:
    """The Chapter 6 car: the paper's strategies and the complete strategy on the two atlases."""
    grids = [("57,600-start atlas (40 x 40 x 36)", 40, 36), ("standard atlas (100 x 100 x 72)", 100, 72)]
    if quick:
        grids = [("quick atlas (12 x 12 x 12)", 12, 12)]
    body = [
        "PGR-O as printed does not reach the goal from a large share of starts (the atlas section above). The "
        '**complete strategy** (`[switching] strategy = "complete"`, `pgr.library.hybrid.manoeuvre`) keeps PGR-O as'
        " the regulator and meets every stall (a singular stop on S1/S2 under saturation, a stall at the goal "
        "position with a heading error, or PGR-O chattering across the y-axis) with the shortest manoeuvre (a "
        "Reeds-Shepp path of the car's turning radius R = 443 mm) to a staging pose (-1 m, 0, 0) or (1 m, 0, 0) in "
        "the goal's frame, from which PGR-O drives straight in: its steering never saturates there (lambda = 0.5 > "
        "lambda1 = 0.1, see the module docstring for the argument), and a Reeds-Shepp path exists from every pose.",
        "",
        "The Chapter 6 car (L = 256 mm, u2max = pi/6, n = 2, lambda = 0.5, lambda1 = lambda2 = 0.1), starts on a "
        "grid over [-5, 5] m x [-5, 5] m and the headings, 300 s, control period 10 ms, arrival within 1 cm and "
        "0.05 rad, batch engine (C kernel):",
        "",
        "| grid | strategy | converged | stopped | time-out | seconds | M robot-steps / s |",
        "|---|---|---|---|---|---|---|",
    ]
    rows: list[Row] = []
    fails: list[str] = []
    dists: list[str] = []
    for label, n_xy, n_th in grids:
        starts = _grid(n_xy, n_th)
        res = {}
        for strat in ("lambda2", "complete"):
            sw = SwitchingConfig(strat) if strat == "complete" else SwitchingConfig(strat, 0.02, 5)
            res[strat] = simulate_batch(RunSpec(CAR, G, duration=DURATION, control_period=H, switching=sw), starts)
        for strat, b in res.items():
            body.append(
                f"| {label} | {strat} | {_pct(b.outcome == 1)} | {_pct(b.outcome == 2)} | {_pct(b.outcome == 3)} | "
                f"{b.seconds:.1f} | {b.steps / b.seconds / 1e6:.1f} |"
            )
        c = res["complete"]
        rows.append(
            Row(
                f"Complete strategy, {label}, 300 s: starts that arrive (1 cm, 0.05 rad)",
                "(not in the dissertation; target >= 99.9 %)",
                _pct(c.outcome == 1),
                f"lambda2 switching: {_pct(res['lambda2'].outcome == 1)}",
                "target met" if np.mean(c.outcome == 1) >= 0.999 else "below target",
            )
        )
        fails += [f"**{label}**, starts that do not arrive with the complete strategy:", "", *_failures(starts, c), ""]
        ok = c.outcome == 1
        yard = reeds_shepp_lengths(CAR, starts)
        ratio = (c.path_length / np.where(yard > 1e-9, yard, np.nan))[ok & (yard > 1e-9)]
        dists += [
            f"**{label}**, complete strategy, over the {int(ok.sum()):,} starts that arrive:",
            "",
            "| quantity | 5 % | median | 95 % | max | unit |",
            "|---|---|---|---|---|---|",
            _dist_row("time to the goal", c.time[ok], "s"),
            _dist_row("path length", c.path_length[ok], "m", ".2f"),
            _dist_row("path length / Reeds-Shepp length", ratio, "", ".2f"),
            _dist_row("reversals", c.reversals[ok].astype(float), "", ".0f"),
            _dist_row("manoeuvres", c.manoeuvres[ok].astype(float), "", ".0f"),
            _dist_row("peak steering", c.peak_steer[ok], "rad", ".3f"),
            "",
        ]
    body += ["", *fails, *dists]
    return Study.of(body, rows)


def two_wheeled_starts(quick: bool) -> Study:
    """The two-wheeled robot at the Fig. 2.2 and Fig. 2.4 gains from random starts in [-2, 2]^2 x [-pi, pi)."""
    n = 1000 if quick else 10_000
    rng = np.random.default_rng(0)
    starts = np.column_stack([rng.uniform(-2, 2, n), rng.uniform(-2, 2, n), rng.uniform(-math.pi, math.pi, n)])
    body = [
        f"The two-wheeled robot from {n:,} random starts in [-2, 2] m x [-2, 2] m x [-pi, pi) (seed 0), 300 s, "
        "10 ms. With the Fig. 2.4 gains PGR-O slides back and forth across the y-axis, where theta_r = atan(n y / x) "
        "jumps by pi ((0, y, 0) is a Filippov equilibrium); the complete strategy takes the fourth crossing as a "
        "stall and drives to the staging pose on arcs of radius 0.25 m.",
        "",
        "| gains | strategy | converged | time-out | median time (s) | 95 % time (s) | manoeuvres (mean) |",
        "|---|---|---|---|---|---|---|",
    ]
    rows = []
    uni = Unicycle()
    for label, g in (("Fig. 2.2", PGROriginGains(2, 4.0, 2.0, 1.0)), ("Fig. 2.4", PGROriginGains(2, 0.1, 0.1, 0.1))):
        res = {
            s: simulate_batch(
                RunSpec(uni, g, duration=DURATION, control_period=H, switching=SwitchingConfig(s)), starts
            )
            for s in ("none", "complete")
        }
        for s, b in res.items():
            ok = b.outcome == 1
            body.append(
                f"| {label} | {s} | {_pct(ok)} | {_pct(b.outcome == 3)} | {np.median(b.time[ok]):.1f} | "
                f"{np.quantile(b.time[ok], 0.95):.1f} | {b.manoeuvres.mean():.2f} |"
            )
        rows.append(
            Row(
                f"Two-wheeled robot, {label} gains, {n:,} random starts, 300 s: arrive",
                "(not in the dissertation; target: all)",
                f"{int((res['complete'].outcome == 1).sum()):,} of {n:,}",
                f"as printed: {int((res['none'].outcome == 1).sum()):,}",
                "target met" if (res["complete"].outcome == 1).all() else "below target",
            )
        )
    body.append("")
    return Study.of(body, rows)


def classical_laws(quick: bool) -> Study:
    """``pgr compare`` on a grid: the five controllers on the same starts with the same steering limit."""
    n_xy, n_th = (5, 6) if quick else (16, 12)
    xs = np.linspace(-5, 5, n_xy)
    starts = _grid(n_xy, n_th)
    runs = compare_controllers(
        RunSpec(CAR, G, DURATION, H, switching=SwitchingConfig("lambda2", 0.02, 5)), starts, controllers=CONTROLLERS
    )
    yard = reeds_shepp_lengths(CAR, starts)
    m = {k: controller_metrics(r, yard) for k, r in runs.items()}
    figures = [
        Figure(
            "figures/compare-success.png",
            "compare_success",
            (runs, (n_xy, n_xy, n_th), xs, xs, "the same starts, u2max = pi/6"),
        ),
        Figure(
            "figures/compare-distributions.png",
            "compare_distributions",
            (runs, yard, f"{len(starts):,} starts, 300 s, arrival within 1 cm and 0.05 rad"),
        ),
    ]

    def f(v, fmt):
        return "-" if v is None else format(v, fmt)

    body = [
        f"`pgr compare` on {n_xy} x {n_xy} x {n_th} = {len(starts):,} starts of the Chapter 6 car (same steering "
        "limit, horizon, control period and tolerances): pgr-paper is PGR-O with lambda2 switching (Section 5.2); the "
        "path ratio is the path length over the Reeds-Shepp length from the start (1 = the shortest path a car "
        "of this turning radius can drive).",
        "",
        "| controller | arrive | median time (s) | 95 % time (s) | median path ratio | 95 % path ratio | median "
        "reversals | max steering (rad) | median final error (mm, rad) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for k, v in m.items():
        body.append(
            f"| {k} | {100 * v['success_fraction']:.1f} % | {f(v['median_time_s'], '.1f')} | "
            f"{f(v['p95_time_s'], '.1f')} | {f(v['median_path_ratio'], '.2f')} | {f(v['p95_path_ratio'], '.2f')} | "
            f"{f(v['median_reversals'], '.0f')} | "
            f"{f(v['max_steer_rad'], '.3f')} | {1e3 * v['median_final_position_error_m']:.1f}, "
            f"{v['median_final_heading_error_rad']:.3f} |"
        )
    body += [
        "",
        "![success maps](figures/compare-success.png)",
        "",
        "![distributions](figures/compare-distributions.png)",
        "",
    ]
    return Study.of(body, figures=figures)
