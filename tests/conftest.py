"""What every test may use: the Agg backend, Hypothesis's profiles, the Chapter 6 car and its gains, seeded
starts, and figures closed after each test (constants for module level are in ``tests/support.py``)."""

import os
import sys

import matplotlib
import pytest
from hypothesis import HealthCheck, settings

from support import CAR, GAINS, random_starts

# the tests draw into files: the Agg backend (no window), chosen here as the CLI chooses it where it draws;
# no library, studies or plotting module chooses one
matplotlib.use("Agg")

settings.register_profile("ci", max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("dev", max_examples=100, deadline=None)
settings.load_profile("ci" if os.environ.get("CI") else "dev")


@pytest.fixture
def car():
    """The robot car of Chapter 6 (L = 0.256 m, u2max = pi/6)."""
    return CAR


@pytest.fixture
def gains():
    """The gains of the Chapter 6 studies (n = 2, lambda = 0.5, lambda1 = lambda2 = 0.1)."""
    return GAINS


@pytest.fixture
def starts():
    """``starts(n, seed, span=5.0, heading=pi)``: seeded random starts (``support.random_starts``)."""
    return random_starts


@pytest.fixture(autouse=True)
def _close_figures():
    """Every figure a test opened is closed after it (matplotlib keeps them otherwise)."""
    yield
    if "matplotlib.pyplot" in sys.modules:
        sys.modules["matplotlib.pyplot"].close("all")
