"""The survey mission of Section 1.1: visit every monitoring pipe, localised by EKF-SLAM.

A mission file (TOML) names the site (the pipes to visit, optional walls and clutter that the
laser also sees, the site's bounds), the robot (the Chapter 6 robot car by default), the laser, the
estimator, the visiting order (``given``, ``nearest`` neighbour, or ``shortest``: nearest neighbour
improved by 2-opt) and, per pipe, the stand-off distance and the approach heading.

**Goal pose of a pipe.** The arm sits ``arm_offset`` ahead of the rear axle; at the goal the pipe is
``standoff`` to the robot's ``side``, abeam of the arm, and the robot heads along ``approach``:
``goal = pipe - R(approach) (arm_offset, +-standoff)`` (+ for a pipe on the left). PGR-O runs in the
goal's frame (the origin of the law moved to the goal) with saturation, singular stops and gain
switching, fed with the EKF-SLAM estimate; one filter and one map serve the whole mission.

Before driving, every goal is checked: inside the site's bounds, and the body at the goal pose
clear of every pipe, clutter object and wall (the footprint of :class:`pgr.engines.goals.Body`). A
mission that fails a check is refused with the goal and the reason (:class:`MissionError`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from ..engines.closed_loop import capture_radius, run_goals
from ..engines.estimators import EstimationSpec
from ..engines.goals import ON_FAILURE, Body, Goal
from ..errors import PgrError
from ..estimation.laser import SITE_PARAMS
from ..hybrid.rules import Termination
from ..hybrid.switching import SwitchingConfig
from ..laws.pgr_origin import PGROriginGains
from ..models import Car, Unicycle
from ..params import param, param_of, validate_fields

__all__ = ["Mission", "MissionError", "PipeTarget", "ORDERS", "plan_order", "check_mission", "run_mission"]

#: visiting orders: as listed, greedy nearest neighbour, nearest neighbour improved by 2-opt
ORDERS = ("given", "nearest", "shortest")


class MissionError(PgrError):
    """A mission that cannot be driven (refused before driving), with the goal and the reason."""


@dataclass(frozen=True)
class PipeTarget:
    """A pipe to visit and the pose to stop at beside it."""

    name: str = param("name", "label", kind="string")
    position: tuple[float, float] = param("position", "pipe centre [x, y]", kind="point", units="m")
    diameter: float = param_of(
        SITE_PARAMS["pipe_diameter"], key="diameter", doc="pipe diameter; default: [site] pipe_diameter", default=0.115
    )
    standoff: float = param(
        "standoff", "pipe centre to the robot's centreline at the goal", units="m", default=0.35, lo=0.0, hi=100.0
    )
    approach: float = param("approach", "robot heading at the goal", units="rad", default=0.0)
    side: str = param(
        "side",
        "side of the robot the pipe is on at the goal",
        kind="string",
        default="left",
        choices=("left", "right"),
    )

    def __post_init__(self) -> None:
        validate_fields(self)

    def goal(self, arm_offset: float) -> tuple[float, float, float]:
        c, s = math.cos(self.approach), math.sin(self.approach)
        lat = self.standoff if self.side == "left" else -self.standoff
        gx = self.position[0] - (c * arm_offset - s * lat)
        gy = self.position[1] - (s * arm_offset + c * lat)
        return gx, gy, self.approach


@dataclass(frozen=True)
class Mission:
    """A validated mission: the robot, its controller and estimator, the pipes and the plan."""

    name: str
    model: Car | Unicycle
    body: Body
    gains: PGROriginGains
    switching: SwitchingConfig
    termination: Termination
    spec: EstimationSpec
    targets: tuple[PipeTarget, ...]
    order: tuple[int, ...]  # indices into targets, in visiting order
    start: tuple[float, float, float]
    control_period: float
    duration: float = 1e4
    arm_offset: float = param(
        "arm_offset",
        "the arm, ahead of the rear axle; the pipe ends abeam of it",
        units="m",
        default=0.128,
        lo=-100.0,
        lo_inclusive=True,
        hi=100.0,
    )
    order_rule: str = param("order", "visiting order", kind="string", default="shortest", choices=ORDERS)
    goal_timeout: float = param("goal_timeout", "time allowed per goal", units="s", default=400.0, lo=0.0, hi=1e6)
    accept_position: float = param(
        "accept_position",
        "a goal counts as reached when the true pose is this close",
        units="m",
        default=0.05,
        lo=0.0,
        hi=100.0,
    )
    accept_heading: float = param(
        "accept_heading", "... and this close in heading", units="rad", default=0.1, lo=0.0, hi=math.pi
    )
    on_failure: str = param(
        "on_failure",
        "after a failed goal: end the mission or go on",
        kind="string",
        default="stop",
        choices=ON_FAILURE,
    )
    bounds: tuple[float, float, float, float] | None = param(
        "bounds",
        "the site's extent [xmin, xmax, ymin, ymax] (m): goals outside are refused",
        kind="bounds",
        default=None,
    )
    description: str = ""
    source: str = ""
    raw: dict = field(default_factory=dict, compare=False, repr=False)

    def __post_init__(self) -> None:
        validate_fields(self)

    @property
    def capture_radius(self) -> float:
        """A stall this close to the goal (estimate) ends the approach: 5 x the controller's tolerance."""
        return min(self.accept_position, capture_radius(self.termination))

    def goals(self) -> list[Goal]:
        return [
            Goal(self.targets[i].goal(self.arm_offset), self.targets[i].name, self.goal_timeout) for i in self.order
        ]


