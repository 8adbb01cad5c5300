"""Three classical posture controllers beside PGR-O, as pure laws on arrays of robots.

Every law regulates to the goal at the origin with heading 0 (positions and headings in the goal's
frame, as :mod:`pgr.library.hybrid.rules`), works out a speed and a path curvature (or a turn rate), and
returns what pgr's models take: ``(u1, u2)`` with ``u1`` the speed (m/s) and ``u2`` the steering
angle atan(L kappa) saturated by :meth:`pgr.Car.apply_limits` for the car, the turn rate for the
two-wheeled robot (:class:`pgr.Unicycle`). They take floats or NumPy arrays of robots (no branches:
masks), and never give NaN or inf for finite poses.

Symbols (paper -> code):

====================  =====================  ==================================================
symbol                name                   meaning
====================  =====================  ==================================================
**polar law**         :func:`polar_law`      Aicardi, Casalino, Bicchi, Balestrino (1995), in the
                                             linear form of PythonRobotics' ``move_to_pose``
rho                   ``rho``                distance to the goal (m)
alpha                 ``alpha``              bearing of the goal from the heading, wrap(atan2(-y, -x)
                                             - theta); from the reversed heading when backward
beta                  ``beta``               wrap(theta_goal - theta - alpha): the goal heading seen
                                             from the line of sight
Kp_rho, Kp_alpha,     ``k_rho``,             v = Kp_rho rho (at most ``max_speed``),
Kp_beta               ``k_alpha``,           omega = Kp_alpha alpha - Kp_beta beta; locally
                      ``k_beta``             exponentially stable for Kp_rho > 0, Kp_beta > 0,
                                             Kp_alpha > Kp_rho
**graceful law**      :func:`graceful_law`   Park & Kuipers (2011), Nav2's graceful controller
r, phi, delta         ``r``, ``phi``,        egocentric polar coordinates: distance, goal heading and
                      ``delta``              robot heading relative to the line of sight
k1, k2                ``k_phi``, ``k_delta`` kappa = -1/r [k2 (delta - atan(-k1 phi))
                                             + (1 + k1 / (1 + (k1 phi)^2)) sin(delta)]
beta, lambda          ``beta``,              v = vmax / (1 + beta |kappa|^lambda), and at most
                      ``lambda_``            vmax r / ``slowdown_radius`` near the goal
**pure pursuit**      :func:`pursuit_law`    the tracker of plan-then-track (:mod:`.batch`)
L_d                   ``lookahead``          look-ahead distance along the path (m)
kappa                 ``kappa``              2 y_l / (x_l^2 + y_l^2), (x_l, y_l) the look-ahead point
                                             in the robot's frame (either gear)
====================  =====================  ==================================================

**Backward motion.** The polar and the graceful law drive backward when the goal is behind the robot
(|alpha| > pi/2, as PythonRobotics and Nav2's ``allow_backward`` do): the law is then applied to the
robot turned by pi (its tail is its nose) aiming at the goal turned by pi, and the speed is negated;
the turn rate is the same, the curvature omega / u1 changes sign. With ``gear_hysteresis`` (our
addition; 0 gives the published rule) the threshold pi/2 moves by that angle towards the gear in
use, passed in as ``gear`` (the sign of the last nonzero u1): without it a car near the goal
changes gear at almost every sample.

**The car.** The laws are written for a robot that can turn at any rate; the car turns at
omega = u1 tan(u2) / L, so it gets u2 = atan(L omega / u1) (0 at u1 = 0), saturated at u2max: the
polar and graceful laws do not know the steering limit (but the graceful speed profile may see the
curvature the car can apply, ``applied_curvature``), which is what the comparison measures; pure
pursuit follows a path planned for it.

Default gains: tuned on the Chapter 6 car (L = 0.256 m, u2max = pi/6, R = 0.443 m) with a 0.5 m/s
speed limit (PGR-O's speeds there, lambda1 x for |x| <= 5 m) by a grid search on 200 random starts
in [-5, 5] m x [-5, 5] m x [-pi, pi] (seed 1; not the evaluation starts), 150 s, h = 0.05 s, for
the largest share converged (1 cm, 0.05 rad), then the shortest median time; see each dataclass.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pgr.library._backend import ops
from pgr.library.geometry.pose import wrap
from pgr.library.geometry.reeds_shepp import reeds_shepp_words
from pgr.library.models import Car, Unicycle, arc_step
from pgr.library.params import param, validate_fields

__all__ = [
    "PolarGains",
    "GracefulGains",
    "PursuitParams",
    "polar_demand",
    "polar_law",
    "graceful_curvature",
    "graceful_demand",
    "graceful_law",
    "pursuit_demand",
    "pursuit_law",
    "command_for",
    "PathSet",
    "plan_paths",
    "path_pose",
]

_PI = math.pi


def _speed_param(default: float):
    return param("max_speed", "speed limit |u1| <= this", units="m/s", default=default, lo=0.0, hi=1e3)


def _backward_param():
    return param("backward", "drive backward when the goal is behind (|alpha| > pi/2)", kind="bool", default=True)


def _hysteresis_param(default: float):
    return param(
        "gear_hysteresis",
        "the gear changes only when the goal's bearing is this far past pi/2 (0: every sample decides afresh)",
        units="rad",
        default=default,
        lo=0.0,
        lo_inclusive=True,
        hi=math.pi / 2,
        hi_inclusive=False,
    )


def _backward(bearing, gear, backward: bool, hysteresis: float):
    """Drive backward? The goal is behind: |bearing| > pi/2, shifted by the hysteresis towards the gear
    in use (``gear``: the sign of the last nonzero u1, 0 at the start)."""
    return (abs(bearing) > 0.5 * _PI + hysteresis * gear) & backward


@dataclass(frozen=True)
class PolarGains:
    """Gains of the polar-coordinate posture law (:func:`polar_law`).

    PythonRobotics' ``move_to_pose`` uses Kp_rho = 9, Kp_alpha = 15, Kp_beta = 3 for a robot with no
    speed limit. Tuned (module docstring) over Kp_rho in {0.2, 0.5, 1, 2}, Kp_alpha in {1, ..., 8},
    Kp_beta in {0.5, ..., 4.5} and the gear hysteresis in {0, 0.3, 0.6}: Kp_rho = 1, Kp_alpha = 4,
    Kp_beta = 3.6, hysteresis 0.3 rad (95 % converged; the success needs Kp_beta / Kp_alpha near
    0.75-0.9, with the Kp_alpha of PythonRobotics' ratio, 0.2, 3 % converge; Kp_rho = 0.5 is as good
    but 30 % slower; the hysteresis adds 0.5 % and ends the chattering between the gears).
    """

    k_rho: float = param("k_rho", "Kp_rho: u1 = Kp_rho rho", units="1/s", default=1.0, lo=0.0, hi=1e3)
    k_alpha: float = param(
        "k_alpha", "Kp_alpha: turn rate per rad of bearing alpha", units="1/s", default=4.0, lo=0.0, hi=1e3
    )
    k_beta: float = param(
        "k_beta",
        "Kp_beta: turn rate per rad of beta (enters as -Kp_beta beta)",
        units="1/s",
        default=3.6,
        lo=0.0,
        lo_inclusive=True,
        hi=1e3,
    )
    max_speed: float = _speed_param(0.5)
    backward: bool = _backward_param()
    gear_hysteresis: float = _hysteresis_param(0.3)

    def __post_init__(self) -> None:
        validate_fields(self)


@dataclass(frozen=True)
class GracefulGains:
    """Gains of the Park-Kuipers graceful law (:func:`graceful_law`).

    Nav2's defaults are k_phi = 2, k_delta = 1, beta = 0.4, lambda = 2, v in [0.1, 0.5] m/s,
    slowdown radius 1.5 m, with the goal reached within 0.25 m and the heading corrected by turning
    on the spot (which a car cannot do). Tuned (module docstring) with beta = 0.4, lambda = 2 over
    k_phi in {1, 1.5, 2, 3}, k_delta in {1, 2, 3, 5, 8, 12}, the slowdown radius in {0.5, 1, 1.5} m,
    the minimum speed in {0, 0.005, 0.02} m/s and ``applied_curvature``: k_phi = 2, k_delta = 8,
    0.5 m, 0, true (93 % converged; k_delta = 1: 64 %; the slowdown radius and the minimum speed
    change the time only; with the law's curvature in the speed profile the same starts fail, by a
    stall instead of a time-out).
    """

    k_phi: float = param("k_phi", "k1: weight of the goal heading phi", default=2.0, lo=0.0, hi=1e3)
    k_delta: float = param("k_delta", "k2: gain of the heading error delta", default=8.0, lo=0.0, hi=1e3)
    beta: float = param(
        "beta",
        "slow-down with curvature: v = vmax / (1 + beta |kappa|^lambda)",
        default=0.4,
        lo=0.0,
        lo_inclusive=True,
        hi=1e3,
    )
    lambda_: float = param("lambda", "exponent of |kappa| in the speed profile", default=2.0, lo=0.0, hi=10.0)
    max_speed: float = _speed_param(0.5)
    min_speed: float = param(
        "min_speed",
        "speed floor away from the goal (Nav2's v_linear_min)",
        units="m/s",
        default=0.0,
        lo=0.0,
        lo_inclusive=True,
        hi=1e3,
    )
    slowdown_radius: float = param(
        "slowdown_radius", "v <= vmax r / this near the goal", units="m", default=0.5, lo=0.0, hi=1e3
    )
    backward: bool = _backward_param()
    gear_hysteresis: float = _hysteresis_param(0.3)
    applied_curvature: bool = param(
        "applied_curvature",
        "the speed profile sees the curvature the car can apply (<= tan(u2max)/L); false: the law's (Nav2)",
        kind="bool",
        default=True,
    )

    def __post_init__(self) -> None:
        validate_fields(self)


@dataclass(frozen=True)
class PursuitParams:
    """Parameters of plan-then-track: the Reeds-Shepp path followed by pure pursuit.

    The path is planned with the radius ``plan_radius`` (absent: the car's minimum turning radius
    times ``radius_factor``; a robot without one, the two-wheeled robot or a car without a steering
    limit, plans with 0.2 m). A piece ends
    (the gear changes at a cusp) when the robot reaches the piece's end along its end tangent, within
    ``cusp_tolerance``; the final alignment rule: a robot that passes the goal outside the
    tolerances plans a new path from where it is, at most ``max_replans`` times, then it stops.

    Tuned (module docstring) over the look-ahead in {0.04, 0.06, 0.1} m (0.25 m: 6 % reach the
    tolerances at the first pass, the rest by new plans), ``lookahead_time`` in {0, 0.4} s and
    ``radius_factor`` in {1, 1.1, 1.3}: 0.06 m, 0.4 s, 1.1 (every start converges at the first pass;
    1.0 leaves no steering margin on the arcs, 1.3 drives 2 % further). The look-ahead is short
    because the simulated car has no actuator lag and no noise: a real one needs a longer one.
    """

    lookahead: float = param(
        "lookahead", "look-ahead distance along the path (at least)", units="m", default=0.06, lo=0.0, hi=1e3
    )
    lookahead_time: float = param(
        "lookahead_time",
        "and at least |u1| times this: the look-ahead grows with the speed",
        units="s",
        default=0.4,
        lo=0.0,
        lo_inclusive=True,
        hi=1e3,
    )
    max_speed: float = _speed_param(0.5)
    min_speed: float = param("min_speed", "speed at the end of a piece", units="m/s", default=0.02, lo=0.0, hi=1e3)
    slowdown_distance: float = param(
        "slowdown_distance",
        "v ramps from min_speed to max_speed over this distance before a piece end",
        units="m",
        default=0.5,
        lo=0.0,
        hi=1e3,
    )
    cusp_tolerance: float = param(
        "cusp_tolerance",
        "a piece ends this far before its end point along its end tangent",
        units="m",
        default=0.002,
        lo=0.0,
        lo_inclusive=True,
        hi=1.0,
    )
    radius_factor: float = param(
        "radius_factor",
        "plan with the car's minimum turning radius times this",
        default=1.1,
        lo=1.0,
        lo_inclusive=True,
        hi=100.0,
    )
    plan_radius: float | None = param(
        "plan_radius",
        "the planning radius; absent = the car's R x radius_factor, or 0.2 m without a minimum turning radius",
        units="m",
        default=None,
        lo=0.0,
        hi=1e3,
        optional=True,
    )
    max_replans: int = param(
        "max_replans",
        "new plans after passing the goal outside the tolerances",
        kind="integer",
        default=10,
        lo=0,
        lo_inclusive=True,
        hi=10_000,
    )

    def __post_init__(self) -> None:
        validate_fields(self)

    def radius_for(self, model: Unicycle | Car) -> float:
        """The planning radius for ``model`` (see the class docstring)."""
        if self.plan_radius is not None:
            return self.plan_radius
        r = model.min_turning_radius
        return r * self.radius_factor if r > 0.0 else 0.2


# -- the models ----------------------------------------------------------------------------------


def command_for(model: Unicycle | Car, u1, kappa=None, omega=None):
    """``(u1, u2)`` for ``model`` from a speed and a curvature (``kappa``) or a turn rate (``omega``).

    Car: u2 = atan(L kappa), kappa = omega / u1 (0 at u1 = 0), saturated at u2max; unicycle: u2 =
    omega = kappa u1."""
    xp = ops(u1)
    if isinstance(model, Car):
        if kappa is None:
            moving = u1 != 0.0
            kappa = omega * moving / (u1 + (moving ^ True))
        return u1, model.apply_limits(xp.arctan(model.wheelbase * kappa))
    if omega is None:
        omega = kappa * u1
    return u1, omega


# -- the polar law -------------------------------------------------------------------------------


def polar_demand(x, y, theta, gains: PolarGains, gear=0.0):
    """(v, omega) of the polar law (module docstring) for a robot that can turn at any rate; ``gear``: the
    sign of the last nonzero u1 (0: none yet), for the gear hysteresis."""
    xp = ops(x)
    rho = xp.sqrt(x * x + y * y)
    alpha = wrap(xp.arctan2(-y, -x) - theta)
    back = _backward(alpha, gear, gains.backward, gains.gear_hysteresis)
    # backward: the robot turned by pi aims at the goal turned by pi
    alpha = xp.where(back, wrap(alpha - _PI), alpha)
    beta = wrap(-theta - alpha)  # wrap(theta_goal - theta - alpha); (theta_goal + pi) - (theta + pi) when backward
    v = xp.minimum(gains.k_rho * rho, gains.max_speed)
    v = xp.where(back, -v, v)
    return v, gains.k_alpha * alpha - gains.k_beta * beta


def polar_law(model: Unicycle | Car, x, y, theta, gains: PolarGains, gear=0.0):
    """``(u1, u2)`` of the polar-coordinate posture law for ``model`` (``gear``: see :func:`polar_demand`)."""
    v, w = polar_demand(x, y, theta, gains, gear)
    return command_for(model, v, omega=w)


# -- the graceful law ----------------------------------------------------------------------------


def graceful_curvature(r, phi, delta, k_phi: float, k_delta: float):
    """Park-Kuipers' curvature kappa = -1/r [k2 (delta - atan(-k1 phi)) + (1 + k1/(1 + (k1 phi)^2)) sin(delta)];
    0 at r = 0."""
    xp = ops(r)
    inner = k_delta * (delta - xp.arctan(-k_phi * phi)) + (1.0 + k_phi / (1.0 + (k_phi * phi) ** 2)) * xp.sin(delta)
    at = r == 0.0
    return -inner * (at ^ True) / (r + at)


def graceful_demand(x, y, theta, gains: GracefulGains, gear=0.0, max_curvature: float = math.inf):
    """(v, kappa) of the graceful law (module docstring); kappa = omega / v in the robot's own sense;
    ``gear`` as in :func:`polar_demand`; the speed profile sees |kappa| capped at ``max_curvature``."""
    xp = ops(x)
    r = xp.sqrt(x * x + y * y)
    los = xp.arctan2(-y, -x)  # the line of sight from the robot to the goal
    delta = wrap(theta - los)
    back = _backward(delta, gear, gains.backward, gains.gear_hysteresis)
    # backward: the robot and the goal both turned by pi (the line of sight stays)
    delta = xp.where(back, wrap(delta + _PI), delta)
    phi = xp.where(back, wrap(_PI - los), wrap(-los))
    kappa = graceful_curvature(r, phi, delta, gains.k_phi, gains.k_delta)
    v = gains.max_speed / (1.0 + gains.beta * xp.minimum(abs(kappa), max_curvature) ** gains.lambda_)
    v = xp.minimum(xp.maximum(v, gains.min_speed), gains.max_speed * r / gains.slowdown_radius)
    v = xp.minimum(v, gains.max_speed)
    # the turned robot's curvature is -kappa for the robot itself
    return xp.where(back, -v, v), xp.where(back, -kappa, kappa)


def graceful_law(model: Unicycle | Car, x, y, theta, gains: GracefulGains, gear=0.0):
    """``(u1, u2)`` of the Park-Kuipers graceful law for ``model`` (``gear``: see :func:`polar_demand`)."""
    cap = math.inf
    if gains.applied_curvature and isinstance(model, Car):
        cap = math.tan(model.steer_limit) / model.wheelbase
    v, kappa = graceful_demand(x, y, theta, gains, gear, cap)
    return command_for(model, v, kappa=kappa)


# -- plan-then-track: the paths as padded arrays, and pure pursuit ---------------------------------


@dataclass
class PathSet:
    """Reeds-Shepp paths of a set of robots as padded arrays (row i: robot i; 5 pieces, zeros unused).

    ``letters`` (n, 5) int8, ``lengths`` (n, 5) signed (m), ``node`` (n, 6, 3): the pose at the start of
    each piece (row 5: the end), ``cum`` (n, 6): the distance to each node, ``piece_end`` (n, 5): the
    distance at the end of each run of one gear ("gear piece", padded with the total), ``piece_gear``
    (n, 5), ``n_pieces`` (n,), ``radius``.
    """

    letters: np.ndarray
    lengths: np.ndarray
    node: np.ndarray
    cum: np.ndarray
    piece_end: np.ndarray
    piece_gear: np.ndarray
    n_pieces: np.ndarray
    radius: float

    ROWS = ("letters", "lengths", "node", "cum", "piece_end", "piece_gear", "n_pieces")

    def take(self, sel) -> PathSet:
        return PathSet(*(getattr(self, k)[sel] for k in self.ROWS), self.radius)

    def put(self, sel, other: PathSet) -> None:
        for k in self.ROWS:
            getattr(self, k)[sel] = getattr(other, k)


def plan_paths(starts, radius: float) -> PathSet:
    """The shortest Reeds-Shepp paths (radius ``radius``) from ``starts`` (n, 3) to the goal."""
    starts = np.asarray(starts, dtype=float).reshape(-1, 3)
    letters, lengths = reeds_shepp_words(starts, radius)
    n, m = lengths.shape
    node = np.zeros((n, m + 1, 3))
    node[:, 0] = starts
    for j in range(m):
        x, y, th = node[:, j, 0], node[:, j, 1], node[:, j, 2]
        ln = lengths[:, j]
        node[:, j + 1] = np.column_stack(arc_step(x, y, th, ln, letters[:, j] * ln / radius, 1.0))
    cum = np.concatenate([np.zeros((n, 1)), np.cumsum(np.abs(lengths), axis=1)], axis=1)
    gear = np.sign(lengths)
    # the gear pieces: a new piece where a nonzero piece has the other gear than the last nonzero one
    piece_end = np.repeat(cum[:, -1:], m, axis=1)
    piece_gear = np.zeros((n, m))
    n_pieces = np.zeros(n, dtype=np.int64)
    last = np.zeros(n)
    for j in range(m):
        g = gear[:, j]
        new = (g != 0.0) & (g != last)
        k = np.maximum(n_pieces - 1 + new, 0)
        n_pieces = n_pieces + new
        rows = np.flatnonzero(g != 0.0)
        piece_gear[rows, k[rows]] = g[rows]
        piece_end[rows, k[rows]] = cum[rows, j + 1]
        last = np.where(g != 0.0, g, last)
    piece_gear[:, 0] = np.where(piece_gear[:, 0] == 0.0, 1.0, piece_gear[:, 0])
    n_pieces = np.maximum(n_pieces, 1)
    return PathSet(letters, lengths, node, cum, piece_end, piece_gear, n_pieces, float(radius))


def path_pose(paths: PathSet, s):
    """(x, y, theta, gear) on each robot's path at the distance ``s`` (n,), clipped to the path."""
    n, m = paths.lengths.shape
    s = np.clip(s, 0.0, paths.cum[:, -1])
    j = np.minimum((s[:, None] > paths.cum[:, 1:]).sum(axis=1), m - 1)
    rows = np.arange(n)
    ln = paths.lengths[rows, j]
    g = np.sign(ln) + (ln == 0.0)
    sig = g * (s - paths.cum[rows, j])
    p = paths.node[rows, j]
    x, y, th = arc_step(p[:, 0], p[:, 1], p[:, 2], sig, paths.letters[rows, j] * sig / paths.radius, 1.0)
    return x, y, th, g


