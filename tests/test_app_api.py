"""The designer's JSON API (``webtension app``), tested over real HTTP without a browser."""

from __future__ import annotations

import json
import math
import re
import socket
import subprocess
import sys
import urllib.error
import urllib.request
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import control
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from webtension.app import compute
from webtension.app.server import HOST, DesignerServer
from webtension.errors import ParameterError

STATIC = Path(compute.__file__).parent / "static"
EA = float(compute.DEFAULTS["ea"])


@pytest.fixture(scope="module")
def server() -> Iterator[DesignerServer]:
    srv = DesignerServer(port=0, calibrate=False)
    srv.start()
    yield srv
    srv.stop()


def _get(server: DesignerServer, path: str) -> tuple[int, str, bytes]:
    with urllib.request.urlopen(server.url + path, timeout=30) as answer:
        return answer.status, answer.headers["Content-Type"], answer.read()


def _post(server: DesignerServer, path: str, body: Any) -> tuple[int, Any]:
    data = body if isinstance(body, bytes) else json.dumps(body).encode()
    request = urllib.request.Request(server.url + path, data=data, method="POST",
                                     headers={"Content-Type": "application/json"})
    try:
        with urllib.request.urlopen(request, timeout=60) as answer:
            raw, status, kind = answer.read(), answer.status, answer.headers["Content-Type"]
    except urllib.error.HTTPError as exc:
        raw, status, kind = exc.read(), exc.code, exc.headers["Content-Type"]
    return status, (json.loads(raw) if kind.startswith("application/json") else raw.decode())


def _compute(server: DesignerServer, **changes: str) -> tuple[int, Any]:
    return _post(server, "api/compute", {**compute.DEFAULTS, **changes})


# ------------------------------------------------------------------------------ serving


def test_binds_to_loopback_only(server: DesignerServer) -> None:
    assert HOST == "127.0.0.1"
    assert server.url.startswith("http://127.0.0.1:")
    assert server._httpd.server_address[0] == "127.0.0.1"


def test_page_and_assets_are_served_and_offline(server: DesignerServer) -> None:
    status, kind, body = _get(server, "")
    assert status == 200 and kind.startswith("text/html")
    html = body.decode()
    assert '<script src="/static/app.js">' in html and "/static/app.css" in html
    for name, kind_prefix in (("app.js", "text/javascript"), ("app.css", "text/css")):
        status, kind, _ = _get(server, f"static/{name}")
        assert status == 200 and kind.startswith(kind_prefix)
    # No CDN, no web font, no remote anything: the only URLs allowed are the SVG namespace and
    # the vendored library's home page in its licence comment (never loaded).
    allowed = {"http://www.w3.org/2000/svg", "https://github.com/leeoniya/uPlot"}
    for path in STATIC.rglob("*"):
        if not path.is_file() or path.suffix not in (".html", ".js", ".css"):
            continue
        urls = set(re.findall(r"(?:https?:)?//[A-Za-z0-9.-]+\.[a-z]{2,}[^\s\"')]*",
                              path.read_text()))
        assert urls <= allowed, (path.name, urls)


def test_unknown_paths_are_404(server: DesignerServer) -> None:
    for path in ("static/../server.py", "static/nope.js", "api/nothing", "static/.hidden"):
        with pytest.raises(urllib.error.HTTPError) as info:
            _get(server, path)
        assert info.value.code == 404


def test_defaults_cover_every_form_field(server: DesignerServer) -> None:
    _, _, body = _get(server, "api/defaults")
    defaults = json.loads(body)["defaults"]
    assert defaults == compute.DEFAULTS
    html = (STATIC / "index.html").read_text()
    fields = set(re.findall(r'data-field="([^"]+)"', html))
    radios = set(re.findall(r'type="radio" name="([^"]+)"', html))
    assert fields | radios == set(defaults)


def test_presets_compute_and_reject_nothing(server: DesignerServer) -> None:
    _, _, body = _get(server, "api/defaults")
    presets = json.loads(body)["presets"]
    assert len(presets) >= 4 and compute.DEFAULTS in presets.values()
    for name, values in presets.items():
        assert set(values) == set(compute.DEFAULTS), name
        status, result = _post(server, "api/compute", values)
        assert status == 200, (name, result)
        if result["kind"] == "active":
            # Stable, or the page says why not: the paper's PI on eq. (9) leaves a mode of over
            # an hour carrying nearly all of a step disturbance (the settling rule).
            metrics = result["metrics"]
            assert metrics["stable"] is True or (
                "does not settle" in metrics["stability_note"] and "PI" in name), name
            # Margins are shown unless a pole is on or outside the unit circle.
            assert metrics["gain_margin_db"] is not None, name
    fife = next(v for k, v in presets.items() if k.startswith("Fife"))
    assert float(fife["L2"]) < 2 * float(fife["L1"])


def test_port_validation() -> None:
    with pytest.raises(ParameterError, match="port"):
        DesignerServer(port=70000)
    with socket.socket() as busy:
        busy.bind((HOST, 0))
        busy.listen()
        with pytest.raises(ParameterError, match="a free port"):
            DesignerServer(port=busy.getsockname()[1])


# ------------------------------------------------------------------------------ physics shown


