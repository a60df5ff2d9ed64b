"""The Fife line served over OPC UA (loopback, ephemeral ports, bounded waits)."""

from __future__ import annotations

import asyncio
import json
import math
import socket
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("asyncua")

from asyncua import Client, ua  # noqa: E402

from opcua_waits import run_bounded  # noqa: E402
from opcua_waits import wait_until as _wait_for  # noqa: E402
from webtension.cli.main import run  # noqa: E402
from webtension.control.pi import PaperPI  # noqa: E402
from webtension.opcua import LineServer, ServeOptions, build_nodes, record, write_log  # noqa: E402
from webtension.sim import load_line  # noqa: E402
from webtension.sim.stepper import LineStepper, StepperOptions  # noqa: E402

#: Circumference of the Fife line's out-of-round infeed nip (fife.toml): f = v / C.
FIFE_RUNOUT_CIRCUMFERENCE = 0.276


def _fife_server(speedup: float, rate: float, *, external: bool = False,
                 kp: float = 0.0, ki: float = 0.0) -> LineServer:
    line = load_line("fife")
    name, options, ctrl = None, {}, None
    if not external:
        name, options = "pi", {"kp": kp, "ki": ki}
        ctrl = PaperPI(kp=kp, ki=ki, sample_period=line.control.sample_period)
    stepper = LineStepper(line, ctrl, options=StepperOptions(external=external))
    return LineServer(stepper, build_nodes(stepper, name, options),
                      ServeOptions(port=0, speedup=speedup, publish_rate=rate,
                                   max_catchup=int(rate)))  # a 1 s stall is made up


def _run(coro: Any, timeout: float = 60.0) -> Any:
    return run_bounded(coro, timeout)


def _node(client: Client, server: LineServer, *path: str) -> Any:
    return client.get_node(server.node_ids[path])


