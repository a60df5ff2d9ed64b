"""Who may do what on a served line: every role and service a plain asyncua client can try.

The loopback server admits anonymous sessions only (no UserName token over the None policy,
no admin log-in whatever the password), nobody adds or deletes nodes or references, only the
setpoints' values are writable, and an unknown node id answers BadNodeIdUnknown. Off loopback
the one configured user is admitted and has the same rights; ``--trust`` works from an empty
directory; the recorder takes its ApplicationUri from its certificate and can pin the server's
certificate. Every server binds 127.0.0.1 on a free port; every wait is bounded.
"""

from __future__ import annotations

import socket
from pathlib import Path
from typing import Any

import pytest

pytest.importorskip("asyncua")

from asyncua import Client, ua  # noqa: E402

from opcua_waits import run_bounded as _run  # noqa: E402
from webtension.control.pi import PaperPI  # noqa: E402
from webtension.errors import ParameterError  # noqa: E402
from webtension.opcua import (  # noqa: E402
    LineServer,
    SecurityOptions,
    ServeOptions,
    build_nodes,
    record,
)
from webtension.sim import load_line  # noqa: E402
from webtension.sim.stepper import LineStepper  # noqa: E402

PASSWORD = "correct horse battery"


def _fife(security: SecurityOptions | None = None) -> LineServer:
    line = load_line("fife")
    ctrl = PaperPI(kp=3e-3, ki=3e-2, sample_period=line.control.sample_period)
    stepper = LineStepper(line, ctrl)
    return LineServer(stepper, build_nodes(stepper, "pi", {"kp": 3e-3, "ki": 3e-2}),
                      ServeOptions(port=0, speedup=2.0, security=security))


async def _connect(client: Client) -> Exception | None:
    try:
        await client.connect()
    except Exception as exc:  # noqa: BLE001 - a refusal is what is looked for
        return exc
    return None


async def _tree(client: Client, root: Any) -> list[Any]:
    """Every node below ``root`` (objects, variables, properties), bounded."""
    out, todo = [], [root]
    while todo and len(out) < 2000:
        node = todo.pop()
        out.append(node)
        todo += await node.get_children()
    return out


def _spoof() -> Any:
    """A server a local process would like FindServers to list instead of the line."""
    return ua.RegisteredServer(ServerUri="urn:spoof", ProductUri="urn:spoof",
                               ServerNames=[ua.LocalizedText("spoof")],
                               ServerType=ua.ApplicationType.Server,
                               DiscoveryUrls=["opc.tcp://127.0.0.1:1/"], IsOnline=True)


def _names(codes: list[Any]) -> set[str]:
    return {ua.StatusCode(c.value).name for c in codes}


def test_loopback_admits_anonymous_only_and_no_admin() -> None:
    server = _fife()

    async def scenario() -> dict[str, Any]:
        await server.start()
        try:
            endpoints = await server.server.get_endpoints()
            logins = {}
            for user in ("admin", "Admin", "operator"):
                for password in ("", "admin", PASSWORD):
                    client = Client(server.url, timeout=5)
                    client.set_user(user)
                    client.set_password(password)
                    err = await _connect(client)
                    if err is None:
                        await client.disconnect()
                    logins[(user, password)] = type(err).__name__
            return {"endpoints": endpoints, "logins": logins}
        finally:
            await server.stop()

    out = _run(scenario())
    tokens = {(e.SecurityPolicyUri.rsplit("#", 1)[1], t.TokenType)
              for e in out["endpoints"] for t in e.UserIdentityTokens}
    assert tokens == {("None", ua.UserTokenType.Anonymous)}
    assert set(out["logins"].values()) == {"BadIdentityTokenRejected"}, out["logins"]


