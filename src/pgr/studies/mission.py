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

**Where the pipe is.** A pipe has two positions: ``surveyed``, where the robot is told it is (an old
survey, a hand-held GPS: decimetres off), and ``position``, where it really is in the simulated
site (``surveyed`` defaults to it; ``present = false`` removes it from the site). The robot plans
from the surveyed positions. With ``goal_anchor = "pipe"`` (the default) each goal is anchored to
its pipe (:class:`pgr.library.simulation.goals.Anchor`): once a mapped landmark lies within ``search_radius``
of the surveyed position, the goal follows that landmark's EKF estimate, so the robot stops beside
the pipe its laser measures, not beside a map position that has drifted; nothing mapped there when
the robot arrives: the goal fails as ``not_found``. ``goal_anchor = "map"`` keeps the goals fixed
in the map frame at the surveyed positions (the behaviour before anchoring). The true errors
``position_error_m`` and ``heading_error_rad`` are always the true pose against the goal built
from the true pipe.

**Trust.** The run stops itself when its estimate cannot be trusted (:class:`MapWatch`: no laser
update for ``max_blind_time``, or the position sigma relative to the map beyond ``max_pose_std``): that goal is
``lost`` and the remaining goals are not attempted, whatever ``on_failure`` says; so does a collision
of the body with a pipe. The visiting order prefers legs that approach each goal along its heading
(:func:`plan_order`): a goal reached from ahead of it is reversed into, with the laser facing away.

