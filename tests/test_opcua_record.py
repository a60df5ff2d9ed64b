"""``webtension opcua record`` against a plain asyncua server built here, and its bad input."""

from __future__ import annotations

import asyncio
import json
import math
import socket
import threading
from pathlib import Path
from typing import Any

import pytest

pytest.importorskip("asyncua")

from asyncua import Server, ua  # noqa: E402

from webtension.cli.main import run  # noqa: E402

FREQ_HZ = 3.0  # the plain server's tension oscillates at this frequency (wall time)


class PlainServer:
    """A bare asyncua server in a thread: rig/tension = 20 + 2 sin(2 pi 3 t) N, every 10 ms."""

    def __init__(self) -> None:
        self.loop = asyncio.new_event_loop()
        self.ready = threading.Event()
        self.url = ""
        self.thread = threading.Thread(target=self.loop.run_forever, daemon=True)
        self._stop = asyncio.Event()
        self.writes = 0

    async def _main(self) -> None:
        server = Server()
        await server.init()
        server.set_endpoint("opc.tcp://127.0.0.1:0/plain/")
        server.set_security_policy([ua.SecurityPolicyType.NoSecurity])
        idx = await server.register_namespace("urn:test:plain")
        rig = await server.nodes.objects.add_object(ua.NodeId("rig", idx), "rig")
        tension = await rig.add_variable(ua.NodeId("rig.tension", idx), "tension", 20.0)
        await rig.add_variable(ua.NodeId("rig.label", idx), "label", "not a number")
        await server.start()
        self.url = f"opc.tcp://127.0.0.1:{server.bserver.port}/plain/"
        self.ready.set()
        t0 = self.loop.time()
        try:
            while not self._stop.is_set():
                t = self.loop.time() - t0
                await tension.write_value(20.0 + 2.0 * math.sin(2 * math.pi * FREQ_HZ * t))
                self.writes += 1
                await asyncio.sleep(0.01)
        finally:
            await server.stop()

    def __enter__(self) -> PlainServer:
        self.thread.start()
        self.future = asyncio.run_coroutine_threadsafe(self._main(), self.loop)
        assert self.ready.wait(30), "the plain server did not start"
        return self

    def __exit__(self, *exc: Any) -> None:
        self.loop.call_soon_threadsafe(self._stop.set)
        self.future.result(timeout=30)
        self.loop.call_soon_threadsafe(self.loop.stop)
        self.thread.join(timeout=10)


@pytest.fixture(scope="module")
def plain() -> Any:
    with PlainServer() as server:
        yield server


def test_record_plain_server_then_fft(plain: PlainServer, tmp_path: Path,
                                      capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "log.csv"
    code = run(["opcua", "record", plain.url, "--node", "ns=2;s=rig.tension",
                "--duration", "3", "--out", str(out)])
    assert code == 0, capsys.readouterr().err
    assert "rows" in capsys.readouterr().out
    header, *rows = out.read_text().splitlines()
    assert header == "time_s,rig.tension"
    assert len(rows) > 30  # ~100 values per second on an idle machine; fewer under load
    capsys.readouterr()
    code = run(["fft", str(out), "--column", "rig.tension", "--time-column", "time_s",
                "--json"])
    assert code == 0
    result = json.loads(capsys.readouterr().out)
    assert result["fundamental_hz"] == pytest.approx(FREQ_HZ, abs=2 * result["resolution_hz"])
    # 2 N; linear resampling of irregular stamps lowers it when a loaded machine spaces the
    # samples out, so the recorded values themselves are checked too: 20 +- 2 N
    assert result["harmonics"][0]["amplitude"] == pytest.approx(2.0, rel=0.25)
    values = [float(r.split(",")[1]) for r in rows]
    assert 17.99 < min(values) < 19.0 and 21.0 < max(values) < 22.01


def test_browse_path_names_the_column(plain: PlainServer, tmp_path: Path) -> None:
    out = tmp_path / "log.csv"
    assert run(["opcua", "record", plain.url, "--node", "rig/tension", "--duration", "0.5",
                "--out", str(out)]) == 0
    assert out.read_text().splitlines()[0] == "time_s,rig.tension"


@pytest.mark.parametrize(("args", "message"), [
    (["--node", "rig/nothing"], "'nothing' not found"),
    (["--node", "ns=2;s=rig.missing"], "--node"),
    (["--node", "rig/label"], "numeric"),
    (["--node", "rig/tension", "--node", "ns=2;s=rig.tension"], "each node once"),
    (["--node", "rig/tension", "--interval", "0"], "--interval"),
])
def test_bad_record_input_is_one_line_and_writes_nothing(
        plain: PlainServer, tmp_path: Path, capsys: pytest.CaptureFixture[str],
        args: list[str], message: str) -> None:
    out = tmp_path / "log.csv"
    code = run(["opcua", "record", plain.url, *args, "--duration", "0.5", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2, err
    assert message in err and len(err.strip().splitlines()) == 1, err
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_unreachable_server_and_bad_out(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]  # closed once the block ends: nothing listens there
    out = tmp_path / "log.csv"
    code = run(["opcua", "record", f"opc.tcp://127.0.0.1:{port}/", "--node", "i=2258",
                "--duration", "0.5", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and "reachable OPC UA server" in err and len(err.strip().splitlines()) == 1
    code = run(["opcua", "record", "opc.tcp://127.0.0.1:1/", "--node", "i=2258",
                "--duration", "1", "--out", str(tmp_path / "log.txt")])
    assert code == 2 and ".csv" in capsys.readouterr().err
    assert not out.exists()
