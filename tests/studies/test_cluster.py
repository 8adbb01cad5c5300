"""The Dask scheduler address is checked and probed before the client connects: tls:// and other
schemes are refused, a silent peer or a non-Dask responder is one line within the time-out."""

from __future__ import annotations

import socket
import threading
import time

import pytest

from pgr.library.errors import PgrError
from pgr.studies.cluster import DaskExecutor, parse_address


def _server(reply: bytes | None) -> tuple[int, threading.Event]:
    """A TCP server on a free port that accepts, writes ``reply`` (or nothing) and holds the line."""
    srv = socket.create_server(("127.0.0.1", 0))
    port = srv.getsockname()[1]
    stop = threading.Event()

    def serve():
        srv.settimeout(0.2)
        conns = []
        while not stop.is_set():
            try:
                c, _ = srv.accept()
            except TimeoutError:
                continue
            if reply:
                c.sendall(reply)
            conns.append(c)
        for c in conns:
            c.close()
        srv.close()

    threading.Thread(target=serve, daemon=True).start()
    return port, stop


@pytest.mark.parametrize(
    "address, match",
    [
        ("tls://127.0.0.1:8786", "only tcp://HOST:PORT is supported"),
        ("ws://127.0.0.1:8786", "only tcp://"),
        ("tcp://127.0.0.1", "expected tcp://HOST:PORT"),
        ("tcp://127.0.0.1:99999", "expected tcp://HOST:PORT"),
        ("", "expected tcp://HOST:PORT"),
    ],
)
def test_addresses_pgr_cannot_use_are_refused(address, match):
    with pytest.raises(PgrError, match=match):
        parse_address(address)
    assert parse_address("127.0.0.1:8786") == ("127.0.0.1", 8786)


@pytest.mark.parametrize(
    "reply, match",
    [
        (None, "no Dask scheduler answered .* within 1 s"),
        (b"HTTP/1.1 200 OK\r\nContent-Length: 0\r\n\r\n", "does not speak the Dask protocol"),
        (b"\x10\x00\x00\x00\x00\x00\x00\x00" + b"x" * 16, "no handshake"),
    ],
)
def test_a_silent_or_foreign_peer_is_one_line_within_the_timeout(reply, match):
    pytest.importorskip("distributed")
    port, stop = _server(reply)
    try:
        t0 = time.perf_counter()
        with pytest.raises(PgrError, match=match):
            DaskExecutor(f"tcp://127.0.0.1:{port}", timeout=1.0)
        assert time.perf_counter() - t0 < 3.0
    finally:
        stop.set()
