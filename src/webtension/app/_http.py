"""The designer's HTTP plumbing, hardened for a local tool that a browser talks to.

The server listens on 127.0.0.1 only, yet any web page the user visits can make their browser
send requests to it, and a hostile DNS name can be pointed at 127.0.0.1 (DNS rebinding). So:

- a request whose ``Host`` is not ``127.0.0.1:PORT`` or ``localhost:PORT`` is refused (403),
  and so is one with two ``Host`` or two ``Content-Length`` headers (400);
- the request line and headers must arrive within :data:`HEADER_TIMEOUT` seconds in all, so
  connections that trickle bytes cannot hold every thread;
- a ``POST`` from another origin is refused: an ``Origin`` (or ``Sec-Fetch-Site``) naming
  another site gets 403, and the body must be ``application/json`` (415), which a page of
  another origin cannot send without the browser asking first (CORS preflight, never granted);
- requests are served by a bounded pool of threads behind a long listen backlog, so 50 clients
  at once are queued rather than reset; past :data:`MAX_PENDING` waiting connections the
  server answers 503 at once;
- the body is read against a deadline: a ``Content-Length`` larger than what arrives (or a
  client that sends a byte a second) gets 408 after :data:`BODY_TIMEOUT` seconds instead of
  holding a thread;
- a JSON body is at most :data:`MAX_BODY` bytes and :data:`MAX_DEPTH` levels deep, with no
  ``NaN``/``Infinity`` literals;
- a client that goes away mid-answer is logged at debug level, not as a traceback.
"""

from __future__ import annotations

import json
import logging
import socket
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, HTTPServer
from typing import Any

__all__ = ["BODY_TIMEOUT", "HEADER_TIMEOUT", "HOST", "MAX_BODY", "MAX_DEPTH", "MAX_PENDING",
           "WORKERS", "BadRequest", "JsonRequestHandler", "LocalHTTPServer", "json_depth"]

logger = logging.getLogger("webtension.app")

#: The only address the designer listens on: it is a local tool, never exposed to a network.
HOST = "127.0.0.1"
#: Largest request body accepted, bytes (a line TOML of a long process line fits easily).
MAX_BODY = 256 * 1024
#: Deepest nesting of a JSON body (the API's bodies are two levels deep at most).
MAX_DEPTH = 8
#: Seconds a client has to send its whole body (and each request line/header read).
BODY_TIMEOUT = 10.0
#: Seconds a client has to send its request line and all its headers (a browser sends them
#: at once; a client trickling bytes is cut off, see ``JsonRequestHandler.setup``).
HEADER_TIMEOUT = 2.0
#: Threads that serve requests (each computes one design at a time).
WORKERS = 16
#: Connections that may wait for a thread; past this the server answers 503 at once.
MAX_PENDING = 512
#: The listen backlog: connections the kernel queues before the server accepts them.
BACKLOG = 256

_DISCONNECTS = (BrokenPipeError, ConnectionResetError, ConnectionAbortedError, TimeoutError)


class BadRequest(Exception):
    """A request refused before it reaches the application: an HTTP status and a message.

    Parameters
    ----------
    status : int
        The HTTP status to answer with.
    message : str
        What was wrong, shown to the client.
    """

    def __init__(self, status: int, message: str) -> None:
        super().__init__(message)
        self.status = int(status)
        self.message = message


def json_depth(data: bytes) -> int:
    """Deepest nesting of brackets in a JSON text, ignoring brackets inside strings.

    Measured before parsing, so that a body nested 30 000 levels deep is refused cheaply
    instead of exhausting the parser's recursion.

    Parameters
    ----------
    data : bytes
        The JSON text (UTF-8).

    Returns
    -------
    int
        0 for a scalar, 1 for a flat object or array, and so on.

    Examples
    --------
    >>> json_depth(b'{"a": [1, {"b": "[[["}]}')
    3
    """
    depth = deepest = 0
    in_string = escaped = False
    for byte in data:
        if in_string:
            if escaped:
                escaped = False
            elif byte == 0x5C:  # backslash
                escaped = True
            elif byte == 0x22:  # closing quote
                in_string = False
        elif byte == 0x22:
            in_string = True
        elif byte in (0x5B, 0x7B):  # [ {
            depth += 1
            deepest = max(deepest, depth)
        elif byte in (0x5D, 0x7D):
            depth -= 1
    return deepest


