"""Fuzzing the designer's HTTP server with hypothesis-generated bodies (issue 11 item 5).

The server runs in its own process on 127.0.0.1 (an ephemeral port) so that its stderr is
exactly what a user would see on the console. Every POST endpoint receives bodies that start
from a valid one and are then mutated: fields deleted, retyped, rescaled to 1e±300, given as
NaN/inf strings, nested, made huge; plus bodies that are not objects, not JSON, or not sent as
``application/json``. Asserted for every case:

- the answer arrives within a time limit (no hang) and is never a 500;
- a 400 is ``{"ok": false, "error": {...}}`` whose error names the field (or, for a body
  refused before the application sees it, says what is wrong with the body);
- a 200 carries only finite numbers (JSON numbers, numeric strings and TOML values);
- and, at the end, the server's stderr holds no traceback and the server still answers.
"""

from __future__ import annotations

import json
import math
import os
import re
import subprocess
import sys
import time
import tomllib
import urllib.error
import urllib.request
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fuzz_counts import case_key, record
from webtension.app import compute
from webtension.app._http import MAX_BODY

#: Seconds one request may take before it counts as a hang: a hang detector, not a speed
#: test. A /api/tune of the paper's line took 13-17 s on an idle core of this machine and
#: passed 30 s with two suites on 2 cores (2026-12-22; 3.7 s since the searches share their
#: verdicts, docs/architecture.md); the server's own body deadline is 10 s.
CASE_LIMIT_S = 90.0
#: Bodies per run: issue 21 asks for at least 500 distinct ones; hypothesis draws some bodies
#: more than once (520 examples gave 376 distinct), so it draws 760.
N_BODIES = 760

_SERVE = """
import sys
from webtension.app.server import DesignerServer
server = DesignerServer(port=0, body_timeout=5.0)
print(server.port, flush=True)
server.serve_forever()
"""


class Server:
    """A designer server in a child process; ``stderr`` is its console output."""

    def __init__(self, tmp: Path) -> None:
        self.stderr_path = tmp / "server-stderr.txt"
        env = {**os.environ, "PYTHONUNBUFFERED": "1"}
        self._stderr = self.stderr_path.open("w")
        self.proc = subprocess.Popen([sys.executable, "-c", _SERVE], stdout=subprocess.PIPE,
                                     stderr=self._stderr, text=True, env=env)
        assert self.proc.stdout is not None
        line = self.proc.stdout.readline()  # bounded: the child prints the port or exits
        if not line.strip().isdigit():
            self.stop()
            raise RuntimeError(f"server did not start: {self.stderr_path.read_text()}")
        self.port = int(line)
        self.url = f"http://127.0.0.1:{self.port}"

    def stderr(self) -> str:
        self._stderr.flush()
        return self.stderr_path.read_text(errors="replace")

    def stop(self) -> None:
        self.proc.terminate()
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(timeout=10)
        self._stderr.close()


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    srv = Server(tmp_path_factory.mktemp("fuzz-http"))
    yield srv
    srv.stop()


def post(server: Server, path: str, data: bytes, content_type: str | None
         ) -> tuple[int, str, bytes]:
    """POST raw bytes to 127.0.0.1; returns status, content type and body."""
    assert server.url.startswith("http://127.0.0.1:")
    headers = {} if content_type is None else {"Content-Type": content_type}
    request = urllib.request.Request(server.url + path, data=data, method="POST",
                                     headers=headers)
    try:
        with urllib.request.urlopen(request, timeout=CASE_LIMIT_S) as answer:
            return answer.status, answer.headers.get("Content-Type", ""), answer.read()
    except urllib.error.HTTPError as exc:
        return exc.code, exc.headers.get("Content-Type", ""), exc.read()
    except (urllib.error.URLError, ConnectionError) as exc:
        # A body over the cap is refused (413) before it is read, so the client may see its
        # upload reset instead of the answer; anything else is a failure.
        reason = getattr(exc, "reason", exc)
        if len(data) > MAX_BODY and isinstance(reason, ConnectionError):
            return 413, "application/json", b'{"ok": false, "error": {"field": null, ' \
                b'"message": "reset while uploading a body over the cap"}}'
        raise


class Case:
    """One request; its repr is short (hypothesis prints it for a failing example)."""

    def __init__(self, path: str, raw: bytes, kind: str | None, body: Any) -> None:
        self.path, self.raw, self.kind, self.body = path, raw, kind, body

    def __repr__(self) -> str:
        text = self.raw[:400].decode(errors="replace")
        more = f"... ({len(self.raw)} bytes)" if len(self.raw) > 400 else ""
        return f"Case({self.path!r}, {self.kind!r}, {text}{more})"


# ------------------------------------------------------------------------------ strategies

#: Values a mutated field may take: wrong types, extremes, non-finite spellings, nesting.
EXTREMES = ["1e300", "-1e300", "1e-300", "-1e-300", "0", "-0", "-1", "1e308", "2e308",
            "NaN", "nan", "inf", "-inf", "Infinity", "-Infinity", "1e999", " ", "", "0x10",
            "1_000", "1e3 m", "3 fpm", "12 lbf", "5 mil", "2 pli", "1 parsec", "☃", "\x00"]
