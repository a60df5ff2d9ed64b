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

import threading
import time
from http import HTTPStatus
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from webtension.app import compute, line_view, loop_views
from webtension.app._http import HOST, BadRequest, JsonRequestHandler, LocalHTTPServer
from webtension.app.experiments import ExperimentPresets
from webtension.app.jobs import JobManager, JobsBusy
from webtension.errors import ParameterError, WebtensionError

__all__ = ["HOST", "DesignerServer", "handle_compute", "handle_line", "handle_toml",
           "handle_tune"]

_CONTENT_TYPES = {
    ".html": "text/html; charset=utf-8",
    ".js": "text/javascript; charset=utf-8",
    ".css": "text/css; charset=utf-8",
    ".png": "image/png",
    ".svg": "image/svg+xml",
    ".txt": "text/plain; charset=utf-8",
}
#: Numerical failures deep inside a model for a combination of in-range values; answered as
#: bad input (400), never as a server error.
_NUMERIC_ERRORS = (ArithmeticError, ValueError, np.linalg.LinAlgError)


def _error(exc: Exception) -> dict[str, Any]:
    field = exc.field if isinstance(exc, ParameterError) else None
    return {"ok": False, "error": {"field": field, "message": str(exc)}}


def _numeric_error(exc: Exception) -> dict[str, Any]:
    return {"ok": False, "error": {"field": None, "message": (
        "the models cannot be evaluated for this combination of values "
        f"({type(exc).__name__}: {exc}); move the last value changed back towards its default")}}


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
    except _NUMERIC_ERRORS as exc:
        return int(HTTPStatus.BAD_REQUEST), _numeric_error(exc)
    result["ok"] = True
    result["elapsed_ms"] = round(1e3 * (time.perf_counter() - start), 1)
    return int(HTTPStatus.OK), result


def handle_toml(values: dict[str, Any]) -> tuple[int, dict[str, Any] | str]:
    """Answer of ``POST /api/toml``: HTTP status and the TOML text (or a JSON error).

    Parameters
    ----------
    values : dict
        The form's field values.
    """
    try:
        return int(HTTPStatus.OK), compute.design_to_toml(compute.parse_design(values))
    except WebtensionError as exc:
        return int(HTTPStatus.BAD_REQUEST), _error(exc)
    except _NUMERIC_ERRORS as exc:
        return int(HTTPStatus.BAD_REQUEST), _numeric_error(exc)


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
        return int(HTTPStatus.OK), {"ok": True, **compute.tune_relaxed(design)}
    except (WebtensionError, *_NUMERIC_ERRORS) as exc:
        return int(HTTPStatus.BAD_REQUEST), {"ok": False, "error": {
            "field": "kp", "message": f"tuning: {exc}"}}


def _static(name: str) -> tuple[bytes, str] | None:
    """An asset of the page: ``static/NAME`` or ``static/vendor/LIB/NAME`` (no other paths)."""
    parts = name.split("/")
    if not 1 <= len(parts) <= 3 or any(
            not p or p.startswith(".") or not all(c.isalnum() or c in "._-" for c in p)
            for p in parts):
        return None
    if len(parts) > 1 and parts[0] != "vendor":
        return None
    suffix = parts[-1][parts[-1].rfind("."):] if "." in parts[-1] else ""
    asset = resources.files("webtension.app").joinpath("static", *parts)
    if suffix not in _CONTENT_TYPES or not asset.is_file():
        return None
    return asset.read_bytes(), _CONTENT_TYPES[suffix]


_POST_ROUTES = {"/api/compute": handle_compute, "/api/tune": handle_tune,
                "/api/toml": handle_toml, "/api/loop": loop_views.handle_loop,
                "/api/sweep": loop_views.handle_sweep}


def _text_of(body: dict[str, Any]) -> tuple[str, str]:
    """The line TOML a request names: a built-in line, the form's design, or a text."""
    if "builtin" in body:
        name = str(body["builtin"])
        return line_view.builtin_text(name), f"{name}.toml"
    if "design" in body:
        values = body["design"]
        if not isinstance(values, dict):
            raise ParameterError("design", type(values).__name__, "an object of field values")
        return compute.design_to_toml(compute.parse_design(values)), "design.toml"
    return body.get("text", ""), str(body.get("filename") or "line.toml")


def handle_line(body: dict[str, Any]) -> tuple[int, dict[str, Any]]:
    """Answer of ``POST /api/line``: a line TOML drawn as its web path.

    Parameters
    ----------
    body : dict
        ``{"builtin": "osu"}``, ``{"design": {field: value}}`` or ``{"text": TOML,
        "filename": "my.toml"}``; with ``"edit": {"table", "name", "key", "value"}`` the value
        is changed first (through the schema, whose error names ``file.toml:LINE [table] key``).
    """
    try:
        text, filename = _text_of(body)
        edit = body.get("edit")
        if edit is not None:
            if not isinstance(edit, dict):
                raise ParameterError("edit", type(edit).__name__, "an object")
            text = line_view.edit_line(text, filename, str(edit.get("table", "")),
                                       str(edit.get("name", "")), str(edit.get("key", "")),
                                       edit.get("value", ""))
        return int(HTTPStatus.OK), line_view.describe_line(text, filename)
    except WebtensionError as exc:
        return int(HTTPStatus.BAD_REQUEST), _error(exc)


