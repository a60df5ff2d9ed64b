"""``webtension opcua serve``: the command, its bad input, and security off loopback."""

from __future__ import annotations

import asyncio
import socket
from pathlib import Path
from typing import Any

import pytest

pytest.importorskip("asyncua")

from asyncua import Client  # noqa: E402

from webtension.cli.main import run  # noqa: E402
from webtension.errors import ParameterError  # noqa: E402
from webtension.opcua import (  # noqa: E402
    PASSWORD_ENV,
    LineServer,
    SecurityOptions,
    ServeOptions,
    build_nodes,
)
from webtension.sim import load_line  # noqa: E402
from webtension.sim.stepper import LineStepper  # noqa: E402


def test_serve_runs_for_its_duration_and_reports_timing(
        capsys: pytest.CaptureFixture[str]) -> None:
    code = run(["opcua", "serve", "fife", "--port", "0", "--speedup", "5", "--duration", "1.5",
                "--param", "kp=3e-3", "--param", "ki=3e-2"])
    err = capsys.readouterr().err
    assert code == 0, err
    assert "serving fife at opc.tcp://127.0.0.1:" in err
    assert "writable ns=2;s=fife.Setpoints.LineSpeedSetpoint" in err
    assert "writable ns=2;s=fife.Setpoints.Controller.kp" in err
    line_time = float(err.split(" s of line time")[0].split()[-1])
    assert line_time > 0.5  # the line ran (1.5 s at 5x would be 7.5 s; no rate is asserted)


@pytest.mark.parametrize(("args", "message"), [
    (["--host", "0.0.0.0"], "--user"),
    (["--user", "op"], "given with --host"),
    (["--speedup", "0"], "--speedup"),
    (["--publish-rate", "5000"], "--publish-rate"),
    (["--external-controller", "--param", "kp=1"], "--external-controller"),
    (["--controller", "nope"], "controller"),
    (["--duration", "-1"], "--duration"),
])
def test_bad_serve_input_is_one_line(capsys: pytest.CaptureFixture[str], args: list[str],
                                     message: str) -> None:
    code = run(["opcua", "serve", "fife", "--port", "0", *args])
    err = capsys.readouterr().err
    assert code == 2, err
    assert message in err and len(err.strip().splitlines()) == 1, err


def test_busy_port_is_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        code = run(["opcua", "serve", "osu", "--port", str(s.getsockname()[1]),
                    "--duration", "1"])
    err = capsys.readouterr().err
    assert code == 2 and "a free port" in err and len(err.strip().splitlines()) == 1, err


