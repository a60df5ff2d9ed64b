"""Writes that cannot break the served line unnoticed, and a failed line that says so.

Gains are range-checked around the tuned design (never negative, at most GAIN_FACTOR x);
the 66.7 -> 80 N reference step that, taken at once, slackens span11 and swings it 0-205 N is
ramped and the line stays taut; a forced divergence flips every measured value to Bad with
frozen timestamps and the unstable bit in Control/Flags, and the Reset method brings the line
back (Good values, advancing timestamps) without restarting the server; Restart puts the
setpoints back. Loopback, ephemeral ports, bounded waits.
"""

from __future__ import annotations

import asyncio
import math
from typing import Any

import pytest

pytest.importorskip("asyncua")

from asyncua import Client, ua  # noqa: E402

from opcua_waits import run_bounded as _run  # noqa: E402
from opcua_waits import wait_until as _until  # noqa: E402
from webtension.control.pi import PaperPI  # noqa: E402
from webtension.opcua import (  # noqa: E402
    LineServer,
    ServeOptions,
    build_nodes,
    command_limit,
    gain_range,
)
from webtension.opcua._nodes import GAIN_FACTOR  # noqa: E402
from webtension.sim import load_line  # noqa: E402
from webtension.sim.stepper import LineStepper  # noqa: E402

KP, KI = 3e-3, 3e-2


def _fife(speedup: float = 4.0) -> LineServer:
    line = load_line("fife")
    c_max = command_limit(line)
    ctrl = PaperPI(kp=KP, ki=KI, sample_period=line.control.sample_period,
                   output_limits=(-c_max, c_max))
    stepper = LineStepper(line, ctrl)
    nodes = build_nodes(stepper, "pi", {"kp": KP, "ki": KI, "output_limits": (-c_max, c_max)})
    return LineServer(stepper, nodes, ServeOptions(port=0, speedup=speedup, max_catchup=50))


def _double(value: float) -> ua.DataValue:
    return ua.DataValue(ua.Variant(value, ua.VariantType.Double))


def test_gain_ranges_follow_the_design() -> None:
    line = load_line("fife")
    assert gain_range("kp", KP, line) == (0.0, GAIN_FACTOR * KP)
    assert gain_range("kp", -1.0, line) == (-GAIN_FACTOR, 0.0)
    # an untuned kp may reach the gain that turns a full-reference error into full command
    low, high = gain_range("kp", 0.0, line)
    assert low == 0.0 and high == pytest.approx(command_limit(line) / 66.7, rel=1e-3)
    assert gain_range("tau", 0.0, line) == (0.0, 0.0)


