"""The control laws: PGR-O to the origin (:mod:`.pgr_origin`), PGR-S along a straight passage
(:mod:`.pgr_straight`) and the PGR-A passage frames on arcs and routes (:mod:`.pgr_arc`)."""

from pgr.library.laws.pgr_arc import Frame, PassageTracker, arc_frame, line_frame, to_local
from pgr.library.laws.pgr_origin import (
    PGROrigin,
    PGROriginGains,
    car_steering,
    heading_error,
    lyapunov,
    singular_index,
    speed_and_turn_demand,
    target_angle,
)
from pgr.library.laws.pgr_straight import PGRSParams, pgr_straight

__all__ = [
    "PGROrigin",
    "PGROriginGains",
    "target_angle",
    "heading_error",
    "speed_and_turn_demand",
    "car_steering",
    "lyapunov",
    "singular_index",
    "PGRSParams",
    "pgr_straight",
    "Frame",
    "PassageTracker",
    "arc_frame",
    "line_frame",
    "to_local",
]
