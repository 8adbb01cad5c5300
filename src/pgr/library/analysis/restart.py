"""What a restart from a singular stop will do, and why (Sections 6.1.2-6.1.3, ``pgr analyze restart``).

After a gain switch at a stop the steering command is close to +-pi/2, so the robot drives along the
minimum turning circle on the side of the command's sign, in the direction sign(u1' u2). It leaves
the circle where the command falls back inside the limit (the leaving point P2 of Section 6.1.2),
or stops where u1 vanishes first (a second singular point). The prediction marches along the circle
from the restart heading, with the law of :mod:`pgr.library.laws.pgr_origin` evaluated on all the headings
of one turn at once, and reports which comes first: ``"converges"`` (leaves the circle before any
root) or ``"second_stop"``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, field

import numpy as np

from pgr.library.analysis.saturation import (
    circle_singular_points,
    f_theta_landmarks,
    min_turning_radius,
    position_on_circle,
    region_of_centre,
    speed_on_circle,
    turning_circles,
)
from pgr.library.geometry.pose import TWO_PI, wrap
from pgr.library.laws.pgr_origin import PGROrigin, PGROriginGains
from pgr.library.models import Car

__all__ = ["RestartAnalysis", "analyze_restart"]


def _bisect(a: float, b: float, still: Callable[[float], bool], iterations: int = 60) -> float:
    """The heading in [a, b] where ``still`` stops holding (true at a, false at b), to ~|b - a| 2^-60."""
    for _ in range(iterations):
        mid = 0.5 * (a + b)
        if still(mid):
            a = mid
        else:
            b = mid
    return b


@dataclass
class RestartAnalysis:
    """What a restart from a singular stop will do, and why (``pgr analyze restart``)."""

    pose: tuple[float, float, float]
    lambda1: float
    lambda2: float
    restart_speed: float  # signed u1' at the restart
    side: str  # which minimum turning circle the saturated robot drives on
    centre: tuple[float, float]
    right_centre: tuple[float, float]
    region: str  # region of the right circle's centre (the dissertation's convention)
    region_of_circle_driven: str
    roots: list[float]  # headings where F = 0 on the circle driven
    roots_negative: list[float]  # those in (-pi, 0)
    roots_positive: list[float]  # those in (0, pi)
    saturated_at_restart: bool
    direction: float  # sign of theta' along the circle
    prediction: str  # "converges" or "second_stop" (or "circles")
    reason: str
    leave_theta: float | None = None  # heading at the leaving point P2
    second_stop_theta: float | None = None
    second_stop_pose: tuple[float, float, float] | None = None
    leave_pose: tuple[float, float, float] | None = None
    region_rule: str = ""  # what the region alone suggests (Section 6.7)
    landmarks: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return asdict(self)


def analyze_restart(
    pose,
    gains: PGROriginGains,
    model: Car,
    restart_speed: float,
    step: float = 1e-3,
    stop_speed: float = 1e-3,
) -> RestartAnalysis:
    """Predict a restart at ``pose`` with the (already switched) ``gains`` and signed ``restart_speed``.

    ``restart_speed`` is the u1' of (5-3)-(5-4); the speed the gains give at the pose is used if it
    differs (a restart with gains not computed by (5-4), e.g. the dissertation's reported values).
    ``stop_speed`` is the simulator's stop threshold: where |u1| falls below it on the circle the
    robot stops in practice even if u1 does not vanish (a near-double root of F), so the prediction
    uses the same criterion as the simulator.
    """
    x0, y0, th0 = (float(v) for v in pose)
    R = min_turning_radius(model)
    u1_0, u2c_0 = PGROrigin(model, gains).command(x0, y0, th0)
    if u1_0 == 0.0:
        u1_0 = restart_speed
    lim = model.max_steer
    saturated = abs(u2c_0) >= lim
    sigma = 1.0 if u2c_0 > 0 else -1.0
    side = "left" if sigma > 0 else "right"
    left_c, right_c = turning_circles(x0, y0, th0, R)
    centre = left_c if side == "left" else right_c
    roots = circle_singular_points(centre, R, gains, side)
    region = region_of_centre(*right_c, R)
    region_driven = region_of_centre(*centre, R)
    direction = 1.0 if u1_0 * sigma > 0 else -1.0
    res = RestartAnalysis(
        pose=(x0, y0, th0),
        lambda1=gains.lambda1,
        lambda2=gains.lambda2,
        restart_speed=u1_0,
        side=side,
        centre=tuple(centre),
        right_centre=tuple(right_c),
        region=region,
        region_of_circle_driven=region_driven,
        roots=roots,
        roots_negative=[r for r in roots if -math.pi < r < 0],
        roots_positive=[r for r in roots if 0 < r < math.pi],
        saturated_at_restart=saturated,
        direction=direction,
        prediction="",
        reason="",
        region_rule="converges (region I)"
        if region[:-1] == "I"
        else "might stop at a second singular point (regions II-IV)",
        landmarks=f_theta_landmarks(right_c, R, gains) if side == "right" else {},
    )
    if not saturated:
        res.prediction = "converges"
        res.reason = (
            f"the steering command {u2c_0:.3f} rad is inside the limit at the restart: the robot "
            "does not drive on the minimum turning circle"
        )
        return res
    _march(res, gains, model, R, sigma, step, stop_speed)
    return res


def _march(res: RestartAnalysis, gains: PGROriginGains, model: Car, R: float, sigma: float, step: float, stop_speed):
    """March along the circle in the direction of travel and set the prediction of ``res``: the headings
    of one turn at once, then the first event refined by bisection with the scalar law."""
    th0, centre, side, lim = res.pose[2], res.centre, res.side, model.max_steer
    sign_u = 1.0 if res.restart_speed > 0 else -1.0
    n = int(math.ceil(TWO_PI / step))
    ths = th0 + res.direction * step * np.arange(1, n + 1)
    px, py = position_on_circle(ths, centre, R, side)
    law = PGROrigin(model, gains)
    u1s, u2cs = law.command(px, py, ths)
    slow = u1s * sign_u < stop_speed
    leave = ~((np.abs(u2cs) >= lim) & (u2cs * sigma > 0))
    k_slow = int(np.argmax(slow)) if slow.any() else n
    k_leave = int(np.argmax(leave)) if leave.any() else n
    if k_slow < n and k_slow <= k_leave:
        b = _bisect(
            th0 if k_slow == 0 else ths[k_slow - 1],
            ths[k_slow],
            lambda t: float(speed_on_circle(t, centre, R, gains, side)) * sign_u >= stop_speed,
        )
        sx, sy = position_on_circle(b, centre, R, side)
        res.prediction = "second_stop"
        res.second_stop_theta = float(b)
        res.second_stop_pose = (float(sx), float(sy), float(b))
        root = any(abs(wrap(b - r_)) < 0.05 for r_ in res.roots)
        what = (
            "meets a root of F"
            if root
            else (f"slows below the stop speed ({stop_speed:g} m/s) without a root of F (a near-double root)")
        )
        res.reason = (
            f"driving on the {side} minimum turning circle the robot {what} at "
            f"theta = {wrap(b):.3f} rad before the steering command comes back inside "
            "the limit"
        )
    elif k_leave < n:

        def saturated(t: float) -> bool:
            mx, my = position_on_circle(t, centre, R, side)
            _, uc = law.command(float(mx), float(my), t)
            return abs(uc) >= lim and uc * sigma > 0

        b = _bisect(th0 if k_leave == 0 else ths[k_leave - 1], ths[k_leave], saturated)
        px_, py_ = position_on_circle(b, centre, R, side)
        res.prediction = "converges"
        res.leave_theta = float(b)
        res.leave_pose = (float(px_), float(py_), float(b))
        res.reason = (
            f"the robot leaves the {side} minimum turning circle at theta = {wrap(b):.3f} rad before any root of F"
        )
    else:
        res.prediction = "circles"
        res.reason = "the robot stays on the minimum turning circle for a full turn"
