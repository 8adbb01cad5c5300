"""The factors' residuals against their noise models, for variance-component estimation:
:func:`factor_residuals`, :func:`robust_scale` and :func:`redundancy` (see :mod:`pgr.library.estimation.smoothing`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pgr.library.errors import ParameterError
from pgr.library.estimation.measurement import residual
from pgr.library.estimation.smoothing.config import require_gtsam

__all__ = ["FactorResiduals", "factor_residuals", "robust_scale", "redundancy"]


@dataclass
class FactorResiduals:
    """The residuals of one factor type at an estimate, per component: ``error`` (n, k) unwhitened (the
    factor's own ``unwhitenedError``: estimate minus measurement), ``sigma`` (n, k) the standard deviation
    of each component in its noise model (the square root of the covariance's diagonal; the base model of
    a robust one), ``index`` (n,) the factor's position in the graph. ``components`` names the columns."""

    components: tuple[str, ...]
    error: np.ndarray
    sigma: np.ndarray
    index: np.ndarray

    @property
    def whitened(self) -> np.ndarray:
        return self.error / self.sigma


def factor_residuals(graph, values) -> dict[str, FactorResiduals]:
    """The residuals of the range-bearing (``range_bearing``: range, bearing) and pose-to-pose
    (``odometry``: dx, dy, dtheta in the factor's frame, GTSAM's ``Local(measured, X_i^-1 X_j)``)
    factors of ``graph`` at ``values``; other factors are left out, among them the self-calibrated
    pose-to-pose factors (``gtsam.CustomFactor``), so with self-calibration ``odometry`` is empty."""
    gtsam = require_gtsam()
    rows: dict[str, tuple[list, list, list]] = {"range_bearing": ([], [], []), "odometry": ([], [], [])}
    for i in range(graph.size()):
        f = graph.at(i)
        if isinstance(f, gtsam.BearingRangeFactor2D):
            e = np.asarray(f.unwhitenedError(values), dtype=float)[::-1]  # GTSAM's (bearing, range)
            nm = f.noiseModel()
            base = nm.noise() if isinstance(nm, gtsam.noiseModel.Robust) else nm
            sig = np.sqrt(np.diag(np.asarray(base.covariance(), dtype=float)))[::-1]
            kind = "range_bearing"
        elif isinstance(f, gtsam.BetweenFactorPose2):
            e = np.asarray(f.unwhitenedError(values), dtype=float)
            sig = np.sqrt(np.diag(np.asarray(f.noiseModel().covariance(), dtype=float)))
            kind = "odometry"
        else:
            continue
        rows[kind][0].append(e)
        rows[kind][1].append(sig)
        rows[kind][2].append(i)
    names = {"range_bearing": ("range", "bearing"), "odometry": ("dx", "dy", "dtheta")}
    out = {}
    for kind, (e, sig, idx) in rows.items():
        k = len(names[kind])
        out[kind] = FactorResiduals(
            names[kind],
            np.array(e, dtype=float).reshape(-1, k),
            np.array(sig, dtype=float).reshape(-1, k),
            np.array(idx, dtype=np.int64),
        )
    return out


def robust_scale(whitened: np.ndarray, redundancy=None) -> np.ndarray:
    """Per column, the robust standard deviation of ``whitened`` residuals (1.4826 times the median
    absolute deviation about the median), divided by the square root of the column's mean
    ``redundancy`` (the share of a residual's variance that is left after the fit; 1 if not given): the
    factor by which each component's standard deviation must be multiplied for the noise model to match
    the residuals (one step of variance-component estimation, robust to outliers)."""
    w = np.asarray(whitened, dtype=float)
    if w.ndim != 2 or w.shape[0] == 0 or not np.all(np.isfinite(w)):
        raise ParameterError("whitened", w.shape, "an (n, k) array of finite residuals, n >= 1")
    med = np.median(w, axis=0)
    s = 1.4826 * np.median(np.abs(w - med), axis=0)
    if redundancy is not None:
        r = np.asarray(redundancy, dtype=float).reshape(-1)
        if r.shape != s.shape or not np.all((r > 0) & (r <= 1 + 1e-9)):
            raise ParameterError("redundancy", redundancy, f"{s.size} numbers in (0, 1]")
        s = s / np.sqrt(r)
    return s


def redundancy(isam, graph, values, indices, eps: float = 1e-6) -> np.ndarray:
    """Each component's redundancy number of the factors ``indices`` of ``graph`` at ``values`` (iSAM2's
    estimate): ``1 - (J C J^T)_kk / Sigma_kk``, with J the Jacobian of the unwhitened error (numerical,
    in GTSAM's tangent spaces), C the joint marginal covariance of the factor's variables from ``isam``
    and Sigma the component's variance in the noise model (the base model of a robust one, the weight
    of the kernel left out), in the components' order of :func:`factor_residuals`. The factors must be
    of one type; returns (len(indices), k). Its sum over all of a graph's components (diagonal noise
    models) is the number of readings less the number of unknowns. ``isam`` may be anything with
    ``jointMarginalCovariance(keys)``: an ISAM2, or the ``gtsam.Marginals`` of a batch solution."""
    if not (isinstance(eps, float) and 0.0 < eps < 1e-2):
        raise ParameterError("eps", eps, "a step 0 < eps < 0.01")
    gtsam = require_gtsam()
    out = []
    for i in indices:
        f = graph.at(int(i))
        keys = list(f.keys())
        point = [chr(gtsam.Symbol(k).chr()) == "l" for k in keys]  # landmarks l(j); poses x(i)
        local = gtsam.Values()
        for key, pt in zip(keys, point, strict=True):
            if pt:
                local.insert(key, gtsam.Point2(*np.asarray(values.atPoint2(key), dtype=float)))
            else:
                local.insert(key, values.atPose2(key))
        e0 = np.asarray(f.unwhitenedError(local), dtype=float)
        cols = []
        for key, pt in zip(keys, point, strict=True):
            for d in range(2 if pt else 3):
                v2 = gtsam.Values(local)
                if pt:
                    v2.update(key, np.asarray(local.atPoint2(key), dtype=float) + eps * np.eye(2)[d])
                else:
                    v2.update(key, local.atPose2(key).retract(eps * np.eye(3)[d]))
                e = np.asarray(f.unwhitenedError(v2), dtype=float)
                # a bearing-range factor's error is GTSAM's (bearing, range): its bearing difference wrapped
                de = residual(e[::-1], e0[::-1])[::-1] if e.size == 2 else e - e0
                cols.append(de / eps)
        J = np.column_stack(cols)
        C = np.asarray(isam.jointMarginalCovariance(keys).fullMatrix(), dtype=float)
        nm = f.noiseModel()
        base = nm.noise() if isinstance(nm, gtsam.noiseModel.Robust) else nm
        S = np.diag(np.asarray(base.covariance(), dtype=float))
        r = 1.0 - np.diag(J @ C @ J.T) / S
        out.append(r[::-1] if isinstance(f, gtsam.BearingRangeFactor2D) else r)
    return np.array(out, dtype=float)
