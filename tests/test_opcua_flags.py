"""The controller's own status word reaches ``Control/Flags`` (and Restart clears it).

A Fife server runs an industrial PI whose command is clipped to ±1 mm/s and whose error limit
is 3 N. Raising the tension reference to 80 N drives the error past the limit with the command
clipped: the kernel sets FLAG_SATURATED (2) and latches FLAG_UNSTABLE (4), and a plain asyncua
client reads both bits in ``Control/Flags`` while the line itself has not diverged
(``Status/Diverged`` empty, values Good). Restart puts the line and the controller back to
their initial state and the bits clear. Loopback, a free port, bounded waits.
"""

from __future__ import annotations

from functools import partial
from typing import Any

import pytest

pytest.importorskip("asyncua")

from asyncua import Client, ua  # noqa: E402

from opcua_waits import run_bounded, wait_until  # noqa: E402
from webtension.control.base import FLAG_SATURATED, FLAG_UNSTABLE  # noqa: E402
from webtension.control.industrial_pi import IndustrialPI  # noqa: E402
from webtension.control.robust import Safeguards  # noqa: E402
from webtension.opcua import LineServer, ServeOptions, build_nodes  # noqa: E402
from webtension.sim import load_line  # noqa: E402
from webtension.sim.stepper import LineStepper  # noqa: E402


def _node(client: Client, server: LineServer, *path: str) -> Any:
    return client.get_node(server.node_ids[path])


def test_controller_flags_reach_control_flags_and_restart_clears_them() -> None:
    line = load_line("fife")
    ctrl = IndustrialPI(3e-3, 3e-2, line.control.sample_period,
                        safeguards=Safeguards(output_limits=(-1e-3, 1e-3), error_limit=3.0))
    stepper = LineStepper(line, ctrl)
    server = LineServer(stepper, build_nodes(stepper), ServeOptions(port=0, speedup=4.0,
                                                                     max_catchup=50))

    async def scenario() -> dict[str, Any]:
        await server.start()
        try:
            async with Client(server.url, timeout=20) as client:
                node = partial(_node, client, server)
                flags, diverged = node("Control", "Flags"), node("Status", "Diverged")
                seen: dict[str, Any] = {"before": await flags.read_value(), "bits": 0}
                await node("Setpoints", "TensionReference").write_value(
                    ua.DataValue(ua.Variant(80.0, ua.VariantType.Double)))

                async def both_bits() -> bool:
                    seen["bits"] |= await flags.read_value()
                    return seen["bits"] & (FLAG_SATURATED | FLAG_UNSTABLE) == \
                        FLAG_SATURATED | FLAG_UNSTABLE
                assert await wait_until(both_bits, 60.0)
                seen["diverged"] = await diverged.read_value()
                seen["tension"] = await node("Spans", "span11", "Tension").read_data_value()
                line_node = client.get_node(ua.NodeId("fife", server.namespace_index))
                await line_node.call_method(f"{server.namespace_index}:Restart")
                clear = 0

                async def cleared() -> bool:
                    nonlocal clear
                    clear = clear + 1 if await flags.read_value() == 0 else 0
                    return clear >= 10  # ten reads in a row, over several cycles
                seen["cleared"] = await wait_until(cleared, 30.0)
                return seen
        finally:
            await server.stop()

    out = run_bounded(scenario())
    assert out["before"] == 0
    assert out["bits"] & FLAG_SATURATED and out["bits"] & FLAG_UNSTABLE
    assert out["diverged"] == "" and out["tension"].StatusCode.is_good()
    assert out["cleared"]
