"""ObjectTypes with members: a plain asyncua client browses each type and its instances.

Every ObjectType (SpanType, RollerType, DancerType, ControllerType) declares its variables
with ModellingRule Mandatory; every object of the tree references its type with
HasTypeDefinition (and no other) and has each declared variable, with the same DataType and
variable type, its range inside the declaration's. One OSU server (two dancers) on 127.0.0.1.
"""

from __future__ import annotations

from typing import Any

import pytest

pytest.importorskip("asyncua")

from asyncua import Client, ua  # noqa: E402

from opcua_waits import run_bounded  # noqa: E402
from webtension.control.pi import PaperPI  # noqa: E402
from webtension.opcua import LineServer, ServeOptions, build_nodes  # noqa: E402
from webtension.sim import load_line  # noqa: E402
from webtension.sim.stepper import LineStepper  # noqa: E402

MEMBERS = {"SpanType": {"Tension"}, "RollerType": {"Speed"}, "DancerType": {"Position"},
           "ControllerType": {"Command", "Flags"}}


async def _variable(node: Any) -> dict[str, Any]:
    rules = await node.get_referenced_nodes(refs=ua.ObjectIds.HasModellingRule)
    props = {}
    for prop in await node.get_properties():
        prules = await prop.get_referenced_nodes(refs=ua.ObjectIds.HasModellingRule)
        props[(await prop.read_browse_name()).Name] = (await prop.read_value(),
                                                       [r.nodeid for r in prules])
    return {"rules": [r.nodeid for r in rules], "props": props,
            "datatype": await node.read_data_type(),
            "type": await node.read_type_definition()}


async def _browse(server: LineServer) -> dict[str, Any]:
    await server.start()
    try:
        async with Client(server.url, timeout=20) as client:
            idx = server.namespace_index
            types: dict[str, Any] = {}
            base = client.get_node(ua.ObjectIds.BaseObjectType)
            for sub in await base.get_children(refs=ua.ObjectIds.HasSubtype):
                name = await sub.read_browse_name()
                if name.NamespaceIndex != idx:
                    continue
                members = {}
                for child in await sub.get_children():
                    members[(await child.read_browse_name()).Name] = await _variable(child)
                types[name.Name] = {"id": sub.nodeid, "members": members,
                                    "abstract": await sub.read_attribute(
                                        ua.AttributeIds.IsAbstract)}
            instances: dict[str, Any] = {}
            line = client.get_node(ua.NodeId(server.stepper.line.name, idx))
            objects = [await line.get_child(f"{idx}:Control")]
            folders = {(await f.read_browse_name()).Name: f for f in await line.get_children()}
            for folder in ("Spans", "Rollers", "Dancers", "LoadCells"):
                objects += await folders[folder].get_children()
            for obj in objects:
                typedefs = await obj.get_referenced_nodes(refs=ua.ObjectIds.HasTypeDefinition)
                children = {}
                for child in await obj.get_children(refs=ua.ObjectIds.HasComponent):
                    children[(await child.read_browse_name()).Name] = await _variable(child)
                instances[obj.nodeid.Identifier] = {
                    "typedefs": [t.nodeid for t in typedefs], "children": children}
            return {"types": types, "instances": instances}
    finally:
        await server.stop()


def test_object_types_declare_their_members_and_instances_reference_them() -> None:
    line = load_line("osu")
    stepper = LineStepper(line, PaperPI(kp=2e-3, ki=2e-2,
                                        sample_period=line.control.sample_period))
    server = LineServer(stepper, build_nodes(stepper, "pi", {"kp": 2e-3, "ki": 2e-2}),
                        ServeOptions(port=0, speedup=2.0))
    out = run_bounded(_browse(server))
    types, instances = out["types"], out["instances"]
    assert {k: set(v["members"]) for k, v in types.items()} == MEMBERS
    mandatory = ua.NodeId(ua.ObjectIds.ModellingRule_Mandatory)
    for name, t in types.items():
        assert t["abstract"].Value.Value is False, name
        for member, m in t["members"].items():
            assert m["rules"] == [mandatory], (name, member)
            assert all(rules == [mandatory] for _, rules in m["props"].values()), (name, member)
    tension = types["SpanType"]["members"]["Tension"]
    assert tension["type"] == ua.NodeId(ua.ObjectIds.AnalogItemType)
    assert tension["props"]["EngineeringUnits"][0].DisplayName.Text == "N"
    assert types["ControllerType"]["members"]["Flags"]["datatype"] == \
        ua.NodeId(ua.ObjectIds.UInt16)
    by_folder = {"Spans": "SpanType", "Rollers": "RollerType", "Dancers": "DancerType",
                 "Control": "ControllerType"}
    seen = set()
    for ident, inst in instances.items():
        parts = ident.split(".")
        folder = parts[1]
        if folder == "LoadCells":  # no type of their own: folders
            assert inst["typedefs"] == [ua.NodeId(ua.ObjectIds.FolderType)], ident
            continue
        tname = by_folder[folder]
        seen.add(tname)
        assert inst["typedefs"] == [types[tname]["id"]], ident  # exactly one, its type
        for member, decl in types[tname]["members"].items():
            got = inst["children"][member]
            assert got["datatype"] == decl["datatype"] and got["type"] == decl["type"], ident
            assert got["rules"] == []  # an instance carries no ModellingRule
            if "EURange" in decl["props"]:
                outer, inner = decl["props"]["EURange"][0], got["props"]["EURange"][0]
                assert outer.Low <= inner.Low and inner.High <= outer.High, (ident, member)
    assert seen == set(MEMBERS)
    assert sum(1 for i in instances if i.split(".")[1] == "Dancers") == 2
