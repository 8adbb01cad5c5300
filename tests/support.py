"""What the tests share that is not a fixture (``tests/conftest.py`` has the fixtures): the repository's
folders, the robot car of Chapter 6 with its gains, and seeded random starts."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from pgr.library.laws.pgr_origin import CHAPTER6_GAINS
from pgr.library.models import CHAPTER6_CAR

__all__ = ["ROOT", "SHARED_DATA", "CAR", "GAINS", "random_starts"]

#: the repository (tests/ is one of its folders)
ROOT = Path(__file__).resolve().parents[1]
#: the real datasets beside the repository (``$PGR_DATA_DIR`` overrides)
SHARED_DATA = ROOT.parent / "shared" / "data"
#: the robot car of Chapter 6: L = 0.256 m, u2max = pi/6
CAR = CHAPTER6_CAR
#: the gains of the Chapter 6 studies: n = 2, lambda = 0.5, lambda1 = lambda2 = 0.1
GAINS = CHAPTER6_GAINS


def random_starts(n: int, seed: int, span: float = 5.0, heading: float = math.pi) -> np.ndarray:
    """``n`` starts (x, y, theta) uniform in [-span, span]^2 x [-heading, heading], drawn from ``seed``."""
    rng = np.random.default_rng(seed)
    return np.column_stack(
        [rng.uniform(-span, span, n), rng.uniform(-span, span, n), rng.uniform(-heading, heading, n)]
    )
