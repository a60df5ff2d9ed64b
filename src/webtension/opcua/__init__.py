"""The simulated line as a live OPC UA server, and a recorder of OPC UA variables.

- :class:`LineServer` serves a :class:`~webtension.sim.stepper.LineStepper` over OPC UA
  (asyncua): measurements published at ``publish_rate``, checked writable setpoints, loopback
  by default, Basic256Sha256 with certificates and a user off loopback.
- :func:`build_nodes` is the node tree (docs/opcua.md draws it).
- :func:`record` and :func:`write_log` subscribe to variables of any OPC UA server and write
  a log ``webtension fft`` reads.

The command line is ``webtension opcua serve LINE`` and ``webtension opcua record URL``.

Examples
--------
>>> from webtension.sim import load_line
>>> from webtension.sim.stepper import LineStepper
>>> from webtension.opcua import build_nodes
>>> [".".join(n.path) for n in build_nodes(LineStepper(load_line("osu")))][:2]
['SimulatedTime', 'Spans.span1.Tension']
"""

from webtension.opcua._nodes import NodeSpec, build_nodes, command_limit, gain_range
from webtension.opcua._record import Recording, record, write_log
from webtension.opcua._security import PASSWORD_ENV, SecurityOptions
from webtension.opcua._server import NAMESPACE_URI, CycleStats, LineServer, ServeOptions

__all__ = [
    "NAMESPACE_URI",
    "PASSWORD_ENV",
    "CycleStats",
    "LineServer",
    "NodeSpec",
    "Recording",
    "SecurityOptions",
    "ServeOptions",
    "build_nodes",
    "command_limit",
    "gain_range",
    "record",
    "write_log",
]