def _refuse_constant(name: str) -> Any:
    raise ValueError(f"{name} is not a JSON number")


class LocalHTTPServer(HTTPServer):
    """An HTTP server on 127.0.0.1 with a bounded thread pool and a long listen backlog.

    Parameters
    ----------
    port : int
        TCP port (0: any free one).
    handler : type
        A :class:`JsonRequestHandler` subclass.
    workers : int
        Threads serving requests.
    body_timeout : float
        Seconds a client has to send a request (see :data:`BODY_TIMEOUT`).
    """

    request_queue_size = BACKLOG
    allow_reuse_address = True

    def __init__(self, port: int, handler: type[JsonRequestHandler], *,
                 workers: int = WORKERS, body_timeout: float = BODY_TIMEOUT) -> None:
        # The pool exists before the socket is bound: a failed bind calls server_close().
        self._pool = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="webtension-http")
        self._pending = 0
        self._lock = threading.Lock()
        self.body_timeout = float(body_timeout)
        super().__init__((HOST, port), handler)

    @property
    def allowed_hosts(self) -> frozenset[str]:
        """The ``Host`` values this server answers: ``127.0.0.1:PORT`` and ``localhost:PORT``."""
        port = self.server_address[1]
        return frozenset({f"{HOST}:{port}", f"localhost:{port}"})

    def process_request(self, request: Any, client_address: Any) -> None:
        """Queue the connection for the thread pool (or answer 503 when too many wait)."""
        with self._lock:
            full = self._pending >= MAX_PENDING
            if not full:
                self._pending += 1
        if full:
            try:
                request.sendall(b"HTTP/1.0 503 Service Unavailable\r\nContent-Length: 0\r\n"
                                b"Retry-After: 1\r\nConnection: close\r\n\r\n")
            except OSError:
                pass
            self.shutdown_request(request)
            return
        try:
            self._pool.submit(self._serve, request, client_address)
        except RuntimeError:  # the pool is shut down: the server is stopping
            self._release()
            self.shutdown_request(request)

    def _release(self) -> None:
        with self._lock:
            self._pending -= 1

    def _serve(self, request: Any, client_address: Any) -> None:
        try:
            self.finish_request(request, client_address)
        except Exception:
            self.handle_error(request, client_address)
        finally:
            self.shutdown_request(request)
            self._release()

    def handle_error(self, request: Any, client_address: Any) -> None:
        """Log a failed request: a client that went away quietly, anything else with its trace."""
        import sys

        exc = sys.exc_info()[1]
        if isinstance(exc, _DISCONNECTS):
            logger.debug("client %s went away: %s", client_address, exc)
        else:
            logger.exception("error while serving %s", client_address)

    def server_close(self) -> None:
        """Close the socket and stop the thread pool."""
        super().server_close()
        self._pool.shutdown(wait=False, cancel_futures=True)