def plan_order(start_xy, points, rule: str) -> list[int]:
    """Visiting order: ``given``, greedy ``nearest`` neighbour, or ``shortest`` (nearest + 2-opt)."""
    n = len(points)
    if rule == "given" or n <= 1:
        return list(range(n))
    P = np.asarray(points, dtype=float)
    cur = np.asarray(start_xy, dtype=float)
    left = list(range(n))
    order: list[int] = []
    while left:
        j = min(left, key=lambda i: float(np.hypot(*(P[i] - cur))))
        order.append(j)
        left.remove(j)
        cur = P[j]
    if rule == "nearest":
        return order

    def length(o):
        pts = np.vstack([np.asarray(start_xy, dtype=float)[None, :], P[o]])
        return float(np.sum(np.hypot(*np.diff(pts, axis=0).T)))

    best = length(order)
    improved = True
    while improved:  # 2-opt on the open path from the fixed start
        improved = False
        for i in range(n - 1):
            for k in range(i + 1, n):
                cand = order[:i] + order[i : k + 1][::-1] + order[k + 1 :]
                L = length(cand)
                if L < best - 1e-12:
                    order, best, improved = cand, L, True
    return order


def _wall_points(walls: np.ndarray, step: float = 0.01) -> np.ndarray:
    pts = []
    for x1, y1, x2, y2 in walls:
        n = max(2, int(math.hypot(x2 - x1, y2 - y1) / step) + 1)
        s = np.linspace(0.0, 1.0, n)
        pts.append(np.column_stack([x1 + s * (x2 - x1), y1 + s * (y2 - y1), np.zeros(n)]))
    return np.vstack(pts) if pts else np.empty((0, 3))


def check_mission(m: Mission) -> None:
    """Refuse, before driving, a mission with an impossible goal (see the module docstring)."""
    obstacles = m.spec.site.pipes
    walls = _wall_points(m.spec.site.walls)
    where = m.source
    j = m.body.hits(*m.start, obstacles)
    if j >= 0:
        raise MissionError(
            f"{where}: the start pose {list(m.start)} overlaps the object at "
            f"({obstacles[j, 0]:g}, {obstacles[j, 1]:g}): refused before driving"
        )
    for tg in m.targets:
        gx, gy, gp = tg.goal(m.arm_offset)
        px, py = tg.position
        if m.bounds is not None:
            x0, x1, y0, y1 = m.bounds
            for what, (qx, qy) in (("pipe", (px, py)), ("goal", (gx, gy))):
                if not (x0 <= qx <= x1 and y0 <= qy <= y1):
                    raise MissionError(
                        f"{where}: pipe {tg.name}: its {what} ({qx:g}, {qy:g}) is beyond the site "
                        f"{list(m.bounds)}: refused before driving"
                    )
        for ox, oy, orad in obstacles:
            if math.hypot(gx - ox, gy - oy) <= orad:
                raise MissionError(
                    f"{where}: pipe {tg.name}: the goal ({gx:g}, {gy:g}) is inside the object at "
                    f"({ox:g}, {oy:g}) (radius {orad:g} m): refused before driving"
                )
        j = m.body.hits(gx, gy, gp, obstacles)
        if j >= 0:
            o = obstacles[j]
            own = math.hypot(o[0] - px, o[1] - py) < 1e-9
            why = (
                f"the stand-off {tg.standoff:g} m is too small for a body {m.body.width:g} m wide and a pipe "
                f"{2 * o[2]:g} m across"
                if own
                else f"the body at the goal overlaps the object at ({o[0]:g}, {o[1]:g})"
            )
            raise MissionError(f"{where}: pipe {tg.name}: unreachable goal: {why}: refused before driving")
        if walls.size and m.body.hits(gx, gy, gp, walls) >= 0:
            raise MissionError(f"{where}: pipe {tg.name}: the body at the goal crosses a wall: refused before driving")


def run_mission(m: Mission, scan_record_every: int = 1):
    """Drive the mission; returns the :class:`pgr.engines.result.ClosedLoopResult` with ``goals``."""
    return run_goals(
        m.model,
        m.gains,
        m.start,
        m.spec,
        m.goals(),
        duration=m.duration,
        control_period=m.control_period,
        termination=replace(m.termination, capture_radius=m.capture_radius),
        switching=m.switching,
        body=m.body,
        on_failure=m.on_failure,
        scan_record_every=scan_record_every,
    )
