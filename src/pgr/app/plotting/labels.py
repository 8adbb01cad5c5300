"""Axis labels in plain words with the dissertation's symbol beside them: one place for every figure.

``speed u1 (m/s)``, ``steering angle u2 (rad)``, ``feedback gain lambda1``: a newcomer reads the
words, a reader of the dissertation finds its symbols. Units in parentheses, SI unless told.
"""

from __future__ import annotations

__all__ = [
    "TIME",
    "HEADING",
    "START_HEADING",
    "position",
    "start_position",
    "speed",
    "steering",
    "gain",
    "STEERING_LIMIT",
]

TIME = "time t (s)"
HEADING = "heading theta (rad)"
START_HEADING = "start heading theta (rad)"
#: the legend of the dashed lines at +-u2max
STEERING_LIMIT = "steering limit ±u2max"

_GAINS = {
    "lambda": "heading gain lambda",
    "lambda1": "feedback gain lambda1",
    "lambda2": "feedback gain lambda2",
    "n": "path exponent n",
}


def position(axis: str, unit: str = "m") -> str:
    """``position x (m)``."""
    return f"position {axis} ({unit})"


def start_position(axis: str, unit: str = "m") -> str:
    """``start position x (m)``: an axis of a grid of starts."""
    return f"start position {axis} ({unit})"


def speed(unit: str = "m") -> str:
    """``speed u1 (m/s)``."""
    return f"speed u1 ({unit}/s)"


def steering(kind: str) -> str:
    """The second input: the car's steering angle, the two-wheeled robot's turn rate."""
    return "steering angle u2 (rad)" if kind == "car" else "turn rate u2 (rad/s)"


def gain(name: str) -> str:
    """``feedback gain lambda1`` (also ``lambda``, ``lambda2``, ``n``)."""
    return _GAINS.get(name, name)