Before driving, the start and every goal are checked: inside the site's bounds, the body clear of
every pipe, clutter object and wall (the footprint of :class:`pgr.library.simulation.goals.Body`), and the pipe
inside the laser's view from its goal (so that the final approach keeps measuring it). A mission
that fails a check is refused with the goal and the reason (:class:`MissionError`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from pgr.library.errors import PgrError
from pgr.library.estimation.laser import SITE_PARAMS
from pgr.library.hybrid.rules import Termination
from pgr.library.hybrid.switching import SwitchingConfig
from pgr.library.laws.pgr_origin import PGROriginGains
from pgr.library.models import Car, Unicycle
from pgr.library.params import param, param_of, validate_fields
from pgr.library.simulation.closed_loop import capture_radius, run_goals
from pgr.library.simulation.estimators import EstimationSpec, MapWatch
from pgr.library.simulation.goals import ON_FAILURE, SEARCH_RADIUS, Anchor, Body, Goal
from pgr.library.simulation.settings import RunSpec

__all__ = [
    "Mission",
    "MissionError",
    "PipeTarget",
    "ORDERS",
    "GOAL_ANCHORS",
    "plan_order",
    "check_mission",
    "run_mission",
    "survey_errors",
]

#: visiting orders: as listed, greedy nearest neighbour, nearest neighbour improved by 2-opt
ORDERS = ("given", "nearest", "shortest")
#: where the goals live: beside the mapped pipe (anchored), or fixed in the map frame
GOAL_ANCHORS = ("pipe", "map")


class MissionError(PgrError):
    """A mission that cannot be driven (refused before driving), with the goal and the reason."""


@dataclass(frozen=True)
class PipeTarget:
    """A pipe to visit and the pose to stop at beside it."""

    name: str = param("name", "label", kind="string")
    position: tuple[float, float] = param(
        "position", "pipe centre [x, y]: where it really is in the simulated site", kind="point", units="m"
    )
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
    surveyed: tuple[float, float] | None = param(
        "surveyed",
        "where the robot is told the pipe is [x, y]; default: position",
        kind="point",
        units="m",
        default=None,
        optional=True,
    )
    present: bool = param(
        "present", "the pipe is in the simulated site (false: it is missing)", kind="bool", default=True
    )

    def __post_init__(self) -> None:
        validate_fields(self)
        if self.surveyed is None:
            object.__setattr__(self, "surveyed", self.position)

    def offset(self, arm_offset: float) -> tuple[float, float]:
        """The goal's position minus the pipe's, in the map frame: -R(approach) (arm_offset, +-standoff)."""
        c, s = math.cos(self.approach), math.sin(self.approach)
        lat = self.standoff if self.side == "left" else -self.standoff
        return -(c * arm_offset - s * lat), -(s * arm_offset + c * lat)

    def goal_beside(self, point, arm_offset: float) -> tuple[float, float, float]:
        """The goal pose beside a pipe at ``point``."""
        dx, dy = self.offset(arm_offset)
        return float(point[0]) + dx, float(point[1]) + dy, self.approach

    def goal(self, arm_offset: float) -> tuple[float, float, float]:
        """The goal beside the true pipe: what the true errors are measured against."""
        return self.goal_beside(self.position, arm_offset)

    def planned_goal(self, arm_offset: float) -> tuple[float, float, float]:
        """The goal beside the surveyed position: what the robot plans with before it sees the pipe."""
        return self.goal_beside(self.surveyed, arm_offset)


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
        default=0.02,
        lo=0.0,
        hi=100.0,
    )
    accept_heading: float = param(
        "accept_heading", "... and this close in heading", units="rad", default=0.035, lo=0.0, hi=math.pi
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
    goal_anchor: str = param(
        "goal_anchor",
        "pipe: each goal follows the estimate of its pipe once mapped; map: goals fixed at the surveyed positions",
        kind="string",
        default="pipe",
        choices=GOAL_ANCHORS,
    )
    search_radius: float = param_of(SEARCH_RADIUS, default=0.5)
    watch: MapWatch = field(default_factory=MapWatch)
    description: str = ""
    source: str = ""
    raw: dict = field(default_factory=dict, compare=False, repr=False)

    def __post_init__(self) -> None:
        validate_fields(self)

    @property
    def capture_radius(self) -> float:
        """A stall this close to the goal (estimate) ends the approach: 5 x the controller's tolerance;
        0 (off) with the complete strategy, which manoeuvres instead of accepting a stall."""
        if self.switching.manoeuvres:
            return 0.0
        return min(self.accept_position, capture_radius(self.termination))

    def goals(self) -> list[Goal]:
        out = []
        for i in self.order:
            tg = self.targets[i]
            anchor = (
                Anchor(tuple(tg.surveyed), tg.offset(self.arm_offset), self.search_radius)
                if self.goal_anchor == "pipe"
                else None
            )
            out.append(
                Goal(
                    tg.planned_goal(self.arm_offset),
                    tg.name,
                    self.goal_timeout,
                    anchor=anchor,
                    true_pose=tg.goal(self.arm_offset),
                )
            )
        return out


#: the weight (m) of the approach term in the cost of a leg (:func:`plan_order`)
APPROACH_WEIGHT = 2.0


def plan_order(start_xy, points, rule: str, headings=None) -> list[int]:
    """Visiting order: ``given``, greedy ``nearest`` neighbour, or ``shortest`` (nearest + 2-opt).

    The cost of a leg is its length; with the goals' ``headings`` it is its length plus
    :data:`APPROACH_WEIGHT` x (1 - cos(the leg's direction - the next goal's heading)): a goal is best
    approached along its heading, with its pipe ahead in the laser's view (a car that reaches a goal
    from ahead of it reverses in, blind, past the pipe). The costs are then asymmetric; 2-opt keeps a
    reversal only when the whole path gets cheaper."""
    n = len(points)
    if rule == "given" or n <= 1:
        return list(range(n))
    P = np.asarray(points, dtype=float)
    H = None if headings is None else np.asarray(headings, dtype=float)

    def cost(a, j: int) -> float:
        d = P[j] - a
        leg = float(np.hypot(*d))
        if H is None or leg == 0.0:
            return leg
        return leg + APPROACH_WEIGHT * (1.0 - math.cos(math.atan2(d[1], d[0]) - H[j]))

    cur = np.asarray(start_xy, dtype=float)
    left = list(range(n))
    order: list[int] = []
    while left:
        j = min(left, key=lambda i: cost(cur, i))
        order.append(j)
        left.remove(j)
        cur = P[j]
    if rule == "nearest":
        return order

    def length(o):
        a = np.asarray(start_xy, dtype=float)
        total = 0.0
        for j in o:
            total += cost(a, j)
            a = P[j]
        return total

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


def survey_errors(n: int, max_error: float, seed: int) -> np.ndarray:
    """``n`` survey errors (n, 2) in m, uniform in the disc of radius ``max_error`` (seeded): the
    error of a surveyed pipe position (an old survey, a hand-held GPS)."""
    rng = np.random.default_rng(seed)
    r = max_error * np.sqrt(rng.random(n))
    a = rng.uniform(-math.pi, math.pi, n)
    return np.column_stack([r * np.cos(a), r * np.sin(a)])


def _wall_points(walls: np.ndarray, step: float = 0.01) -> np.ndarray:
    pts = []
    for x1, y1, x2, y2 in walls:
        n = max(2, int(math.hypot(x2 - x1, y2 - y1) / step) + 1)
        s = np.linspace(0.0, 1.0, n)
        pts.append(np.column_stack([x1 + s * (x2 - x1), y1 + s * (y2 - y1), np.zeros(n)]))
    return np.vstack(pts) if pts else np.empty((0, 3))


def _known_objects(m: Mission) -> np.ndarray:
    """What the robot knows of the site before driving: the mission pipes at their surveyed
    positions, and the other objects (clutter) of the site."""
    present = sum(tg.present for tg in m.targets)
    pipes = [[tg.surveyed[0], tg.surveyed[1], 0.5 * tg.diameter] for tg in m.targets]
    return np.vstack([np.asarray(pipes, dtype=float).reshape(-1, 3), m.spec.site.pipes[present:]])


def _outside(m: Mission, qx: float, qy: float) -> bool:
    if m.bounds is None:
        return False
    x0, x1, y0, y1 = m.bounds
    return not (x0 <= qx <= x1 and y0 <= qy <= y1)


def pipe_in_view(m: Mission, tg: PipeTarget) -> str:
    """Why the laser would not see pipe ``tg`` from its goal pose (so the final approach could not
    keep measuring it), or ""."""
    from pgr.library.estimation.laser import sensor_pose
    from pgr.library.estimation.measurement import predict_measurement

    lp = m.spec.laser
    sx, sy, sth = sensor_pose(tg.planned_goal(m.arm_offset), lp)
    z = predict_measurement((sx, sy, sth), [tg.surveyed[:2]], signature=False)[0][0]  # (6-18): range, bearing
    rng, bearing = float(z[0]), float(z[1])
    if abs(bearing) > 0.5 * lp.fov:
        return (
            f"the pipe is at bearing {math.degrees(bearing):.1f} deg from the laser at the goal, outside its field"
            f" of view (+-{math.degrees(0.5 * lp.fov):.1f} deg)"
        )
    if not lp.range_min < rng <= lp.range_max:
        return (
            f"the pipe is {rng:.3g} m from the laser at the goal, outside its range"
            f" ({lp.range_min:g}, {lp.range_max:g}] m"
        )
    return ""


def check_mission(m: Mission) -> None:
    """Refuse, before driving, a mission with an impossible start or goal (see the module docstring).

    The checks use what the robot knows: the pipes at their surveyed positions."""
    obstacles = _known_objects(m)
    walls = _wall_points(m.spec.site.walls)
    where = m.source
    sx, sy, _ = m.start
    if _outside(m, sx, sy):
        raise MissionError(
            f"{where}: the start pose {list(m.start)} is beyond the site {list(m.bounds)}: refused before driving"
        )
    j = m.body.hits(*m.start, obstacles)
    if j >= 0:
        raise MissionError(
            f"{where}: the start pose {list(m.start)} overlaps the object at "
            f"({obstacles[j, 0]:g}, {obstacles[j, 1]:g}): refused before driving"
        )
    if walls.size and m.body.hits(*m.start, walls) >= 0:
        raise MissionError(f"{where}: the start pose {list(m.start)} crosses a wall: refused before driving")
    for tg in m.targets:
        gx, gy, gp = tg.planned_goal(m.arm_offset)
        px, py = tg.surveyed
        for what, (qx, qy) in (("pipe", tg.position), ("surveyed position", (px, py)), ("goal", (gx, gy))):
            if _outside(m, qx, qy):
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
        if m.goal_anchor == "pipe":
            why = pipe_in_view(m, tg)
            if why:
                raise MissionError(
                    f"{where}: pipe {tg.name}: {why}; an anchored goal needs the pipe in view at the end of"
                    " the approach (change standoff, side, approach or [laser] mount/fov): refused before driving"
                )


def run_mission(m: Mission, scan_record_every: int = 1):
    """Drive the mission; returns the :class:`pgr.library.simulation.result.ClosedLoopResult` with ``goals``."""
    return run_goals(
        RunSpec(
            m.model,
            m.gains,
            duration=m.duration,
            control_period=m.control_period,
            termination=replace(m.termination, capture_radius=m.capture_radius),
            switching=m.switching,
        ),
        m.start,
        m.spec,
        m.goals(),
        body=m.body,
        on_failure=m.on_failure,
        scan_record_every=scan_record_every,
        watch=m.watch,
    )
