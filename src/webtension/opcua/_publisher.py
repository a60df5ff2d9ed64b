"""What a served line publishes each cycle: values with status codes that say when it has failed.

A running line publishes every measured value as ``Good`` with one source and server
timestamp per cycle. A value outside its own EURange is ``UncertainEngineeringUnitsExceeded``;
while a span is slack (tension 0: the web lies loose, the model's values still computed but the
line is not in a state to produce on) every measured value is ``UncertainSensorNotAccurate``.
A diverged line publishes each measured value once more, with its last good value and
timestamps, as ``BadDeviceFailure``, and then nothing until it is reset: the timestamps stop,
so a recorder files no new rows and a client's subscription sees one change to Bad. The
``Status`` variables (cycles, why it diverged, slack) describe the server, not the line, and
``Control/Flags`` is the status word that reports the failure (bit 4 while diverged): they
stay Good with fresh timestamps.
"""

from __future__ import annotations

import math
from datetime import UTC, datetime
from typing import Any

from webtension.opcua._asyncua import ua_module
from webtension.opcua._nodes import NodeSpec

__all__ = ["Publisher", "variant_type", "convert"]


def variant_type(kind: str) -> Any:
    """The asyncua VariantType of a :class:`NodeSpec` kind.

    Parameters
    ----------
    kind : str
        ``"double"``, ``"boolean"``, ``"uint16"``, ``"uint32"`` or ``"string"``.
    """
    ua = ua_module()

    return {"double": ua.VariantType.Double, "boolean": ua.VariantType.Boolean,
            "uint16": ua.VariantType.UInt16, "uint32": ua.VariantType.UInt32,
            "string": ua.VariantType.String}[kind]


def convert(kind: str, value: Any) -> Any:
    """``value`` as the Python type of a :class:`NodeSpec` kind.

    Parameters
    ----------
    kind : str
        As :func:`variant_type`.
    value : object
        The value read.
    """
    if kind == "boolean":
        return bool(value)
    if kind in ("uint16", "uint32"):
        return int(value)
    if kind == "string":
        return str(value)
    return float(value)


class Publisher:
    """Writes the published variables of a line into the address space (module description).

    Parameters
    ----------
    aspace : asyncua AddressSpace
        The server's address space.
    published : list of (NodeId, NodeSpec)
        The variables written each cycle.
    """

    def __init__(self, aspace: Any, published: list[tuple[Any, NodeSpec]]) -> None:
        self._aspace = aspace
        self._published = [(nid, spec, variant_type(spec.kind)) for nid, spec in published]
        self._last: dict[Any, Any] = {}
        self._last_stamp = datetime.now(UTC)
        self.failed_published = False

    async def publish(self, health: str) -> None:
        """Write every published variable for this cycle.

        Parameters
        ----------
        health : str
            ``"good"``, ``"slack"`` or ``"diverged"``.
        """
        ua = ua_module()

        now = datetime.now(UTC)
        write = self._aspace.write_attribute_value
        failed = health == "diverged"
        codes = ua.StatusCodes
        for node_id, spec, vt in self._published:
            line_value = spec.path[0] != "Status" and spec.path != ("Control", "Flags")
            if failed and line_value:
                if self.failed_published:
                    continue
                last = self._last.get(node_id)
                if last is None:
                    last = ua.Variant(convert(spec.kind, spec.read()), vt)
                await write(node_id, ua.AttributeIds.Value, ua.DataValue(
                    last, StatusCode=ua.StatusCode(codes.BadDeviceFailure),
                    SourceTimestamp=self._last_stamp, ServerTimestamp=self._last_stamp))
                continue
            value = convert(spec.kind, spec.read())
            code = codes.Good
            if line_value and health == "slack":
                code = codes.UncertainSensorNotAccurate
            if line_value and spec.kind == "double" and not (
                    math.isnan(spec.low) or spec.low <= value <= spec.high):
                code = codes.UncertainEngineeringUnitsExceeded
            variant = ua.Variant(value, vt)
            if line_value:
                self._last[node_id] = variant
            await write(node_id, ua.AttributeIds.Value, ua.DataValue(
                variant, StatusCode=ua.StatusCode(code), SourceTimestamp=now,
                ServerTimestamp=now))
        if failed:
            self.failed_published = True
        else:
            self._last_stamp = now
            self.failed_published = False
