"""New-landmark candidates (unknown association): the confirmation rule of both back ends, written once.

A feature that the association leaves unpaired and far from every landmark
(:func:`pgr.library.estimation.association.associate`: ``unmatched``) is a *candidate*; a candidate seen
``confirm_count`` times within ``confirm_window`` s (:class:`pgr.library.estimation.association.AssociationConfig`)
enters the map. For each scan, :meth:`NewLandmarks.step`:

1. drops the candidates not seen for more than ``confirm_window`` s;
2. places each unmatched feature by (6-22) from the pose, ``m = g(x, z)``, with the covariance
   ``C = G_r Sigma_rr G_r^T + G_z R G_z^T``;
3. pairs it with the nearest candidate not yet paired in this scan, by the Mahalanobis distance of the two
   positions under ``C + C_candidate`` (the 2 x 2 position blocks, in closed form; a candidate whose sum is
   not positive definite is passed over), if that distance is below ``chi2(2, gate_probability)``: the
   candidate is seen once more and takes this sighting's position and covariance (the pose has moved on since
   the first); at ``confirm_count`` sightings it is confirmed;
4. makes an unpaired feature a new candidate (confirmed at once when ``confirm_count`` is 1).

The EKF (:class:`pgr.library.estimation.ekf_slam.EKFSlam`) adds a confirmed candidate from its latest sighting
(the only one it can use); the smoother (:class:`pgr.library.estimation.smoothing.ISAM2Slam`) adds it with
every sighting it kept (``keep``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from pgr.library.estimation.association import AssociationConfig, chi2_quantile
from pgr.library.estimation.measurement import inverse_measurement

__all__ = ["Candidate", "NewLandmarks"]


@dataclass
class Candidate:
    """A feature seen but not yet mapped: its position (d,) and covariance (d, d) in the map frame from the
    latest sighting, how often and when it was last seen, and what the caller kept of each sighting."""

    position: np.ndarray
    cov: np.ndarray
    seen: int
    last_t: float
    sightings: list = field(default_factory=list)


class NewLandmarks:
    """The candidates of one estimator (see the module docstring)."""

    def __init__(self, association: AssociationConfig) -> None:
        self.association = association
        self.candidates: list[Candidate] = []

    def __len__(self) -> int:
        return len(self.candidates)

    def _nearest(self, lx: float, ly: float, C2: np.ndarray, used: set[int]) -> tuple[int, float]:
        """The candidate nearest to the position (lx, ly) of covariance ``C2`` (2 x 2) among those not in
        ``used``, and its squared Mahalanobis distance (-1, inf: none)."""
        best, best_d2 = -1, math.inf
        for ci, c in enumerate(self.candidates):
            if ci in used:
                continue
            ex, ey = lx - float(c.position[0]), ly - float(c.position[1])
            (s00, s01), (s10, s11) = (c.cov[:2, :2] + C2).tolist()
            det = s00 * s11 - s01 * s10
            if not det > 0.0:
                continue
            d2 = (s11 * ex * ex - (s01 + s10) * ex * ey + s00 * ey * ey) / det
            if d2 < best_d2:
                best, best_d2 = ci, d2
        return best, best_d2

    def step(
        self,
        pose,
        pose_cov: np.ndarray,
        z: np.ndarray,
        R: np.ndarray,
        unmatched: list[int],
        t: float,
        signature: bool = False,
        keep: Callable[[int], object] | None = None,
    ) -> tuple[list[tuple[int, Candidate]], list[int]]:
        """One scan's unmatched features ``unmatched`` (indices into ``z`` (k, m), ``R`` (k, m, m)) seen at
        ``t`` from ``pose`` with covariance ``pose_cov`` (3 x 3). ``keep(i)``: what to keep of feature i's
        sighting (``None``: nothing). Returns the confirmed candidates with the feature that confirmed each,
        in order, and the features left tentative."""
        cfg = self.association
        self.candidates = [c for c in self.candidates if t - c.last_t <= cfg.confirm_window]
        if not unmatched:
            return [], []
        gate = chi2_quantile(2, cfg.gate_probability)
        used: set[int] = set()
        confirmed: list[tuple[int, Candidate]] = []
        tentative: list[int] = []
        for i in unmatched:
            lm, Gr, Gz = inverse_measurement(pose, z[i], signature)
            C = Gr @ pose_cov @ Gr.T + Gz @ R[i] @ Gz.T
            sighting = [] if keep is None else [keep(i)]
            if cfg.confirm_count <= 1:
                confirmed.append((i, Candidate(lm, C, 1, t, sighting)))
                continue
            best, best_d2 = self._nearest(float(lm[0]), float(lm[1]), C[:2, :2], used)
            if best >= 0 and best_d2 < gate:
                c = self.candidates[best]
                used.add(best)
                c.seen += 1
                c.last_t = t
                c.position, c.cov = lm, C  # the latest sighting: the pose has moved on since the first
                c.sightings.extend(sighting)
                if c.seen >= cfg.confirm_count:
                    confirmed.append((i, c))
                else:
                    tentative.append(i)
            else:
                self.candidates.append(Candidate(lm, C, 1, t, sighting))
                used.add(len(self.candidates) - 1)
                tentative.append(i)
        if confirmed:
            done = {id(c) for _, c in confirmed}
            self.candidates = [c for c in self.candidates if id(c) not in done]
        return confirmed, tentative
