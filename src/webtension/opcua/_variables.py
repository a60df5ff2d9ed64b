"""How one variable of a served line's tree is made: value, description, unit, range, type.

The same construction serves the instances (``Spans/span11/Tension``) and the
InstanceDeclarations of their ObjectTypes (``SpanType/Tension``,
:mod:`webtension.opcua._types`), so a type declares exactly what its instances carry:
a Description, the ``EngineeringUnits`` property when the variable has a unit, and with an
``EURange`` the type definition ``AnalogItemType`` (whose EURange property is mandatory).
"""

from __future__ import annotations

import math
from typing import Any

from webtension.opcua._asyncua import ua_module
from webtension.opcua._nodes import UNECE_CODES, NodeSpec
from webtension.opcua._publisher import variant_type

__all__ = ["add_variable", "eu_information", "retype"]


async def add_variable(parent: Any, node_id: Any, name: Any, spec: NodeSpec,
                       value: Any) -> tuple[Any, list[Any]]:
    """Add the variable of ``spec`` below ``parent``; returns it and its properties.

    Parameters
    ----------
    parent : asyncua Node
        The object (or ObjectType) it belongs to.
    node_id : asyncua NodeId
        Its NodeId; the properties get ``<identifier>.EngineeringUnits`` and ``.EURange``.
    name : asyncua QualifiedName
        Its browse name.
    spec : NodeSpec
        Unit, range, kind and description.
    value : Any
        Its initial value (converted to the spec's kind).

    Returns
    -------
    (Node, list of Node)
        The variable and the properties added to it.
    """
    ua = ua_module()
    node = await parent.add_variable(node_id, name, ua.Variant(value, variant_type(spec.kind)))
    await node.write_attribute(ua.AttributeIds.Description, ua.DataValue(
        ua.Variant(ua.LocalizedText(spec.description), ua.VariantType.LocalizedText)))
    props = []
    if spec.unit:
        props.append(await node.add_property(
            ua.NodeId(f"{node_id.Identifier}.EngineeringUnits", node_id.NamespaceIndex),
            ua.QualifiedName("EngineeringUnits", 0), eu_information(spec.unit)))
    if not math.isnan(spec.low):
        props.append(await node.add_property(
            ua.NodeId(f"{node_id.Identifier}.EURange", node_id.NamespaceIndex),
            ua.QualifiedName("EURange", 0), ua.Range(spec.low, spec.high)))
        # with its EURange (mandatory) it is an AnalogItem: say so, for HMIs that look
        await retype(node, ua.ObjectIds.BaseDataVariableType, ua.ObjectIds.AnalogItemType)
    return node, props


async def retype(node: Any, old: int, new: Any) -> None:
    """Replace ``node``'s HasTypeDefinition ``old`` by ``new``.

    Parameters
    ----------
    node : asyncua Node
        The node.
    old : int
        ObjectIds number of the type definition it was created with.
    new : int or asyncua NodeId
        The type definition it gets.
    """
    ua = ua_module()
    await node.delete_reference(ua.NodeId(old), ua.ObjectIds.HasTypeDefinition,
                                bidirectional=False)
    await node.add_reference(new if isinstance(new, ua.NodeId) else ua.NodeId(new),
                             ua.ObjectIds.HasTypeDefinition, bidirectional=False)


def eu_information(unit: str) -> Any:
    """OPC UA EUInformation of ``unit`` (UNECE code when it has one, else UnitId -1).

    Parameters
    ----------
    unit : str
        The unit as the tree writes it (``"N"``, ``"m/s"``...).

    Returns
    -------
    asyncua EUInformation
    """
    ua = ua_module()

    code = UNECE_CODES.get(unit)
    unit_id = -1
    if code is not None:
        unit_id = 0
        for ch in code:
            unit_id = (unit_id << 8) | ord(ch)
    return ua.EUInformation(NamespaceUri="http://www.opcfoundation.org/UA/units/un/cefact",
                            UnitId=unit_id, DisplayName=ua.LocalizedText(unit),
                            Description=ua.LocalizedText(unit))