class _Handler(JsonRequestHandler):
    jobs: JobManager
    experiments: ExperimentPresets

    def _job_route(self, method: str, path: str, body: Any) -> tuple[int, Any, str | None,
                                                                     dict[str, str] | None]:
        """``POST /api/jobs`` starts, ``GET /api/jobs/ID`` reports, ``POST /api/jobs/ID/cancel``
        cancels, ``GET /api/jobs/ID/files/NAME`` downloads."""
        parts = path.strip("/").split("/")
        if method == "POST" and parts == ["api", "jobs"]:
            if not isinstance(body, dict) or not isinstance(body.get("design"), dict):
                raise BadRequest(HTTPStatus.BAD_REQUEST,
                                 'bad request: {"design": {field: value}, "duration": ...}')
            try:
                started = self.jobs.start(body["design"], body.get("duration", "60"),
                                          body.get("line"))
            except JobsBusy as exc:
                return HTTPStatus.TOO_MANY_REQUESTS, {"ok": False, "error": {
                    "field": None, "message": str(exc)}}, None, None
            except WebtensionError as exc:
                return HTTPStatus.BAD_REQUEST, _error(exc), None, None
            return HTTPStatus.ACCEPTED, {"ok": True, **started.status()}, None, None
        job = self.jobs.get(parts[2]) if len(parts) >= 3 else None
        if job is None:
            raise BadRequest(HTTPStatus.NOT_FOUND, "no such job")
        if method == "POST" and parts[3:] == ["cancel"]:
            self.jobs.cancel(job.id)
            return HTTPStatus.OK, {"ok": True, **job.status()}, None, None
        if method == "GET" and len(parts) == 3:
            return HTTPStatus.OK, {"ok": True, **job.status()}, None, None
        if method == "GET" and len(parts) == 5 and parts[3] == "files" \
                and parts[4] in job.files and job.folder is not None:
            kind = {"csv": "text/csv; charset=utf-8", "json": "application/json",
                    "toml": "text/plain; charset=utf-8"}[parts[4].rsplit(".", 1)[1]]
            return HTTPStatus.OK, (job.folder / parts[4]).read_bytes(), kind, {
                "Content-Disposition": f'attachment; filename="{parts[4]}"'}
        raise BadRequest(HTTPStatus.NOT_FOUND, "not found")

    def route(self, method: str, path: str, body: Any) -> tuple[int, Any, str | None,
                                                                 dict[str, str] | None]:
        if path == "/api/jobs" or path.startswith("/api/jobs/"):
            return self._job_route(method, path, body)
        if method == "GET" and path == "/api/experiments":
            return HTTPStatus.OK, self.experiments.status(), None, None
        if method == "GET" and path == "/api/lines":
            return HTTPStatus.OK, {"lines": line_view.list_lines()}, None, None
        if method == "POST" and path == "/api/line":
            if not isinstance(body, dict):
                raise BadRequest(HTTPStatus.BAD_REQUEST, "bad request: a JSON object")
            status, drawn = handle_line(body)
            return status, drawn, None, None
        if method == "GET":
            if path == "/favicon.ico":
                return HTTPStatus.NO_CONTENT, b"", "image/x-icon", None
            if path == "/api/defaults":
                return HTTPStatus.OK, {"defaults": compute.DEFAULTS,
                                       "presets": compute.PRESETS}, None, None
            name = "index.html" if path in ("/", "/index.html") else (
                path[len("/static/"):] if path.startswith("/static/") else None)
            found = _static(name) if name else None
            if found is None:
                raise BadRequest(HTTPStatus.NOT_FOUND, "not found")
            return HTTPStatus.OK, found[0], found[1], None
        handler = _POST_ROUTES.get(path)
        if handler is None:
            raise BadRequest(HTTPStatus.NOT_FOUND, "not found")
        if not isinstance(body, dict):
            raise BadRequest(HTTPStatus.BAD_REQUEST, "bad request: a JSON object of field values")
        status, answer = handler(body)
        if isinstance(answer, str):
            return status, answer, "text/plain; charset=utf-8", {
                "Content-Disposition": 'attachment; filename="design.toml"'}
        return status, answer, None, None


class DesignerServer:
    """The designer's HTTP server on 127.0.0.1.

    Parameters
    ----------
    port : int
        TCP port; 0 picks a free one (see :attr:`port` after construction).
    quiet : bool
        Do not log each request (logger ``webtension.app``).
    body_timeout : float
        Seconds a client has to send its request; a slower or shorter body gets 408.
    calibrate : bool
        Compute the paper's experiments' calibrated presets in the background
        (``GET /api/experiments``; tens of seconds of one core, once).
    report : str or Path, optional
        A ``webtension reproduce`` output directory whose ``summary.json`` the presets'
        numbers are read from (:class:`~webtension.app.experiments.ExperimentPresets`).
    """

    def __init__(self, port: int = 8050, *, quiet: bool = True,
                 body_timeout: float = 10.0, calibrate: bool = True,
                 report: str | Path | None = None) -> None:
        if not (isinstance(port, int) and 0 <= port <= 65535):
            raise ParameterError("port", port, "an integer from 0 to 65535")
        self.jobs = JobManager()
        self.experiments = ExperimentPresets(enabled=calibrate, report=report)
        handler = type("Handler", (_Handler,), {"quiet": quiet, "jobs": self.jobs,
                                                "experiments": self.experiments})
        try:
            self._httpd = LocalHTTPServer(port, handler, body_timeout=body_timeout)
        except OSError as exc:
            raise ParameterError("port", port, f"a free port ({exc.strerror})") from None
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
        self.jobs.close()
