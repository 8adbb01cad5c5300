"""Chapter 2 (and the car of Chapter 4): PGR-O to the origin, one function per study.

* :func:`fig2_2_several_starts`: Fig. 2.2 (Section 2.1.2), several starts with n = 2, lambda = 4,
  lambda1 = 2, lambda2 = 1 (and n = 3 in state 6);
* :func:`fig2_4_experiment_start`: Fig. 2.4 (Section 2.1.3), the experiment's start and the turning
  point of the backing-up manoeuvre;
* :func:`lyapunov_function_2_11`: the Lyapunov function (2-11) along two-wheeled runs (Section 2.1.1,
  (2-11)-(2-14));
* :func:`simulator_against_solve_ivp`: the simulator against a tight-tolerance ``solve_ivp`` reference
  (Figs. 2.4 and 5.5);
* :func:`y_axis_oscillation`: a finding, the sliding mode of the paper's law on the y-axis
  (theta_r of (2-17), (2-19) is discontinuous on x = 0);
* :func:`car_without_steering_limit`: the car-like law (4-14), (4-15) without a steering limit is
  the two-wheeled closed loop.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from pgr.library.laws.pgr_origin import PGROriginGains
from pgr.library.models import Car, Unicycle
from pgr.library.simulation.reference import reference_simulate
from pgr.library.simulation.settings import RunSpec
from pgr.library.simulation.single import simulate
from pgr.studies.reproduction.study import Context, Figure, Row, Section, Study, section

if TYPE_CHECKING:
    from pgr.library.simulation.result import SimulationResult

__all__ = ["run", "lyapunov_study", "integration_check"]

LYAPUNOV_STEPS = (0.02, 0.01)  # s, the control periods of the Lyapunov study


def lyapunov_study(gains: PGROriginGains, starts: np.ndarray, h: float, duration: float) -> dict:
    """Largest one-step increase of V (2-11) over unicycle runs, away from y-axis crossings.

    Returns the maximum increase, the same divided by h^3 (the local discretisation order), the number of
    steps examined, and the number of steps that crossed x = 0 (where theta_r jumps by pi and V
    jumps with it; they are excluded and counted).
    """
    model = Unicycle()
    worst = -math.inf
    steps = 0
    crossings = 0
    jump_max = 0.0
    for s in starts:
        r = simulate(RunSpec(model, gains, duration=duration, control_period=h), s)
        dv = np.diff(r.lyapunov)
        cross = (r.x[:-1] * r.x[1:]) < 0.0
        crossings += int(cross.sum())
        if cross.any():
            jump_max = max(jump_max, float(np.abs(dv[cross]).max()))
        ok = ~cross
        steps += int(ok.sum())
        if ok.any():
            worst = max(worst, float(dv[ok].max()))
    return {
        "max_increase": worst,
        "max_increase_over_h3": worst / (h * h * h),
        "steps": steps,
        "crossing_steps": crossings,
        "max_jump_at_crossing": jump_max,
    }


def integration_check(ctx: Context, scenario_name: str) -> dict:
    """Max distance between pgr's exact-arc run of the shipped scenario ``scenario_name`` and the solve_ivp
    reference, over the run."""
    sc = ctx.scenario(scenario_name)
    r = ctx.run_scenario(sc)
    ref = reference_simulate(sc.model, sc.controller(), sc.start, duration=r.time, control_period=sc.control_period)
    pos = np.hypot(r.x - ref[: len(r.x), 0], r.y - ref[: len(r.x), 1])
    head = np.abs(r.theta - ref[: len(r.x), 2])
    return {"steps": len(r.x) - 1, "max_position_m": float(pos.max()), "max_heading_rad": float(head.max())}


def _random_starts(n: int, seed: int, span: float) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.column_stack(
        [rng.uniform(-span, span, n), rng.uniform(-span, span, n), rng.uniform(-math.pi, math.pi, n)]
    )


def run(ctx: Context, quick: bool) -> Section:
    """The section "Chapter 2", its studies in the order of the report."""
    fig22 = [ctx.scenario(f"fig2-2-state{i}") for i in range(1, 7)]
    fig24 = ctx.scenario("fig2-4")
    several_starts = fig2_2_several_starts(ctx, fig22)
    experiment_start, r24 = fig2_4_experiment_start(ctx, fig24)
    return section(
        "Chapter 2: PGR to the origin, two-wheeled robot",
        [
            several_starts,
            experiment_start,
            lyapunov_function_2_11(quick, fig24.gains, fig22[0].gains),
            simulator_against_solve_ivp(ctx),
            y_axis_oscillation(quick, fig24.gains, fig22[0].gains),
            car_without_steering_limit(fig24, r24.time),
        ],
    )


def fig2_2_several_starts(ctx: Context, scs: list[Any]) -> Study:
    """Fig. 2.2: the six shipped starts ``fig2-2-state1`` ... ``fig2-2-state6``, all should converge."""
    res = [ctx.run_scenario(s) for s in scs]
    labels = [
        f"state {i + 1}: start ({s.start[0]:g}, {s.start[1]:g}, {s.start[2]:.2f}), n = {s.gains.n:g}"
        for i, s in enumerate(scs)
    ]
    figure = Figure(
        "figures/fig2-2.png",
        "trajectories",
        (res, labels, "Fig. 2.2: two-wheeled PGR-O, lambda = 4, lambda1 = 2, lambda2 = 1"),
    )
    conv = sum(r.outcome == "converged" for r in res)
    fwd_back = [i + 1 for i, r in enumerate(res) if r.u1[0] > 0 and r.events_of("reversal")]
    rows = [
        Row(
            "Fig. 2.2: starts that converge",
            "all",
            f"{conv} of {len(res)}",
            "none" if conv == len(res) else f"{len(res) - conv} do not",
            "agrees" if conv == len(res) else "differs",
        )
    ]
    body = [
        "### Fig. 2.2: two-wheeled PGR-O from several starts",
        "",
        "The figure's starts are not in the text; ours are in the shipped scenarios "
        "`fig2-2-state1` ... `fig2-2-state6` (`pgr scenarios show fig2-2-state2`). State 6 repeats "
        "state 2 with n = 3, as the text changes only n there.",
        "",
        "| state | start (x, y, theta) | n | outcome | time (s) | reversals | moves forward, then backward |",
        "|---|---|---|---|---|---|---|",
    ]
    for i, (s, r) in enumerate(zip(scs, res, strict=True)):
        fb = "yes" if (i + 1) in fwd_back else "no"
        body.append(
            f"| {i + 1} | ({s.start[0]:g}, {s.start[1]:g}, {s.start[2]:.3f}) | {s.gains.n:g} | "
            f"{r.outcome} | {r.time:.2f} | {len(r.events_of('reversal'))} | {fb} |"
        )
    body += ["", "![Fig. 2.2](figures/fig2-2.png)", ""]
    return Study.of(body, rows, [figure])


def fig2_4_experiment_start(ctx: Context, sc: Any) -> tuple[Study, SimulationResult]:
    """Fig. 2.4: the experiment's start; where the robot stops backing up. Returns the study and the run."""
    r = ctx.run_scenario(sc)
    rev = r.events_of("reversal")
    figure = Figure(
        "figures/fig2-4.png",
        "trajectory",
        (r, "Fig. 2.4: start (-0.7 m, 0.3 m, pi), n = 2, lambda = lambda1 = lambda2 = 0.1"),
        {"kind": "unicycle"},
    )
    turn_x = rev[0].pose[0] if rev else float("nan")
    rows = [
        Row(
            "Fig. 2.4: x where the robot stops backing up (m)",
            "about -0.5",
            f"{turn_x:.4f}",
            f"{abs(turn_x + 0.5):.4f} m",
            "agrees (< 0.05 m)" if abs(turn_x + 0.5) < 0.05 else "differs",
        ),
        Row(
            "Fig. 2.4: converges to the origin",
            "yes",
            f"{r.outcome} at t = {r.time:.1f} s",
            "",
            "agrees" if r.success else "differs",
        ),
    ]
    body = [
        "### Fig. 2.4: the experiment's start",
        "",
        f"The robot backs up (u1 < 0) until t = {rev[0].t:.2f} s at "
        f"({rev[0].pose[0]:.4f} m, {rev[0].pose[1]:.4f} m), where u1 changes sign, then drives "
        f"forward and {r.outcome} at t = {r.time:.2f} s (tolerances "
        f"{sc.termination.position_tolerance} m, {sc.termination.heading_tolerance} rad)."
        if rev
        else "No reversal found.",
        "",
        "![Fig. 2.4](figures/fig2-4.png)",
        "",
    ]
    return Study.of(body, rows, [figure]), r


