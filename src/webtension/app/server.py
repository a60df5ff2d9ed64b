"""The designer's local web server (standard library only; binds to 127.0.0.1).

Routes
------
``GET /``
    The page (``static/index.html``).
``GET /static/<file>``
    The page's script and style sheet, shipped inside the package (nothing from the internet).
``GET /api/defaults``
    ``{"defaults": {field: value}, "presets": {name: {field: value}}}``: the form's initial
    values and the starting points of the preset menu.
``POST /api/compute``
    Body: a JSON object of field values. Answer: ``{"ok": true, "frequency", "time",
    "spectrum", "metrics", "warnings", "elapsed_ms"}``, or, for bad input, HTTP 400 with
    ``{"ok": false, "error": {"field": NAME, "message": TEXT}}`` — the
    :class:`~webtension.errors.ParameterError` naming the form field.
``POST /api/tune``
    Body as for ``/api/compute``. Answer: ``{"ok": true, "values": {"kp": ..., "ki" or
    "kimc": ...}}``, the controller's gains tuned for ``max |S| <= 1.6``, or HTTP 400 with the
    reason no gains exist (``field`` ``"kp"``).
``POST /api/toml``
    Body as for ``/api/compute``. Answer: the design as a line TOML file that
    ``webtension simulate`` reads (``text/plain``), or the same 400 error.

Examples
--------
>>> import json, urllib.request
>>> server = DesignerServer(port=0)
>>> server.start()
>>> with urllib.request.urlopen(server.url + "api/defaults") as answer:
...     "L1" in json.load(answer)["defaults"]
True
>>> server.stop()
"""

from __future__ import annotations

import json
import threading
import time
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from importlib import resources
from typing import Any

from webtension.app import compute
from webtension.errors import ParameterError, WebtensionError

__all__ = ["HOST", "DesignerServer", "handle_compute", "handle_toml", "handle_tune"]

#: The only address the designer listens on: it is a local tool, never exposed to a network.
HOST = "127.0.0.1"

_CONTENT_TYPES = {
    ".html": "text/html; charset=utf-8",
    ".js": "text/javascript; charset=utf-8",
    ".css": "text/css; charset=utf-8",
    ".png": "image/png",
    ".svg": "image/svg+xml",
}
_MAX_BODY = 64 * 1024


def _error(exc: Exception) -> dict[str, Any]:
    field = exc.field if isinstance(exc, ParameterError) else None
    return {"ok": False, "error": {"field": field, "message": str(exc)}}


def handle_compute(values: dict[str, Any]) -> tuple[int, dict[str, Any]]:
    """Answer of ``POST /api/compute``: HTTP status and JSON body.

    Parameters
    ----------
    values : dict
        The form's field values.

    Examples
    --------
    >>> status, body = handle_compute({"L1": "0"})
    >>> status, body["error"]["field"]
    (400, 'L1')
    """
    start = time.perf_counter()
    try:
        result = compute.evaluate(compute.parse_design(values))
    except WebtensionError as exc:
        return int(HTTPStatus.BAD_REQUEST), _error(exc)
    result["ok"] = True
    result["elapsed_ms"] = round(1e3 * (time.perf_counter() - start), 1)
    return int(HTTPStatus.OK), result


def handle_toml(values: dict[str, Any]) -> tuple[int, dict[str, Any] | str]:
    """Answer of ``POST /api/tune``
    Body as for ``/api/compute``. Answer: ``{"ok": true, "values": {"kp": ..., "ki" or
    "kimc": ...}}``, the controller's gains tuned for ``max |S| <= 1.6``, or HTTP 400 with the
    reason no gains exist (``field`` ``"kp"``).
``POST /api/toml``: HTTP status and the TOML text (or a JSON error).

    Parameters
    ----------
    values : dict
        The form's field values.
    """
    try:
        return int(HTTPStatus.OK), compute.design_to_toml(compute.parse_design(values))
    except WebtensionError as exc:
        return int(HTTPStatus.BAD_REQUEST), _error(exc)


def handle_tune(values: dict[str, Any]) -> tuple[int, dict[str, Any]]:
    """Answer of ``POST /api/tune``: the controller's gains for ``max |S| <= 1.6``.

    Parameters
    ----------
    values : dict
        The form's field values.
    """
    try:
        design = compute.parse_design(values)
    except WebtensionError as exc:
        return int(HTTPStatus.BAD_REQUEST), _error(exc)
    try:
        return int(HTTPStatus.OK), {"ok": True, "values": compute.tune_gains(design)}
    except WebtensionError as exc:
        return int(HTTPStatus.BAD_REQUEST), {"ok": False, "error": {
            "field": "kp", "message": f"tuning: {exc}"}}