def test_passive_attenuation_is_eq_22(server: DesignerServer) -> None:
    status, body = _compute(server, dancer="passive", mass="2.0", spring="800", damping="40")
    assert status == 200 and body["ok"] and body["kind"] == "passive"
    freq = np.array(body["frequency"]["x"], dtype=float)
    r_page = np.array(body["frequency"]["series"][0]["values"], dtype=float)
    # Closed form (20)-(22), computed here from the raw numbers.
    k1, k2 = EA / 1.2, EA / 1.0
    s = 2j * np.pi * freq
    q = 2.0 * s**2 + 40.0 * s + 800.0
    np.testing.assert_allclose(r_page, np.abs(q / (q + k1 + k2)), rtol=1e-4)
    m = body["metrics"]
    assert m["low_frequency_ratio"] == pytest.approx(800 / (800 + k1 + k2), rel=1e-9)
    assert m["resonance_hz"] == pytest.approx(math.sqrt((800 + k1 + k2) / 2.0) / (2 * math.pi))
    assert m["fundamental_hz"] == pytest.approx(0.284 / 0.38)
    for plot in ("frequency", "time", "spectrum"):
        for series in body[plot]["series"]:
            assert len(series["values"]) == len(body[plot]["x"])


def test_spectrum_peak_is_at_the_disturbance(server: DesignerServer) -> None:
    _, body = _compute(server, disturbance="frequency", freq_hz="1.5", duration="20")
    spec = body["spectrum"]
    freq = np.array(spec["x"], dtype=float)
    locked = np.array(spec["series"][1]["values"], dtype=float)
    assert freq[np.argmax(locked)] == pytest.approx(1.5, abs=0.11)  # 0.1 Hz bins
    # The trace's amplitude at f0 is the one the metrics report.
    assert body["metrics"]["amplitude_locked_N"] == pytest.approx(locked.max(), rel=0.1)


def test_units_are_accepted_in_fields(server: DesignerServer) -> None:
    _, with_units = _compute(server, speed="200 fpm", L1="47.24409 in")
    _, si = _compute(server, speed=str(200 * 0.3048 / 60), L1="1.2")
    assert with_units["metrics"]["fundamental_hz"] == pytest.approx(
        si["metrics"]["fundamental_hz"], rel=1e-9)
    assert with_units["metrics"]["K1_N_per_m"] == pytest.approx(si["metrics"]["K1_N_per_m"],
                                                                rel=1e-6)


def test_imc_time_response_matches_its_sensitivity(server: DesignerServer) -> None:
    """The simulated reduction at f0 equals |S(e^{jωT})| of the sampled loop, built here."""
    kp, kimc, ts = 1e-4, 1e-4, 1e-3
    status, body = _compute(server, dancer="active", controller="imc", kp=str(kp),
                            kimc=str(kimc), imc_freq_hz="auto", sample_period=str(ts),
                            duration="30")
    assert status == 200 and body["metrics"]["stable"] is True
    m = body["metrics"]
    f0 = m["fundamental_hz"]
    ratio_sim = m["amplitude_dancer_N"] / m["amplitude_locked_N"]

    from webtension.model.paper_active import active_transfer_functions
    from webtension.model.presets import osu_section

    wb = 2 * np.pi * 7.0
    plant = control.series(control.tf([wb], [1, wb]),
                           active_transfer_functions(osu_section())["U_to_T2"])
    plant_d = control.c2d(control.ss(plant), ts, method="zoh")
    wt = 2 * np.pi * f0 * ts
    # Eq. (26): Kp + K_imc sin(wT) z^-1 / (1 - 2 cos(wT) z^-1 + z^-2), at a point off its pole.
    f_check = 0.9 * f0
    z = np.exp(2j * np.pi * f_check * ts)
    c = kp + kimc * np.sin(wt) / z / (1 - 2 * np.cos(wt) / z + 1 / z**2)
    sens_check = 1 / (1 + c * plant_d(z))
    freq = np.array(body["frequency"]["x"], dtype=float)
    sens_page = np.array(body["frequency"]["series"][0]["values"], dtype=float)
    assert np.interp(f_check, freq, sens_page) == pytest.approx(abs(sens_check), rel=0.03)
    # At f0 the internal model rejects the disturbance (|S| = 0): the simulation, after its
    # transient, is left with a few percent.
    assert ratio_sim < 0.1
    assert m["reduction_percent"] == pytest.approx(100 * (1 - ratio_sim))


def test_physical_model_has_no_rhp_zero(server: DesignerServer) -> None:
    _, paper = _compute(server, dancer="active", L2="3.0", model="paper")
    _, physical = _compute(server, dancer="active", L2="3.0", model="physical")
    assert paper["metrics"]["non_minimum_phase"] is True
    assert paper["metrics"]["rhp_zeros"][0][0] > 0
    assert physical["metrics"]["non_minimum_phase"] is False


