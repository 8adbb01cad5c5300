"""The analysis of Chapters 5-6: singular surfaces (:mod:`.singular`), steering saturation with its
minimum turning circles, F(theta) and regions (:mod:`.saturation`), restart predictions
(:mod:`.restart`)."""

from pgr.library.analysis.restart import RestartAnalysis, analyze_restart
from pgr.library.analysis.saturation import (
    circle_singular_points,
    f_theta,
    f_theta_landmarks,
    min_turning_radius,
    position_on_circle,
    region_of_centre,
    speed_on_circle,
    turning_circles,
)
from pgr.library.analysis.singular import classify_pose, singular_surfaces

__all__ = [
    "singular_surfaces",
    "classify_pose",
    "min_turning_radius",
    "turning_circles",
    "region_of_centre",
    "position_on_circle",
    "speed_on_circle",
    "f_theta",
    "f_theta_landmarks",
    "circle_singular_points",
    "RestartAnalysis",
    "analyze_restart",
]
