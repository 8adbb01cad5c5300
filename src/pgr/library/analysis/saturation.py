"""Steering saturation (Section 6.1): minimum turning circles, F(theta) and the region division.

Symbols (dissertation -> code):

==============  ======================  ========================================================
symbol          name                    meaning
==============  ======================  ========================================================
R               ``min_turning_radius``  L / tan(u2max) (6-1)
(x_l, y_l)      ``turning_circles``     centre of the left minimum turning circle (6-2), (6-3)
(x_r, y_r)      ``turning_circles``     centre of the right one (6-4), (6-5)
F(theta)        ``f_theta``             (6-7): -u1 sec(theta) csc(theta) on the circle
a, b, c, d      ``f_theta_landmarks``   F1(-pi/2), F1(pi/2), F2(0), F2(pi) (Section 6.1.3)
e, f            ``f_theta_landmarks``   min of F on (-pi, -pi/2), max of F on (0, pi/2)
I-IV, 1-4       ``region_of_centre``    region (|x_r| vs R, |y_r| vs R) and quadrant of a centre
==============  ======================  ========================================================

**The speed on a turning circle.** A robot on the right circle of centre (x_r, y_r) at heading theta
is at (x_r - R sin(theta), y_r + R cos(theta)), so (6-6) is::

    u1(theta) = -lambda1 x_r cos - lambda2 y_r sin + (lambda1 - lambda2) R sin cos      (right)
    u1(theta) = -lambda1 x_l cos - lambda2 y_l sin - (lambda1 - lambda2) R sin cos      (left)

and F(theta) = -u1 / (sin cos). Its roots are the singular points on the circle. With t =
tan(theta/2), u1 (1 + t^2)^2 is a quartic in t, so the roots are found exactly (``numpy.roots``)
and polished by Newton steps, never by a sampling that could miss a pair.
"""

from __future__ import annotations

import math

import numpy as np

from pgr.library.geometry.pose import wrap
from pgr.library.laws.pgr_origin import PGROriginGains
from pgr.library.models import Car

__all__ = [
    "min_turning_radius",
    "turning_circles",
    "region_of_centre",
    "position_on_circle",
    "speed_on_circle",
    "f_theta",
    "f_theta_landmarks",
    "circle_singular_points",
]


def min_turning_radius(model: Car) -> float:
    """R = L / tan(u2max) (6-1) of a car with a steering limit (:attr:`pgr.Car.min_turning_radius`)."""
    if not isinstance(model, Car) or model.max_steer is None:
        raise ValueError("the minimum turning radius of Chapter 6 needs a car with a steering limit (max_steer)")
    return model.min_turning_radius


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
    return -gains.lambda1 * xc * c - gains.lambda2 * yc * s + k * (gains.lambda1 - gains.lambda2) * R * s * c


def f_theta(theta, centre, R: float, gains: PGROriginGains, side: str = "right"):
    """F(theta) (6-7) = lambda1 (x_r csc - R) + lambda2 (y_r sec + R) for the right circle.

    Infinite (NaN is never returned) at the poles sin = 0 or cos = 0.
    """
    k = _side_sign(side)
    xc, yc = centre
    theta = np.asarray(theta, dtype=float)
    s, c = np.sin(theta), np.cos(theta)
    with np.errstate(divide="ignore", invalid="ignore"):
        f = gains.lambda1 * (xc / s - k * R) + gains.lambda2 * (yc / c + k * R)
    return np.where(np.isfinite(f), f, np.inf)


def f_theta_landmarks(centre, R: float, gains: PGROriginGains) -> dict:
    """The values a-f of Section 6.1.3 for the right circle (a: F1(-pi/2), b: F1(pi/2), c: F2(0),
    d: F2(+-pi), e: min F on (-pi, -pi/2), f: max F on (0, pi/2))."""
    xr, yr = centre
    a = gains.lambda1 * (-xr - R)
    b = gains.lambda1 * (xr - R)
    c = gains.lambda2 * (yr + R)
    d = gains.lambda2 * (-yr + R)
    th_e = np.linspace(-math.pi + 1e-6, -math.pi / 2 - 1e-6, 2001)
    th_f = np.linspace(1e-6, math.pi / 2 - 1e-6, 2001)
    fe = f_theta(th_e, centre, R, gains)
    ff = f_theta(th_f, centre, R, gains)
    return {"a": a, "b": b, "c": c, "d": d, "e": float(fe.min()), "f": float(ff.max())}


def circle_singular_points(centre, R: float, gains: PGROriginGains, side: str = "right") -> list[float]:
    """Headings in (-pi, pi] where u1 = 0 on the circle (the roots of F), sorted, exact (quartic)."""
    k = _side_sign(side)
    xc, yc = centre
    l1, l2 = gains.lambda1, gains.lambda2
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
        polished.append(wrap(th))
    polished.sort()
    out: list[float] = []
    for th in polished:  # merge double roots found twice
        if not out or abs(wrap(th - out[-1])) > 1e-9:
            out.append(th)
    if len(out) > 1 and abs(wrap(out[0] - out[-1])) <= 1e-9:
        out.pop()
    return out
