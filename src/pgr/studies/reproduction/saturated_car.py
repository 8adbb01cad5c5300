"""The robot car of Chapters 5-6 with its steering limit, shared by ``ch5_switching``,
``ch6_conditions`` and ``ch6_saturation``: the car, the gains, u1', one simulation call and the
formatting of poses and outcomes in the words of the text.

Symbols: L the wheelbase (0.256 m), u2max the steering limit (pi/6), u1' the speed at a restart
(:data:`U1P`), lambda1, lambda2 the feedback gains of (2-17), (2-19)."""

from __future__ import annotations

import math

from pgr.library.analysis import classify_pose
from pgr.library.laws.pgr_origin import PGROriginGains
from pgr.library.models import Car
from pgr.library.simulation.settings import RunSpec
from pgr.library.simulation.single import simulate

__all__ = ["CAR", "GAINS", "U1P", "mm", "mm_xy", "outcome_in_words", "simulate_car"]

CAR = Car(0.256, math.pi / 6)
GAINS = PGROriginGains(2, 0.5, 0.1, 0.1)  # Table 6.1 is lost: see the Chapter 4-5 section
U1P = 0.02  # m/s, u1' of Sections 6.5-6.6


def mm(p) -> str:
    """A pose (m, m, rad) as (mm, mm, rad)."""
    return f"({p[0] * 1e3:.1f}, {p[1] * 1e3:.1f}, {p[2]:.2f})"


def mm_xy(p) -> str:
    """The position of a pose in mm."""
    return f"({p[0] * 1e3:.1f}, {p[1] * 1e3:.1f})"


def simulate_car(gains, start, duration=300.0, switching=None):
    """PGR-O on :data:`CAR` with a 10 ms control period."""
    return simulate(RunSpec(CAR, gains, duration=duration, control_period=0.01, switching=switching), start)


def outcome_in_words(r) -> str:
    """Our outcome in the words of the text."""
    if r.outcome == "converged":
        return "converges"
    if r.outcome == "stopped":
        crossed = r.event_counts.get("y_axis_crossing", 0) > 0
        if crossed:
            surf = classify_pose(
                *r.final_pose, PGROriginGains(2, 0.5, r.final_gains["lambda1"], r.final_gains["lambda2"]), tol=0.05
            )
            return f"crosses the y-axis, stops on {surf}" if surf in ("S1", "S2") else "crosses the y-axis, stops"
        return "second stop"
    return r.outcome