class _Handler(BaseHTTPRequestHandler):
    server_version = "webtension-designer"
    quiet = True

    def log_message(self, format: str, *args: Any) -> None:  # noqa: A002 - stdlib signature
        if not self.quiet:
            super().log_message(format, *args)

    def _send(self, status: int, body: bytes, content_type: str,
              extra: dict[str, str] | None = None) -> None:
        self.send_response(status)
        self.send_header("Content-Type", content_type)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", "no-store")
        for key, value in (extra or {}).items():
            self.send_header(key, value)
        self.end_headers()
        self.wfile.write(body)

    def _send_json(self, status: int, payload: dict[str, Any]) -> None:
        self._send(status, json.dumps(payload, allow_nan=False).encode(),
                   "application/json; charset=utf-8")

    def do_GET(self) -> None:  # noqa: N802 - stdlib naming
        path = self.path.split("?", 1)[0]
        if path == "/favicon.ico":
            self._send(HTTPStatus.NO_CONTENT, b"", "image/x-icon")
            return
        if path == "/api/defaults":
            self._send_json(HTTPStatus.OK, {"defaults": compute.DEFAULTS,
                                            "presets": compute.PRESETS})
            return
        name = "index.html" if path in ("/", "/index.html") else None
        if path.startswith("/static/"):
            name = path[len("/static/"):]
        static = resources.files("webtension.app") / "static"
        if name is None or "/" in name or name.startswith(".") or "." not in name:
            self._send(HTTPStatus.NOT_FOUND, b"not found", "text/plain; charset=utf-8")
            return
        asset = static / name
        suffix = name[name.rindex("."):]
        if not asset.is_file() or suffix not in _CONTENT_TYPES:
            self._send(HTTPStatus.NOT_FOUND, b"not found", "text/plain; charset=utf-8")
            return
        self._send(HTTPStatus.OK, asset.read_bytes(), _CONTENT_TYPES[suffix])

    def do_POST(self) -> None:  # noqa: N802 - stdlib naming
        path = self.path.split("?", 1)[0]
        if path not in ("/api/compute", "/api/toml", "/api/tune"):
            self._send(HTTPStatus.NOT_FOUND, b"not found", "text/plain; charset=utf-8")
            return
        try:
            length = int(self.headers.get("Content-Length", "0"))
            if not 0 < length <= _MAX_BODY:
                raise ValueError(f"a body of 1 to {_MAX_BODY} bytes, got {length}")
            values = json.loads(self.rfile.read(length))
            if not isinstance(values, dict):
                raise ValueError("a JSON object of field values")
        except ValueError as exc:
            self._send_json(HTTPStatus.BAD_REQUEST, {"ok": False, "error": {
                "field": None, "message": f"bad request: {exc}"}})
            return
        try:
            if path in ("/api/compute", "/api/tune"):
                status, body = (handle_compute if path == "/api/compute" else handle_tune)(values)
                self._send_json(status, body)
                return
            status, text = handle_toml(values)
        except Exception as exc:  # a bug must not kill the server: report it on the page
            self._send_json(HTTPStatus.INTERNAL_SERVER_ERROR, {"ok": False, "error": {
                "field": None, "message": f"internal error: {type(exc).__name__}: {exc}"}})
            return
        if isinstance(text, dict):
            self._send_json(status, text)
        else:
            self._send(status, text.encode(), "text/plain; charset=utf-8",
                       {"Content-Disposition": 'attachment; filename="design.toml"'})


class DesignerServer:
    """The designer's HTTP server on 127.0.0.1.

    Parameters
    ----------
    port : int
        TCP port; 0 picks a free one (see :attr:`port` after construction).
    quiet : bool
        Do not log each request on stderr.
    """

    def __init__(self, port: int = 8050, *, quiet: bool = True) -> None:
        if not (isinstance(port, int) and 0 <= port <= 65535):
            raise ParameterError("port", port, "an integer from 0 to 65535")
        handler = type("Handler", (_Handler,), {"quiet": quiet})
        try:
            self._httpd = ThreadingHTTPServer((HOST, port), handler)
        except OSError as exc:
            raise ParameterError("port", port, f"a free port ({exc.strerror})") from None
        self._httpd.daemon_threads = True
        self._thread: threading.Thread | None = None

    @property
    def port(self) -> int:
        """The port the server listens on."""
        return int(self._httpd.server_address[1])

    @property
    def url(self) -> str:
        """``http://127.0.0.1:PORT/``."""
        return f"http://{HOST}:{self.port}/"

    def warm_up(self) -> float:
        """Compute the default designs once (compiles the simulation kernels); returns seconds.

        The first computation of each kind compiles numba kernels (seconds); afterwards a
        parameter change takes tens of milliseconds.
        """
        start = time.perf_counter()
        for kind, controller in (("passive", "pi"), ("active", "pi"), ("active", "imc")):
            compute.evaluate(compute.parse_design(
                {**compute.DEFAULTS, "dancer": kind, "controller": controller}))
        return time.perf_counter() - start

    def serve_forever(self) -> None:
        """Serve in the calling thread until :meth:`stop` (or Ctrl-C)."""
        self._httpd.serve_forever(poll_interval=0.2)

    def start(self) -> None:
        """Serve in a background (daemon) thread."""
        self._thread = threading.Thread(target=self.serve_forever, name="webtension-app",
                                        daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """Stop serving and close the socket."""
        if self._thread is not None:
            self._httpd.shutdown()
            self._thread.join(timeout=5)
            self._thread = None
        self._httpd.server_close()