def lyapunov_function_2_11(quick: bool, fig24_gains: PGROriginGains, fig22_gains: PGROriginGains) -> Study:
    """(2-11) along two-wheeled runs from random starts: V rises only by the sampling error, away from x = 0."""
    n_starts = 40 if quick else 200
    starts = _random_starts(n_starts, seed=1, span=2.0)
    lyap = {}
    for label, g, dur in (("Fig. 2.4 gains", fig24_gains, 120.0), ("Fig. 2.2 gains", fig22_gains, 20.0)):
        lyap[label] = [lyapunov_study(g, starts, h, dur) for h in LYAPUNOV_STEPS]
    body = [
        "### The Lyapunov function (2-11) along two-wheeled runs",
        "",
        f"{n_starts} random starts (seed 1) in [-2, 2] m x [-2, 2] m x [-pi, pi]. V = (e^2 + "
        "lambda1 x^2 + lambda2 y^2)/2 should not increase: dV/dt = -lambda e^2 - u1^2 <= 0 (the "
        "printed (2-14) has a sign slip). With sampled control V may rise by a local error per step. "
        "The steps where the path crosses x = 0 are left out and counted: there theta_r = "
        "atan(n y/x) jumps by pi (we keep the paper's law; theta_r(0, y) is the limit from the "
        "right, (pi/2) sign(y)) and e jumps with it.",
        "",
        "| gains | h (s) | steps | largest one-step rise of V | rise / h^3 | crossing steps | "
        "largest jump of V at a crossing |",
        "|---|---|---|---|---|---|---|",
    ]
    for label, studies in lyap.items():
        for h, st in zip(LYAPUNOV_STEPS, studies, strict=True):
            body.append(
                f"| {label} | {h} | {st['steps']} | {st['max_increase']:.2e} | "
                f"{st['max_increase_over_h3']:.2e} | {st['crossing_steps']} | "
                f"{st['max_jump_at_crossing']:.3f} |"
            )
    rises = {k: [st["max_increase"] for st in v] for k, v in lyap.items()}
    texts = []
    for k, (r02, r01) in rises.items():
        if r02 <= 0 and r01 <= 0:
            texts.append(f"with the {k} V never rose at all")
        elif r01 <= 0:
            texts.append(f"with the {k} V rose by at most {r02:.1e} at h = 0.02 s and never at h = 0.01 s")
        else:
            texts.append(
                f"with the {k} the largest rise shrinks by a factor of {r02 / max(r01, 1e-300):.1f} when h is halved"
            )
    body += [
        "",
        "Away from the y-axis, " + "; ".join(texts) + ": what rise there is comes from sampling "
        "(a local error of order h^3), and V does not increase in continuous time. At a crossing of "
        "the y-axis V jumps by up to pi^2/2 (e jumps by pi), so (2-11) is a Lyapunov function only "
        "piecewise, on each side of x = 0.",
        "",
    ]
    return Study.of(body)