def test_negative_gain_refused_reference_step_ramped_line_stays_taut() -> None:
    server = _fife()
    seen: dict[str, Any] = {"slack": 0, "flags": 0, "tension": []}

    async def scenario() -> dict[str, Any]:
        await server.start()
        try:
            async with Client(server.url, timeout=20) as client:
                def node(*path: str) -> Any:
                    return client.get_node(server.node_ids[path])
                kp, ki = node("Setpoints", "Controller", "kp"), node("Setpoints", "Controller",
                                                                     "ki")
                ref = node("Setpoints", "TensionReference")
                codes = {}
                for name, target, value in (("kp<0", kp, -0.003), ("ki<0", ki, -1e-3),
                                            ("kp>4x", kp, 5 * KP), ("kp ok", kp, 2 * KP),
                                            ("kp back", kp, KP), ("ref 80", ref, 80.0)):
                    try:
                        await target.write_value(_double(value))
                        codes[name] = "Good"
                    except ua.UaStatusCodeError as exc:
                        codes[name] = type(exc).__name__
                seen["ramp_start"] = server.stepper.reference
                t0 = server.stepper.time

                async def settled() -> bool:
                    seen["slack"] += server.health == "slack"
                    seen["flags"] |= await node("Control", "Flags").read_value()
                    if server.stepper.time > t0 + 1.0:
                        seen["tension"].append(server.stepper.value("span11.tension_N"))
                    return server.stepper.time > t0 + 6.0
                assert await _until(settled, 90.0)
                rng = await kp.get_child("0:EURange")
                return {"codes": codes, "kp": await kp.read_value(),
                        "ref": await ref.read_value(), "kp_range": await rng.read_value(),
                        "flags_type": await node("Control", "Flags").read_data_type_as_variant_type()}
        finally:
            await server.stop()

    out = _run(scenario())
    assert out["codes"] == {"kp<0": "BadOutOfRange", "ki<0": "BadOutOfRange",
                            "kp>4x": "BadOutOfRange", "kp ok": "Good", "kp back": "Good",
                            "ref 80": "Good"}
    assert out["kp"] == pytest.approx(KP)
    assert (out["kp_range"].Low, out["kp_range"].High) == (0.0, pytest.approx(4 * KP))
    assert out["flags_type"] == ua.VariantType.UInt16
    assert out["ref"] == 80.0
    assert seen["ramp_start"] < 70.0  # the step was not applied at once
    assert server.stepper.reference == 80.0  # ... and the ramp arrived
    assert seen["slack"] == 0 and seen["flags"] & 4 == 0 and not server.diverged
    tension = seen["tension"][len(seen["tension"]) // 2:]
    assert tension and 75.0 < min(tension) and max(tension) < 85.0


def test_divergence_flips_values_to_bad_and_reset_recovers() -> None:
    server = _fife()

    async def read_all(client: Client) -> dict[tuple[str, ...], ua.DataValue]:
        out = {}
        for path, node_id in server.node_ids.items():
            out[path] = await client.get_node(node_id).read_data_value(raise_on_bad_status=False)
        return out

    async def scenario() -> dict[str, Any]:
        await server.start()
        try:
            async with Client(server.url, timeout=20) as client:
                line = client.get_node(ua.NodeId("fife", server.namespace_index))
                ref = client.get_node(server.node_ids[("Setpoints", "TensionReference")])
                await ref.write_value(_double(70.0))
                await asyncio.sleep(0.3)
                before = await read_all(client)
                server.stepper.x[:] = math.nan  # a forced divergence

                async def diverged() -> bool:
                    return bool(server.diverged)
                assert await _until(diverged, 30.0)
                await asyncio.sleep(0.3)
                bad1 = await read_all(client)
                await asyncio.sleep(0.5)
                bad2 = await read_all(client)
                await line.call_method(f"{server.namespace_index}:Reset")
                await asyncio.sleep(0.5)
                good1 = await read_all(client)
                await asyncio.sleep(0.3)
                good2 = await read_all(client)
                await line.call_method(f"{server.namespace_index}:Restart")
                restarted = {"ref": await ref.read_value(), "reference": server.stepper.reference,
                             "enabled": server.stepper.enabled}
                return {"before": before, "bad1": bad1, "bad2": bad2, "good1": good1,
                        "good2": good2, "restarted": restarted}
        finally:
            await server.stop()

    out = _run(scenario())
    measured = [p for p in server.node_ids if p[0] not in ("Setpoints", "Status")
                and p != ("Control", "Flags")]
    assert len(measured) > 40
    for p in measured:
        assert out["before"][p].StatusCode.is_good(), p
        bad = out["bad1"][p]
        assert bad.StatusCode.name == "BadDeviceFailure", (p, bad.StatusCode)
        # the timestamps stop: the same stamp 0.5 s later
        assert out["bad2"][p].SourceTimestamp == bad.SourceTimestamp, p
        assert out["good1"][p].StatusCode.is_good(), p
        assert out["good2"][p].SourceTimestamp > out["good1"][p].SourceTimestamp, p
    flags = out["bad1"][("Control", "Flags")]  # the status word says why, and stays Good
    assert flags.StatusCode.is_good() and flags.Value.Value & 4
    assert out["bad1"][("Status", "Diverged")].Value.Value.startswith("t = ")
    assert out["good1"][("Status", "Diverged")].Value.Value == ""
    assert out["good1"][("Setpoints", "DancerEnable")].Value.Value is False  # reset: off
    clock = ("SimulatedTime",)
    assert out["good2"][clock].Value.Value > out["before"][clock].Value.Value
    assert out["restarted"] == {"ref": pytest.approx(66.7), "reference": pytest.approx(66.7),
                                "enabled": True}