def pursuit_demand(x, y, theta, paths: PathSet, piece, s, params: PursuitParams):
    """One sample of pure pursuit along each robot's path (arrays of n robots).

    ``piece``: the current gear piece, ``s``: the distance along the path reached so far. Returns
    ``(v, kappa, piece, s, passed_goal)``: the command, the updated piece and progress, and
    whether the robot has passed the end of its last piece (the final alignment rule's trigger)."""
    n = len(x)
    rows = np.arange(n)
    end = paths.piece_end[rows, piece]
    start = np.where(piece > 0, paths.piece_end[rows, np.maximum(piece - 1, 0)], 0.0)
    gear = paths.piece_gear[rows, piece]
    # the progress: two Newton steps of the projection onto the path, within the piece, never back
    s_new = s
    for _ in range(2):
        px, py, pth, _g = path_pose(paths, s_new)
        along = gear * ((x - px) * np.cos(pth) + (y - py) * np.sin(pth))
        s_new = np.clip(s_new + along, start, end)
    s_new = np.maximum(s_new, s)
    # the end of the piece, and whether the robot has reached it along its end tangent
    ex, ey, eth, _g = path_pose(paths, end)
    ahead = gear * ((x - ex) * np.cos(eth) + (y - ey) * np.sin(eth))  # > 0: past the end
    reached = ahead >= -params.cusp_tolerance
    last = piece >= paths.n_pieces - 1
    nxt = reached & ~last
    piece = piece + nxt
    s_new = np.where(nxt, end, s_new)
    passed = reached & last
    # the new piece's values where the piece changed
    end = paths.piece_end[rows, piece]
    gear = paths.piece_gear[rows, piece]
    ex, ey, eth, _g = np.where(nxt, path_pose(paths, end), (ex, ey, eth, _g))
    # the speed: max_speed, ramped down to min_speed at the piece's end
    remaining = np.maximum(end - s_new, 0.0)
    v = np.clip(params.max_speed * remaining / params.slowdown_distance, params.min_speed, params.max_speed)
    # the look-ahead point: on the piece, or beyond its end on the end tangent
    target = s_new + np.maximum(params.lookahead, params.lookahead_time * v)
    over = np.maximum(target - end, 0.0)
    lx, ly, _lth, _g = path_pose(paths, np.minimum(target, end))
    lx = lx + gear * over * np.cos(eth)
    ly = ly + gear * over * np.sin(eth)
    dx, dy = lx - x, ly - y
    c, sn = np.cos(theta), np.sin(theta)
    fx, fy = c * dx + sn * dy, -sn * dx + c * dy
    d2 = fx * fx + fy * fy
    kappa = 2.0 * fy / np.maximum(d2, 1e-12)
    return gear * v, kappa, piece, s_new, passed


def pursuit_law(model: Unicycle | Car, x, y, theta, paths: PathSet, piece, s, params: PursuitParams):
    """``(u1, u2, piece, s, passed_goal)`` of pure pursuit for ``model`` (see :func:`pursuit_demand`)."""
    v, kappa, piece, s, passed = pursuit_demand(x, y, theta, paths, piece, s, params)
    u1, u2 = command_for(model, v, kappa=kappa)
    return u1, u2, piece, s, passed