field_value = st.one_of(
    st.sampled_from(EXTREMES),
    st.sampled_from([1e300, -1e300, 1e-300, -1e-300, 0, -1, 10**400, 2**63, True, False,
                     None]),
    st.floats(allow_nan=False, allow_infinity=False),
    st.integers(min_value=-10**30, max_value=10**30),
    st.text(max_size=40),
    st.builds(lambda n, c: c * n, st.sampled_from([1_000, 10_000, 60_000]),
              st.sampled_from(["9", "a", "1e300,"])),                       # huge strings
    st.lists(st.sampled_from(["1", 1.0, None]), max_size=4),
    st.fixed_dictionaries({"value": st.sampled_from(["1", "1e300", "nan"])}),
    st.recursive(st.just("1"), lambda inner: st.lists(inner, max_size=2), max_leaves=6),
)


def mutate(base: dict[str, Any], draw: st.DrawFn) -> dict[str, Any]:
    """Delete, retype or rescale some of ``base``'s fields; sometimes add unknown ones."""
    body = dict(base)
    keys = sorted(body)
    for key in draw(st.lists(st.sampled_from(keys), min_size=1, max_size=4, unique=True)):
        action = draw(st.sampled_from(["delete", "retype", "retype", "scale"]))
        if action == "delete":
            del body[key]
        elif action == "scale":
            try:
                number = float(str(body[key]))
            except ValueError:
                body[key] = draw(field_value)
            else:
                factor = draw(st.sampled_from([1e300, 1e-300, -1.0, 0.0, 1e6, 1e-6]))
                body[key] = repr(number * factor) if draw(st.booleans()) else number * factor
        else:
            body[key] = draw(field_value)
    if draw(st.integers(0, 9)) == 0:
        body[draw(st.text(max_size=12))] = draw(field_value)
    return body


DESIGNS = [compute.DEFAULTS, *compute.PRESETS.values()]
FORM_ENDPOINTS = ("/api/compute", "/api/tune", "/api/toml")


@st.composite
def request_case(draw: st.DrawFn) -> Case:
    """(path, raw body, content type, the parsed body or None when it is not JSON)."""
    # Weights: a tuning that succeeds costs ~0.5 s (a design search), so /api/tune gets 1 in
    # 13 cases; its valid bodies are tested in test_app_api.py.
    path = draw(st.sampled_from(["/api/compute"] * 3 + ["/api/toml"] * 3 + ["/api/line"] * 3
                                + ["/api/tune", "/api/jobs", "/api/jobs",
                                   "/api/jobs/job1/cancel"]))
    design = draw(st.sampled_from(DESIGNS))
    if path in FORM_ENDPOINTS:
        body: Any = mutate(design, draw)
    elif path == "/api/line":
        base = draw(st.sampled_from([
            {"builtin": "osu"}, {"builtin": "fife"}, {"design": design},
            {"builtin": "osu", "edit": {"table": "span", "name": "span1", "key": "length",
                                        "value": "1.0 m"}},
            {"text": "[line]\nname = 'x'\n", "filename": "x.toml"}]))
        body = mutate(base, draw)
        if "design" in body and isinstance(body["design"], dict) and draw(st.booleans()):
            body["design"] = mutate(body["design"], draw)
        if "edit" in body and isinstance(body["edit"], dict):
            body["edit"] = mutate(body["edit"], draw)
    elif path == "/api/jobs":
        # Always-invalid duration or design so that no background simulation is started
        # (two at most may run; a run is tested in test_app_api.py).
        body = {"design": mutate(design, draw) if draw(st.booleans()) else design,
                "duration": draw(st.sampled_from(["0", "-1", "1e300", "nan", "inf", "1e-300",
                                                  "", None, [], {}, True, "1e9 s", "x"]))}
        if draw(st.booleans()):
            body = mutate(body, draw)
    else:
        body = draw(field_value)
    shape = draw(st.sampled_from(["json"] * 12 + ["list", "scalar", "garbage", "nested",
                                                  "text/plain", "form", "untyped", "huge"]))
    kind: str | None = "application/json"
    if shape == "list":
        body = [body]
    elif shape == "scalar":
        body = draw(field_value)
    elif shape == "nested":
        for _ in range(draw(st.integers(2, 40))):
            body = {"design": body}
    elif shape == "huge":
        body = {**body, "pad": "9" * (MAX_BODY + 1)} if isinstance(body, dict) else body
    if shape == "garbage":
        raw = draw(st.sampled_from([b"{", b"NaN", b'{"L1": NaN}', b'{"L1": Infinity}',
                                    b"\xff\xfe\x00", b"[" * 5000, b'{"a":1}{"b":2}',
                                    b"{'L1': 1}", b"\x00" * 64]))
        return Case(path, raw, kind, None)
    raw = json.dumps(body).encode()
    if shape == "text/plain":
        kind = "text/plain"
    elif shape == "form":
        kind = "application/x-www-form-urlencoded"
    elif shape == "untyped":
        kind = None
    return Case(path, raw, kind, body)


