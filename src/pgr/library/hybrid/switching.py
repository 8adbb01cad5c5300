"""Feedback gain switching at singular stops (Section 5.2) and its extension (Section 6.7).

Symbols: u1' (``restart_speed``, signed at use) is the small restart speed whose sign is opposite
to u1 before the stop; lambda1', lambda2' the switched gains.

* ``lambda2`` (the dissertation's default), (5-4)::

      lambda2' = (-u1' - lambda1 x cos(theta)) / (y sin(theta))

* ``lambda1``, the same with the roles swapped::

      lambda1' = (-u1' - lambda2 y sin(theta)) / (x cos(theta))

  Both make u1 = u1' at the stop pose (5-3); the singular surfaces move to S1', S2' (5-5).
* ``extended`` (Section 6.7): switch lambda2 as above; if the analysis of the restart
  (:func:`pgr.library.analysis.analyze_restart`) predicts a second stop (extra roots of F(theta) between the
  restart and the leaving point), raise lambda1 as well: lambda1' = k lambda1 for the first factor k
  of the scan 1.1, 1.25, 1.5, 2, 3, 5, 10, ... (up to ``extended_max_factor``) whose restart, with
  lambda2' recomputed by (5-4) so that the restart speed stays u1', is predicted to converge with a
  margin (u1 stays above three times the stop speed on the circle until the leaving point); then the
  smallest such k on a 5 % geometric grid between that factor and the one before (about 20 restart
  analyses at most instead of a full 5 % scan). If none does, the plain lambda2 switch is used and
  the decision says so. (The dissertation keeps lambda2' when it raises lambda1 to 0.2; recomputing
  it keeps u1 = u1' at the restart, which (5-3) asks for.)

A switch is infeasible when the new gain would not be a finite positive number (for example
y sin(theta) = 0 for lambda2), or when it exceeds ``max_gain_ratio`` (default 100) times the gain it
replaces or the run's first gain: (5-4) divides by y sin(theta), so close to y sin(theta) = 0 it
gives an enormous gain, and the restarted robot would run away at an enormous speed; repeated
switches must not compound (three switches of 13 x each once took lambda2 from 0.1 to 1362 and the
car to 1e204 m). The run then ends at the stop and the decision gives the reason.

The formulas (:func:`lambda2_switch`, :func:`lambda1_switch`, :func:`acceptable`) take floats or
arrays: the Regulator switches one robot, the batch engine every stopped robot of a chunk at once
(:func:`switch_stopped`), with the same lines.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pgr.library._backend import ops
from pgr.library.analysis.restart import analyze_restart
from pgr.library.errors import ParameterError, PgrError
from pgr.library.hybrid.rules import sign_before_stop
from pgr.library.laws.pgr_origin import PGROriginGains
from pgr.library.models import Car, Unicycle
from pgr.library.params import param, validate_fields

__all__ = [
    "SwitchingConfig",
    "SwitchDecision",
    "STRATEGIES",
    "STRATEGY_KEYS",
    "check_strategy_keys",
    "GAIN_MAX",
    "lambda1_switch",
    "lambda2_switch",
    "acceptable",
    "may_switch",
    "check_restart_speed",
    "switch_gains",
    "restart_at_stop",
    "switch_stopped",
]

STRATEGIES = ("none", "lambda2", "lambda1", "extended", "complete")
#: the [switching] keys that apply only to some strategies (a scenario that sets one for another
#: strategy is refused)
STRATEGY_KEYS = {
    "restart_speed": ("lambda2", "lambda1", "extended"),
    "max_switches": ("lambda2", "lambda1", "extended"),
    "max_gain_ratio": ("lambda2", "lambda1", "extended"),
    "extended_max_factor": ("extended",),
    "staging_distance": ("complete",),
    "manoeuvre_speed": ("complete",),
    "max_manoeuvres": ("complete",),
    "max_crossings": ("complete",),
}

#: the largest gain a switch may produce: the upper bound of lambda1 and lambda2 in the declarations
GAIN_MAX = 1e6


@dataclass(frozen=True)
class SwitchingConfig:
    """What the controller does at a singular stop."""

    strategy: str = param(
        "strategy",
        "what to do at a singular stop: nothing, switch lambda2 (5-4), switch lambda1, the extended switching "
        "of Section 6.7, or complete: a Reeds-Shepp manoeuvre into PGR-O's funnel (pgr.library.hybrid.manoeuvre)",
        kind="string",
        default="none",
        choices=STRATEGIES,
    )
    restart_speed: float = param(
        "restart_speed",
        "|u1'|, the restart speed after a switch; its sign is opposite to u1 before the stop",
        units="m/s",
        default=0.02,
        lo=0.0,
        hi=1e3,
        note="restart_speed > stop_speed",
    )
    max_switches: int = param(
        "max_switches",
        "the most switches in one run; the next stop ends the run",
        kind="integer",
        default=5,
        lo=0,
        lo_inclusive=True,
        hi=10_000,
    )
    extended_max_factor: float = param(
        "extended_max_factor", "extended: largest lambda1'/lambda1 tried", default=10.0, lo=1.0, hi=1000.0
    )
    max_gain_ratio: float = param(
        "max_gain_ratio",
        "a switch is refused when (5-4) gives a gain above this many times the gain it replaces or the run's "
        "first gain (near y sin(theta) = 0 it would be enormous; repeated switches must not compound)",
        default=100.0,
        lo=1.0,
        hi=1e6,
    )

    staging_distance: float = param(
        "staging_distance",
        "complete: d, the staging poses (-d, 0, 0) and (d, 0, 0) in the goal's frame, where PGR-O takes over",
        units="m",
        default=1.0,
        lo=0.0,
        hi=1e3,
    )
    manoeuvre_speed: float = param(
        "manoeuvre_speed", "complete: the speed of the manoeuvre", units="m/s", default=0.2, lo=0.0, hi=1e3
    )
    max_crossings: int = param(
        "max_crossings",
        "complete: this many y-axis crossings since the start or the last manoeuvre make a stall (PGR-O chatters "
        "across the y-axis, where theta_r jumps by pi)",
        kind="integer",
        default=4,
        lo=1,
        lo_inclusive=True,
        hi=10_000,
    )
    max_manoeuvres: int = param(
        "max_manoeuvres",
        "complete: the most manoeuvres in one run; the next stop ends the run",
        kind="integer",
        default=5,
        lo=0,
        lo_inclusive=True,
        hi=10_000,
    )

    def __post_init__(self) -> None:
        validate_fields(self)

    @property
    def manoeuvres(self) -> bool:
        """The complete strategy: stalls are met with a manoeuvre, not a gain switch."""
        return self.strategy == "complete"


def check_strategy_keys(strategy: str, keys) -> None:
    """Refuse [switching] keys that only apply to another strategy (``keys``: the keys a file sets)."""
    for k in keys:
        for_ = STRATEGY_KEYS.get(k)
        if for_ is not None and strategy not in for_:
            raise PgrError(
                f"[switching] {k}: only for strategy = {' / '.join(repr(x) for x in for_)}, not for {strategy!r}"
            )


def _extends(config: SwitchingConfig, model: Car | Unicycle) -> bool:
    """Extended switching does more than a lambda2 switch only for a car with a steering limit."""
    return config.strategy == "extended" and isinstance(model, Car) and model.max_steer is not None


def check_restart_speed(config: SwitchingConfig, termination) -> None:
    """A restart must be faster than the stop speed, or the restarted robot stops at once and every
    switch is spent at the same pose."""
    if config.strategy not in ("none", "complete") and config.restart_speed <= termination.stop_speed:
        raise ParameterError(
            "restart_speed", config.restart_speed, f"restart_speed > stop_speed ({termination.stop_speed:g} m/s)"
        )


@dataclass(frozen=True)
class SwitchDecision:
    ok: bool
    gains: PGROriginGains
    restart_speed: float  # signed u1'
    reason: str
    prediction: str = ""  # of the restart analysis, where one was made


# -- the formulas, for one robot or many -------------------------------------------------------------


def lambda2_switch(x, y, theta, lambda1, u1p):
    """lambda2' of (5-4); NaN where y sin(theta) = 0."""
    xp = ops(x)
    den = y * xp.sin(theta)
    bad = den == 0.0
    return xp.where(bad, math.nan, (-u1p - lambda1 * x * xp.cos(theta)) / xp.where(bad, 1.0, den))


