"""SE(2) for the smoother: composing and inverting poses (x, y, phi), the rotation of a pose's tangent space
into the map frame, and a covariance made safely positive definite for GTSAM."""

from __future__ import annotations

import math

import numpy as np

from pgr.library.geometry.pose import wrap

__all__ = ["compose", "inverse", "rot3", "spd"]


def compose(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a (+) b for poses (..., 3)."""
    c, s = np.cos(a[..., 2]), np.sin(a[..., 2])
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a[..., 0] + c * b[..., 0] - s * b[..., 1]
    out[..., 1] = a[..., 1] + s * b[..., 0] + c * b[..., 1]
    out[..., 2] = wrap(a[..., 2] + b[..., 2])
    return out


def inverse(a: np.ndarray) -> np.ndarray:
    """(-) a for poses (..., 3): a (+) (-) a = 0."""
    c, s = np.cos(a[..., 2]), np.sin(a[..., 2])
    out = np.empty_like(a)
    out[..., 0] = -c * a[..., 0] - s * a[..., 1]
    out[..., 1] = s * a[..., 0] - c * a[..., 1]
    out[..., 2] = -a[..., 2]
    return out


def rot3(phi: float) -> np.ndarray:
    """blockdiag(R(phi), 1): body-frame (tangent) perturbation -> map-frame perturbation of a pose."""
    c, s = math.cos(phi), math.sin(phi)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def spd(C: np.ndarray, floor: float = 1e-12) -> np.ndarray:
    """The symmetric part of ``C`` plus ``floor`` on the diagonal (a noise model GTSAM can factor)."""
    C = 0.5 * (C + C.T)
    return C + floor * np.eye(C.shape[0])
