"""Running atlas chunks on a Dask distributed cluster (``pgr atlas --scheduler ADDRESS``).

Each chunk of starts is one task; the results come back in order and are written into the same
arrays as a local run, so the atlas file is identical. Workers build (or load from their cache) the
C kernel themselves, or fall back to the NumPy engine. Needs ``dask[distributed]``.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator

from ..errors import PgrError
from ..limits import CONNECT_TIMEOUT

__all__ = ["DaskExecutor"]


class DaskExecutor:
    """Connect to a scheduler within ``timeout`` seconds, or raise :class:`PgrError`."""

    def __init__(self, address: str, timeout: float = 10.0) -> None:
        timeout = CONNECT_TIMEOUT.check(timeout)
        try:
            from distributed import Client
        except ImportError:  # pragma: no cover - dask is a declared dependency
            raise PgrError("--scheduler needs dask.distributed: pip install 'dask[distributed]'") from None
        try:
            self.client = Client(address, timeout=timeout)
        except (OSError, TimeoutError, ValueError) as exc:
            raise PgrError(f"cannot reach the Dask scheduler at {address!r} within {timeout:g} s ({exc})") from None

    def map_chunks(self, fn: Callable, items: Iterable) -> Iterator:
        futures = self.client.map(fn, list(items), pure=False)
        for f in futures:
            yield f.result()

    def close(self) -> None:
        self.client.close()
