"""Circle (pipe) features from one laser scan, after Xavier et al. (ICRA 2005), the method [34] cites.

1. **Segmentation** at range jumps: consecutive returns belong to one segment unless the jump
   exceeds the adaptive breakpoint ``r sin(step) / sin(lambda - step) + 3 sigma_r`` (Borges and
   Aldon), or a beam returns nothing.
2. **Inscribed angle variance (IAV).** For the end points A, B of a segment and each point P between
   them, the angle APB is constant on a circular arc (the inscribed angle theorem) and close to pi on
   a line. A segment is an arc when the mean angle lies in ``[iav_mean_min, iav_mean_max]``
   (Xavier: 90-135 deg) and its standard deviation is below ``iav_std_max`` (Xavier: 8.6 deg). Walls
   give about 180 deg; corners a large spread.
3. **Circle fit**: the algebraic (Kasa) fit, refined by Gauss-Newton on the geometric distances.
   The centre must lie beyond the points (a pipe is seen from outside).
4. **Radius filter**: ``radius_min <= r <= radius_max`` (the pipes are 115 mm across).

Each feature is ``(range, bearing, diameter)`` of the centre in the sensor frame, with its 3 x 3
covariance from the fit: ``sigma^2 (J^T J)^-1`` for the centre and radius, with ``sigma`` the larger
of the fit residual and the laser's range noise, mapped to range and bearing by the Jacobian.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from pgr.library.errors import ParameterError
from pgr.library.estimation.laser import URG_04LX, LaserParams, beam_angles
from pgr.library.params import real

__all__ = [
    "CircleExtractor",
    "CircleFeature",
    "extract_circles",
    "segment_scan",
    "fit_circle",
    "ScanError",
    "evaluate_extractor",
]


class ScanError(ParameterError):
    pass


@dataclass(frozen=True)
class CircleExtractor:
    """Settings of :func:`extract_circles` (defaults for the 115 mm pipes and the URG-04LX)."""

    breakpoint_lambda: float = math.radians(10.0)
    min_points: int = 5
    iav_mean_min: float = math.radians(90.0)
    iav_mean_max: float = math.radians(140.0)
    iav_std_max: float = math.radians(8.6)
    iav_noise_factor: float = 2.0  # allowance, in predicted noise standard deviations of the angles
    known_radius: float | None = None  # refit the centre with this radius (the pipes' 0.0575 m)
    require_isolated: bool = True  # a pipe stands in front: both neighbour beams are farther or empty
    radius_min: float = 0.03
    radius_max: float = 0.12
    max_fit_rms: float = 0.02  # m

    def __post_init__(self) -> None:
        for name in ("breakpoint_lambda", "iav_mean_min", "iav_mean_max", "iav_std_max"):
            v = real(name, getattr(self, name))
            if not (0.0 < v <= math.pi):
                raise ParameterError(name, v, "0 < value <= pi rad")
        if self.iav_mean_min >= self.iav_mean_max:
            raise ParameterError("iav_mean_max", self.iav_mean_max, f"> iav_mean_min ({self.iav_mean_min:.4g})")
        if isinstance(self.min_points, bool) or not isinstance(self.min_points, int) or self.min_points < 3:
            raise ParameterError("min_points", self.min_points, "an integer >= 3")
        if not (0.0 < real("radius_min", self.radius_min) < real("radius_max", self.radius_max)):
            raise ParameterError("radius_max", self.radius_max, f"> radius_min ({self.radius_min:g}) > 0")
        if not (real("max_fit_rms", self.max_fit_rms) > 0):
            raise ParameterError("max_fit_rms", self.max_fit_rms, "> 0")


_DEFAULT = CircleExtractor()


@dataclass(frozen=True)
class CircleFeature:
    range: float
    bearing: float
    diameter: float
    cov: np.ndarray  # 3 x 3 over (range, bearing, diameter)
    centre: tuple[float, float]  # sensor frame
    points: int
    iav_mean: float
    iav_std: float

    @property
    def z(self) -> np.ndarray:
        return np.array([self.range, self.bearing, self.diameter])


@dataclass
class ScanFeatures:
    features: list[CircleFeature] = field(default_factory=list)
    segments: int = 0
    arcs: int = 0
    rejected_radius: int = 0
    rejected_fit: int = 0
    bad_readings: int = 0  # NaN or negative ranges, skipped

    def z(self) -> np.ndarray:
        return np.array([f.z for f in self.features]) if self.features else np.empty((0, 3))

    def covs(self) -> np.ndarray:
        return np.array([f.cov for f in self.features]) if self.features else np.empty((0, 3, 3))


def _clean(ranges, p: LaserParams) -> tuple[np.ndarray, int]:
    r = np.asarray(ranges, dtype=float).reshape(-1)
    n = p.n_beams
    if r.size != n:
        raise ScanError("ranges", f"{r.size} readings", f"one reading per beam ({n} for this laser)")
    bad = np.isnan(r) | (r < 0)
    nbad = int(bad.sum())
    r = np.where(bad | (r < p.range_min) | (r > p.range_max), np.inf, r)
    return r, nbad


def segment_scan(ranges, p: LaserParams, ex: CircleExtractor | None = None) -> list[np.ndarray]:
    """Index arrays of the segments of a scan (returns split at range jumps and missing beams)."""
    r, _ = _clean(ranges, p)
    return _segments(r, p, ex or _DEFAULT)


def _segments(r: np.ndarray, p: LaserParams, ex: CircleExtractor) -> list[np.ndarray]:
    ok = np.isfinite(r)
    k = math.sin(p.step) / math.sin(ex.breakpoint_lambda - p.step) if ex.breakpoint_lambda > p.step else 1.0
    idx = np.flatnonzero(ok)
    if idx.size == 0:
        return []
    prev = r[idx[:-1]]
    # a new segment after a missing beam, or at a range jump beyond the breakpoint rule
    jump = np.abs(r[idx[1:]] - prev) > prev * k + 3.0 * p.range_std(prev)
    starts = np.flatnonzero((idx[1:] != idx[:-1] + 1) | jump) + 1
    return np.split(idx, starts)


def _solve_normal(G: np.ndarray, m: int) -> tuple[float, ...] | None:
    """The Gauss-Newton step from ``G = U^T U`` with ``U = [J | res]`` (``m`` = 2 or 3 unknowns):
    ``(J^T J) step = -J^T res`` by Cramer's rule on floats (a 2x2 or 3x3 solve: no LAPACK call per
    iteration); ``None`` when the normal matrix is singular or the step is not finite."""
    a = G.tolist()
    if m == 2:
        (p, q), (_, s) = a[0][:2], a[1][:2]
        b0, b1 = -a[0][2], -a[1][2]
        det = p * s - q * q
        if not det > 0.0:
            return None
        step = ((b0 * s - q * b1) / det, (p * b1 - q * b0) / det)
    else:
        (p, q, u), (_, s, v), (_, _, w) = a[0][:3], a[1][:3], a[2][:3]
        b0, b1, b2 = -a[0][3], -a[1][3], -a[2][3]
        c00, c01, c02 = s * w - v * v, u * v - q * w, q * v - s * u
        det = p * c00 + q * c01 + u * c02
        if not det > 0.0:
            return None
        c11, c12, c22 = p * w - u * u, q * u - p * v, p * s - q * q
        step = (
            (c00 * b0 + c01 * b1 + c02 * b2) / det,
            (c01 * b0 + c11 * b1 + c12 * b2) / det,
            (c02 * b0 + c12 * b1 + c22 * b2) / det,
        )
    return step if all(math.isfinite(v) for v in step) else None


def _circle_columns(x: np.ndarray, y: np.ndarray, cx: float, cy: float, r: float, m: int) -> np.ndarray:
    """``U = [J | res]`` of the circle residuals dist - r: J's columns d(res)/d(cx, cy[, r])."""
    dx, dy = x - cx, y - cy
    dist = np.maximum(np.hypot(dx, dy), 1e-12)
    U = np.empty((x.size, m + 1))
    U[:, 0] = -dx / dist
    U[:, 1] = -dy / dist
    if m == 3:
        U[:, 2] = -1.0
    U[:, m] = dist - r
    return U