class JsonRequestHandler(BaseHTTPRequestHandler):
    """Request handler with the checks of this module; subclasses implement ``route``.

    ``route(method, path, body)`` returns ``(status, payload, content_type, headers)`` where
    ``payload`` is a JSON-ready object or bytes; ``body`` is the parsed JSON of a POST (or
    ``None`` for a GET). It may raise :class:`BadRequest`.
    """

    server: LocalHTTPServer
    server_version = "webtension-designer"
    protocol_version = "HTTP/1.0"  # one request per connection: a slow client holds no thread
    quiet = True

    def setup(self) -> None:
        """Apply the read timeout and start the header deadline before anything is read.

        A socket timeout bounds each read, not the whole: a client trickling one byte every
        few seconds would hold a thread for ever, and :data:`WORKERS` of them every thread.
        So the request line and headers must all arrive within :data:`HEADER_TIMEOUT`; past
        it a timer shuts the connection down and the thread is free again.
        """
        super().setup()
        self.connection.settimeout(self.server.body_timeout)
        self._header_timer = threading.Timer(min(HEADER_TIMEOUT, self.server.body_timeout),
                                             self._cut)
        self._header_timer.daemon = True
        self._header_timer.start()

    def _cut(self) -> None:
        logger.debug("headers not complete within %g s: closing", HEADER_TIMEOUT)
        try:
            self.connection.shutdown(socket.SHUT_RDWR)
        except OSError:
            pass

    def parse_request(self) -> bool:
        """Parse the request line and headers, then stop the header deadline."""
        ok = super().parse_request()
        timer = getattr(self, "_header_timer", None)
        if timer is not None:
            timer.cancel()
        return bool(ok)

    def finish(self) -> None:
        """Stop the header deadline (a connection closed before its headers) and close."""
        timer = getattr(self, "_header_timer", None)
        if timer is not None:
            timer.cancel()
        super().finish()

    def log_message(self, format: str, *args: Any) -> None:  # noqa: A002 - stdlib signature
        """Log a request line (only when the server is not quiet)."""
        if not self.quiet:
            logger.info("%s - %s", self.address_string(), format % args)

    # ------------------------------------------------------------------ answers
    def send_payload(self, status: int, payload: Any, content_type: str | None = None,
                     headers: dict[str, str] | None = None) -> None:
        """Send ``payload`` (JSON-ready object, str or bytes); a vanished client is ignored."""
        if isinstance(payload, bytes):
            body, kind = payload, content_type or "application/octet-stream"
        elif isinstance(payload, str):
            body, kind = payload.encode(), content_type or "text/plain; charset=utf-8"
        else:
            body = json.dumps(payload, allow_nan=False).encode()
            kind = content_type or "application/json; charset=utf-8"
        try:
            self.send_response(int(status))
            self.send_header("Content-Type", kind)
            self.send_header("Content-Length", str(len(body)))
            self.send_header("Cache-Control", "no-store")
            self.send_header("X-Content-Type-Options", "nosniff")
            self.send_header("Connection", "close")
            for key, value in (headers or {}).items():
                self.send_header(key, value)
            self.end_headers()
            if self.command != "HEAD":
                self.wfile.write(body)
        except _DISCONNECTS as exc:
            logger.debug("client went away before the answer: %s", exc)
            self.close_connection = True

    def send_refusal(self, exc: BadRequest) -> None:
        """Answer a :class:`BadRequest` as ``{"ok": false, "error": {...}}``."""
        self.send_payload(exc.status, {"ok": False, "error": {
            "field": None, "message": exc.message}})

    # ------------------------------------------------------------------ checks
    def check_host(self) -> None:
        """Refuse a ``Host`` that is not this server (DNS rebinding), or two of them."""
        hosts = self.headers.get_all("Host") or []
        if len(hosts) > 1:  # only the first would be checked, a proxy may use the second
            raise BadRequest(HTTPStatus.BAD_REQUEST, f"{len(hosts)} Host headers: one only")
        host = (self.headers.get("Host") or "").strip().lower()
        if host not in self.server.allowed_hosts:
            raise BadRequest(HTTPStatus.FORBIDDEN,
                             f"Host {host!r} is not this server: use "
                             + " or ".join(sorted(self.server.allowed_hosts)))

    def check_same_origin(self) -> None:
        """Refuse a POST another site's page sends, and any body that is not JSON."""
        origin = self.headers.get("Origin")
        allowed = {f"http://{host}" for host in self.server.allowed_hosts}
        if origin is not None and origin.strip().lower() not in allowed:
            raise BadRequest(HTTPStatus.FORBIDDEN,
                             f"cross-origin request from {origin!r} refused")
        site = (self.headers.get("Sec-Fetch-Site") or "").strip().lower()
        if site in ("cross-site", "same-site"):
            raise BadRequest(HTTPStatus.FORBIDDEN, f"cross-origin request ({site}) refused")
        kind = (self.headers.get("Content-Type") or "").split(";", 1)[0].strip().lower()
        if kind != "application/json":
            raise BadRequest(HTTPStatus.UNSUPPORTED_MEDIA_TYPE,
                             f"the body must be application/json, not {kind or 'untyped'}")

    def read_body(self) -> bytes:
        """Read exactly ``Content-Length`` bytes within the server's body deadline."""
        lengths = self.headers.get_all("Content-Length") or []
        if len(lengths) > 1:  # which one frames the body? (request smuggling) refuse both
            self.close_connection = True
            raise BadRequest(HTTPStatus.BAD_REQUEST,
                             f"{len(lengths)} Content-Length headers: one only")
        if self.headers.get("Transfer-Encoding") is not None:
            self.close_connection = True
            raise BadRequest(HTTPStatus.BAD_REQUEST, "Transfer-Encoding is not accepted: "
                             "send a Content-Length")
        text = self.headers.get("Content-Length")
        if text is None:
            raise BadRequest(HTTPStatus.LENGTH_REQUIRED, "a Content-Length header is required")
        try:
            length = int(text.strip())
        except ValueError:
            raise BadRequest(HTTPStatus.BAD_REQUEST,
                             f"Content-Length {text[:20]!r} is not a number") from None
        if not 0 < length <= MAX_BODY:
            raise BadRequest(HTTPStatus.REQUEST_ENTITY_TOO_LARGE if length > MAX_BODY
                             else HTTPStatus.BAD_REQUEST,
                             f"a body of 1 to {MAX_BODY} bytes is required, got {length}")
        deadline = time.monotonic() + self.server.body_timeout
        chunks: list[bytes] = []
        received = 0
        while received < length:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                break
            self.connection.settimeout(remaining)
            try:
                chunk = self.rfile.read1(length - received)
            except TimeoutError:
                break
            if not chunk:
                break
            chunks.append(chunk)
            received += len(chunk)
        if received < length:
            self.close_connection = True
            raise BadRequest(HTTPStatus.REQUEST_TIMEOUT,
                             f"the body ended after {received} of {length} bytes "
                             f"(within {self.server.body_timeout:g} s)")
        return b"".join(chunks)

    def read_json(self) -> Any:
        """The POST body parsed as JSON, within the size and depth caps."""
        data = self.read_body()
        depth = json_depth(data)
        if depth > MAX_DEPTH:
            raise BadRequest(HTTPStatus.BAD_REQUEST,
                             f"JSON nested {depth} levels deep (at most {MAX_DEPTH})")
        try:
            return json.loads(data, parse_constant=_refuse_constant)
        except (ValueError, RecursionError) as exc:
            raise BadRequest(HTTPStatus.BAD_REQUEST, f"bad request: not JSON ({exc})") from None

    # ------------------------------------------------------------------ dispatch
    def route(self, method: str, path: str, body: Any) -> tuple[int, Any, str | None,
                                                                 dict[str, str] | None]:
        """Answer one request; subclasses implement it."""
        raise BadRequest(HTTPStatus.NOT_FOUND, "not found")

    def _dispatch(self, method: str) -> None:
        try:
            self.check_host()
            body = None
            if method == "POST":
                self.check_same_origin()
                body = self.read_json()
            path = self.path.split("?", 1)[0]
            status, payload, kind, headers = self.route(method, path, body)
        except BadRequest as exc:
            self.send_refusal(exc)
            return
        except Exception as exc:  # a bug must not kill the server: report it, keep serving
            logger.exception("internal error on %s %s", method, self.path[:200])
            self.send_payload(HTTPStatus.INTERNAL_SERVER_ERROR, {"ok": False, "error": {
                "field": None, "message": f"internal error: {type(exc).__name__}: {exc}"}})
            return
        self.send_payload(status, payload, kind, headers)

    def do_GET(self) -> None:  # noqa: N802 - stdlib naming
        """Serve a GET."""
        self._dispatch("GET")

    def do_HEAD(self) -> None:  # noqa: N802 - stdlib naming
        """Serve a HEAD (as GET, without the body)."""
        self._dispatch("GET")

    def do_POST(self) -> None:  # noqa: N802 - stdlib naming
        """Serve a POST."""
        self._dispatch("POST")
