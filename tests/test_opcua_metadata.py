"""What a commissioning tool reads about a served line: BuildInfo, namespaces, types, ranges.

One Fife server on 127.0.0.1 (ephemeral port); every variable of the line's tree is read.
"""

from __future__ import annotations

import asyncio
import math
from typing import Any

import pytest

pytest.importorskip("asyncua")

from asyncua import Client, ua  # noqa: E402

from webtension import __version__  # noqa: E402
from webtension.control.pi import PaperPI  # noqa: E402
from webtension.opcua import NAMESPACE_URI, LineServer, ServeOptions, build_nodes  # noqa: E402
from webtension.sim import load_line  # noqa: E402
from webtension.sim.stepper import LineStepper  # noqa: E402


def test_metadata_of_the_fife_server() -> None:
    line = load_line("fife")
    stepper = LineStepper(line, PaperPI(kp=3e-3, ki=3e-2,
                                        sample_period=line.control.sample_period))
    server = LineServer(stepper, build_nodes(stepper, "pi", {"kp": 3e-3, "ki": 3e-2}),
                        ServeOptions(port=0, speedup=2.0, publish_rate=50.0))

    async def scenario() -> dict[str, Any]:
        await server.start()
        try:
            async with Client(server.url, timeout=20) as client:
                out: dict[str, Any] = {"ns": await client.get_namespace_array(),
                                       "build": await client.get_node(
                                           ua.ObjectIds.Server_ServerStatus_BuildInfo)
                                       .read_value()}
                variables = {}
                for path, node_id in server.node_ids.items():
                    node = client.get_node(node_id)
                    props = {}
                    for prop in await node.get_properties():
                        props[(await prop.read_browse_name()).Name] = await prop.read_value()
                    msi = await node.read_attribute(ua.AttributeIds.MinimumSamplingInterval)
                    variables[path] = {
                        "msi": msi.Value.Value, "props": props,
                        "type": await node.read_type_definition(),
                        "datatype": await node.read_data_type_as_variant_type()}
                out["variables"] = variables
                objects = {}
                for name in ("Spans.span11", "Rollers.r11", "Dancers.dancer", "Control"):
                    obj = client.get_node(ua.NodeId(f"fife.{name}", server.namespace_index))
                    typedef = client.get_node(await obj.read_type_definition())
                    parent = await typedef.get_parent()
                    objects[name] = ((await typedef.read_browse_name()).Name, parent.nodeid)
                out["objects"] = objects
                await asyncio.sleep(1.5)  # the diagnostics summary is written once a second
                out["diag"] = await client.get_node(
                    ua.ObjectIds.Server_ServerDiagnostics_ServerDiagnosticsSummary).read_value()
                out["diag_on"] = await client.get_node(
                    ua.ObjectIds.Server_ServerDiagnostics_EnabledFlag).read_value()
                return out
        finally:
            await server.stop()

    out = asyncio.run(asyncio.wait_for(scenario(), 120))
    assert out["ns"][1] == "urn:webtension:opcua:server" and out["ns"][2] == NAMESPACE_URI
    assert out["build"].ProductName == "webtension line server"
    assert out["build"].ManufacturerName == "webtension"
    assert out["build"].SoftwareVersion == str(__version__)
    variables = out["variables"]
    assert len(variables) > 50
    for path, v in variables.items():
        assert v["msi"] == pytest.approx(20.0), path  # the 50 Hz publishing period
        if "EURange" in v["props"]:
            rng = v["props"]["EURange"]
            assert math.isfinite(rng.Low) and math.isfinite(rng.High), path
            assert rng.Low < rng.High, path
            assert v["type"] == ua.NodeId(ua.ObjectIds.AnalogItemType), path
        if v["datatype"] == ua.VariantType.Boolean:
            assert v["type"] == ua.NodeId(ua.ObjectIds.TwoStateDiscreteType), path
            assert {"TrueState", "FalseState"} <= set(v["props"]), path
    assert "EURange" in variables[("Control", "Command")]["props"]
    assert "EURange" in variables[("Setpoints", "Controller", "kp")]["props"]
    assert variables[("Control", "Flags")]["datatype"] == ua.VariantType.UInt16
    assert {k: v[0] for k, v in out["objects"].items()} == {
        "Spans.span11": "SpanType", "Rollers.r11": "RollerType",
        "Dancers.dancer": "DancerType", "Control": "ControllerType"}
    assert {v[1] for v in out["objects"].values()} == {ua.NodeId(ua.ObjectIds.BaseObjectType)}
    assert out["diag_on"] is True
    assert out["diag"].CumulatedSessionCount >= 1