def lambda1_switch(x, y, theta, lambda2, u1p):
    """lambda1' of (5-4) with the roles swapped; NaN where x cos(theta) = 0."""
    xp = ops(x)
    den = x * xp.cos(theta)
    bad = den == 0.0
    return xp.where(bad, math.nan, (-u1p - lambda2 * y * xp.sin(theta)) / xp.where(bad, 1.0, den))


def acceptable(new, old, first, ratio: float):
    """A usable gain: finite, positive, at most GAIN_MAX and ``ratio`` x the gain it replaces and the first."""
    xp = ops(new)
    with xp.errstate(invalid="ignore"):
        fin = xp.isfinite(new)
        v = xp.where(fin, new, -1.0)
        return fin & (v > 0.0) & (v <= GAIN_MAX) & (v <= ratio * old) & (v <= ratio * first)


def may_switch(switches, config: SwitchingConfig | None):
    """A restart may be tried: a strategy is set and fewer than ``max_switches`` have been made."""
    if config is None or config.strategy in ("none", "complete"):
        return switches < 0  # False, of the shape of ``switches``
    return switches < config.max_switches


# -- one robot ---------------------------------------------------------------------------------------


def switch_gains(
    pose,
    gains: PGROriginGains,
    u1_sign_before: float,
    config: SwitchingConfig,
    model: Car | Unicycle,
    stop_speed: float = 1e-3,
    initial: PGROriginGains | None = None,
) -> SwitchDecision:
    """The gains to restart with from a singular stop at ``pose`` (see the module docstring).

    ``initial`` are the run's first gains (default: ``gains``): a new gain is refused above
    ``max_gain_ratio`` times the gain it replaces *and* times the first one.
    """
    x, y, th = pose
    run_first = initial or gains
    sign = 1.0 if u1_sign_before > 0 else -1.0
    u1p = -sign * config.restart_speed
    strategy = config.strategy
    ratio = config.max_gain_ratio
    if strategy == "none":
        return SwitchDecision(False, gains, u1p, "no switching strategy")
    if strategy == "lambda1":
        l1 = lambda1_switch(x, y, th, gains.lambda2, u1p)
        if not acceptable(l1, gains.lambda1, run_first.lambda1, ratio):
            return SwitchDecision(
                False, gains, u1p, f"(5-4) for lambda1 gives {l1:.4g}, not a positive gain at most {ratio:g} x lambda1"
            )
        return SwitchDecision(True, gains.with_gains(lambda1=l1), u1p, "lambda1 switched by (5-4)")
    l2 = lambda2_switch(x, y, th, gains.lambda1, u1p)
    if not acceptable(l2, gains.lambda2, run_first.lambda2, ratio):
        return SwitchDecision(
            False, gains, u1p, f"(5-4) gives lambda2' = {l2:.4g}, not a positive gain at most {ratio:g} x lambda2"
        )
    new = gains.with_gains(lambda2=l2)
    if not _extends(config, model):
        why = "lambda2 switched by (5-4)"
        if strategy == "extended":
            why += " (no steering limit: nothing to extend)"
        return SwitchDecision(True, new, u1p, why)
    return _extended(pose, gains, new, u1p, config, model, stop_speed, run_first)


