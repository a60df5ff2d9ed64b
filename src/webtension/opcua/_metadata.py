"""What a commissioning tool reads about a served line besides its values.

- BuildInfo (product webtension, its version) and the ApplicationUri
  ``urn:webtension:opcua:server`` (namespace 1, as OPC UA Part 5 asks), in every mode;
- ObjectTypes ``SpanType``, ``RollerType``, ``DancerType`` and ``ControllerType`` (subtypes
  of BaseObjectType in the line's namespace), the type definitions of the span, roller and
  dancer objects and of ``Control``;
- ``TwoStateDiscreteType`` with TrueState/FalseState texts for the Boolean variables;
- ServerDiagnostics enabled, its summary kept up to date by the server once a second (the
  subscription counts, and the sessions that reached authentication and were admitted or
  refused; asyncua maintains none of them).
"""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Any

from webtension.opcua._asyncua import ua_module

__all__ = ["OBJECT_TYPES", "describe_server", "mark_two_state", "update_diagnostics"]

#: The ObjectTypes of the tree: folder of the objects -> (type name, description).
OBJECT_TYPES: dict[str, tuple[str, str]] = {
    "Spans": ("SpanType", "a free web span between two rollers: its tension"),
    "Rollers": ("RollerType", "a roller (idler, driven, nip, dancer, wound roll): its speed"),
    "Dancers": ("DancerType", "a dancer roller: its position on its stroke"),
    "Control": ("ControllerType", "the tension controller of the line's [control] loop: its "
                "command and status word"),
}


async def describe_server(server: Any, idx: int) -> dict[str, Any]:
    """Set BuildInfo, the ApplicationUri and diagnostics; add the ObjectTypes.

    Parameters
    ----------
    server : asyncua.Server
        An initialised server, its line namespace registered.
    idx : int
        Index of the line's namespace.

    Returns
    -------
    dict
        Folder name (``"Spans"``...) -> NodeId of the ObjectType of its objects.
    """
    from pathlib import Path

    import webtension
    from webtension import __version__
    from webtension.opcua._security import APPLICATION_URI

    ua = ua_module()
    await server.set_application_uri(APPLICATION_URI)
    await server.set_build_info("urn:webtension", "webtension",
                                "webtension line server", str(__version__), str(__version__),
                                datetime.fromtimestamp(Path(webtension.__file__).stat().st_mtime,
                                                       UTC))
    await server.get_node(ua.ObjectIds.Server_ServerDiagnostics_EnabledFlag).write_value(
        ua.DataValue(ua.Variant(True, ua.VariantType.Boolean)))
    types: dict[str, Any] = {}
    base = server.get_node(ua.ObjectIds.BaseObjectType)
    for folder, (name, text) in OBJECT_TYPES.items():
        node = await base.add_object_type(ua.NodeId(name, idx), ua.QualifiedName(name, idx))
        await node.write_attribute(ua.AttributeIds.Description, ua.DataValue(
            ua.Variant(ua.LocalizedText(text), ua.VariantType.LocalizedText)))
        types[folder] = node.nodeid
    return types


async def mark_two_state(node: Any, idx: int, true_text: str, false_text: str) -> None:
    """Type a Boolean variable ``TwoStateDiscreteType`` with its TrueState and FalseState.

    Parameters
    ----------
    node : asyncua Node
        The variable (typed BaseDataVariableType).
    idx : int
        Namespace of its properties' NodeIds.
    true_text, false_text : str
        What TRUE and FALSE mean.
    """
    ua = ua_module()
    ident = node.nodeid.Identifier
    for prop, text in (("TrueState", true_text), ("FalseState", false_text)):
        await node.add_property(ua.NodeId(f"{ident}.{prop}", idx), ua.QualifiedName(prop, 0),
                                ua.Variant(ua.LocalizedText(text), ua.VariantType.LocalizedText))
    await node.delete_reference(ua.NodeId(ua.ObjectIds.BaseDataVariableType),
                                ua.ObjectIds.HasTypeDefinition, bidirectional=False)
    await node.add_reference(ua.NodeId(ua.ObjectIds.TwoStateDiscreteType),
                             ua.ObjectIds.HasTypeDefinition, bidirectional=False)


async def update_diagnostics(server: Any, admitted: int, refused: int) -> None:
    """Write the ServerDiagnosticsSummary.

    Parameters
    ----------
    server : asyncua.Server
        The running server.
    admitted, refused : int
        Sessions the user manager admitted and refused so far.
    """
    ua = ua_module()
    subscriptions = len(server.iserver.subscription_service.subscriptions)
    fields = {"CumulatedSessionCount": admitted, "RejectedSessionCount": refused,
              "SecurityRejectedSessionCount": refused,
              "CurrentSubscriptionCount": subscriptions}
    summary = ua.ServerDiagnosticsSummaryDataType(**fields)
    write = server.iserver.aspace.write_attribute_value
    name = "Server_ServerDiagnostics_ServerDiagnosticsSummary"
    await write(ua.NodeId(getattr(ua.ObjectIds, name)), ua.AttributeIds.Value,
                ua.DataValue(ua.Variant(summary)))
    for field, value in fields.items():  # its components, which tools read one by one
        await write(ua.NodeId(getattr(ua.ObjectIds, f"{name}_{field}")), ua.AttributeIds.Value,
                    ua.DataValue(ua.Variant(value, ua.VariantType.UInt32)))
