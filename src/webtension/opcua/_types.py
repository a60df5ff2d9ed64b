"""The ObjectTypes of a served line, with their members, and the instances that use them.

``SpanType``, ``RollerType``, ``DancerType`` and ``ControllerType`` are subtypes of
BaseObjectType in the line's namespace. Each declares the variables every instance of it
carries (OPC UA Part 3 InstanceDeclarations: ``SpanType/Tension``, ``RollerType/Speed``,
``DancerType/Position``, ``ControllerType/Command`` and ``ControllerType/Flags``) with the
ModellingRule ``Mandatory``, the same DataType, unit and variable type as the instances, and
an EURange covering the instances' ranges; their properties (EngineeringUnits, EURange) are
Mandatory too. The members are taken from the tree itself (:func:`type_members`): a variable
is a member when every object of its folder has it, so a type never declares what an
instance lacks.

The objects reference their type with HasTypeDefinition. They are created as plain objects
and then retyped rather than instantiated from the type: asyncua's instantiation would copy
the declarations into every object under the very NodeIds the tree gives its variables.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from webtension.opcua._asyncua import ua_module
from webtension.opcua._nodes import NodeSpec
from webtension.opcua._publisher import convert
from webtension.opcua._variables import add_variable

__all__ = ["OBJECT_TYPES", "add_object_types", "type_members", "typed_path"]

#: Folder of the objects -> (type name, its description, {member: description}).
OBJECT_TYPES: dict[str, tuple[str, str, dict[str, str]]] = {
    "Spans": ("SpanType", "a free web span between two rollers: its tension",
              {"Tension": "tension of the span"}),
    "Rollers": ("RollerType", "a roller (idler, driven, nip, dancer, wound roll): its speed",
                {"Speed": "web speed on the roller"}),
    "Dancers": ("DancerType", "a dancer roller: its position on its stroke",
                {"Position": "position of the dancer (0 mid-stroke)"}),
    "Control": ("ControllerType", "the tension controller of the line's [control] loop: its "
                "command and status word",
                {"Command": "command held on the controlled actuator",
                 "Flags": "the controller's status word, the PLC block's Status"}),
}


def typed_path(path: tuple[str, ...]) -> str | None:
    """The folder whose ObjectType the object at ``path`` has, or None (a plain folder).

    Parameters
    ----------
    path : tuple of str
        Browse path of an object below the line's object (``("Spans", "span11")``).

    Returns
    -------
    str or None
    """
    if path == ("Control",):
        return "Control"
    if len(path) == 2 and path[0] in OBJECT_TYPES and path[0] != "Control":
        return path[0]
    return None


def type_members(nodes: list[NodeSpec]) -> dict[str, list[NodeSpec]]:
    """The members of each ObjectType: the variables every object of its folder has.

    Parameters
    ----------
    nodes : list of NodeSpec
        The tree.

    Returns
    -------
    dict
        Folder -> one NodeSpec per member (the first instance's, its range widened to cover
        every instance, its description the type's), in tree order.
    """
    by_object: dict[str, dict[tuple[str, ...], dict[str, NodeSpec]]] = {}
    for spec in nodes:
        folder = typed_path(spec.path[:-1])
        if folder is not None:
            by_object.setdefault(folder, {}).setdefault(spec.path[:-1], {})[spec.path[-1]] = spec
    out: dict[str, list[NodeSpec]] = {}
    for folder, objects in by_object.items():
        texts = OBJECT_TYPES[folder][2]
        first = next(iter(objects.values()))
        members = []
        for name, spec in first.items():
            specs = [o[name] for o in objects.values() if name in o]
            if name not in texts or len(specs) != len(objects):
                continue
            low, high = spec.low, spec.high
            if not math.isnan(low):
                low, high = min(s.low for s in specs), max(s.high for s in specs)
            members.append(dataclasses.replace(spec, path=(OBJECT_TYPES[folder][0], name),
                                               low=low, high=high, description=texts[name],
                                               write=None, tick=None, restart=None))
        out[folder] = members
    return out


async def add_object_types(server: Any, idx: int, nodes: list[NodeSpec]) -> dict[str, Any]:
    """Add the ObjectTypes with their InstanceDeclarations.

    Parameters
    ----------
    server : asyncua.Server
        An initialised server, its line namespace registered.
    idx : int
        Index of the line's namespace.
    nodes : list of NodeSpec
        The tree (the members are found in it).

    Returns
    -------
    dict
        Folder name (``"Spans"``...) -> NodeId of the ObjectType of its objects.
    """
    ua = ua_module()
    members = type_members(nodes)
    types: dict[str, Any] = {}
    base = server.get_node(ua.ObjectIds.BaseObjectType)
    for folder, (name, text, _) in OBJECT_TYPES.items():
        if folder not in members:  # the line has no such object (no dancer, no controller)
            continue
        node = await base.add_object_type(ua.NodeId(name, idx), ua.QualifiedName(name, idx))
        await node.write_attribute(ua.AttributeIds.Description, ua.DataValue(
            ua.Variant(ua.LocalizedText(text), ua.VariantType.LocalizedText)))
        for spec in members[folder]:
            member, props = await add_variable(
                node, ua.NodeId(".".join(spec.path), idx), ua.QualifiedName(spec.path[-1], idx),
                spec, convert(spec.kind, _default(spec.kind)))
            for declared in (member, *props):
                await declared.set_modelling_rule(True)  # Mandatory
        types[folder] = node.nodeid
    return types


def _default(kind: str) -> Any:
    """The value of a declaration (a type's member has no value of its own)."""
    return {"double": 0.0, "boolean": False, "string": ""}.get(kind, 0)
