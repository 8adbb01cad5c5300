"""Slow, obvious reference twins of the fast code, for tests and for the reproduction report.

:func:`reference_simulate` is the closed loop of :func:`pgr.simulate` integrated by
``scipy.integrate.solve_ivp`` (DOP853, tight tolerances) over each control period instead of the
closed-form arc: the same zero-order hold, the law evaluated on the reference's own state. The two
agree to the integrator's tolerance, which shows that the simulator's result depends on the control
period only.
"""

from __future__ import annotations

import math

import numpy as np

from pgr.library.models import Car, Unicycle

__all__ = ["reference_simulate"]


def reference_simulate(
    model: Unicycle | Car,
    law,
    start,
    *,
    duration: float,
    control_period: float,
    rtol: float = 1e-12,
    atol: float = 1e-13,
) -> np.ndarray:
    """Poses at every control sample, shape (steps + 1, 3), integrated with ``solve_ivp``."""
    from scipy.integrate import solve_ivp

    h = control_period
    n = int(math.ceil(duration / h - 1e-9))
    out = np.empty((n + 1, 3))
    s = np.array(start, dtype=float)
    out[0] = s
    for k in range(n):
        u1, u2c = law.command(*s)
        u2 = model.apply_limits(u2c)
        w = model.turn_rate(u1, u2)

        def f(_t, q, u1=u1, w=w):
            return [u1 * math.cos(q[2]), u1 * math.sin(q[2]), w]

        sol = solve_ivp(f, (0.0, h), s, method="DOP853", rtol=rtol, atol=atol)
        s = sol.y[:, -1]
        out[k + 1] = s
    return out