# ------------------------------------------------------------------------------ checks

_NUMBER = re.compile(r"^\s*[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?\s*$|^\s*[-+]?(nan|inf|infinity)\s*$",
                     re.IGNORECASE)


def non_finite(value: Any, where: str = "") -> list[str]:
    """Paths in a decoded answer that hold a non-finite number (or a numeric string of one)."""
    if isinstance(value, bool) or value is None:
        return []
    if isinstance(value, int | float):
        return [] if math.isfinite(value) else [f"{where}={value!r}"]
    if isinstance(value, str):
        if _NUMBER.match(value) and not math.isfinite(float(value)):
            return [f"{where}={value!r}"]
        return []
    if isinstance(value, dict):
        return [bad for key, item in value.items() for bad in non_finite(item, f"{where}.{key}")]
    if isinstance(value, list):
        return [bad for i, item in enumerate(value) for bad in non_finite(item, f"{where}[{i}]")]
    return [f"{where}: unexpected {type(value).__name__}"]


def check_answer(path: str, body: Any, status: int, kind: str, raw: bytes) -> None:
    """The assertions of the module docstring for one answer."""
    assert status != 500, raw[:500]
    assert status in (200, 202, 400, 404, 408, 411, 413, 415, 429), (status, raw[:300])
    if status == 200 and path == "/api/toml":
        assert kind.startswith("text/plain"), kind
        doc = tomllib.loads(raw.decode())
        assert not non_finite(doc), non_finite(doc)
        return
    assert kind.startswith("application/json"), (status, kind, raw[:200])
    answer = json.loads(raw)  # the server never writes NaN/Infinity (json allow_nan=False)
    if status in (200, 202):
        assert answer.get("ok") is True, answer
        bad = non_finite(answer)
        assert not bad, (path, bad[:5])
        return
    error = answer["error"]
    assert answer["ok"] is False and isinstance(error["message"], str) and error["message"]
    assert "Traceback" not in error["message"]
    if status == 400 and isinstance(body, dict) and path in FORM_ENDPOINTS:
        # The application saw an object of fields: its error must say which field is wrong.
        # A body refused before the application parses it (depth, size, syntax) says so.
        named = error["field"] or re.match(r"JSON nested|bad request: not JSON|a body of",
                                           error["message"]) or next((k for k in body if isinstance(k, str) and k and
                                        re.search(rf"\b{re.escape(k)}\b", error["message"])),
                                       None)
        assert named, (path, error)


# ------------------------------------------------------------------------------ the fuzz


@settings(max_examples=N_BODIES, deadline=None, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                 HealthCheck.function_scoped_fixture])
@given(case=request_case())
def test_every_post_endpoint_survives_fuzzed_bodies(server: Server, case: Case) -> None:
    path, raw, kind, body = case.path, case.raw, case.kind, case.body
    key = case_key(path, raw, kind)
    start = time.monotonic()
    try:
        status, answer_kind, answer = post(server, path, raw, kind)
    except BaseException:
        record("HTTP bodies", key, "hang")  # no answer within the client's time limit
        raise
    if time.monotonic() - start >= CASE_LIMIT_S:
        record("HTTP bodies", key, "hang")
    try:
        check_answer(path, body, status, answer_kind, answer)
    except AssertionError:
        record("HTTP bodies", key, "traceback" if status == 500 else "wrong")
        raise
    record("HTTP bodies", key, "ok")
    assert time.monotonic() - start < CASE_LIMIT_S
    assert server.proc.poll() is None, server.stderr()
    console = server.stderr()
    assert "Traceback" not in console, console[-3000:]


def test_the_server_console_holds_no_traceback_and_still_serves(server: Server) -> None:
    # (Under xdist this may get its own server; the fuzz checks the console after each case.)
    status, kind, raw = post(server, "/api/compute", json.dumps(compute.DEFAULTS).encode(),
                             "application/json")
    assert status == 200, raw[:300]
    log = server.stderr()
    assert "Traceback" not in log and "Error" not in log, log[-3000:]


@pytest.mark.parametrize("value", [")", "(", "1 m)", "[", "10**400", 10**400])
def test_regression_values_that_gave_http_500(server: Server, value: Any) -> None:
    # Found by the fuzz above: pint's tokenizer raised TokenError on an unbalanced bracket and
    # float() an OverflowError on a huge integer; both reached the server as a 500.
    for path in ("/api/compute", "/api/jobs"):
        body = {**compute.DEFAULTS, "L1": value} if path == "/api/compute" else {
            "design": compute.DEFAULTS, "duration": value}
        status, _, raw = post(server, path, json.dumps(body).encode(), "application/json")
        error = json.loads(raw)["error"]
        assert status == 400 and error["field"] in ("L1", "sim_duration"), raw[:300]
