"""Figures (imports matplotlib; never imported by the numerics).

``trajectory``: runs in the dissertation's layout (x-y path with poses and events, u1 and u2 over
time). ``analysis``: singular surfaces (Fig. 5.1), F(theta) (Figs. 6.3-6.7), the region map
(Fig. 6.8) and restart predictions.
"""

from pgr.app.plotting.trajectory import multi_trajectory_figure, save, trajectory_figure

__all__ = ["multi_trajectory_figure", "save", "trajectory_figure"]
