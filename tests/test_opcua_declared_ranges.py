"""The controller gains an OPC UA client may write stay inside the class's declared ranges.

A served gain's EURange is the design's neighbourhood (0 to GAIN_FACTOR x the design value)
cut to ``Capabilities.ranges``, so the range a commissioning tool reads is the range a write
is held to, and no write reaches ``make_controller`` only to be refused there.
"""

from __future__ import annotations

import pytest

pytest.importorskip("asyncua")

from webtension.control.pi import PaperPI  # noqa: E402
from webtension.control.registry import capabilities  # noqa: E402
from webtension.errors import ParameterError  # noqa: E402
from webtension.opcua import NodeSpec, build_nodes  # noqa: E402
from webtension.opcua._nodes import GAIN_FACTOR  # noqa: E402
from webtension.sim import load_line  # noqa: E402
from webtension.sim.stepper import LineStepper  # noqa: E402


def _gain_nodes(kp: float, ki: float) -> dict[str, NodeSpec]:
    line = load_line("fife")
    assert line.control is not None
    stepper = LineStepper(line, PaperPI(kp=kp, ki=ki, sample_period=line.control.sample_period))
    nodes = build_nodes(stepper, "pi", {"kp": kp, "ki": ki})
    return {n.path[-1]: n for n in nodes if n.path[:2] == ("Setpoints", "Controller")}


def test_a_gain_near_its_declared_limit_is_served_only_up_to_it() -> None:
    kp_high = capabilities("pi").ranges["kp"][1]
    kp = 0.5 * kp_high  # GAIN_FACTOR x kp would pass the declared limit
    assert GAIN_FACTOR * kp > kp_high
    nodes = _gain_nodes(kp, 3e-2)
    node = nodes["kp"]
    assert (node.low, node.high) == (0.0, kp_high)
    assert node.write is not None
    node.write(kp_high)
    with pytest.raises(ParameterError, match=r"kp"):
        node.write(kp_high * 1.01)


def test_a_small_design_keeps_its_neighbourhood() -> None:
    nodes = _gain_nodes(3e-3, 3e-2)
    for name, design in (("kp", 3e-3), ("ki", 3e-2)):
        node = nodes[name]
        assert node.low == 0.0
        assert node.high == pytest.approx(GAIN_FACTOR * design)
        assert node.write is not None
        with pytest.raises(ParameterError):
            node.write(-design)