def fit_circle(pts: np.ndarray, iterations: int = 10):
    """Least-squares circle through ``pts`` (n, 2): returns ``(cx, cy, r, rms, JtJ)`` or ``None``."""
    x, y = pts[:, 0], pts[:, 1]
    A = np.column_stack([x, y, np.ones_like(x)])
    b = x * x + y * y
    try:
        sol, *_ = np.linalg.lstsq(A, b, rcond=None)
    except np.linalg.LinAlgError:
        return None
    cx, cy = 0.5 * float(sol[0]), 0.5 * float(sol[1])
    rr = float(sol[2]) + cx * cx + cy * cy
    if not (rr > 0):
        return None
    r = math.sqrt(rr)
    for _ in range(iterations):
        U = _circle_columns(x, y, cx, cy, r, 3)
        step = _solve_normal(U.T @ U, 3)
        if step is None:
            return None
        cx, cy, r = cx + step[0], cy + step[1], r + step[2]
        if max(abs(step[0]), abs(step[1]), abs(step[2])) < 1e-10:
            break
    if not all(math.isfinite(v) for v in (cx, cy, r)) or r <= 0:
        return None
    U = _circle_columns(x, y, cx, cy, r, 3)
    res = U[:, 3]
    J = U[:, :3]
    return cx, cy, r, float(np.sqrt(np.mean(res * res))), J.T @ J


