"""Geometry: poses, the angle wrap and frames (:mod:`.pose`), and passages made of lines and arcs
(:mod:`.routes`)."""

from pgr.library.geometry.pose import TWO_PI, Pose, as_pose, from_frame, to_frame, wrap
from pgr.library.geometry.routes import JOIN_TOLERANCE, Arc, Line, Route, s_shaped_passage

__all__ = [
    "Pose",
    "wrap",
    "as_pose",
    "to_frame",
    "from_frame",
    "TWO_PI",
    "Line",
    "Arc",
    "Route",
    "JOIN_TOLERANCE",
    "s_shaped_passage",
]