def _extended(pose, gains, new, u1p, config, model, stop_speed, run_first) -> SwitchDecision:
    """Section 6.7: raise lambda1 as well when the lambda2 switch alone predicts a second stop."""
    x, y, th = pose
    first = analyze_restart(pose, new, model, u1p, stop_speed=stop_speed)
    if first.prediction != "second_stop":
        return SwitchDecision(True, new, u1p, f"lambda2 switched by (5-4); {first.reason}", first.prediction)

    def converges(k: float):
        l1 = gains.lambda1 * k
        l2 = lambda2_switch(x, y, th, l1, u1p)
        if not acceptable(l2, gains.lambda2, run_first.lambda2, config.max_gain_ratio):
            return None
        cand = gains.with_gains(lambda1=l1, lambda2=l2)
        a = analyze_restart(pose, cand, model, u1p, stop_speed=3.0 * stop_speed)
        return (cand, a) if a.prediction == "converges" else None

    # coarse-to-fine: scan a few factors, then the 5 % grid inside the first bracket that succeeds
    coarse = [f for f in (1.1, 1.25, 1.5, 2.0, 3.0, 5.0, 10.0, 30.0, 100.0) if f < config.extended_max_factor]
    coarse.append(config.extended_max_factor)
    lo = 1.0
    for hi in coarse:
        hit = converges(hi)
        if hit is None:
            lo = hi
            continue
        k = lo * 1.05
        while k < hi - 1e-12:
            fine = converges(k)
            if fine is not None:
                hit = fine
                break
            k *= 1.05
        cand, a = hit
        return SwitchDecision(
            True,
            cand,
            u1p,
            f"extended: lambda2 alone predicts a second stop ({first.reason}); lambda1' = {cand.lambda1:.4g} "
            f"with lambda2' = {cand.lambda2:.4g} removes it ({a.reason})",
            a.prediction,
        )
    return SwitchDecision(
        True,
        new,
        u1p,
        f"extended: no lambda1' up to {config.extended_max_factor:g} x lambda1 removes the second stop; "
        "lambda2 switched alone",
        first.prediction,
    )


