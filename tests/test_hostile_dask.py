"""`slung sweep --dask ADDRESS` fails fast (issue 16 item 12): one line, exit 2, within 5 s,
against servers this test starts on 127.0.0.1 (never another address): a web server that waits
for a request, one that answers HTTP 400 at once, and a closed port."""

from __future__ import annotations

import http.server
import socket
import socketserver
import subprocess
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

pytest.importorskip("dask.distributed")

SWEEP = "scenario: 3\nmethod: grid\nmode: check\nvary:\n  controller.alpha: {values: [15, 20]}\n"


class _Quiet(http.server.BaseHTTPRequestHandler):
    def log_message(self, *args) -> None:
        pass


class _BadRequest(socketserver.BaseRequestHandler):
    def handle(self) -> None:  # a 400 before anything is asked (as some proxies do)
        self.request.sendall(b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n")


def _serve(server: socketserver.BaseServer) -> Iterator[int]:
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield server.server_address[1]
    finally:
        server.shutdown()
        server.server_close()


@pytest.fixture
def http_port() -> Iterator[int]:
    yield from _serve(http.server.ThreadingHTTPServer(("127.0.0.1", 0), _Quiet))


@pytest.fixture
def bad_request_port() -> Iterator[int]:
    yield from _serve(socketserver.ThreadingTCPServer(("127.0.0.1", 0), _BadRequest))


@pytest.fixture
def closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]  # closed on return: nothing listens there


@pytest.mark.parametrize("which", ["http_port", "bad_request_port", "closed_port"])
def test_a_dask_address_that_is_no_scheduler_fails_fast(run_slung, tmp_path: Path, request,
                                                        which: str) -> None:
    """In a subprocess with a time-out: a command that hangs fails the test, not the suite."""
    port = request.getfixturevalue(which)
    sweep = tmp_path / "s.yaml"
    sweep.write_text(SWEEP)
    out = tmp_path / "r.csv"
    for address in (f"tcp://127.0.0.1:{port}", f"127.0.0.1:{port}"):
        start = time.perf_counter()
        try:
            code, _, err = run_slung("sweep", sweep, "--dask", address, "-o", out, timeout=20)
        except subprocess.TimeoutExpired:
            pytest.fail(f"--dask {address}: still running after 20 s")
        elapsed = time.perf_counter() - start
        lines = err.strip().splitlines()
        assert code == 2 and len(lines) == 1, err
        assert lines[0].startswith(f"slung: error: --dask {address}: cannot reach a Dask "
                                   f"scheduler there"), err
        assert elapsed < 5, elapsed
        assert list(tmp_path.iterdir()) == [sweep]