def simulator_against_solve_ivp(ctx: Context) -> Study:
    """The exact-arc simulator against DOP853 at rtol = 1e-12 on the runs of Figs. 2.4 and 5.5."""
    checks = {n: integration_check(ctx, n) for n in ("fig2-4", "fig5-5")}
    body = [
        "### The simulator against a tight-tolerance solve_ivp run",
        "",
        "Same zero-order hold, the law evaluated on the reference's own state, each period "
        "integrated by DOP853 with rtol = 1e-12 (`pgr.library.simulation.reference.reference_simulate`).",
        "",
        "| scenario | steps | max position difference (m) | max heading difference (rad) |",
        "|---|---|---|---|",
    ]
    for n, c in checks.items():
        body.append(f"| {n} | {c['steps']} | {c['max_position_m']:.1e} | {c['max_heading_rad']:.1e} |")
    body.append("")
    return Study.of(body)


def y_axis_oscillation(quick: bool, fig24_gains: PGROriginGains, fig22_gains: PGROriginGains) -> Study:
    """Finding: theta_r = atan(n y / x) is discontinuous on x = 0 and the law slides along the y-axis."""
    u = Unicycle()
    ys = []
    for h in (0.01, 0.001):
        ry = simulate(RunSpec(u, fig22_gains, duration=30.0, control_period=h), (0.0, 1.0, 0.0))
        ys.append((h, ry))
    figure = Figure(
        "figures/yaxis-sliding.png",
        "trajectory",
        (ys[0][1], "Start on the y-axis (0, 1 m, 0), Fig. 2.2 gains, h = 0.01 s"),
        {"kind": "unicycle"},
    )
    n_rand = 50 if quick else 200
    stats = _random_start_convergence(_random_starts(n_rand, seed=2, span=2.0), fig24_gains, fig22_gains)
    body = [
        "### Finding: the paper's law oscillates across the y-axis",
        "",
        "theta_r = atan(n y / x) is discontinuous on x = 0, while x' = u1 cos(theta) is not. Near "
        "the axis with |theta| small, u1 ~ -lambda2 y sin(theta): on the right theta is driven "
        "up towards +pi/2 and the robot moves left, on the left theta is driven down and the robot "
        "moves right. The robot crosses the axis again and again with theta swinging about 0 "
        "(u2 jumps between about +-lambda pi/2), while y decays only at the rate lambda2 "
        "<sin^2 theta>: arbitrarily slowly for a small swing. A start on the axis with theta = 0 "
        "does not move at all in continuous time (u1 = 0, and the two one-sided turn rates "
        "cancel: an equilibrium in the sense of Filippov); sampled control makes it creep, faster "
        "for a longer control period. So PGR-O to the origin as printed is not globally "
        "convergent in finite time; pgr keeps the paper's law and reports these runs honestly "
        "(outcome `timeout`, and `y_axis_crossing` counts in `summary.json`).",
        "",
        "| h (s) | start | outcome after 30 s | y at the end (m) | y-axis crossings |",
        "|---|---|---|---|---|",
    ]
    for h, ry in ys:
        body.append(
            f"| {h} | (0, 1, 0) | {ry.outcome} | {ry.y[-1]:.3f} | {ry.event_counts.get('y_axis_crossing', 0)} |"
        )
    body += [
        "",
        f"Random starts (seed 2, {n_rand} in [-2, 2] m x [-2, 2] m x [-pi, pi], h = 0.01 s):",
        "",
        "| gains | horizon (s) | converged | not converged, oscillating across the y-axis |",
        "|---|---|---|---|",
    ]
    for label, dur, cn, osc in stats:
        body.append(f"| {label} | {dur:g} | {cn} of {n_rand} | {osc} |")
    body += ["", "![y-axis](figures/yaxis-sliding.png)", ""]
    return Study.of(body, figures=[figure])