@pytest.mark.parametrize("controller", ["pi", "imc"])
def test_tuned_gains_meet_the_bound(server: DesignerServer, controller: str) -> None:
    values = {**compute.DEFAULTS, "dancer": "active", "controller": controller}
    status, tuned = _post(server, "api/tune", values)
    assert status == 200 and tuned["ok"], tuned
    if controller == "pi":
        # On the paper's model no PI within any bound of the ladder settles on the line's time
        # scale: the tuner relaxes to the best reachable design (max|S| <= 1.6, poles inside the
        # unit circle), says which rule it dropped and the mode that is left.
        assert tuned["met"] is False and tuned["settles"] is False
        assert tuned["max_sensitivity"] == 1.6
        assert set(tuned["values"]) == {"kp", "ki"}
        assert "best reachable" in tuned["note"] and "settle within" in tuned["note"]
        assert "carries" in tuned["note"]
        status, body = _post(server, "api/compute", {**values, **tuned["values"]})
        assert status == 200 and body["metrics"]["peak_sensitivity"] <= 1.6 * (1 + 1e-3)
        return
    assert tuned["met"] is True and tuned["note"] == ""
    assert set(tuned["values"]) == ({"kp", "ki"} if controller == "pi" else {"kp", "kimc"})
    status, body = _post(server, "api/compute", {**values, **tuned["values"]})
    assert status == 200
    assert body["metrics"]["stable"] is True
    assert body["metrics"]["peak_sensitivity"] <= 1.6 * (1 + 1e-3)
    # The page's |S| on its own grid respects the bound too.
    assert max(v for v in body["frequency"]["series"][0]["values"] if v is not None) <= 1.61


def test_impossible_tuning_says_why(server: DesignerServer) -> None:
    status, body = _post(server, "api/tune", {**compute.DEFAULTS, "dancer": "active",
                                              "controller": "pi", "model": "physical"})
    # Not an input error: the design is valid, no gains of this controller can stabilise it.
    assert status == 200 and body["values"] == {} and body["met"] is False, body
    assert body["max_sensitivity"] is None and "s = 0" in body["note"]


# ------------------------------------------------------------------------------ warnings


def _codes(body: dict[str, Any]) -> list[str]:
    return [w["code"] for w in body["warnings"]]


@pytest.mark.parametrize("dancer", ["passive", "active"])
def test_span_ratio_warning_appears_and_disappears(server: DesignerServer, dancer: str) -> None:
    _, bad = _compute(server, dancer=dancer, L1="1.0", L2="2.5")
    warning = next(w for w in bad["warnings"] if w["code"] == "span_ratio")
    assert warning["field"] == "L2" and "2·L1" in warning["message"]
    _, good = _compute(server, dancer=dancer, L1="1.0", L2="1.9")
    assert "span_ratio" not in _codes(good)


def test_resonance_in_band_warning(server: DesignerServer) -> None:
    f0 = 0.284 / 0.38
    k_total = 400 + EA / 1.2 + EA / 1.0
    mass = k_total / (2 * np.pi * f0) ** 2  # puts the resonance exactly on f0
    _, body = _compute(server, mass=f"{mass:.6g}")
    assert body["metrics"]["resonance_hz"] == pytest.approx(f0, rel=1e-4)
    assert "resonance_in_band" in _codes(body)
    _, default = _compute(server)
    assert "resonance_in_band" not in _codes(default)


def test_stroke_and_actuator_warnings(server: DesignerServer) -> None:
    _, body = _compute(server, stroke="0.1 mm")
    assert "stroke" in _codes(body)
    peak = body["metrics"]["peak_displacement_m"]
    _, roomy = _compute(server, stroke=f"{4 * peak:.6g}")
    assert "stroke" not in _codes(roomy)
    _, active = _compute(server, dancer="active", controller="imc", max_velocity="2e-3",
                         bandwidth_hz="0.5", amplitude="50")
    assert {"velocity", "bandwidth"} <= set(_codes(active)), active
    assert active["metrics"]["peak_velocity_m_s"] > 2e-3


def test_unstable_gains_are_reported(server: DesignerServer) -> None:
    status, body = _compute(server, dancer="active", controller="pi", kp="0.05", ki="0.1")
    assert status == 200
    assert body["metrics"]["stable"] is False
    assert "unstable" in _codes(body)


def test_the_banner_says_which_kind_of_instability() -> None:
    # Growing, on the unit circle, or inside it but not settling: three different messages.
    assert "lower the gains" in compute._unstable_message(1.01)
    assert "marginally stable" in compute._unstable_message(1.0)
    assert "does not settle" in compute._unstable_message(0.9999998)


def test_a_loop_that_does_not_settle_is_named_so(server: DesignerServer) -> None:
    status, body = _compute(server, dancer="active", controller="pi", kp="5e-4", ki="2e-3")
    assert status == 200 and body["metrics"]["stable"] is False
    assert "does not settle" in body["metrics"]["stability_note"]
    banner = next(w for w in body["warnings"] if w["code"] == "unstable")
    assert "does not settle" in banner["message"]
    assert body["metrics"]["gain_margin_db"] is not None  # inside the unit circle: true margins


@settings(max_examples=8, deadline=None)
@given(l1=st.floats(0.3, 3.0), l2=st.floats(0.3, 6.0), speed=st.floats(0.1, 5.0),
       kind=st.sampled_from(["passive", "active"]), model=st.sampled_from(["paper", "physical"]))
def test_span_warning_iff_l2_exceeds_twice_l1(l1: float, l2: float, speed: float, kind: str,
                                              model: str) -> None:
    body = compute.evaluate(compute.parse_design({
        **compute.DEFAULTS, "L1": repr(l1), "L2": repr(l2), "speed": repr(speed),
        "dancer": kind, "model": model}))
    assert ("span_ratio" in _codes(body)) == (l2 > 2 * l1)
    # The paper's model has its right-half-plane zero exactly then; the physical one never.
    assert body["metrics"]["non_minimum_phase"] == (model == "paper" and l2 > 2 * l1)
    json.dumps(body, allow_nan=False)  # what the server sends must be strict JSON