def _isolated(r: np.ndarray, seg: np.ndarray, p: LaserParams) -> bool:
    """Both beams beside the segment return nothing or something clearly farther (an object in front).

    An empty neighbour next to a return close to ``range_max`` proves nothing (the surface may go on
    just beyond the range limit): such segments are not isolated."""
    for end, nb in ((seg[0], seg[0] - 1), (seg[-1], seg[-1] + 1)):
        margin = 3.0 * float(p.range_std(r[end])) + 0.02
        if 0 <= nb < r.size and np.isfinite(r[nb]):
            if r[nb] < r[end] + margin:
                return False
        elif r[end] > p.range_max - margin - 0.1:
            return False
    return True


def _fit_centre(pts: np.ndarray, cx: float, cy: float, radius: float, iterations: int = 10):
    """Gauss-Newton for the centre of a circle of known ``radius``; returns (cx, cy, JtJ) or None."""
    x, y = pts[:, 0], pts[:, 1]
    U = _circle_columns(x, y, cx, cy, radius, 2)
    for _ in range(iterations):
        step = _solve_normal(U.T @ U, 2)
        if step is None:
            return None
        cx, cy = cx + step[0], cy + step[1]
        U = _circle_columns(x, y, cx, cy, radius, 2)
        if max(abs(step[0]), abs(step[1])) < 1e-10:
            break
    if not (math.isfinite(cx) and math.isfinite(cy)):
        return None
    J = U[:, :2]
    return cx, cy, J.T @ J


def extract_circles(ranges, p: LaserParams = URG_04LX, ex: CircleExtractor = _DEFAULT) -> ScanFeatures:
    """Circle features of one scan (see the module docstring). NaN or negative readings are skipped
    and counted in ``bad_readings``; a scan of the wrong length is a :class:`ScanError`."""
    r, nbad = _clean(ranges, p)
    out = ScanFeatures(bad_readings=nbad)
    ang = beam_angles(p)
    segs = _segments(r, p, ex)
    out.segments = len(segs)
    for seg in segs:
        if seg.size < ex.min_points:
            continue
        if ex.require_isolated and not _isolated(r, seg, p):
            continue
        pts = np.column_stack([r[seg] * np.cos(ang[seg]), r[seg] * np.sin(ang[seg])])
        A, B = pts[0], pts[-1]
        if math.dist(A, B) > 2.0 * ex.radius_max:
            continue
        P = pts[1:-1]
        va = A[None, :] - P
        vb = B[None, :] - P
        cosang = np.sum(va * vb, axis=1) / np.maximum(np.linalg.norm(va, axis=1) * np.linalg.norm(vb, axis=1), 1e-15)
        iav = np.arccos(np.clip(cosang, -1.0, 1.0))
        mean, std = float(np.mean(iav)), float(np.std(iav))
        # range noise alone spreads each angle by about sigma sqrt(1/|PA|^2 + 1/|PB|^2): allow for it
        sig = float(p.range_std(np.mean(r[seg])))
        la = np.maximum(np.linalg.norm(va, axis=1), 1e-9)
        lb = np.maximum(np.linalg.norm(vb, axis=1), 1e-9)
        noise_std = sig * math.sqrt(float(np.mean(1.0 / la**2 + 1.0 / lb**2)))
        allow = ex.iav_noise_factor * noise_std
        mean_allow = ex.iav_noise_factor * noise_std / math.sqrt(max(iav.size, 1))
        if not (ex.iav_mean_min - mean_allow <= mean <= ex.iav_mean_max + mean_allow and std <= ex.iav_std_max + allow):
            continue
        out.arcs += 1
        fit = fit_circle(pts)
        if fit is None:
            out.rejected_fit += 1
            continue
        cx, cy, rad, rms, JtJ = fit
        dc = math.hypot(cx, cy)
        if rms > ex.max_fit_rms or dc <= float(np.mean(np.hypot(pts[:, 0], pts[:, 1]))):
            out.rejected_fit += 1
            continue
        if not (ex.radius_min <= rad <= ex.radius_max):
            out.rejected_radius += 1
            continue
        sigma2 = max(rms * rms * seg.size / max(seg.size - 3, 1), float(p.range_std(dc)) ** 2)
        try:
            C = sigma2 * np.linalg.inv(JtJ)
        except np.linalg.LinAlgError:
            out.rejected_fit += 1
            continue
        if ex.known_radius is not None:
            refit = _fit_centre(pts, cx, cy, ex.known_radius)
            if refit is not None:
                cx, cy, JtJ2 = refit
                dc = math.hypot(cx, cy)
                C2 = sigma2 * np.linalg.inv(JtJ2)
                C = np.zeros((3, 3))
                C[:2, :2] = C2
                C[2, 2] = sigma2 * float(np.linalg.inv(JtJ)[2, 2])
        # (cx, cy, r) -> (range, bearing, diameter)
        G = np.array([[cx / dc, cy / dc, 0.0], [-cy / dc**2, cx / dc**2, 0.0], [0.0, 0.0, 2.0]])
        cov = G @ C @ G.T
        out.features.append(
            CircleFeature(dc, math.atan2(cy, cx), 2.0 * rad, 0.5 * (cov + cov.T), (cx, cy), int(seg.size), mean, std)
        )
    return out