def restart_at_stop(
    pose,
    gains: PGROriginGains,
    u1: float,
    prev_u1_sign: float,
    config: SwitchingConfig | None,
    switches: int,
    model: Car | Unicycle,
    stop_speed: float = 1e-3,
    initial: PGROriginGains | None = None,
) -> SwitchDecision | None:
    """What the controller does at a singular stop: ``None`` when no switch may be tried (no strategy,
    or ``max_switches`` reached), else :func:`switch_gains` with the sign of u1 before the stop."""
    if not may_switch(switches, config):
        return None
    return switch_gains(pose, gains, sign_before_stop(prev_u1_sign, u1), config, model, stop_speed, initial)


# -- many robots (the batch engine) ------------------------------------------------------------------


def switch_stopped(st, rows, switches, first: PGROriginGains, config, model, stop_speed):
    """Switch the gains of the stopped robots ``st`` (indices) in place; returns a mask over ``st`` of
    the robots that restart. ``rows`` holds the robots' hybrid state by the names of
    :data:`pgr.library.hybrid.state.ROWS` (``x``, ``y``, ``theta``, ``lambda1``, ``lambda2``, ``u1_at_stop``,
    ``sign``: arrays); ``switches[k]`` is robot ``st[k]``'s count and is incremented here.

    ``lambda2`` and ``lambda1`` are evaluated on the arrays with the formulas above; ``extended``
    runs :func:`switch_gains` robot by robot (its restart analysis is scalar and runs only at stops).
    """
    x, y, th, lambda1, lambda2 = rows.x, rows.y, rows.theta, rows.lambda1, rows.lambda2
    restart = np.zeros(len(st), dtype=bool)
    ok = np.asarray(may_switch(switches, config), dtype=bool)
    if not ok.any():
        return restart
    pos = np.flatnonzero(ok)
    idx = st[ok]
    before = sign_before_stop(rows.sign[idx], rows.u1_at_stop[idx])
    u1p = -before * config.restart_speed
    xs, ys, ts = x[idx], y[idx], th[idx]
    if not _extends(config, model):
        if config.strategy == "lambda1":
            new = lambda1_switch(xs, ys, ts, lambda2[idx], u1p)
            target, first_gain = lambda1, first.lambda1
        else:
            new = lambda2_switch(xs, ys, ts, lambda1[idx], u1p)
            target, first_gain = lambda2, first.lambda2
        good = acceptable(new, target[idx], first_gain, config.max_gain_ratio)
        target[idx[good]] = new[good]
        restart[pos[good]] = True
    else:
        for k, i in enumerate(idx):
            g = PGROriginGains(first.n, first.lambda_, float(lambda1[i]), float(lambda2[i]))
            d = switch_gains(
                (float(x[i]), float(y[i]), float(th[i])), g, float(before[k]), config, model, stop_speed, first
            )
            if d.ok:
                lambda1[i], lambda2[i] = d.gains.lambda1, d.gains.lambda2
                restart[pos[k]] = True
    switches[restart] += 1
    return restart