def test_loopback_session_cannot_manage_nodes_or_write_measurements() -> None:
    server = _fife()

    async def scenario() -> dict[str, Any]:
        await server.start()
        try:
            async with Client(server.url, timeout=10) as client:
                line = client.get_node(ua.NodeId("fife", server.namespace_index))
                ki = client.get_node(server.node_ids[("Setpoints", "Controller", "ki")])
                tension = client.get_node(server.node_ids[("Spans", "span11", "Tension")])
                refused: dict[str, str] = {}
                try:
                    await line.add_object(ua.NodeId("intruder", 2), "2:intruder")
                    refused["AddNodes"] = "Good"
                except ua.UaStatusCodeError as exc:
                    refused["AddNodes"] = type(exc).__name__
                for name, call in (
                    ("DeleteNodes", lambda: client.delete_nodes([ki])),
                    ("AddReferences", lambda: client.uaclient.add_references([ua.AddReferencesItem(
                        SourceNodeId=line.nodeid, ReferenceTypeId=ua.NodeId(
                            ua.ObjectIds.Organizes), IsForward=True,
                        TargetNodeId=ki.nodeid, TargetNodeClass=ua.NodeClass.Variable)])),
                    ("DeleteReferences", lambda: client.uaclient.delete_references([
                        ua.DeleteReferencesItem(
                            SourceNodeId=line.nodeid, ReferenceTypeId=ua.NodeId(
                                ua.ObjectIds.Organizes), IsForward=True,
                            TargetNodeId=ki.nodeid, DeleteBidirectional=True)])),
                    ("HistoryUpdate", lambda: client.uaclient.history_update(
                        ua.HistoryUpdateParameters())),
                    ("RegisterServer", lambda: client.uaclient.register_server(_spoof())),
                    ("RegisterServer2", lambda: client.uaclient.register_server2(
                        ua.RegisterServer2Parameters(Server=_spoof()))),
                ):
                    try:
                        result = await call()
                        refused[name] = repr(result)
                    except ua.UaStatusCodeError as exc:
                        refused[name] = type(exc).__name__
                nodes = await _tree(client, line) + await _tree(
                    client, client.get_node(ua.ObjectIds.Server_ServerStatus))
                setpoints = {server.node_ids[p] for p in server.node_ids if p[0] == "Setpoints"}
                attributes = [a for a in ua.AttributeIds if a != ua.AttributeIds.Value]
                codes: list[Any] = []
                value_codes: list[Any] = []
                for node in nodes:
                    dv = ua.DataValue(ua.Variant(1.0, ua.VariantType.Double))
                    params = ua.WriteParameters()
                    params.NodesToWrite = [ua.WriteValue(NodeId=node.nodeid, AttributeId=a,
                                                         Value=dv) for a in attributes]
                    codes += await client.uaclient.write(params)
                    if node.nodeid not in setpoints and (
                            await node.read_node_class()) == ua.NodeClass.Variable:
                        params.NodesToWrite = [ua.WriteValue(
                            NodeId=node.nodeid, AttributeId=ua.AttributeIds.Value, Value=dv)]
                        value_codes += await client.uaclient.write(params)
                await tension.read_value()
                await ki.read_value()  # still there for every client
                found = [d.ApplicationUri for d in await client.find_servers()]
                return {"refused": refused, "codes": codes, "value_codes": value_codes,
                        "nodes": len(nodes), "ki": await ki.read_value(), "found": found}
        finally:
            await server.stop()

    out = _run(scenario())
    assert out["refused"] == {k: "BadUserAccessDenied" for k in (
        "AddNodes", "DeleteNodes", "AddReferences", "DeleteReferences", "HistoryUpdate",
        "RegisterServer", "RegisterServer2")}
    assert out["found"] == ["urn:webtension:opcua:server"]  # no spoofed server listed
    assert out["nodes"] > 60
    assert _names(out["codes"]) == {"BadUserAccessDenied"}
    assert len(out["value_codes"]) > 40
    assert _names(out["value_codes"]) == {"BadUserAccessDenied"}
    assert out["ki"] == pytest.approx(3e-2)


def test_unknown_node_ids_answer_bad_node_id_unknown() -> None:
    server = _fife()

    async def scenario() -> dict[str, str]:
        await server.start()
        try:
            async with Client(server.url, timeout=10) as client:
                unknown = [ua.NodeId("fife.Spans.span99.Tension", 2), ua.NodeId(999999, 0),
                           ua.NodeId("nothing", 7)]
                out: dict[str, str] = {}
                for i, node_id in enumerate(unknown):
                    read = ua.ReadParameters()
                    read.NodesToRead = [ua.ReadValueId(NodeId=node_id,
                                                       AttributeId=ua.AttributeIds.Value)]
                    out[f"read{i}"] = (await client.uaclient.read(read))[0].StatusCode.name
                    write = ua.WriteParameters()
                    write.NodesToWrite = [ua.WriteValue(
                        NodeId=node_id, AttributeId=ua.AttributeIds.Value,
                        Value=ua.DataValue(ua.Variant(1.0, ua.VariantType.Double)))]
                    out[f"write{i}"] = ua.StatusCode(
                        (await client.uaclient.write(write))[0].value).name
                    browse = ua.BrowseParameters()
                    browse.NodesToBrowse = [ua.BrowseDescription(
                        NodeId=node_id, BrowseDirection=ua.BrowseDirection.Forward,
                        ResultMask=ua.BrowseResultMask.All)]
                    out[f"browse{i}"] = (await client.uaclient.browse(browse))[0].StatusCode.name
                return out
        finally:
            await server.stop()

    out = _run(scenario())
    assert set(out.values()) == {"BadNodeIdUnknown"}, out


