"""The page's server refuses ambiguous framing, frees trickling connections, never evaluates a
field, never fails on depth (issue 21 items 3 and 5). Loopback only (127.0.0.1)."""

from __future__ import annotations

import json
import socket
import threading
import urllib.request
from collections.abc import Iterator
from typing import Any

import pytest

from webtension.app._http import HEADER_TIMEOUT, WORKERS
from webtension.app.server import DesignerServer


@pytest.fixture
def server() -> Iterator[DesignerServer]:
    srv = DesignerServer(port=0, body_timeout=5.0)
    srv.start()
    yield srv
    srv.stop()


def _raw(port: int, request: bytes, timeout: float = 20.0) -> bytes:
    with socket.create_connection(("127.0.0.1", port), timeout=timeout) as sock:
        sock.sendall(request)
        chunks = []
        while True:
            chunk = sock.recv(65536)
            if not chunk:
                break
            chunks.append(chunk)
    return b"".join(chunks)


def _post(port: int, path: str, body: dict[str, Any], timeout: float = 60.0
          ) -> tuple[int, dict[str, Any]]:
    request = urllib.request.Request(f"http://127.0.0.1:{port}{path}",
                                     data=json.dumps(body).encode(), method="POST",
                                     headers={"Content-Type": "application/json"})
    try:
        with urllib.request.urlopen(request, timeout=timeout) as answer:
            return answer.status, json.load(answer)
    except urllib.error.HTTPError as exc:
        return exc.code, json.load(exc)


def test_two_host_headers_are_refused(server: DesignerServer) -> None:
    answer = _raw(server.port, f"GET /api/defaults HTTP/1.1\r\nHost: 127.0.0.1:{server.port}"
                  "\r\nHost: evil.example\r\n\r\n".encode())
    assert answer.startswith(b"HTTP/1.0 400") and b"Host headers" in answer


def test_two_content_lengths_are_refused(server: DesignerServer) -> None:
    body = b'{"builtin": "osu"}'
    answer = _raw(server.port, (f"POST /api/line HTTP/1.1\r\nHost: 127.0.0.1:{server.port}\r\n"
                                "Content-Type: application/json\r\n"
                                f"Content-Length: {len(body)}\r\nContent-Length: 5\r\n\r\n"
                                ).encode() + body)
    assert answer.startswith(b"HTTP/1.0 400") and b"Content-Length" in answer


def test_trickling_connections_do_not_block_other_clients(server: DesignerServer) -> None:
    stop = threading.Event()
    cut: list[bool] = []

    def trickle() -> None:
        with socket.create_connection(("127.0.0.1", server.port), timeout=30) as sock:
            try:
                for byte in b"GET /api/defaults HTTP/1.1\r\nHost: x\r\n":
                    if stop.wait(1.0):
                        return
                    try:
                        if sock.recv(1, socket.MSG_DONTWAIT) == b"":
                            cut.append(True)  # the server closed it: what this test wants
                            return
                    except BlockingIOError:
                        pass
                    sock.sendall(bytes([byte]))
            except OSError:  # reset by the server
                cut.append(True)

    threads = [threading.Thread(target=trickle, daemon=True) for _ in range(WORKERS + 4)]
    for t in threads:
        t.start()
    try:
        # Every worker thread is held by a trickler for HEADER_TIMEOUT at most, so this request
        # is answered long before the tricklers' 40 bytes (40 s) are through.
        with urllib.request.urlopen(f"http://127.0.0.1:{server.port}/api/defaults",
                                    timeout=10 * HEADER_TIMEOUT + 10) as answer:
            assert answer.status == 200
    finally:
        stop.set()
        for t in threads:
            t.join(timeout=30)
    assert cut  # and the tricklers were cut off, not served


@pytest.mark.parametrize("value", ['"9**9**9"', '"1 ' + "m/" * 3000 + 'm"',
                                   '"' + "(" * 400 + '1"'])
def test_an_expression_in_a_line_field_is_refused_not_evaluated(server: DesignerServer,
                                                                value: str) -> None:
    text = line_text().replace("length = 1.0", f"length = {value}", 1)
    status, answer = _post(server.port, "/api/line", {"text": text, "filename": "x.toml"})
    assert status == 400 and answer["ok"] is False
    # ... and the server still answers the next client.
    with urllib.request.urlopen(f"http://127.0.0.1:{server.port}/api/defaults",
                                timeout=30) as reply:
        assert reply.status == 200


def line_text() -> str:
    from webtension.sim.line import builtin_line_path

    text = builtin_line_path("osu").read_text(encoding="utf-8")
    import re

    first = re.search(r"^length\s*=\s*[^\n]+$", text, re.MULTILINE)
    assert first is not None
    return text[:first.start()] + "length = 1.0" + text[first.end():]


def test_a_decimal_comma_in_a_span_is_a_decimal_point(server: DesignerServer) -> None:
    text = line_text()
    comma = text.replace("length = 1.0", 'length = "1,5 m"', 1)
    dot = text.replace("length = 1.0", 'length = "1.5 m"', 1)
    a = _post(server.port, "/api/line", {"text": comma, "filename": "x.toml"})
    b = _post(server.port, "/api/line", {"text": dot, "filename": "x.toml"})
    assert a[0] == b[0] == 200
    lengths = [[span["length_m"] for span in answer[1]["spans"]] for answer in (a, b)]
    assert lengths[0] == lengths[1] and lengths[0][0] == 1.5  # not 15


@pytest.mark.parametrize("depth", [40, 20_000, 60_000])
def test_a_deeply_nested_line_is_a_400_not_a_500(server: DesignerServer, depth: int) -> None:
    text = line_text() + "\nextra = " + "[" * depth + "]" * depth + "\n"
    status, answer = _post(server.port, "/api/line", {"text": text, "filename": "x.toml"})
    assert status == 400 and "levels" in json.dumps(answer)
