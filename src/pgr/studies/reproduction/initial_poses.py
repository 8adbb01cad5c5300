"""Recovering lost initial poses: starts whose run stops at a given singular point.

Tables 6.1 and 6.2 (parameters and initial poses) are missing from the dissertation; only the
first singular points of the runs survive. :func:`starts_reaching` finds starts by **backward
shooting**: it takes the point on the singular surface at the reported position (the reported
heading, rounded to 0.01 rad, is generally not exactly on the surface), perturbs the heading a
little off the surface, integrates the closed loop *backward* in time, and keeps the poses it
passes as candidate starts. The forward flow is attracted to the surface (that is why the robot
stalls there), so each candidate's forward run stops close to the target; every candidate is
checked by a forward simulation and ranked by the distance of its stop from the target.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pgr.library.analysis import region_of_centre, singular_surfaces, turning_circles
from pgr.library.geometry.pose import wrap
from pgr.library.hybrid.rules import Termination
from pgr.library.laws.pgr_origin import PGROrigin, PGROriginGains
from pgr.library.models import Car
from pgr.library.simulation.settings import RunSpec
from pgr.library.simulation.single import simulate

__all__ = ["Candidate", "starts_reaching"]


@dataclass(frozen=True)
class Candidate:
    start: tuple[float, float, float]
    stop: tuple[float, float, float]
    position_error: float  # m, stop against the target position
    heading_error: float  # rad, stop against the target heading (wrapped)
    start_region: str  # region of the start's right minimum-turning-circle centre
    backward_time: float  # s
    outcome: str


def starts_reaching(
    target,
    model: Car,
    gains: PGROriginGains,
    *,
    control_period: float = 0.01,
    backward_time: float = 30.0,
    sample_every: float = 0.5,
    min_distance: float = 0.3,
    perturbations=(0.005, -0.005, 0.02, -0.02, 0.1, -0.1),
    termination: Termination | None = None,
) -> list[Candidate]:
    """Candidate starts (|theta| <= pi, at least ``min_distance`` from the target) whose forward
    run stops near ``target`` = (x, y, theta), best first."""
    x1, y1, th1 = target
    s1, s2 = singular_surfaces(x1, y1, gains)
    th_s = s1 if abs(wrap(th1 - s1)) <= abs(wrap(th1 - s2)) else s2
    law = PGROrigin(model, gains)
    h = control_period
    every = max(1, int(round(sample_every / h)))
    R = model.min_turning_radius
    spec = RunSpec(model, gains, duration=300.0, control_period=h, termination=termination)
    out: list[Candidate] = []
    for d in perturbations:
        x, y, th = x1, y1, th_s + d
        for k in range(1, int(backward_time / h) + 1):
            u1, u2c = law.command(x, y, th)
            x, y, th = model.step(x, y, th, u1, model.apply_limits(u2c), -h)
            if k % every or abs(th) > math.pi or math.hypot(x - x1, y - y1) < min_distance:
                continue
            r = simulate(spec, (x, y, th))
            fx, fy, fth = r.final_pose
            out.append(
                Candidate(
                    start=(x, y, th),
                    stop=(fx, fy, fth),
                    position_error=math.hypot(fx - x1, fy - y1),
                    heading_error=abs(wrap(fth - th1)),
                    start_region=region_of_centre(*turning_circles(x, y, th, R)[1], R) if R > 0 else "",
                    backward_time=k * h,
                    outcome=r.outcome,
                )
            )
    out.sort(key=lambda c: (c.outcome != "stopped", c.position_error))
    return out