def test_fife_follows_speed_setpoint_and_the_recorded_tension_has_its_runout(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Write a speed setpoint, see the line follow, record a tension, run webtension fft."""
    server = _fife_server(speedup=2.0, rate=100.0)
    v_new = 1.8  # m/s, from the line's 1.52 m/s

    async def scenario() -> Any:
        await server.start()
        try:
            async with Client(server.url) as client:
                setpoint = _node(client, server, "Setpoints", "LineSpeedSetpoint")
                speed = _node(client, server, "Rollers", "r11", "Speed")
                assert await setpoint.read_value() == pytest.approx(1.52)
                await setpoint.write_value(ua.DataValue(ua.Variant(v_new, ua.VariantType.Double)))

                async def arrived() -> bool:
                    return bool(abs(await speed.read_value() - v_new) < 0.01)
                assert await _wait_for(arrived, timeout=60.0), "the line did not follow"
                await asyncio.sleep(0.5)  # let the ramp's transient pass
            return await record(server.url, ["fife/Spans/span11/Tension",
                                             "ns=2;s=fife.Rollers.r11.Speed"],
                                4.0, time_node="fife/SimulatedTime")
        finally:
            await server.stop()

    recording = _run(scenario())
    assert recording.columns == ("fife.Spans.span11.Tension [N]", "fife.Rollers.r11.Speed [m/s]")
    assert np.all(np.diff(recording.time) > 0)
    # 8 s of line time if the line keeps time; 3 s are enough for fft's 2-bin tolerance
    # (0.67 Hz) to tell the new runout (6.52 Hz) from the old one (5.51 Hz)
    assert recording.time[-1] - recording.time[0] > 3.0
    np.testing.assert_allclose(recording.values[:, 1], v_new, atol=0.02)
    log = write_log(recording, tmp_path / "log.csv")
    assert log.read_text().splitlines()[0].startswith("time_s,")
    capsys.readouterr()
    # Search 4-12 Hz: it holds the runout at the old (5.51 Hz) and the new speed (6.52 Hz) but
    # not the line's 3.3 Hz mode, which the speed ramp rings for seconds with the dancer held.
    code = run(["fft", str(log), "--column", "fife.Spans.span11.Tension",
                "--time-column", "time_s", "--fmin", "4", "--fmax", "12", "--json"])
    assert code == 0
    result = json.loads(capsys.readouterr().out)
    # the fundamental is the infeed nip's runout at the NEW speed, in line time
    expected = v_new / FIFE_RUNOUT_CIRCUMFERENCE
    assert result["fundamental_hz"] == pytest.approx(expected, abs=2 * result["resolution_hz"])


def test_bad_writes_get_bad_status_and_the_line_runs_on() -> None:
    server = _fife_server(speedup=5.0, rate=50.0)

    async def scenario() -> dict[str, Any]:
        await server.start()
        try:
            async with Client(server.url) as client:
                speed = _node(client, server, "Setpoints", "LineSpeedSetpoint")
                enable = _node(client, server, "Setpoints", "DancerEnable")
                kp = _node(client, server, "Setpoints", "Controller", "kp")
                tension = _node(client, server, "Spans", "span11", "Tension")
                clock = _node(client, server, "SimulatedTime")
                cases = [
                    (speed, ua.Variant(99.0, ua.VariantType.Double), "BadOutOfRange"),
                    (speed, ua.Variant(-1.0, ua.VariantType.Double), "BadOutOfRange"),
                    (speed, ua.Variant(math.nan, ua.VariantType.Double), "BadOutOfRange"),
                    (speed, ua.Variant(2, ua.VariantType.Int32), "BadTypeMismatch"),
                    (speed, ua.Variant("5 N", ua.VariantType.String), "BadTypeMismatch"),
                    (speed, ua.Variant("fast", ua.VariantType.String), "BadTypeMismatch"),
                    (speed, ua.Variant([1.0, 2.0], ua.VariantType.Double), "BadTypeMismatch"),
                    (enable, ua.Variant(1.0, ua.VariantType.Double), "BadTypeMismatch"),
                    (kp, ua.Variant(math.inf, ua.VariantType.Double), "BadOutOfRange"),
                    (tension, ua.Variant(10.0, ua.VariantType.Double), "BadUserAccessDenied"),
                ]
                t0 = await clock.read_value()
                for node, variant, status in cases:
                    with pytest.raises(ua.UaStatusCodeError) as err:
                        await node.write_value(ua.DataValue(variant))
                    assert type(err.value).__name__ == status, (variant, err.value)
                assert await speed.read_value() == pytest.approx(1.52)
                assert server.stepper.speed_target == pytest.approx(1.52)
                # a unit string of the right dimension is converted: 300 fpm = 1.524 m/s
                await speed.write_value(ua.DataValue(ua.Variant("300 fpm", ua.VariantType.String)))
                assert await speed.read_value() == pytest.approx(1.524)
                await kp.write_value(ua.DataValue(ua.Variant(1e-3, ua.VariantType.Double)))
                assert server.stepper.c_params[0] == pytest.approx(1e-3)
                await enable.write_value(ua.DataValue(ua.Variant(False, ua.VariantType.Boolean)))
                assert not server.stepper.enabled
                async def ran_on() -> bool:
                    return bool(await clock.read_value() - t0 > 1.0)
                assert await _wait_for(ran_on, timeout=60.0)  # the line ran on
                typedefs = await tension.get_references(refs=ua.ObjectIds.HasTypeDefinition,
                                                        direction=ua.BrowseDirection.Forward)
                assert [r.NodeId for r in typedefs] == [ua.NodeId(ua.ObjectIds.AnalogItemType)]
                props: dict[str, Any] = {}
                for path in (("Spans", "span11", "Tension"), ("Dancers", "dancer", "Position"),
                             ("Setpoints", "LineSpeedSetpoint")):
                    props[path[-1]] = {}
                    for prop in await _node(client, server, *path).get_properties():
                        name = (await prop.read_browse_name()).Name
                        props[path[-1]][name] = await prop.read_value()
                return props
        finally:
            await server.stop()

    props = _run(scenario())
    assert not server.diverged
    # engineering units and ranges are properties of the variables
    assert props["Tension"]["EngineeringUnits"].DisplayName.Text == "N"
    # UNECE code NEW (newton), encoded as OPC UA Part 8 says
    assert props["Tension"]["EngineeringUnits"].UnitId == (
        (ord("N") << 16) | (ord("E") << 8) | ord("W"))
    assert props["Position"]["EngineeringUnits"].DisplayName.Text == "m"
    rng = props["LineSpeedSetpoint"]["EURange"]
    assert rng.Low < 1.52 < rng.High
    assert props["Position"]["EURange"].High > props["Position"]["EURange"].Low


def test_hostile_clients_do_not_stop_the_line() -> None:
    """Subscribe to everything, flood reads and writes, drop connections mid-session."""
    server = _fife_server(speedup=5.0, rate=50.0)

    class Sink:
        count = 0

        def datachange_notification(self, node: Any, val: Any, data: Any) -> None:
            Sink.count += 1

    async def everything(client: Client) -> list[Any]:
        """Every variable under Objects (the line's and the server's own), up to 1500."""
        found: list[Any] = []
        stack = [client.nodes.objects]
        visited = 0
        while stack and len(found) < 1500 and visited < 600:
            node = stack.pop()
            visited += 1
            for desc in await node.get_children_descriptions():
                child = client.get_node(desc.NodeId)
                if desc.NodeClass == ua.NodeClass.Variable:
                    found.append(child)
                stack.append(child)
        return found

    async def scenario() -> None:
        await server.start()
        try:
            host, port = "127.0.0.1", int(server.url.rsplit(":", 1)[1].split("/")[0])
            greedy = Client(server.url)
            await greedy.connect()
            nodes = await everything(greedy)
            assert len(nodes) > 100
            sub = await greedy.create_subscription(0, Sink())
            await sub.subscribe_data_change(nodes, sampling_interval=0)
            t_start = server.stepper.time
            # garbage on a raw socket, then a half-open connection that just goes away
            for payload in (b"HEL\x00garbage" * 50, b"\xff" * 10_000, b""):
                s = socket.create_connection((host, port), timeout=2)
                s.sendall(payload)
                s.close()
            flooder = Client(server.url, timeout=30)
            await flooder.connect()
            speed = flooder.get_node(server.node_ids[("Setpoints", "LineSpeedSetpoint")])
            refused = 0
            try:
                for _ in range(300):
                    try:
                        await speed.write_value(ua.DataValue(ua.Variant(1e9,
                                                                        ua.VariantType.Double)))
                    except ua.UaStatusCodeError:
                        refused += 1
            except (ConnectionError, TimeoutError):
                pass  # on a loaded machine the flooding client may give up: its own business
            assert refused > 0 and server.stepper.speed_target == pytest.approx(1.52)
            # a client that vanishes without closing its session
            protocol = flooder.uaclient.protocol
            if protocol is not None and protocol.transport is not None:
                protocol.transport.abort()
            # the line goes on: 2 s more line time (a progress check, not a rate: on a loaded
            # machine the wall time it takes varies; the wait is only bounded)
            t_after = server.stepper.time

            async def progressed() -> bool:
                return server.stepper.time > t_after + 2.0
            assert await _wait_for(progressed, timeout=60.0), (t_start, server.stepper.time)
            assert Sink.count > 0  # and the greedy subscription was being served
            async with Client(server.url, timeout=30) as fresh:  # and it serves a newcomer
                clock = fresh.get_node(server.node_ids[("SimulatedTime",)])
                assert await clock.read_value() > t_after + 2.0
            try:
                await greedy.disconnect()
            except (ConnectionError, TimeoutError):
                pass
        finally:
            await server.stop()

    _run(scenario(), timeout=180.0)
    assert not server.diverged


def test_external_controller_takes_the_dancer_command_from_a_node() -> None:
    server = _fife_server(speedup=5.0, rate=50.0, external=True)

    async def scenario() -> None:
        await server.start()
        try:
            async with Client(server.url) as client:
                command = _node(client, server, "Setpoints", "DancerCommand")
                position = _node(client, server, "Dancers", "dancer", "Position")
                assert ("Setpoints", "Controller", "kp") not in server.node_ids
                x0 = await position.read_value()
                with pytest.raises(ua.UaStatusCodeError):
                    await command.write_value(ua.DataValue(ua.Variant(100.0,
                                                                      ua.VariantType.Double)))
                await command.write_value(ua.DataValue(ua.Variant(0.002, ua.VariantType.Double)))

                async def moved() -> bool:
                    return bool(await position.read_value() - x0 > 1e-3)
                assert await _wait_for(moved, timeout=60.0)
                assert server.stepper.command == pytest.approx(0.002)
        finally:
            await server.stop()

    _run(scenario())


def test_docs_show_the_tree_that_is_served() -> None:
    """docs/opcua.md's node tree names every folder and leaf the Fife server builds."""
    docs = (Path(__file__).resolve().parents[1] / "docs" / "opcua.md").read_text()
    tree = docs.split("```text\nObjects/", 1)[1].split("```", 1)[0]
    server = _fife_server(speedup=1.0, rate=10.0)
    external = _fife_server(speedup=1.0, rate=10.0, external=True)
    paths = {spec.path for spec in server.nodes} | {spec.path for spec in external.nodes}
    for path in paths:
        for part in (path[0], path[-1]):
            name = part if not part.startswith(("span", "r", "guide")) else None
            if name is not None:
                assert name in tree, f"{'/'.join(path)} is served but not in docs/opcua.md"
    assert {p[0] for p in paths} == {"SimulatedTime", "Spans", "Rollers", "Dancers",
                                     "LoadCells", "Control", "Setpoints", "Status"}


def test_a_client_closes_a_loop_through_the_external_command() -> None:
    """A PLC-like client: P control of the dancer's position through DancerCommand."""
    server = _fife_server(speedup=5.0, rate=50.0, external=True)
    # 3 mm: between the two nips each mm of dancer travel stretches the web (span11 is 82 N,
    # not 66.7 N, with the dancer held there; 10 mm slackens span11), so a small target
    target = 0.003  # m, from mid-stroke
    gain = 1.0  # 1/s: velocity command per metre of position error

    async def scenario() -> list[float]:
        await server.start()
        try:
            async with Client(server.url) as client:
                position = _node(client, server, "Dancers", "dancer", "Position")
                command = _node(client, server, "Setpoints", "DancerCommand")
                clock = _node(client, server, "SimulatedTime")
                errors: list[float] = []
                t_last = t_start = await clock.read_value()
                deadline = asyncio.get_running_loop().time() + 120.0
                # 10 s of line time (10 time constants) and at least 60 cycles
                while t_last < t_start + 10.0 or len(errors) < 60:
                    assert asyncio.get_running_loop().time() < deadline, "the line stalled"
                    error = target - await position.read_value()
                    now = await clock.read_value()
                    # a PLC knows its cycle: keep gain x cycle <= 0.5 (a loaded machine
                    # stretches the client's cycle in line time)
                    k = min(gain, 0.5 / max(now - t_last, 1e-3))
                    t_last = now
                    velocity = max(-0.005, min(0.005, k * error))
                    await command.write_value(ua.DataValue(ua.Variant(velocity,
                                                                      ua.VariantType.Double)))
                    errors.append(error)
                    await asyncio.sleep(0.02)
                return errors
        finally:
            await server.stop()

    errors = np.array(_run(scenario(), timeout=180.0))
    assert errors[0] == pytest.approx(target, abs=1e-4)  # it started at mid-stroke
    # the loop brought it there (P control of an integrating actuator: no offset)
    assert np.max(np.abs(errors[-10:])) < 3e-4
    assert server.stepper.events() == [] and not server.diverged  # no slack, no end stop


def test_a_failing_step_is_reported_and_the_server_keeps_publishing() -> None:
    server = _fife_server(speedup=5.0, rate=50.0)

    def broken(duration: float) -> None:
        raise RuntimeError("simulated bug")

    async def scenario() -> tuple[int, int, str]:
        await server.start()
        try:
            server.stepper.advance = broken  # type: ignore[method-assign]
            await asyncio.sleep(0.3)
            cycles = server.stats.cycles
            async with Client(server.url) as client:
                status = await _node(client, server, "Status", "Diverged").read_value()
            await _wait_for(lambda: _true_after(server, cycles), timeout=30.0)
            return cycles, server.stats.cycles, status
        finally:
            await server.stop()

    before, after, status = _run(scenario())
    assert "internal error RuntimeError: simulated bug" in status
    assert after > before  # the publishing cycles go on


async def _true_after(server: LineServer, cycles: int) -> bool:
    return server.stats.cycles > cycles + 5