def test_short_password_is_refused(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(PASSWORD_ENV, "short")
    with pytest.raises(ParameterError, match=PASSWORD_ENV):
        SecurityOptions.from_environment("op")


async def _client_certificate(folder: Path) -> tuple[Path, Path]:
    from asyncua.crypto.cert_gen import setup_self_signed_certificate
    from cryptography.x509.oid import ExtendedKeyUsageOID

    cert, key = folder / "client_cert.der", folder / "client_key.pem"
    await setup_self_signed_certificate(key, cert, "urn:webtension:test:client",
                                        socket.gethostname(), [ExtendedKeyUsageOID.CLIENT_AUTH],
                                        {"commonName": "test client"})
    return cert, key


def test_basic256sha256_with_user_and_password(tmp_path: Path) -> None:
    password = "correct horse battery"
    security = SecurityOptions(user="operator", password=password, pki_dir=tmp_path / "pki")
    stepper = LineStepper(load_line("osu"))
    server = LineServer(stepper, build_nodes(stepper),
                        ServeOptions(host="127.0.0.1", port=0, speedup=5, security=security))

    async def attempt(url: str, cert: Path, key: Path, user: str | None, pwd: str | None,
                      secure: bool) -> Any:
        client = Client(url, timeout=5)
        if secure:
            await client.set_security_string(f"Basic256Sha256,SignAndEncrypt,{cert},{key}")
        if user:
            client.set_user(user)
            client.set_password(pwd or "")
        try:
            await client.connect()
        except Exception as exc:  # noqa: BLE001 - any refusal is what we look for
            return exc
        try:
            return await client.get_node(server.node_ids[("SimulatedTime",)]).read_value()
        finally:
            await client.disconnect()

    async def scenario() -> list[Any]:
        cert, key = await _client_certificate(tmp_path)
        await server.start()
        try:
            endpoints = await server.server.get_endpoints()
            url = server.url
            return [
                {e.SecurityPolicyUri.rsplit("#", 1)[1] for e in endpoints},
                await attempt(url, cert, key, "operator", password, secure=True),
                await attempt(url, cert, key, "operator", "wrong password", secure=True),
                await attempt(url, cert, key, None, None, secure=True),
                await attempt(url, cert, key, "operator", password, secure=False),
            ]
        finally:
            await server.stop()

    policies, good, wrong, anonymous, plain = asyncio.run(asyncio.wait_for(scenario(), 90))
    assert policies == {"Basic256Sha256"}
    assert isinstance(good, float) and good >= 0.0
    for refused in (wrong, anonymous, plain):
        assert isinstance(refused, Exception), refused
    assert (tmp_path / "pki" / "server_cert.der").exists()
    assert (tmp_path / "pki" / "server_key.pem").stat().st_mode & 0o077 == 0


def test_benchmark_smoke() -> None:
    """benchmarks/bench_opcua.py runs and reports every column (a smoke run, not a measurement)."""
    import sys

    bench = Path(__file__).resolve().parents[1] / "benchmarks"
    sys.path.insert(0, str(bench))
    try:  # the client process (spawned) imports bench_opcua from the same path
        import bench_opcua

        report = bench_opcua.run(duration=1.0, rates=(20.0,), warmup=0.3, throwaway=False)
    finally:
        sys.path.remove(str(bench))
    row = report["rows"][0]
    assert row["cycles"] > 5 and row["client_samples"] > 2 and not row["diverged"]
    assert row["line_time"] > 0 and row["wall"] > 0
    text = bench_opcua.format_report(report)
    assert "20Hz" in text and "bare p99" in text


@pytest.mark.parametrize(("sig", "code"), [("SIGINT", 130), ("SIGTERM", 143)])
def test_signal_stops_the_server_cleanly(sig: str, code: int, tmp_path: Path) -> None:
    """Ctrl-C or SIGTERM: the server stops, prints its timing, exits 130 / 143, no traceback."""
    import os
    import signal
    import subprocess
    import sys
    import time

    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1] / "src")}
    proc = subprocess.Popen([sys.executable, "-m", "webtension", "opcua", "serve", "osu",
                             "--port", "0", "--speedup", "2"], stderr=subprocess.PIPE,
                            stdout=subprocess.DEVNULL, text=True, env=env)
    try:
        assert proc.stderr is not None
        deadline = time.monotonic() + 120
        for text in proc.stderr:  # wait until it serves
            if "serving osu" in text or time.monotonic() > deadline:
                break
        time.sleep(1.0)
        proc.send_signal(getattr(signal, sig))
        rest = proc.stderr.read()
        assert proc.wait(timeout=60) == code
    finally:
        if proc.poll() is None:
            proc.kill()
    assert "s of line time" in rest and "aborted" in rest
    assert "Traceback" not in rest


def test_without_asyncua_the_command_says_how_to_install(
        monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    import sys

    monkeypatch.setitem(sys.modules, "asyncua", None)  # import asyncua raises ImportError
    code = run(["opcua", "record", "opc.tcp://127.0.0.1:4840/", "--node", "i=2258",
                "--duration", "1", "--out", "x.csv"])
    err = capsys.readouterr().err
    assert code == 2 and 'pip install "webtension[plant]"' in err


def test_trust_directory_admits_only_its_client_certificates(tmp_path: Path) -> None:
    password = "correct horse battery"
    trusted_dir, other_dir = tmp_path / "trusted", tmp_path / "other"
    trusted_dir.mkdir()
    other_dir.mkdir()

    async def scenario() -> tuple[Any, Any]:
        cert, key = await _client_certificate(trusted_dir)
        other_cert, other_key = await _client_certificate(other_dir)
        trust = tmp_path / "trust"
        trust.mkdir()
        (trust / "client_cert.der").write_bytes(cert.read_bytes())
        security = SecurityOptions(user="operator", password=password,
                                   pki_dir=tmp_path / "pki", trust_dir=trust)
        stepper = LineStepper(load_line("osu"))
        server = LineServer(stepper, build_nodes(stepper),
                            ServeOptions(host="127.0.0.1", port=0, security=security))
        await server.start()

        async def attempt(c: Path, k: Path) -> Any:
            client = Client(server.url, timeout=5)
            client.application_uri = "urn:webtension:test:client"  # as in its certificate
            await client.set_security_string(f"Basic256Sha256,SignAndEncrypt,{c},{k}")
            client.set_user("operator")
            client.set_password(password)
            try:
                await client.connect()
            except Exception as exc:  # noqa: BLE001 - a refusal is what we look for
                return exc
            try:
                return await client.get_node(server.node_ids[("SimulatedTime",)]).read_value()
            finally:
                await client.disconnect()

        try:
            return await attempt(cert, key), await attempt(other_cert, other_key)
        finally:
            await server.stop()

    trusted, untrusted = asyncio.run(asyncio.wait_for(scenario(), 90))
    assert isinstance(trusted, float)
    assert type(untrusted).__name__ == "BadCertificateUntrusted"
