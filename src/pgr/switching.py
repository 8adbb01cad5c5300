"""Feedback gain switching at singular stops (Section 5.2) and its extension (Section 6.7).

Symbols: u1' (``restart_speed``, signed at use) is the small restart speed whose sign is opposite
to u1 before the stop; lambda1', lambda2' the switched gains.

* ``lambda2`` (the dissertation's default), (5-4)::

      lambda2' = (-u1' - lambda1 x cos(theta)) / (y sin(theta))

* ``lambda1``, the same with the roles swapped::

      lambda1' = (-u1' - lambda2 y sin(theta)) / (x cos(theta))

  Both make u1 = u1' at the stop pose (5-3); the singular surfaces move to S1', S2' (5-5).
* ``extended`` (Section 6.7): switch lambda2 as above; if the analysis of the restart
  (:func:`pgr.analysis.analyze_restart`) predicts a second stop (extra roots of F(theta) between the
  restart and the leaving point), raise lambda1 as well: lambda1' = k lambda1 for the first factor k
  of the scan 1.1, 1.25, 1.5, 2, 3, 5, 10, ... (up to ``extended_max_factor``) whose restart, with
  lambda2' recomputed by (5-4) so that the restart speed stays u1', is predicted to converge with a
  margin (u1 stays above three times the stop speed on the circle until the leaving point); then the
  smallest such k on a 5 % geometric grid between that factor and the one before (about 20 restart
  analyses at most instead of a full 5 % scan). If none does, the
  plain lambda2 switch is used and the decision says so. (The dissertation keeps lambda2' when it
  raises lambda1 to 0.2; recomputing it keeps u1 = u1' at the restart, which (5-3) asks for.)

A switch is infeasible when the new gain would not be a finite positive number (for example
y sin(theta) = 0 for lambda2), or when it exceeds ``max_gain_ratio`` (default 100) times the gain it
replaces: (5-4) divides by y sin(theta), so close to y sin(theta) = 0 it gives an enormous gain, and the
restarted robot would run away at an enormous speed (u1 grows with the gain as soon as it moves). The
run then ends at the stop and the decision gives the reason.
The switching state (gains in force, number of switches) is explicit: it lives in the simulator's
loop, and :func:`switch_gains` is a pure function of the stop.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ._validate import positive, real
from .controllers import PGROriginGains
from .errors import ParameterError
from .models import Car, Unicycle

__all__ = ["SwitchingConfig", "SwitchDecision", "restart_at_stop", "switch_gains", "STRATEGIES"]

STRATEGIES = ("none", "lambda2", "lambda1", "extended")

_GAIN_MAX = 1e6


@dataclass(frozen=True)
class SwitchingConfig:
    """What the simulator does at a singular stop."""

    strategy: str = "none"
    restart_speed: float = 0.02  # m/s, magnitude of u1'
    max_switches: int = 5
    extended_max_factor: float = 10.0
    max_gain_ratio: float = 100.0

    def __post_init__(self) -> None:
        if self.strategy not in STRATEGIES:
            raise ParameterError("strategy", self.strategy, " / ".join(STRATEGIES))
        object.__setattr__(self, "restart_speed", positive("restart_speed", self.restart_speed, 1e3))
        if (
            isinstance(self.max_switches, bool)
            or not isinstance(self.max_switches, int)
            or not (0 <= self.max_switches <= 10_000)
        ):
            raise ParameterError("max_switches", self.max_switches, "an integer 0 <= max_switches <= 10000")
        f = real("extended_max_factor", self.extended_max_factor)
        if not (1.0 < f <= 1000.0):
            raise ParameterError("extended_max_factor", self.extended_max_factor, "1 < value <= 1000")
        object.__setattr__(self, "extended_max_factor", f)
        g = real("max_gain_ratio", self.max_gain_ratio)
        if not (1.0 < g <= 1e6):
            raise ParameterError("max_gain_ratio", self.max_gain_ratio, "1 < value <= 1e6")
        object.__setattr__(self, "max_gain_ratio", g)


@dataclass(frozen=True)
class SwitchDecision:
    ok: bool
    gains: PGROriginGains
    restart_speed: float  # signed u1'
    reason: str
    prediction: str = ""  # of the restart analysis, where one was made


def _lambda2_switch(x, y, th, g: PGROriginGains, u1p: float) -> float:
    den = y * math.sin(th)
    if den == 0.0:
        return math.nan
    return (-u1p - g.lam1 * x * math.cos(th)) / den


def _lambda1_switch(x, y, th, g: PGROriginGains, u1p: float) -> float:
    den = x * math.cos(th)
    if den == 0.0:
        return math.nan
    return (-u1p - g.lam2 * y * math.sin(th)) / den


def _ok(v: float, old: float = math.inf, ratio: float = math.inf, first: float = math.inf) -> bool:
    """A usable gain: finite, positive, at most ``ratio`` times the gain it replaces and the run's first."""
    return math.isfinite(v) and 0.0 < v <= _GAIN_MAX and v <= ratio * old and v <= ratio * first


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

    ``initial`` are the run's first gains: a new gain is refused above ``max_gain_ratio`` times the
    gain it replaces *and* times the first one, so that repeated switches cannot compound into a
    runaway (three switches of 13 x each took lambda2 from 0.1 to 1362 and the car away to 1e200 m).
    """
    x, y, th = pose
    run_first = initial or gains
    sign = 1.0 if u1_sign_before > 0 else -1.0
    u1p = -sign * config.restart_speed
    strategy = config.strategy
    if strategy == "none":
        return SwitchDecision(False, gains, u1p, "no switching strategy")
    if strategy == "lambda1":
        l1 = _lambda1_switch(x, y, th, gains, u1p)
        if not _ok(l1, gains.lam1, config.max_gain_ratio, run_first.lam1):
            return SwitchDecision(
                False,
                gains,
                u1p,
                f"(5-4) for lambda1 gives {l1:.4g}, not a positive gain at most {config.max_gain_ratio:g} x lambda1",
            )
        return SwitchDecision(True, gains.with_gains(lam1=l1), u1p, "lambda1 switched by (5-4)")
    l2 = _lambda2_switch(x, y, th, gains, u1p)
    if not _ok(l2, gains.lam2, config.max_gain_ratio, run_first.lam2):
        return SwitchDecision(
            False,
            gains,
            u1p,
            f"(5-4) gives lambda2' = {l2:.4g}, not a positive gain at most {config.max_gain_ratio:g} x lambda2",
        )
    new = gains.with_gains(lam2=l2)
    if strategy == "lambda2" or not isinstance(model, Car) or model.max_steer is None:
        why = "lambda2 switched by (5-4)"
        if strategy == "extended":
            why += " (no steering limit: nothing to extend)"
        return SwitchDecision(True, new, u1p, why)
    from .analysis import analyze_restart

    first = analyze_restart(pose, new, model, u1p, stop_speed=stop_speed)
    if first.prediction != "second_stop":
        return SwitchDecision(True, new, u1p, f"lambda2 switched by (5-4); {first.reason}", first.prediction)

    def converges(k: float):
        l1 = gains.lam1 * k
        l2 = _lambda2_switch(x, y, th, gains.with_gains(lam1=l1), u1p)
        if not _ok(l2, gains.lam2, config.max_gain_ratio, run_first.lam2):
            return None
        cand = gains.with_gains(lam1=l1, lam2=l2)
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
            f"extended: lambda2 alone predicts a second stop ({first.reason}); lambda1' = {cand.lam1:.4g} "
            f"with lambda2' = {cand.lam2:.4g} removes it ({a.reason})",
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
    """What a simulator does at a singular stop: ``None`` when no switch may be tried (no strategy,
    or ``max_switches`` reached), else :func:`switch_gains` with the sign of u1 before the stop
    (the last nonzero sign, or the sign at the stop)."""
    if config is None or config.strategy == "none" or switches >= config.max_switches:
        return None
    before = prev_u1_sign if prev_u1_sign != 0.0 else (1.0 if u1 >= 0 else -1.0)
    return switch_gains(pose, gains, before, config, model, stop_speed, initial)
