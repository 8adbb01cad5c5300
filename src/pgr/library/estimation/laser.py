"""A 2-D laser range finder cast against circular pipes and straight walls.

Defaults are the Hokuyo URG-04LX of the dissertation's robot car (public datasheet): 240 deg field
of view in 683 steps of 360/1024 deg, 20 mm to 4 m, accuracy +-10 mm up to 1 m and +-1 % beyond,
100 ms per scan. pgr models the accuracy as Gaussian range noise with standard deviation
``max(range_noise, range_noise_fraction * r)``; every figure is a parameter.

Symbols: a beam ``i`` leaves the sensor at angle ``angle_min + i step`` from the sensor's x axis
(counter-clockwise), the sensor sits at ``mount = (x, y, yaw)`` in the vehicle frame. A beam that
hits nothing within ``range_max``, or drops out (probability ``dropout``), returns ``inf``: a scan
never holds NaN.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from pgr.library.errors import ParameterError
from pgr.library.geometry.pose import wrap
from pgr.library.params import Param, param, validate_fields

__all__ = [
    "LaserParams",
    "Site",
    "SITE_PARAMS",
    "scan",
    "sensor_pose",
    "heading_bearings",
    "vehicle_pose_cov",
    "beam_angles",
    "URG_04LX",
]


@dataclass(frozen=True)
class LaserParams:
    """A planar laser scanner (defaults: Hokuyo URG-04LX)."""

    fov: float = param(
        "fov",
        "field of view; URG-04LX: 240 deg",
        units="rad",
        default=math.radians(240.0),
        lo=0.0,
        hi=2.0 * math.pi,
    )
    step: float = param(
        "step",
        "angle between beams; URG-04LX: 360/1024 deg",
        units="rad",
        default=math.radians(360.0 / 1024.0),
        lo=0.0,
        hi=2.0 * math.pi,
        note="step <= fov, at most 100000 beams",
    )
    range_min: float = param(
        "range_min",
        "shortest range",
        units="m",
        default=0.02,
        lo=0.0,
        lo_inclusive=True,
        hi=1e4,
        note="range_min < range_max",
    )
    range_max: float = param("range_max", "longest range; beyond: no return", units="m", default=4.0, lo=0.0, hi=1e4)
    range_noise: float = param(
        "range_noise",
        "range noise standard deviation floor",
        units="m",
        default=0.01,
        lo=0.0,
        lo_inclusive=True,
        hi=10.0,
    )
    range_noise_fraction: float = param(
        "range_noise_fraction",
        "range noise as a fraction of the range",
        default=0.01,
        lo=0.0,
        lo_inclusive=True,
        hi=10.0,
    )
    scan_period: float = param(
        "scan_period",
        "time between scans",
        units="s",
        default=0.1,
        lo=0.0,
        hi=1e3,
        note="control_period <= scan_period",
    )
    mount: tuple[float, float, float] = param(
        "mount",
        "laser position and yaw in the vehicle frame [x m, y m, yaw rad] (from the rear axle)",
        kind="pose",
        default=(0.0, 0.0, 0.0),
    )
    dropout: float = param(
        "dropout",
        "probability that a beam returns nothing",
        default=0.0,
        lo=0.0,
        lo_inclusive=True,
        hi=1.0,
        hi_inclusive=False,
    )

    def __post_init__(self) -> None:
        validate_fields(self)
        if self.step > self.fov:
            raise ParameterError("step", self.step, f"0 < step <= fov ({self.fov:.4g} rad)")
        if self.fov / self.step > 100_000:
            raise ParameterError("step", self.step, "at most 100000 beams per scan")
        if not self.range_min < self.range_max:
            raise ParameterError("range_max", self.range_max, f"range_min ({self.range_min:g}) < range_max <= 10000 m")

    def check_period(self, control_period: float) -> None:
        """A scan at most every control period: the loop takes one scan per period at the most."""
        if self.scan_period < control_period - 1e-12:
            raise ParameterError("scan_period", self.scan_period, f"scan_period >= control_period = {control_period!r}")

    @property
    def n_beams(self) -> int:
        return int(math.floor(self.fov / self.step + 1e-9)) + 1

    def range_std(self, r):
        return np.maximum(self.range_noise, self.range_noise_fraction * np.asarray(r))


URG_04LX = LaserParams()


def beam_angles(p: LaserParams) -> np.ndarray:
    """Beam directions in the sensor frame, centred on its x axis."""
    n = p.n_beams
    return -0.5 * (n - 1) * p.step + p.step * np.arange(n)


#: the [site] keys of scenario and mission files: what the laser sees besides walls
SITE_PARAMS = {
    "pipes": Param("pipes", "pipe centres [[x, y], ...] (m), or [[x, y, diameter], ...]", kind="points"),
    "pipe_diameter": Param(
        "pipe_diameter",
        "diameter of pipes given as [x, y]; the dissertation's: 0.115",
        units="m",
        default=0.115,
        lo=0.0,
        hi=100.0,
    ),
    "walls": Param("walls", "wall segments [[x1, y1, x2, y2], ...] (m) that the laser also sees", kind="segments"),
    "clutter": Param(
        "clutter", "other round objects the laser sees [[x, y] or [x, y, diameter], ...] (not visited)", kind="points"
    ),
}


@dataclass(frozen=True)
class Site:
    """What the laser sees: pipes (centre x, y and radius, m) and wall segments (x1, y1, x2, y2)."""

    pipes: np.ndarray = field(default_factory=lambda: np.empty((0, 3)))
    walls: np.ndarray = field(default_factory=lambda: np.empty((0, 4)))

    def __post_init__(self) -> None:
        pipes = np.asarray(self.pipes, dtype=float).reshape(-1, 3) if np.size(self.pipes) else np.empty((0, 3))
        walls = np.asarray(self.walls, dtype=float).reshape(-1, 4) if np.size(self.walls) else np.empty((0, 4))
        if not (np.all(np.isfinite(pipes)) and np.all(np.isfinite(walls))):
            raise ParameterError("site", "non-finite coordinates", "finite pipe and wall coordinates")
        if pipes.size and np.any(pipes[:, 2] <= 0):
            raise ParameterError("pipes", pipes[pipes[:, 2] <= 0][0].tolist(), "a radius > 0")
        object.__setattr__(self, "pipes", pipes)
        object.__setattr__(self, "walls", walls)


def sensor_pose(vehicle_pose, p: LaserParams) -> np.ndarray:
    """The sensor's pose in the map frame for a vehicle at ``vehicle_pose``."""
    x, y, th = (float(v) for v in vehicle_pose)
    mx, my, myaw = p.mount
    c, s = math.cos(th), math.sin(th)
    return np.array([x + c * mx - s * my, y + s * mx + c * my, th + myaw])


