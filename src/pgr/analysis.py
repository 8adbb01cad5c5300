"""Singular surfaces, minimum turning circles, F(theta) and the region division (Chapters 5-6).

Symbols (dissertation -> code):

==============  ======================  ========================================================
symbol          name                    meaning
==============  ======================  ========================================================
S1, S2          ``singular_surfaces``   the surfaces u1 = 0 (5-1) in x-y-theta space
D1, D2          ``classify_pose``       x < 0 with u1 > 0 (forward to the goal); x > 0, u1 < 0
R               ``min_turning_radius``  L / tan(u2max) (6-1)
(x_l, y_l)      ``turning_circles``     centre of the left minimum turning circle (6-2), (6-3)
(x_r, y_r)      ``turning_circles``     centre of the right one (6-4), (6-5)
F(theta)        ``f_theta``             (6-7): -u1 sec(theta) csc(theta) on the circle
a, b, c, d      ``f_theta_landmarks``   F1(-pi/2), F1(pi/2), F2(0), F2(pi) (Section 6.1.3)
e, f            ``f_theta_landmarks``   min of F on (-pi, -pi/2), max of F on (0, pi/2)
I-IV, 1-4       ``region_of_centre``    region (|x_r| vs R, |y_r| vs R) and quadrant of a centre
==============  ======================  ========================================================

**S1 and S2.** (5-1), lambda1 x cos(theta) + lambda2 y sin(theta) = 0, has two solutions in heading
for every (x, y) != 0, pi apart. We name them by the two sheets of the helicoid of Fig. 5.1:
``S1: theta = atan2(-lambda1 x, lambda2 y)`` and ``S2: theta = atan2(lambda1 x, -lambda2 y)`` (mod
2 pi). With these names Fig. 5.5's P1 lies on S1 and condition 4's second stop (after crossing the
y-axis) on S2, as the text says.

**The speed on a turning circle.** A robot on the right circle of centre (x_r, y_r) at heading theta
is at (x_r - R sin(theta), y_r + R cos(theta)), so (6-6) is::

    u1(theta) = -lambda1 x_r cos - lambda2 y_r sin + (lambda1 - lambda2) R sin cos      (right)
    u1(theta) = -lambda1 x_l cos - lambda2 y_l sin - (lambda1 - lambda2) R sin cos      (left)

and F(theta) = -u1 / (sin cos). Its roots are the singular points on the circle. With t =
tan(theta/2), u1 (1 + t^2)^2 is a quartic in t, so the roots are found exactly (``numpy.roots``)
and polished by Newton steps, never by a sampling that could miss a pair.

**A restart** (``analyze_restart``): after a gain switch at a stop the steering command is close to
+-pi/2, so the robot drives along the minimum turning circle on the side of the command's sign,
in the direction sign(u1' u2). It leaves the circle where the command falls back inside the limit
(the leaving point P2 of Section 6.1.2), or stops where u1 vanishes first (a second singular point).
The prediction marches along the circle from the restart heading and reports which comes first:
``"converges"`` (leaves the circle before any root) or ``"second_stop"``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, field

import numpy as np

from .controllers import PGROriginGains, pgr_origin_car
from .models import Car

__all__ = [
    "singular_surfaces",
    "classify_pose",
    "min_turning_radius",
    "turning_circles",
    "region_of_centre",
    "speed_on_circle",
    "f_theta",
    "f_theta_landmarks",
    "circle_singular_points",
    "RestartAnalysis",
    "analyze_restart",
]

_TWO_PI = 2.0 * math.pi


def _wrap(a: float) -> float:
    w = math.fmod(a + math.pi, _TWO_PI)
    if w <= 0.0:
        w += _TWO_PI
    return w - math.pi


def singular_surfaces(x: float, y: float, gains: PGROriginGains) -> tuple[float, float]:
    """Headings (theta on S1, theta on S2) in (-pi, pi] at which u1 = 0 at (x, y) (5-1), (5-2)."""
    if x == 0.0 and y == 0.0:
        return math.nan, math.nan
    s1 = math.atan2(-gains.lam1 * x, gains.lam2 * y)
    return s1, _wrap(s1 + math.pi)


def classify_pose(x: float, y: float, theta: float, gains: PGROriginGains, tol: float = 1e-9) -> str:
    """One of ``D1``, ``D2``, ``outside D1``, ``outside D2``, ``S1``, ``S2``, ``y-axis``, ``origin``.

    D1 (x < 0): u1 > 0, the robot drives forward to the goal; D2 (x > 0): u1 < 0, backward (Section
    5.1). A pose whose normalised u1 is within ``tol`` of 0 is on S1 or S2.
    """
    if x == 0.0 and y == 0.0:
        return "origin"
    a, b = gains.lam1 * x, gains.lam2 * y
    u1n = -(a * math.cos(theta) + b * math.sin(theta)) / math.hypot(a, b)
    if abs(u1n) <= tol:
        s1, s2 = singular_surfaces(x, y, gains)
        return "S1" if abs(_wrap(theta - s1)) < abs(_wrap(theta - s2)) else "S2"
    if x == 0.0:
        return "y-axis"
    if x < 0.0:
        return "D1" if u1n > 0 else "outside D1"
    return "D2" if u1n < 0 else "outside D2"


def min_turning_radius(model: Car) -> float:
    """R = L / tan(u2max) (6-1); the model must have a steering limit."""
    if model.max_steer is None:
        raise ValueError("the minimum turning radius needs a steering limit (max_steer)")
    return model.wheelbase / math.tan(model.max_steer)


def turning_circles(x: float, y: float, theta: float, R: float):
    """((x_l, y_l), (x_r, y_r)): centres of the left (6-2), (6-3) and right (6-4), (6-5) circles."""
    s, c = math.sin(theta), math.cos(theta)
    return (x - R * s, y + R * c), (x + R * s, y - R * c)


def region_of_centre(xc: float, yc: float, R: float) -> str:
    """Region I-IV of Fig. 6.8 with the quadrant as subscript, e.g. ``"III3"``.

    I: |x| > R and |y| > R; II: |x| < R, |y| > R; III: |x| > R, |y| < R; IV: |x| < R, |y| < R.
    Quadrants 1-4 counter-clockwise from x > 0, y > 0; a centre on an axis goes to the quadrant
    on the positive side (x = 0 counts as x > 0, y = 0 as y > 0), and |x| = R counts as |x| < R.
    """
    big_x, big_y = abs(xc) > R, abs(yc) > R
    region = {(True, True): "I", (False, True): "II", (True, False): "III", (False, False): "IV"}[(big_x, big_y)]
    if xc >= 0:
        quadrant = 1 if yc >= 0 else 4
    else:
        quadrant = 2 if yc >= 0 else 3
    return f"{region}{quadrant}"


def _side_sign(side: str) -> float:
    if side not in ("right", "left"):
        raise ValueError(f"side must be 'right' or 'left', not {side!r}")
    return 1.0 if side == "right" else -1.0


def position_on_circle(theta, centre, R: float, side: str):
    """Position of a robot with heading ``theta`` on the circle of ``centre`` (inverse of (6-2)-(6-5))."""
    k = _side_sign(side)
    xc, yc = centre
    return xc - k * R * np.sin(theta), yc + k * R * np.cos(theta)


def speed_on_circle(theta, centre, R: float, gains: PGROriginGains, side: str = "right"):
    """u1 (6-6) of a robot on the minimum turning circle, as a function of its heading."""
    k = _side_sign(side)
    xc, yc = centre
    s, c = np.sin(theta), np.cos(theta)
    return -gains.lam1 * xc * c - gains.lam2 * yc * s + k * (gains.lam1 - gains.lam2) * R * s * c


def f_theta(theta, centre, R: float, gains: PGROriginGains, side: str = "right"):
    """F(theta) (6-7) = lambda1 (x_r csc - R) + lambda2 (y_r sec + R) for the right circle.

    Infinite (NaN is never returned) at the poles sin = 0 or cos = 0.
    """
    k = _side_sign(side)
    xc, yc = centre
    theta = np.asarray(theta, dtype=float)
    s, c = np.sin(theta), np.cos(theta)
    with np.errstate(divide="ignore", invalid="ignore"):
        f = gains.lam1 * (xc / s - k * R) + gains.lam2 * (yc / c + k * R)
    return np.where(np.isfinite(f), f, np.inf)


def f_theta_landmarks(centre, R: float, gains: PGROriginGains) -> dict:
    """The values a-f of Section 6.1.3 for the right circle (a: F1(-pi/2), b: F1(pi/2), c: F2(0),
    d: F2(+-pi), e: min F on (-pi, -pi/2), f: max F on (0, pi/2))."""
    xr, yr = centre
    a = gains.lam1 * (-xr - R)
    b = gains.lam1 * (xr - R)
    c = gains.lam2 * (yr + R)
    d = gains.lam2 * (-yr + R)
    th_e = np.linspace(-math.pi + 1e-6, -math.pi / 2 - 1e-6, 2001)
    th_f = np.linspace(1e-6, math.pi / 2 - 1e-6, 2001)
    fe = f_theta(th_e, centre, R, gains)
    ff = f_theta(th_f, centre, R, gains)
    return {"a": a, "b": b, "c": c, "d": d, "e": float(fe.min()), "f": float(ff.max())}


def circle_singular_points(centre, R: float, gains: PGROriginGains, side: str = "right") -> list[float]:
    """Headings in (-pi, pi] where u1 = 0 on the circle (the roots of F), sorted, exact (quartic)."""
    k = _side_sign(side)
    xc, yc = centre
    l1, l2 = gains.lam1, gains.lam2
    m = k * (l1 - l2) * R
    # u1 (1+t^2)^2 with s = 2t/(1+t^2), c = (1-t^2)/(1+t^2):
    # -l1 xc (1 - t^4) - 2 l2 yc t (1 + t^2) + 2 m t (1 - t^2)
    coeffs = [l1 * xc, -2.0 * l2 * yc - 2.0 * m, 0.0, -2.0 * l2 * yc + 2.0 * m, -l1 * xc]
    scale = max(abs(v) for v in coeffs)
    roots: list[float] = []
    if scale == 0.0:
        return roots
    coeffs = [v / scale for v in coeffs]
    # drop leading zeros (root at t = infinity, theta = pi, when xc = 0)
    while coeffs and abs(coeffs[0]) < 1e-14:
        coeffs.pop(0)
        roots.append(math.pi)
    if len(coeffs) > 1:
        for t in np.roots(coeffs):
            if abs(t.imag) <= 1e-7 * max(1.0, abs(t.real)):
                roots.append(2.0 * math.atan(t.real))

    def u(th):
        return float(speed_on_circle(th, centre, R, gains, side))

    def du(th, h=1e-7):
        return (u(th + h) - u(th - h)) / (2 * h)

    polished = []
    for th in roots:
        for _ in range(8):
            d = du(th)
            if d == 0.0:
                break
            step = u(th) / d
            th -= step
            if abs(step) < 1e-15:
                break
        polished.append(_wrap(th))
    polished.sort()
    out: list[float] = []
    for th in polished:  # merge double roots found twice
        if not out or abs(_wrap(th - out[-1])) > 1e-9:
            out.append(th)
    if len(out) > 1 and abs(_wrap(out[0] - out[-1])) <= 1e-9:
        out.pop()
    return out


def _bisect(a: float, b: float, still: Callable[[float], bool], iterations: int = 60) -> float:
    """The heading in [a, b] where ``still`` stops holding (true at a, false at b), to ~|b - a| 2^-60."""
    for _ in range(iterations):
        mid = 0.5 * (a + b)
        if still(mid):
            a = mid
        else:
            b = mid
    return b


def _car_command_np(x, y, th, g: PGROriginGains, L: float):
    """(u1, u2 command) of (4-14), (4-15) for arrays, the same formulas as pgr.controllers."""
    c, s = np.cos(th), np.sin(th)
    u1 = -(g.lam1 * x * c + g.lam2 * y * s)
    sc = np.maximum(np.abs(x), g.n * np.abs(y))
    origin = sc == 0
    scs = np.where(origin, 1.0, sc)
    xs, ys = x / scs, y / scs
    den = np.where(origin, 1.0, xs * xs + (g.n * ys) ** 2)
    ff = np.where(origin, 0.0, g.n * (xs * s - ys * c) * (-(g.lam1 * xs * c + g.lam2 * ys * s)) / den)
    x0 = x == 0
    thr = np.where(
        x0, np.where(y > 0, math.pi / 2, np.where(y < 0, -math.pi / 2, 0.0)), np.arctan(g.n * y / np.where(x0, 1.0, x))
    )
    num = L * (-g.lam * (th - thr) + ff)
    sign = np.where(u1 < 0, -1.0, 1.0)
    return u1, np.arctan2(num * sign, np.abs(u1))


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
    u1_0, u2c_0 = pgr_origin_car(x0, y0, th0, gains, model.wheelbase)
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
        lambda1=gains.lam1,
        lambda2=gains.lam2,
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
    # march along the circle in the direction of travel: vectorised over the headings of one turn,
    # then the first event is refined by bisection with the scalar law
    sign_u = 1.0 if u1_0 > 0 else -1.0
    n = int(math.ceil(_TWO_PI / step))
    ths = th0 + direction * step * np.arange(1, n + 1)
    px, py = position_on_circle(ths, centre, R, side)
    u1s, u2cs = _car_command_np(px, py, ths, gains, model.wheelbase)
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
        root = any(abs(_wrap(b - r_)) < 0.05 for r_ in roots)
        what = (
            "meets a root of F"
            if root
            else (f"slows below the stop speed ({stop_speed:g} m/s) without a root of F (a near-double root)")
        )
        res.reason = (
            f"driving on the {side} minimum turning circle the robot {what} at "
            f"theta = {_wrap(b):.3f} rad before the steering command comes back inside "
            "the limit"
        )
        return res
    if k_leave < n:

        def saturated(t: float) -> bool:
            mx, my = position_on_circle(t, centre, R, side)
            _, uc = pgr_origin_car(float(mx), float(my), t, gains, model.wheelbase)
            return abs(uc) >= lim and uc * sigma > 0

        b = _bisect(th0 if k_leave == 0 else ths[k_leave - 1], ths[k_leave], saturated)
        px_, py_ = position_on_circle(b, centre, R, side)
        res.prediction = "converges"
        res.leave_theta = float(b)
        res.leave_pose = (float(px_), float(py_), float(b))
        res.reason = (
            f"the robot leaves the {side} minimum turning circle at theta = {_wrap(b):.3f} rad before any root of F"
        )
        return res
    res.prediction = "circles"
    res.reason = "the robot stays on the minimum turning circle for a full turn"
    return res
