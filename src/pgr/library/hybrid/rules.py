"""The hybrid rules of a PGR-O run, written once for one robot and for arrays of robots.

Every engine calls these functions: the :class:`pgr.Regulator` (and through it the single-run
simulator, the closed loop and the mission) on floats, the NumPy batch engine on arrays
(:mod:`pgr.library._backend`). The C kernel of :mod:`pgr.library.simulation` is the one hand copy, pinned to the NumPy
engine by tests. Positions and headings are in the goal's frame (the goal at the origin).

At each control sample, with the command (u1, u2) of the law, the applied turn rate theta' and the
singular index rho (:func:`pgr.library.laws.pgr_origin.singular_index`), the run's status is, in this order
(:func:`evaluate`):

1. ``converged``: |(x, y)| <= ``position_tolerance`` and |wrap(theta)| <= ``heading_tolerance``,
   or the robot stalls (|u1| < ``stop_speed``) within ``capture_radius`` of the goal (0: off; near
   the goal u1 ~ lambda1 x vanishes before a residual heading error does, and a car cannot turn on
   the spot);
2. ``stopped``: a singular stop: |(x, y)| > ``position_tolerance``,
   |u1| < ``stop_speed``, |theta'| < ``stop_turn_rate`` and rho < ``stop_ratio`` (rho is 0 on S1, S2
   and about 1 on the final approach, where u1 ~ lambda1 r is small only because r is). For the car
   this is the stall on a singular surface (5-1) under steering saturation. With the complete
   strategy a stall inside the position tolerance (heading outside its tolerance) is a stop too, and
   so is chattering across the y-axis (:func:`chattering`). A
   switching strategy may then restart the robot (:mod:`pgr.library.hybrid.switching`; the complete
   strategy's manoeuvre, :mod:`pgr.library.hybrid.manoeuvre`), and the rules are evaluated again;
3. ``timeout``: the time allowed has passed (:func:`timed_out`, with a relative tolerance for the
   rounding of sample times k h);
4. else ``driving``.

Between samples: a ``reversal`` when u1 changes sign (:func:`reversal`), a ``y_axis_crossing`` when x
changes sign away from the goal, where theta_r = atan(n y / x) jumps by pi (:func:`y_axis_crossing`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pgr.library._backend import ops
from pgr.library.geometry.pose import TWO_PI, wrap
from pgr.library.hybrid.events import StatusCode
from pgr.library.params import param, validate_fields

__all__ = [
    "Termination",
    "evaluate",
    "timed_out",
    "start_heading",
    "heading_turns",
    "STOP_KEYS",
    "reversal",
    "y_axis_crossing",
    "sign_before_stop",
    "chattering",
    "steps_until_timeout",
    "TIME_RTOL",
]

#: the [switching] keys that are tolerances of the stop rule
STOP_KEYS = ("stop_speed", "stop_turn_rate", "stop_ratio")

_CONVERGED, _STOPPED, _TIMEOUT = int(StatusCode.CONVERGED), int(StatusCode.STOPPED), int(StatusCode.TIMEOUT)

#: relative tolerance of :func:`timed_out`: a time within this fraction of the limit has reached it
#: (sample times k h carry rounding error)
TIME_RTOL = 1e-12


@dataclass(frozen=True)
class Termination:
    """Tolerances of the rules (SI units)."""

    position_tolerance: float = param(
        "position_tolerance", "converged when |(x, y)| <= this", units="m", default=0.01, lo=0.0, hi=1e6
    )
    heading_tolerance: float = param(
        "heading_tolerance", "and |wrap(theta)| <= this", units="rad", default=0.05, lo=0.0, hi=math.pi
    )
    stop_speed: float = param(
        "stop_speed", "a stop is |u1| below this away from the goal", units="m/s", default=1e-3, lo=0.0, hi=1e3
    )
    stop_turn_rate: float = param(
        "stop_turn_rate", "and |theta'| below this", units="rad/s", default=1e-2, lo=0.0, hi=1e3
    )
    stop_ratio: float = param(
        "stop_ratio",
        "and the singular index |u1|/|(lambda1 x, lambda2 y)| below this (tells a stall on S1/S2 from a slow "
        "final approach)",
        default=0.2,
        lo=0.0,
        hi=1.0,
    )
    capture_radius: float = param(
        "capture_radius",
        "a stall (|u1| < stop_speed) this close to the goal counts as arrival; 0: off",
        units="m",
        default=0.0,
        lo=0.0,
        lo_inclusive=True,
        hi=1e6,
    )

    def __post_init__(self) -> None:
        validate_fields(self)


def evaluate(
    x, y, theta, u1, turn_rate, rho, elapsed, limit: float, tol: Termination, stall_at_goal: bool = False, chatter=False
):
    """(status code, at the goal): the rules at one sample, in their order (the module docstring).

    ``at the goal`` (within the tolerances) tells a convergence from a capture. ``stall_at_goal``
    (the complete strategy) makes a stall inside the position tolerance with the heading outside
    its tolerance a stop too (u1 = 0 there for any gains: the robot would wait for the time-out), and
    so is ``chatter`` (:func:`chattering`: PGR-O slides back and forth across the y-axis)."""
    r2 = x * x + y * y
    p2 = tol.position_tolerance * tol.position_tolerance
    slow = abs(u1) < tol.stop_speed
    # 1. converged: within the tolerances, or stalled within the capture radius
    at_goal = (r2 <= p2) & (abs(wrap(theta)) <= tol.heading_tolerance)
    cap = tol.capture_radius
    conv = at_goal | ((r2 <= cap * cap) & slow & (cap > 0.0))
    # 2. a singular stop: stuck away from the goal on a singular surface (5-1)
    singular = (r2 > p2) & (rho < tol.stop_ratio)
    stop = (slow & (abs(turn_rate) < tol.stop_turn_rate) & (singular | (stall_at_goal & (r2 <= p2)))) | chatter
    # 3. the time allowed has passed
    tout = timed_out(elapsed, limit)
    # the order: converged before a stop before the time-out (status codes 0-3)
    not_conv = conv ^ True
    return _CONVERGED * conv + _STOPPED * (stop & not_conv) + _TIMEOUT * (tout & not_conv & (stop ^ True)), at_goal


def timed_out(elapsed, limit: float):
    """The time allowed (``limit`` s, ``inf`` for none) has passed: rule 3 of :func:`evaluate`."""
    return elapsed >= limit * (1.0 - TIME_RTOL)


def start_heading(theta_rel):
    """The heading relative to the goal at the first sample after a reset, taken within [-pi, pi]: as
    given where it lies there (the dissertation's starts run as printed, pi and -pi included), else
    moved there by a multiple of 2 pi. The laws then use the continuous heading from it (2-5)."""
    xp = ops(theta_rel)
    return xp.where(abs(theta_rel) <= math.pi, theta_rel, wrap(theta_rel))


def heading_turns(theta_rel):
    """The whole turns k that :func:`start_heading` takes off: theta_rel - 2 pi k is the heading the
    laws follow from a start, and again after a manoeuvre of the complete strategy."""
    xp = ops(theta_rel)
    return xp.round((theta_rel - start_heading(theta_rel)) / TWO_PI)


def reversal(prev_sign, u1):
    """(u1 changed sign, the sign to remember): the last nonzero sign of u1 is what counts."""
    sg = 1.0 * (u1 > 0.0) - 1.0 * (u1 < 0.0)
    rev = (prev_sign != 0.0) & (sg != 0.0) & (sg != prev_sign)
    return rev, sg + prev_sign * (sg == 0.0)


def y_axis_crossing(x_before, x, y, tol: Termination):
    """x changed sign between two samples, away from the goal."""
    return (((x_before < 0.0) & (x > 0.0)) | ((x_before > 0.0) & (x < 0.0))) & (
        x * x + y * y > tol.position_tolerance * tol.position_tolerance
    )


def chattering(crossings_since, max_crossings: int):
    """The complete strategy's chatter rule: ``max_crossings`` y-axis crossings since the start or the
    last manoeuvre (theta_r = atan(n y / x) jumps by pi at x = 0, and (0, y, 0) is a Filippov
    equilibrium of the two-wheeled robot: it slides along the axis instead of converging)."""
    return crossings_since >= max_crossings


def sign_before_stop(prev_sign, u1):
    """The sign of u1 before a stop: the last nonzero sign, else the sign at the stop (0 counts as +)."""
    return prev_sign + (prev_sign == 0.0) * (1.0 - 2.0 * (u1 < 0.0))


def steps_until_timeout(limit: float, h: float) -> int:
    """The first sample index k at which :func:`timed_out` holds for the time k h."""
    if math.isinf(limit):
        return 2**62
    k = max(0, int(math.ceil(limit / h)) - 2)
    while not timed_out(k * h, limit):
        k += 1
    return k