# ------------------------------------------------------------------------------ bad input


@pytest.mark.parametrize(("field", "value"), [
    ("L1", "-1"), ("L1", "abc"), ("L2", ""), ("mass", "0"), ("speed", "3 kg"),
    ("circumference", "0"), ("amplitude", "-2"), ("harmonics", "20"), ("duration", "1e6"),
    ("sample_period", "1"), ("dancer", "rocket"), ("ea", "-5"), ("inertia", "nan"),
    ("bandwidth_hz", "0"), ("kp", "x"),
])
def test_bad_field_names_the_field(server: DesignerServer, field: str, value: str) -> None:
    changes = {field: value}
    if field in ("bandwidth_hz", "kp"):
        changes["dancer"] = "active"
    status, body = _compute(server, **changes)
    assert status == 400 and body["ok"] is False
    assert body["error"]["field"] == field
    assert field in body["error"]["message"]


def test_material_web_fields_are_validated(server: DesignerServer) -> None:
    status, body = _compute(server, web_input="material", thickness="-1 mil")
    assert status == 400 and body["error"]["field"] == "thickness"
    status, body = _compute(server, web_input="material", modulus="4 GPa", width="6 in",
                            thickness="2 mil")
    assert status == 200
    assert body["metrics"]["EA_N"] == pytest.approx(4e9 * 0.1524 * 2 * 25.4e-6, rel=1e-9)


def test_malformed_requests(server: DesignerServer) -> None:
    status, body = _post(server, "api/compute", b"{not json")
    assert status == 400 and body["error"]["field"] is None
    status, body = _post(server, "api/compute", [1, 2])
    assert status == 400 and "JSON object" in body["error"]["message"]


# ------------------------------------------------------------------------------ TOML


@pytest.mark.parametrize("dancer", ["passive", "active"])
def test_saved_toml_loads_as_a_line(server: DesignerServer, dancer: str, tmp_path: Path) -> None:
    from webtension.sim import load_line

    status, text = _post(server, "api/toml", {**compute.DEFAULTS, "dancer": dancer,
                                              "L1": "1.3", "L2": "0.9", "mass": "4",
                                              "speed": "1.016", "harmonics": "2"})
    assert status == 200 and isinstance(text, str)
    path = tmp_path / "design.toml"
    path.write_text(text)
    line = load_line(str(path))
    spans = {span.name: span.length for span in line.spans}
    assert spans["L1"] == pytest.approx(1.3) and spans["L2"] == pytest.approx(0.9)
    assert line.settings.speed == pytest.approx(1.016)
    assert line.settings.tension == pytest.approx(36.5)
    dancer_element = next(e for e in line.elements if e.kind == "dancer")
    assert dancer_element.dancer is not None
    assert dancer_element.dancer.mass == pytest.approx(4.0)
    ecc = next(e for e in line.elements if e.name == "ecc")
    assert 2 * np.pi * ecc.radius == pytest.approx(0.38)  # the out-of-round circumference
    if dancer == "active":
        assert dancer_element.dancer.actuator is not None
        assert line.control is not None and line.control.actuator == "dancer"
    else:
        assert dancer_element.dancer.stiffness == pytest.approx(400.0)
        assert dancer_element.dancer.actuator is None