def heading_bearings(bearings, mount_yaw: float) -> np.ndarray:
    """Bearings measured from the laser's axis as bearings from the vehicle's heading (the laser mounted
    ``mount_yaw`` rad from it, counter-clockwise), wrapped to (-pi, pi]: the frame the filter measures in."""
    return wrap(np.asarray(bearings, dtype=float) + mount_yaw)


def vehicle_pose_cov(sensor_cov, vehicle_heading: float, mount) -> np.ndarray:
    """The 3x3 covariance of the vehicle pose (x, y, theta) from the covariance of the sensor pose
    that :func:`sensor_pose` gives for it: J P J^T with J the Jacobian of the vehicle pose
    (x_s - R(theta) m, y_s - ..., theta_s - yaw_m) with respect to the sensor pose."""
    P = np.asarray(sensor_cov, dtype=float).reshape(3, 3)
    mx, my, _ = (float(v) for v in mount)
    c, s = math.cos(vehicle_heading), math.sin(vehicle_heading)
    J = np.array([[1.0, 0.0, s * mx + c * my], [0.0, 1.0, -c * mx + s * my], [0.0, 0.0, 1.0]])
    return J @ P @ J.T


def _cast(origin: np.ndarray, dirs: np.ndarray, site: Site) -> np.ndarray:
    """Distance along each unit direction to the first pipe or wall (inf if none)."""
    n = dirs.shape[0]
    best = np.full(n, np.inf)
    if site.pipes.size:
        oc = origin[None, :2] - site.pipes[:, :2]  # (P, 2)
        b = dirs @ oc.T  # (n, P): d . (o - c)
        cc = np.sum(oc * oc, axis=1) - site.pipes[:, 2] ** 2  # (P,)
        disc = b * b - cc[None, :]
        with np.errstate(invalid="ignore"):
            sq = np.sqrt(np.where(disc >= 0, disc, np.nan))
            t = -b - sq
            t = np.where(cc[None, :] < 0, -b + sq, t)  # inside a pipe: the far wall
        t = np.where((disc >= 0) & (t > 0), t, np.inf)
        best = np.minimum(best, np.min(t, axis=1))
    if site.walls.size:
        p = site.walls[:, :2]
        e = site.walls[:, 2:] - p  # (W, 2)
        w = p - origin[None, :2]  # (W, 2)
        den = dirs[:, 0:1] * e[None, :, 1] - dirs[:, 1:2] * e[None, :, 0]  # cross(d, e)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (w[None, :, 0] * e[None, :, 1] - w[None, :, 1] * e[None, :, 0]) / den
            s = (w[None, :, 0] * dirs[:, 1:2] - w[None, :, 1] * dirs[:, 0:1]) / den
        ok = (np.abs(den) > 1e-12) & (t > 0) & (s >= 0) & (s <= 1)
        t = np.where(ok, t, np.inf)
        best = np.minimum(best, np.min(t, axis=1))
    return best


def scan(vehicle_pose, site: Site, p: LaserParams = URG_04LX, rng: np.random.Generator | None = None) -> np.ndarray:
    """One scan: ranges (m) of every beam, ``inf`` for no return. Noise and dropouts need ``rng``."""
    sp = sensor_pose(vehicle_pose, p)
    ang = sp[2] + beam_angles(p)
    dirs = np.column_stack([np.cos(ang), np.sin(ang)])
    r = _cast(sp, dirs, site)
    if rng is not None:
        hit = np.isfinite(r)
        r = np.where(hit, r + rng.standard_normal(r.size) * p.range_std(np.where(hit, r, 0.0)), r)
        if p.dropout > 0:
            r = np.where(rng.random(r.size) < p.dropout, np.inf, r)
    return np.where((r < p.range_min) | (r > p.range_max), np.inf, r)