def _random_start_convergence(
    starts: np.ndarray, fig24_gains: PGROriginGains, fig22_gains: PGROriginGains
) -> list[tuple[str, float, int, int]]:
    """(gains, horizon, converged, oscillating across the y-axis) of unicycle runs from ``starts``."""
    u = Unicycle()
    stats = []
    for label, g, dur in (("Fig. 2.4 gains", fig24_gains, 300.0), ("Fig. 2.2 gains", fig22_gains, 60.0)):
        conv_n = 0
        osc = 0
        for s0 in starts:
            rr = simulate(RunSpec(u, g, duration=dur, control_period=0.01), s0)
            conv_n += rr.success
            osc += (not rr.success) and rr.event_counts.get("y_axis_crossing", 0) > 10
        stats.append((label, dur, conv_n, osc))
    return stats


def car_without_steering_limit(fig24: Any, unicycle_time: float) -> Study:
    """The car-like law (4-14), (4-15) without a steering limit from Fig. 2.4's start: the unicycle's loop."""
    car = Car(0.256)
    rc = simulate(RunSpec(car, fig24.gains, duration=300.0, control_period=0.01), fig24.start)
    body = [
        "The car-like law (4-14), (4-15) without a steering limit gives theta' = -lambda e + "
        "(d theta_r/ds) u1, the two-wheeled closed loop: from Fig. 2.4's start the car "
        f"{rc.outcome} at t = {rc.time:.2f} s (unicycle: {unicycle_time:.2f} s). Singular stops need "
        "saturation (Chapter 5).",
        "",
    ]
    return Study.of(body)