def test_saved_toml_runs_with_webtension_simulate(server: DesignerServer, tmp_path: Path,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    """The command written at the top of the file runs the line (exit code 0)."""
    from webtension.cli import main as cli_main

    assert "webtension.cli.simulate" in cli_main.COMMAND_MODULES
    status, text = _post(server, "api/toml", {**compute.DEFAULTS, "disturbance": "frequency",
                                              "freq_hz": "2", "duration": "2"})
    assert status == 200
    command = next(line for line in text.splitlines() if line.startswith("# Run it: "))
    args = command.removeprefix("# Run it: ").split()
    assert args[:3] == ["webtension", "simulate", "design.toml"]
    (tmp_path / "design.toml").write_text(text)
    code = cli_main.run(["simulate", str(tmp_path / "design.toml"), *args[3:], "--no-progress",
                         "--out", str(tmp_path / "run")])
    assert code == 0
    out = capsys.readouterr().out
    assert "L2" in out and (tmp_path / "run").is_dir()


def test_toml_of_bad_input_is_an_error(server: DesignerServer) -> None:
    status, body = _post(server, "api/toml", {**compute.DEFAULTS, "L2": "-3"})
    assert status == 400 and body["error"]["field"] == "L2"


# ------------------------------------------------------------------------------ CLI


def test_cli_port_in_use_exits_2(capsys: pytest.CaptureFixture[str]) -> None:
    from webtension.cli.main import main

    with socket.socket() as busy:
        busy.bind((HOST, 0))
        busy.listen()
        with pytest.raises(SystemExit) as info:
            main(["app", "--port", str(busy.getsockname()[1]), "--no-browser"])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "port" in err


def test_cli_serves_the_page() -> None:
    process = subprocess.Popen(
        [sys.executable, "-m", "webtension", "app", "--port", "0", "--no-browser"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert process.stdout is not None
        url = None
        for _ in range(5):
            line = process.stdout.readline()
            found = re.search(r"http://127\.0\.0\.1:\d+/", line)
            if found:
                url = found.group(0)
                break
        assert url is not None, process.stderr.read() if process.stderr else ""
        with urllib.request.urlopen(url, timeout=30) as answer:
            assert b"dancer designer" in answer.read()
    finally:
        process.terminate()
        process.wait(timeout=10)


# ------------------------------------------------------------------------------ hardening
# Hostile and broken requests, all sent to 127.0.0.1 with bounded loops and timeouts.


def _raw(server: DesignerServer, request: bytes, *, timeout: float = 30.0) -> tuple[int, bytes]:
    """Send raw bytes, read the whole answer; (status, body)."""
    with socket.create_connection((HOST, server.port), timeout=timeout) as sock:
        sock.sendall(request)
        chunks = []
        while True:
            chunk = sock.recv(65536)
            if not chunk:
                break
            chunks.append(chunk)
    answer = b"".join(chunks)
    head, _, body = answer.partition(b"\r\n\r\n")
    return int(head.split()[1]), body


def _request(method: str, path: str, headers: dict[str, str], body: bytes = b"") -> bytes:
    lines = [f"{method} {path} HTTP/1.1", *(f"{k}: {v}" for k, v in headers.items())]
    if body and "Content-Length" not in headers:
        lines.append(f"Content-Length: {len(body)}")
    return ("\r\n".join(lines) + "\r\n\r\n").encode() + body


def _host(server: DesignerServer) -> str:
    return f"127.0.0.1:{server.port}"


@pytest.mark.parametrize("host", ["evil.example.com", "", "127.0.0.1", "127.0.0.1:1",
                                  "localhost.evil.example.com:{port}"])
def test_foreign_host_is_refused(server: DesignerServer, host: str) -> None:
    """DNS rebinding: a page of another name resolving to 127.0.0.1 gets nothing."""
    headers = {"Host": host.format(port=server.port)} if host else {}
    status, body = _raw(server, _request("GET", "/api/defaults", headers))
    assert status == 403 and b"Host" in body
    status, _ = _raw(server, _request("POST", "/api/compute", {
        **headers, "Content-Type": "application/json"}, b"{}"))
    assert status == 403


@pytest.mark.parametrize("host", ["127.0.0.1:{port}", "localhost:{port}", "LOCALHOST:{port}"])
def test_own_host_is_served(server: DesignerServer, host: str) -> None:
    status, body = _raw(server, _request("GET", "/api/defaults",
                                         {"Host": host.format(port=server.port)}))
    assert status == 200 and b"defaults" in body


@pytest.mark.parametrize(("headers", "status"), [
    ({"Origin": "http://evil.example.com"}, 403),
    ({"Origin": "null"}, 403),
    ({"Origin": "http://127.0.0.1:1"}, 403),
    ({"Sec-Fetch-Site": "cross-site"}, 403),
    ({"Content-Type": "text/plain"}, 415),
    ({"Content-Type": "application/x-www-form-urlencoded"}, 415),
    ({"Content-Type": None}, 415),
    ({"Origin": "http://127.0.0.1:{port}", "Sec-Fetch-Site": "same-origin"}, 200),
    ({"Origin": "http://localhost:{port}"}, 200),
])
def test_cross_origin_posts_are_refused(server: DesignerServer, headers: dict[str, Any],
                                        status: int) -> None:
    sent = {"Host": _host(server), "Content-Type": "application/json"}
    for key, value in headers.items():
        if value is None:
            sent.pop(key)
        else:
            sent[key] = value.format(port=server.port)
    got, body = _raw(server, _request("POST", "/api/tune", sent,
                                      json.dumps({"dancer": "active",
                                                  "controller": "imc"}).encode()))
    assert got == status, body
    if status != 200:
        assert json.loads(body)["ok"] is False


def test_fifty_concurrent_clients_are_all_served(server: DesignerServer) -> None:
    """50 clients connect at once (a barrier), half GET, half POST a design: no resets."""
    import threading

    barrier = threading.Barrier(50, timeout=30)
    results: list[Any] = []
    lock = threading.Lock()
    design = json.dumps({**compute.DEFAULTS, "duration": "2", "freq_hz": "2",
                         "disturbance": "frequency"}).encode()

    def client(i: int) -> None:
        try:
            sock = socket.create_connection((HOST, server.port), timeout=60)
            barrier.wait()
            with sock:
                if i % 2:
                    sock.sendall(_request("GET", "/api/defaults", {"Host": _host(server)}))
                else:
                    sock.sendall(_request("POST", "/api/compute", {
                        "Host": _host(server), "Content-Type": "application/json"}, design))
                data = b""
                while chunk := sock.recv(65536):
                    data += chunk
            outcome: Any = int(data.split()[1])
        except Exception as exc:  # a reset shows up here
            outcome = repr(exc)
        with lock:
            results.append(outcome)

    threads = [threading.Thread(target=client, args=(i,)) for i in range(50)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(timeout=120)
    assert results == [200] * 50, results


def test_short_body_times_out_without_holding_the_server() -> None:
    """Content-Length larger than the body: 408 after the body timeout, and in the meantime
    (with more stalled clients than worker threads) the server keeps answering."""
    import time

    from webtension.app._http import WORKERS

    srv = DesignerServer(port=0, body_timeout=1.0)
    srv.start()
    stalled = []
    try:
        start = time.monotonic()
        for _ in range(WORKERS + 4):
            sock = socket.create_connection((HOST, srv.port), timeout=30)
            sock.sendall(_request("POST", "/api/compute", {
                "Host": _host(srv), "Content-Type": "application/json",
                "Content-Length": "5000"}, b'{"L1": '))
            stalled.append(sock)
        status, _ = _raw(srv, _request("GET", "/api/defaults", {"Host": _host(srv)}))
        assert status == 200
        for sock in stalled:
            data = b""
            while chunk := sock.recv(65536):
                data += chunk
            assert int(data.split()[1]) == 408 and b"5000" in data
        assert time.monotonic() - start < 20
        # A client that sends nothing at all is dropped after the timeout too.
        with socket.create_connection((HOST, srv.port), timeout=10) as idle:
            assert idle.recv(100) == b""  # closed by the server, not by this 10 s timeout
    finally:
        for sock in stalled:
            sock.close()
        srv.stop()


@pytest.mark.parametrize(("body", "status", "words"), [
    (b"[" * 30_000 + b"]" * 30_000, 400, "nested"),
    (b'{"a": ' * 20 + b"1" + b"}" * 20, 400, "nested"),
    (b'{"L1": NaN}', 400, "NaN"),
    (b'{"L1": Infinity}', 400, "Infinity"),
    (b'{"L1": 1' + b"0" * 5000 + b"}", 400, ""),
    (b"\xff\xfe{", 400, "JSON"),
    (b" " * 300_000, 413, "bytes"),
])
def test_json_size_and_depth_are_capped(server: DesignerServer, body: bytes, status: int,
                                        words: str) -> None:
    got, answer = _raw(server, _request("POST", "/api/compute", {
        "Host": _host(server), "Content-Type": "application/json",
        "Content-Length": str(len(body))}, body))
    assert got == status
    if status == 413:
        return
    error = json.loads(answer)["error"]
    assert words in error["message"]


def test_missing_or_bad_content_length(server: DesignerServer) -> None:
    base = {"Host": _host(server), "Content-Type": "application/json"}
    status, _ = _raw(server, _request("POST", "/api/compute", base))
    assert status == 411
    status, _ = _raw(server, _request("POST", "/api/compute", {**base, "Content-Length": "x"}))
    assert status == 400
    status, _ = _raw(server, _request("POST", "/api/compute", {**base, "Content-Length": "-5"}))
    assert status == 400


_EXTREMES = ["1e300", "-1e300", "1e-300", "-1e-300", "inf", "-inf", "nan", "9" * 60,
             "1e308 m", 1e300, -1e300, True, [1], {"a": 1}]


#: The form context in which each field is read (a field of the other mode is ignored).
_CONTEXT = {"modulus": {"web_input": "material"}, "width": {"web_input": "material"},
            "thickness": {"web_input": "material"}, "freq_hz": {"disturbance": "frequency"},
            "imc_freq_hz": {"controller": "imc"}, "kimc": {"controller": "imc"}}


@pytest.mark.parametrize("field", sorted(compute.FIELD_RANGES))
def test_extreme_values_are_400_naming_the_field(field: str) -> None:
    """Every numeric field at absurd values: a 400 that names the field, never a 500; an
    in-range extreme (1e-300 for a spring that may be 0) is computed with finite numbers."""
    from webtension.app.server import handle_compute, handle_tune

    dancer = "passive" if field in ("mass", "spring", "damping") else "active"
    base = {**compute.DEFAULTS, "dancer": dancer, "duration": "5", **_CONTEXT.get(field, {})}
    for value in _EXTREMES:
        body = {**base, field: value}
        status, answer = handle_compute(body)
        if status == 400:
            error = answer["error"]
            assert error["field"] == field and field in error["message"], (value, error)
        else:
            assert status == 200, (value, answer)
            json.dumps(answer, allow_nan=False)  # finite numbers only
        if dancer == "active" and value in ("1e300", "nan"):
            status, answer = handle_tune(body)
            assert status == 400 and answer["error"]["field"] in (field, "kp"), answer


def test_disconnecting_clients_are_logged_quietly(caplog: pytest.LogCaptureFixture,
                                                  capfd: pytest.CaptureFixture[str]) -> None:
    """Clients that hang up before the answer: no traceback, no error log, still serving."""
    import logging
    import time

    srv = DesignerServer(port=0, calibrate=False)
    srv.start()
    try:
        # (WARNING, not DEBUG: the quiet debug records are not what is tested, and a handler
        # another test left on the "webtension" logger may point at a closed stream)
        with caplog.at_level(logging.WARNING, logger="webtension.app"):
            design = json.dumps(compute.DEFAULTS).encode()
            for _ in range(10):
                sock = socket.create_connection((HOST, srv.port), timeout=10)
                sock.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, b"\x01\x00\x00\x00"
                                b"\x00\x00\x00\x00")  # close with a reset
                sock.sendall(_request("POST", "/api/compute", {
                    "Host": _host(srv), "Content-Type": "application/json"}, design))
                sock.close()
            time.sleep(3.0)
            status, _ = _raw(srv, _request("GET", "/api/defaults", {"Host": _host(srv)}))
            assert status == 200
        assert not [r for r in caplog.records if r.levelno >= logging.WARNING]
        err = capfd.readouterr().err
        assert "Traceback" not in err and "BrokenPipe" not in err
    finally:
        srv.stop()


# ------------------------------------------------------------------------------ the line drawn


@pytest.mark.parametrize("name", ["osu", "fife"])
def test_builtin_lines_are_described_as_their_web_path(server: DesignerServer, name: str) -> None:
    from webtension.sim import load_line

    status, view = _post(server, "api/line", {"builtin": name})
    assert status == 200 and view["ok"]
    line = load_line(name)
    assert [e["name"] for e in view["elements"]] == [e.name for e in line.elements]
    assert [e["kind"] for e in view["elements"]] == [e.kind for e in line.elements]
    assert [s["length_m"] for s in view["spans"]] == pytest.approx(
        [s.length for s in line.spans])
    assert [c["name"] for c in view["load_cells"]] == [c.name for c in line.load_cells]
    n = len(line.elements)
    for i, span in enumerate(view["spans"]):  # span i runs from element i to i + 1
        assert span["from"] == line.elements[i].name
        assert span["to"] == line.elements[(i + 1) % n].name


def test_the_designs_line_is_drawn(server: DesignerServer) -> None:
    status, view = _post(server, "api/line", {"design": {**compute.DEFAULTS, "L1": "1.3"}})
    assert status == 200
    spans = {s["name"]: s["length_m"] for s in view["spans"]}
    assert spans["L1"] == pytest.approx(1.3)
    assert any(e["kind"] == "dancer" and e["dancer"] == "passive" for e in view["elements"])


def test_edits_round_trip_through_the_schema(server: DesignerServer, tmp_path: Path) -> None:
    from webtension.sim import load_line

    status, view = _post(server, "api/line", {"builtin": "osu", "edit": {
        "table": "element", "name": "passive", "key": "dancer.mass", "value": "4.5 kg"}})
    assert status == 200
    text = view["text"]
    assert 'mass = "4.5 kg"' in text and "# 8.2 lbf reference tension" in text  # comments kept
    (tmp_path / "osu.toml").write_text(text)
    edited = load_line(str(tmp_path / "osu.toml"))
    assert edited.element("passive").dancer.mass == pytest.approx(4.5)
    # Only that value changed.
    original = load_line("osu")
    assert [s.length for s in edited.spans] == [s.length for s in original.spans]
    # A span length, on the edited text.
    status, again = _post(server, "api/line", {"text": text, "filename": "osu.toml", "edit": {
        "table": "span", "name": original.spans[2].name, "key": "length", "value": "2.5"}})
    assert status == 200
    assert again["spans"][2]["length_m"] == pytest.approx(2.5)


@pytest.mark.parametrize(("edit", "words"), [
    ({"table": "element", "name": "passive", "key": "dancer.mass", "value": "-3 kg"},
     "osu.toml:66 [element 'passive'.dancer] mass"),
    ({"table": "element", "name": "passive", "key": "dancer.mass", "value": "3 m"}, "mass"),
    ({"table": "element", "name": "nope", "key": "radius", "value": "1"}, "nope"),
    ({"table": "element", "name": "passive", "key": "nope.x", "value": "1"}, "nope"),
    ({"table": "bogus", "name": "x", "key": "y", "value": "1"}, "bogus"),
    ({"table": "span", "name": "x", "key": "a b", "value": "1"}, "key"),
])
def test_bad_edits_give_the_schemas_error(server: DesignerServer, edit: dict[str, str],
                                          words: str) -> None:
    status, body = _post(server, "api/line", {"builtin": "osu", "edit": edit})
    assert status == 400 and words in body["error"]["message"], body


def test_a_broken_line_file_names_file_and_line(server: DesignerServer) -> None:
    from webtension.app.line_view import builtin_text

    text = builtin_text("osu").replace('name = "master"', 'name = "master"\nbogus_key = 1', 1)
    status, body = _post(server, "api/line", {"text": text, "filename": "mine.toml"})
    assert status == 400 and "mine.toml:" in body["error"]["message"]
    assert "bogus_key" in body["error"]["message"]
    status, body = _post(server, "api/line", {"text": "[line", "filename": "x.toml"})
    assert status == 400 and "x.toml" in body["error"]["message"]


# ------------------------------------------------------------------------------ simulate on the line


def _wait_job(server: DesignerServer, job_id: str, timeout: float = 240.0) -> dict[str, Any]:
    import time

    end = time.monotonic() + timeout
    seen = []
    while time.monotonic() < end:
        _, kind, raw = _get(server, f"api/jobs/{job_id}")
        job = json.loads(raw)
        seen.append(job["progress"])
        if job["state"] not in ("queued", "running"):
            job["seen_progress"] = seen
            return job
        time.sleep(0.1)
    raise AssertionError(f"job {job_id} still running after {timeout} s")


def test_a_run_on_the_line_in_the_background(server: DesignerServer) -> None:
    """The nonlinear simulator runs the design's saved line, dancer working and locked; the
    reduction is recomputed here from the downloaded CSV."""
    from webtension.analysis.spectrum import amplitude_at

    design = {**compute.DEFAULTS, "disturbance": "frequency", "freq_hz": "2"}
    status, job = _post(server, "api/jobs", {"design": design, "duration": "30"})
    assert status == 202 and job["state"] in ("queued", "running")
    # The server answers other requests while the job runs.
    assert _get(server, "api/defaults")[0] == 200
    job = _wait_job(server, job["id"])
    assert job["state"] == "done", job["message"]
    assert job["progress"] == 1.0 and job["seen_progress"] == sorted(job["seen_progress"])
    result = job["result"]
    assert set(job["files"]) == {"run.csv", "summary.json", "design.toml"}
    _, kind, raw = _get(server, f"api/jobs/{job['id']}/files/run.csv")
    rows = np.loadtxt(raw.decode().splitlines()[1:], delimiter=",")
    t, lc, locked = rows[:, 0], rows[:, 1], rows[:, 3]
    assert t[-1] == pytest.approx(30.0, abs=0.01)
    steady = t >= 0.5 * t[-1]
    fs = 1 / np.median(np.diff(t))
    a = amplitude_at(lc[steady] - lc[steady].mean(), fs, 2.0)
    b = amplitude_at(locked[steady] - locked[steady].mean(), fs, 2.0)
    assert result["reduction_percent"] == pytest.approx(100 * (1 - a / b), abs=0.5)
    _, _, summary = _get(server, f"api/jobs/{job['id']}/files/summary.json")
    assert json.loads(summary)["reduction_percent"] == pytest.approx(result["reduction_percent"])
    assert result["linear_reduction_percent"] is not None
    assert len(result["comparison"]["rows"]) == 2


def test_jobs_are_bounded_and_cancellable(server: DesignerServer) -> None:
    from webtension.app.jobs import MAX_RUNNING

    design = {**compute.DEFAULTS, "disturbance": "frequency", "freq_hz": "2"}
    ids = []
    for _ in range(MAX_RUNNING):
        status, job = _post(server, "api/jobs", {"design": design, "duration": "600"})
        assert status == 202
        ids.append(job["id"])
    status, body = _post(server, "api/jobs", {"design": design, "duration": "600"})
    assert status == 429 and "running" in body["error"]["message"]
    for job_id in ids:
        status, _ = _post(server, f"api/jobs/{job_id}/cancel", {})
        assert status == 200
    for job_id in ids:
        job = _wait_job(server, job_id, timeout=120)
        assert job["state"] == "cancelled" and job["progress"] < 1.0


@pytest.mark.parametrize(("body", "field"), [
    ({"design": {**compute.DEFAULTS}, "duration": "1e300"}, "sim_duration"),
    ({"design": {**compute.DEFAULTS}, "duration": "0.5"}, "sim_duration"),
    ({"design": {**compute.DEFAULTS}, "duration": True}, "sim_duration"),
    ({"design": {**compute.DEFAULTS, "L1": "-1"}, "duration": "30"}, "L1"),
])
def test_bad_job_requests_name_the_field(server: DesignerServer, body: dict[str, Any],
                                         field: str) -> None:
    status, answer = _post(server, "api/jobs", body)
    assert status == 400 and answer["error"]["field"] == field
    with pytest.raises(urllib.error.HTTPError) as info:
        _get(server, "api/jobs/job999")
    assert info.value.code == 404


# ------------------------------------------------------------------------------ calibrated presets


def _fake_calibration(monkeypatch: pytest.MonkeyPatch) -> Any:
    """The real fits take tens of seconds; the wiring is tested with known numbers."""
    from webtension.experiments import presets

    fake = presets.CalibratedParameters(eq22_damping=1234.5, sim_damping=678.9,
                                        active_kp=0.0012, active_ki=0.012, seed=0)
    monkeypatch.setattr(presets, "calibrated_parameters", lambda seed=0, quick=False: fake)
    return fake


def test_experiment_presets_carry_the_calibrated_parameters(
        monkeypatch: pytest.MonkeyPatch) -> None:
    import time

    from webtension.experiments.presets import PRESETS, preset_parameters

    fake = _fake_calibration(monkeypatch)
    srv = DesignerServer(port=0)
    srv.start()
    try:
        for _ in range(100):
            _, _, raw = _get(srv, "api/experiments")
            answer = json.loads(raw)
            if answer["state"] != "calibrating":
                break
            time.sleep(0.1)
        assert answer["state"] == "ready", answer
        osu = {k: p for k, p in PRESETS.items() if p.line == "osu"}
        assert len(answer["presets"]) == len(osu)
        for key, preset in osu.items():
            title = next(t for t in answer["presets"] if t.startswith(preset.title + " —"))
            values = answer["presets"][title]
            params = preset_parameters(key)
            assert float(values["speed"]) == pytest.approx(params["speed_m_s"], rel=1e-5)
            if preset.dancer == "passive":
                assert float(values["damping"]) == pytest.approx(fake.eq22_damping)
                assert "1234" in answer["notes"][title] and "678.9" in answer["notes"][title]
            else:
                assert (float(values["kp"]), float(values["ki"])) == pytest.approx(
                    (fake.active_kp, fake.active_ki))
            status, body = _post(srv, "api/compute", values)
            assert status == 200, body
    finally:
        srv.stop()