def evaluate_extractor(
    noise_levels=(0.0, 0.005, 0.01, 0.02),
    ranges=(0.5, 1.0, 2.0, 3.0),
    scans: int = 200,
    seed: int = 0,
    known_radius: float | None = None,
    pipe_radius: float = 0.0575,
) -> list[dict]:
    """Detection rate, false positives and centre error of :func:`extract_circles` on simulated scans.

    Each scan holds one pipe at the given range and a random bearing in the field of view, and, as
    clutter, a long wall, a second wall meeting it in a corner and a short L-shaped corner. A pipe
    counts as *visible* when the noise-free scan has at least ``min_points`` returns on it; the
    detection rate is over visible pipes. A false positive is any feature more than 0.1 m from the pipe.
    """
    from pgr.library.estimation.laser import Site, scan

    rng = np.random.default_rng(seed)
    ex = CircleExtractor(known_radius=known_radius)
    walls = [[-2.0, 3.5, 4.0, 3.5], [4.0, 3.5, 4.0, -3.5], [-0.5, -2.6, 1.0, -2.6], [1.0, -2.6, 1.0, -3.5]]
    rows = []
    for sigma in noise_levels:
        lp = LaserParams(range_noise=sigma, range_noise_fraction=sigma)
        for rr in ranges:
            visible = detected = fp = 0
            errs: list[float] = []
            for _ in range(scans):
                b = rng.uniform(-0.45 * lp.fov, 0.45 * lp.fov)
                c = (rr * math.cos(b), rr * math.sin(b))
                site = Site(pipes=[[c[0], c[1], pipe_radius]], walls=walls)
                clean = scan((0.0, 0.0, 0.0), site, lp)
                ang = beam_angles(lp)
                hits = np.isfinite(clean)
                px, py = clean * np.cos(ang), clean * np.sin(ang)
                on_pipe = hits & (np.hypot(px - c[0], py - c[1]) < pipe_radius + 1e-6)
                f = extract_circles(scan((0.0, 0.0, 0.0), site, lp, rng), lp, ex)
                near = [ft for ft in f.features if math.dist(ft.centre, c) < 0.1]
                fp += len(f.features) - len(near)
                if int(on_pipe.sum()) >= ex.min_points:
                    visible += 1
                    if near:
                        detected += 1
                        errs.append(math.dist(near[0].centre, c))
            rows.append(
                {
                    "noise_m": sigma,
                    "range_m": rr,
                    "visible": visible,
                    "detection_rate": detected / visible if visible else math.nan,
                    "false_positives_per_scan": fp / scans,
                    "centre_error_mm": 1000 * float(np.mean(errs)) if errs else math.nan,
                }
            )
    return rows
