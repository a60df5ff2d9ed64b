"""What one publishing cycle writes: Good, Uncertain while slack or out of range, Bad once.

The publisher of a served line is driven directly (no server, no network) with a recording
address space, cycle by cycle through the three health states, so each status code and
timestamp rule is checked exactly: a slack line publishes its measured values
UncertainSensorNotAccurate (the Status variables and Control/Flags stay Good), a value
outside its EURange is UncertainEngineeringUnitsExceeded, a diverged line writes each measured
value once more as BadDeviceFailure with its last good value and timestamp and then nothing,
and a recovered line is Good with fresh timestamps again.
"""

from __future__ import annotations

import asyncio
import math
from typing import Any

import pytest

pytest.importorskip("asyncua")

from asyncua import ua  # noqa: E402

from webtension.opcua import NodeSpec  # noqa: E402
from webtension.opcua._publisher import Publisher  # noqa: E402


class _Space:
    """Records every write of a cycle: node id -> DataValue."""

    def __init__(self) -> None:
        self.cycle: dict[Any, Any] = {}

    async def write_attribute_value(self, node_id: Any, attr: Any, dv: Any) -> None:
        assert attr == ua.AttributeIds.Value
        self.cycle[node_id] = dv


def _publish(pub: Publisher, space: _Space, health: str) -> dict[Any, Any]:
    space.cycle = {}
    asyncio.run(pub.publish(health))
    return space.cycle


def test_status_codes_and_timestamps_follow_the_line_health() -> None:
    values = {"tension": 60.0, "flags": 0}
    tension = NodeSpec(("Spans", "span1", "Tension"), "N", 0.0, 100.0, "double", "tension",
                       lambda: values["tension"])
    flags = NodeSpec(("Control", "Flags"), "", math.nan, math.nan, "uint16", "flags",
                     lambda: values["flags"])
    cycles = NodeSpec(("Status", "Cycles"), "", math.nan, math.nan, "uint32", "cycles",
                      lambda: 7)
    ids = {"tension": ua.NodeId("t", 2), "flags": ua.NodeId("f", 2), "cycles": ua.NodeId("c", 2)}
    space = _Space()
    pub = Publisher(space, [(ids["tension"], tension), (ids["flags"], flags),
                            (ids["cycles"], cycles)])

    def codes(cycle: dict[Any, Any]) -> dict[str, str]:
        return {k: cycle[v].StatusCode.name for k, v in ids.items() if v in cycle}

    good = _publish(pub, space, "good")
    assert codes(good) == {"tension": "Good", "flags": "Good", "cycles": "Good"}
    slack = _publish(pub, space, "slack")
    assert codes(slack) == {"tension": "UncertainSensorNotAccurate", "flags": "Good",
                            "cycles": "Good"}
    values["tension"] = 150.0  # above its EURange of 0-100 N
    assert codes(_publish(pub, space, "good"))["tension"] == "UncertainEngineeringUnitsExceeded"
    values["tension"] = 61.0
    last_good = _publish(pub, space, "good")
    values.update(tension=math.nan, flags=4)
    bad = _publish(pub, space, "diverged")
    assert codes(bad) == {"tension": "BadDeviceFailure", "flags": "Good", "cycles": "Good"}
    assert bad[ids["tension"]].Value.Value == 61.0  # the last good value ...
    assert bad[ids["tension"]].SourceTimestamp == last_good[ids["tension"]].SourceTimestamp
    assert bad[ids["flags"]].Value.Value == 4  # the status word says why, fresh
    again = _publish(pub, space, "diverged")
    assert set(again) == {ids["flags"], ids["cycles"]}  # the line's values are not rewritten
    values["tension"] = 62.0
    back = _publish(pub, space, "good")
    assert codes(back)["tension"] == "Good" and back[ids["tension"]].Value.Value == 62.0
    assert back[ids["tension"]].SourceTimestamp > bad[ids["tension"]].SourceTimestamp
