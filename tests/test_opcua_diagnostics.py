"""ServerDiagnostics counters that count: sessions, subscriptions, rejected requests.

A Fife server on 127.0.0.1 (free port). Plain asyncua clients open and close sessions and
subscriptions, try a user-name log-in the loopback server does not offer, and send requests
it refuses (AddNodes, DeleteNodes); a last client reads the summary and its components and
compares them with what was done.
"""

from __future__ import annotations

import asyncio
from typing import Any

import pytest

pytest.importorskip("asyncua")

from asyncua import Client, ua  # noqa: E402

from opcua_waits import run_bounded, wait_until  # noqa: E402
from webtension.control.pi import PaperPI  # noqa: E402
from webtension.opcua import LineServer, ServeOptions, build_nodes  # noqa: E402
from webtension.sim import load_line  # noqa: E402
from webtension.sim.stepper import LineStepper  # noqa: E402

SUMMARY = "Server_ServerDiagnostics_ServerDiagnosticsSummary"


class _Handler:
    def datachange_notification(self, node: Any, val: Any, data: Any) -> None:
        pass


def _server() -> LineServer:
    line = load_line("fife")
    stepper = LineStepper(line, PaperPI(kp=3e-3, ki=3e-2,
                                        sample_period=line.control.sample_period))
    return LineServer(stepper, build_nodes(stepper, "pi", {"kp": 3e-3, "ki": 3e-2}),
                      ServeOptions(port=0, speedup=2.0, publish_rate=50.0))


async def _summary(client: Client) -> dict[str, int]:
    value = await client.get_node(getattr(ua.ObjectIds, SUMMARY)).read_value()
    fields = ("CurrentSessionCount", "CumulatedSessionCount", "RejectedSessionCount",
              "SecurityRejectedSessionCount", "CurrentSubscriptionCount",
              "CumulatedSubscriptionCount", "PublishingIntervalCount", "RejectedRequestsCount",
              "SecurityRejectedRequestsCount", "SessionTimeoutCount", "SessionAbortCount")
    out = {f: getattr(value, f) for f in fields}
    for f in fields[:9]:  # the component variables say the same
        node = client.get_node(getattr(ua.ObjectIds, f"{SUMMARY}_{f}"))
        out[f"component {f}"] = await node.read_value()
    return out


def test_diagnostics_summary_counts_sessions_subscriptions_and_refusals() -> None:
    server = _server()

    async def scenario() -> dict[str, Any]:
        await server.start()
        try:
            snapshots: dict[str, Any] = {}
            tension = server.node_ids[("Spans", "span11", "Tension")]
            async with Client(server.url, timeout=10) as first:
                # two subscriptions at different publishing intervals, one at the same
                subs = [await first.create_subscription(period, _Handler())
                        for period in (50, 200, 200)]
                for sub in subs:
                    await sub.subscribe_data_change(first.get_node(tension))
                async with Client(server.url, timeout=10) as second:
                    refused = []
                    for call in (
                            lambda: second.delete_nodes([second.get_node(tension)]),
                            lambda: second.nodes.objects.add_folder(
                                ua.NodeId("intruder", 2), "2:intruder")):
                        try:
                            await call()
                            refused.append("Good")
                        except ua.UaStatusCodeError as exc:
                            refused.append(type(exc).__name__)
                    snapshots["refused"] = refused
                    intruder = Client(server.url, timeout=5)
                    intruder.set_user("admin")
                    intruder.set_password("admin")
                    try:
                        await intruder.connect()
                        snapshots["login"] = "admitted"
                        await intruder.disconnect()
                    except Exception as exc:  # noqa: BLE001 - the refusal is looked for
                        snapshots["login"] = type(exc).__name__

                    async def both_open() -> bool:
                        s = await _summary(second)
                        return (s["CurrentSessionCount"] == 2
                                and s["RejectedRequestsCount"] >= 3)

                    assert await wait_until(both_open, 10.0)
                    snapshots["open"] = await _summary(second)
                await subs[0].delete()
            async with Client(server.url, timeout=10) as last:
                async def settled() -> bool:
                    s = await _summary(last)
                    return s["CurrentSessionCount"] == 1 and s["CurrentSubscriptionCount"] == 0

                assert await wait_until(settled, 10.0)
                snapshots["after"] = await _summary(last)
            return snapshots
        finally:
            await server.stop()

    out = run_bounded(scenario())
    assert out["refused"] == ["BadUserAccessDenied", "BadUserAccessDenied"]
    assert out["login"] != "admitted"
    during, after = out["open"], out["after"]
    assert during["CurrentSessionCount"] == 2 and during["CumulatedSessionCount"] == 2
    assert during["CurrentSubscriptionCount"] == 3
    assert during["CumulatedSubscriptionCount"] == 3
    assert during["PublishingIntervalCount"] == 2  # 50 ms and 200 ms
    # the user-name log-in: one rejected session, for security (a token not offered)
    assert during["RejectedSessionCount"] == 1 and during["SecurityRejectedSessionCount"] == 1
    # DeleteNodes, AddNodes and the refused ActivateSession: rejected for security
    assert during["RejectedRequestsCount"] == 3
    assert during["SecurityRejectedRequestsCount"] == 3
    for field in ("CurrentSessionCount", "CumulatedSubscriptionCount",
                  "RejectedRequestsCount"):
        assert during[f"component {field}"] == during[field]
    # both earlier sessions closed (their subscriptions with them), the reader's is open
    assert after["CurrentSessionCount"] == 1 and after["CumulatedSessionCount"] == 3
    assert after["CurrentSubscriptionCount"] == 0 and after["PublishingIntervalCount"] == 0
    assert after["CumulatedSubscriptionCount"] == 3
    assert after["RejectedSessionCount"] == 1
    assert after["SessionTimeoutCount"] == 0 and after["SessionAbortCount"] == 0


def test_counters_of_two_servers_stay_apart() -> None:
    a, b = _server(), _server()

    async def scenario() -> tuple[dict[str, int], dict[str, int]]:
        await a.start()
        await b.start()
        try:
            async with Client(a.url, timeout=10) as ca:
                try:
                    await ca.delete_nodes([ca.get_node(a.node_ids[("Control", "Command")])])
                except ua.UaStatusCodeError:
                    pass
                async with Client(b.url, timeout=10) as cb:
                    async def counted() -> bool:
                        return (await _summary(ca))["RejectedRequestsCount"] == 1

                    assert await wait_until(counted, 10.0)
                    await asyncio.sleep(1.2)  # b's summary is written once a second too
                    return await _summary(ca), await _summary(cb)
        finally:
            await a.stop()
            await b.stop()

    sa, sb = run_bounded(scenario())
    assert sa["RejectedRequestsCount"] == 1 and sb["RejectedRequestsCount"] == 0
    assert sa["CurrentSessionCount"] == 1 and sb["CurrentSessionCount"] == 1