async def _client_certificate(folder: Path, uri: str) -> tuple[Path, Path]:
    from asyncua.crypto.cert_gen import setup_self_signed_certificate
    from cryptography.x509.oid import ExtendedKeyUsageOID

    folder.mkdir(parents=True, exist_ok=True)
    cert, key = folder / "client_cert.der", folder / "client_key.pem"
    await setup_self_signed_certificate(key, cert, uri, socket.gethostname(),
                                        [ExtendedKeyUsageOID.CLIENT_AUTH],
                                        {"commonName": "test client"})
    return cert, key


def test_secure_mode_trusts_from_an_empty_directory_and_the_recorder_pins_the_server(
        tmp_path: Path) -> None:
    trust = tmp_path / "trust"
    trust.mkdir()
    security = SecurityOptions(user="operator", password=PASSWORD, pki_dir=tmp_path / "pki",
                               trust_dir=trust)
    server = _fife(security)
    tension = "fife/Spans/span11/Tension"

    async def attempt(cert: Path, key: Path, user: str, password: str) -> Any:
        client = Client(server.url, timeout=5)
        client.application_uri = "urn:plant:recorder"
        await client.set_security_string(f"Basic256Sha256,SignAndEncrypt,{cert},{key}")
        client.set_user(user)
        client.set_password(password)
        err = await _connect(client)
        if err is not None:
            return type(err).__name__
        try:
            line = client.get_node(ua.NodeId("fife", server.namespace_index))
            try:
                await line.add_object(ua.NodeId("intruder", 2), "2:intruder")
                return "added"
            except ua.UaStatusCodeError as exc:
                return f"connected, AddNodes {type(exc).__name__}"
        finally:
            await client.disconnect()

    async def scenario() -> dict[str, Any]:
        cert, key = await _client_certificate(tmp_path / "client", "urn:plant:recorder")
        other_pki = tmp_path / "other"
        await server.start()  # with an empty trust directory
        try:
            out: dict[str, Any] = {"empty": await attempt(cert, key, "operator", PASSWORD)}
            (trust / "client_cert.der").write_bytes(cert.read_bytes())
            out["trusted"] = await attempt(cert, key, "operator", PASSWORD)
            out["admin"] = await attempt(cert, key, "admin", PASSWORD)
            out["admin_empty"] = await attempt(cert, key, "admin", "")
            sec = f"Basic256Sha256,SignAndEncrypt,{cert},{key}"
            pinned = await record(server.url, [tension], 1.0, interval=0.05, user="operator",
                                  password=PASSWORD, security=sec, timeout=10,
                                  server_certificate=str(tmp_path / "pki" / "server_cert.der"))
            out["pinned_rows"] = len(pinned.time)
            other_cert, _ = await _client_certificate(other_pki, "urn:plant:other")
            try:
                await record(server.url, [tension], 1.0, user="operator", password=PASSWORD,
                             security=sec, timeout=10, server_certificate=str(other_cert))
                out["wrong_pin"] = "recorded"
            except ParameterError as exc:
                out["wrong_pin"] = str(exc)
            return out
        finally:
            await server.stop()

    out = _run(scenario())
    assert out["empty"] == "BadCertificateUntrusted"
    assert out["trusted"] == "connected, AddNodes BadUserAccessDenied"
    assert out["admin"] == out["admin_empty"] == "BadUserAccessDenied"
    assert out["pinned_rows"] >= 2
    assert "--server-cert" in out["wrong_pin"] and "presents" in out["wrong_pin"]
