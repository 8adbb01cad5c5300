"""One BLAS thread for the estimators' loops: :func:`one_blas_thread`.

The filters' matrices are a few hundred rows at most, where waking a second BLAS thread for each product costs
more than it gives; the EKF's loop, the smoother's and the team's run inside this limit.
"""

from __future__ import annotations

from contextlib import contextmanager

__all__ = ["one_blas_thread"]


@contextmanager
def one_blas_thread():
    """A context in which BLAS runs on one thread (``threadpoolctl``)."""
    import scipy.linalg.blas  # noqa: F401  (loaded before the limit: its BLAS would otherwise keep a spinning thread)
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        yield
