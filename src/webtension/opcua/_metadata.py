"""What a commissioning tool reads about a served line besides its values.

- BuildInfo (product webtension, its version) and the ApplicationUri
  ``urn:webtension:opcua:server`` (namespace 1, as OPC UA Part 5 asks), in every mode;
- (the ObjectTypes, with their members, are :mod:`webtension.opcua._types`'s);
- ``TwoStateDiscreteType`` with TrueState/FalseState texts for the Boolean variables;
- ServerDiagnostics enabled (its summary is counted by :mod:`webtension.opcua._diagnostics`).
"""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Any

from webtension.opcua._asyncua import ua_module
from webtension.opcua._variables import retype

__all__ = ["describe_server", "mark_two_state"]


async def describe_server(server: Any) -> None:
    """Set BuildInfo and the ApplicationUri, and switch the diagnostics on.

    Parameters
    ----------
    server : asyncua.Server
        An initialised server.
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
    await retype(node, ua.ObjectIds.BaseDataVariableType, ua.ObjectIds.TwoStateDiscreteType)
