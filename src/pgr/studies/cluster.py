"""Running atlas chunks on a Dask distributed cluster (``pgr atlas --scheduler ADDRESS``).

Each chunk of starts is one task; the results come back in order and are written into the same
arrays as a local run, so the atlas file is identical. Workers build (or load from their cache) the
C kernel themselves, or fall back to the NumPy engine. Needs ``dask[distributed]``.

A scheduler runs the pickled code it is sent, and its workers run it: give only the address of a
scheduler on a network you trust. Only ``tcp://HOST:PORT`` (or ``HOST:PORT``) is accepted: ``tls://``
would need certificate options pgr does not take, and is refused. Before the Dask client connects,
the address is probed within the time-out: a Dask scheduler greets a new connection with its
handshake, so a silent peer (or an HTTP server, which waits for a request) is refused with one line
instead of hanging or being read as a Dask message.
"""

from __future__ import annotations

import socket
import struct
import time
from collections.abc import Callable, Iterable, Iterator
from urllib.parse import urlsplit

from pgr.library.errors import PgrError, require_extra
from pgr.library.resources import CONNECT_TIMEOUT

__all__ = ["DaskExecutor"]


#: the largest first message a scheduler's handshake may have (it is about 60 bytes)
_HANDSHAKE_MAX = 1 << 16


def parse_address(address: str) -> tuple[str, int]:
    """``(host, port)`` of ``tcp://HOST:PORT`` or ``HOST:PORT``; :class:`PgrError` for anything else."""
    a = address.strip()
    if "://" not in a:
        a = "tcp://" + a
    u = urlsplit(a)
    if u.scheme != "tcp":
        raise PgrError(
            f"--scheduler {address!r}: only tcp://HOST:PORT is supported ({u.scheme}:// would need options pgr "
            "does not take); a scheduler runs pickled code, so use one only on a network you trust"
        )
    try:
        port = u.port
    except ValueError:
        port = None
    if not u.hostname or port is None or not 0 < port < 65536 or u.path not in ("", "/"):
        raise PgrError(f"--scheduler {address!r}: expected tcp://HOST:PORT")
    return u.hostname, port


def _probe(address: str, host: str, port: int, timeout: float) -> None:
    """Connect and read the scheduler's greeting within ``timeout`` s; :class:`PgrError` otherwise."""
    deadline = time.monotonic() + timeout
    try:
        with socket.create_connection((host, port), timeout=timeout) as c:
            data = b""
            while len(data) < 8:
                c.settimeout(max(deadline - time.monotonic(), 0.001))
                chunk = c.recv(8 - len(data))
                if not chunk:
                    raise PgrError(f"the peer at {address!r} closed the connection: not a Dask scheduler")
                data += chunk
            (length,) = struct.unpack("<Q", data)
            if not 0 < length <= _HANDSHAKE_MAX:
                raise PgrError(f"the peer at {address!r} does not speak the Dask protocol (first bytes {data!r})")
            body = b""
            while len(body) < length:
                c.settimeout(max(deadline - time.monotonic(), 0.001))
                chunk = c.recv(length - len(body))
                if not chunk:
                    break
                body += chunk
            if b"pickle-protocol" not in body:
                raise PgrError(f"the peer at {address!r} does not speak the Dask protocol (no handshake)")
    except TimeoutError:
        raise PgrError(
            f"no Dask scheduler answered at {address!r} within {timeout:g} s (a silent peer, or not a scheduler)"
        ) from None
    except OSError as exc:
        raise PgrError(f"cannot reach the Dask scheduler at {address!r} within {timeout:g} s ({exc})") from None


class DaskExecutor:
    """Connect to a scheduler within ``timeout`` seconds, or raise :class:`PgrError`."""

    def __init__(self, address: str, timeout: float = 10.0) -> None:
        timeout = CONNECT_TIMEOUT.check(timeout)
        host, port = parse_address(address)
        _probe(address, host, port, timeout)
        Client = require_extra("distributed", "cluster", "pgr atlas --scheduler").Client
        try:
            self.client = Client(f"tcp://{host}:{port}", timeout=timeout)
        except (OSError, TimeoutError, ValueError) as exc:
            raise PgrError(f"cannot reach the Dask scheduler at {address!r} within {timeout:g} s ({exc})") from None

    def map_chunks(self, fn: Callable, items: Iterable) -> Iterator:
        futures = self.client.map(fn, list(items), pure=False)
        for f in futures:
            yield f.result()

    def close(self) -> None:
        self.client.close()
