"""The services a served line answers with: writes checked, unknown nodes named as such.

asyncua's attribute service stores any write a user's access level allows; the one installed
here first checks a write to a setpoint (type, unit, range: :func:`setpoint_check`) and answers
a write to a node that does not exist with ``BadNodeIdUnknown`` (asyncua says
``BadUserAccessDenied``). The view service answers a browse of an unknown node with
``BadNodeIdUnknown`` too (asyncua says ``BadNodeIdInvalid``, which means a malformed id).

RegisterServer and RegisterServer2 are refused (``BadUserAccessDenied``): asyncua answers them
before any session or permission check, so any local process could add a server of its
choosing to the list FindServers returns (a client looking for the line could be sent to it).
A line server is no discovery server; nobody registers with it.
"""

from __future__ import annotations

import dataclasses
import logging
from datetime import UTC, datetime
from typing import Any

from webtension.errors import ParameterError
from webtension.opcua._asyncua import ua_module
from webtension.opcua._nodes import NodeSpec

__all__ = ["install_services", "setpoint_check"]

_log = logging.getLogger("webtension.opcua")


def install_services(server: Any, checks: dict[Any, Any]) -> None:
    """Replace ``server``'s attribute and view services by the checked ones.

    Parameters
    ----------
    server : asyncua.Server
        An initialised server.
    checks : dict
        ``NodeId -> check`` (:func:`setpoint_check`) of every writable setpoint.
    """
    _CheckedAttributeService.install(server, checks)
    _install_view_service(server)
    _refuse_registration(server)


def _refuse_registration(server: Any) -> None:
    ua = ua_module()

    def refuse(*args: Any, **kwargs: Any) -> Any:
        raise ua.uaerrors.BadUserAccessDenied()

    server.iserver.register_server = refuse
    server.iserver.register_server2 = refuse


def _install_view_service(server: Any) -> None:
    ua = ua_module()
    from asyncua.server.address_space import ViewService

    aspace = server.iserver.aspace

    class Named(ViewService):  # type: ignore[misc]
        def browse(self, params: Any) -> list[Any]:
            results = super().browse(params)
            for desc, res in zip(params.NodesToBrowse, results, strict=True):
                if desc.NodeId not in aspace:
                    res.StatusCode = ua.StatusCode(ua.StatusCodes.BadNodeIdUnknown)
            return results

    server.iserver.view_service = Named(aspace)


class _CheckedAttributeService:
    """Factory of an asyncua AttributeService whose writes to setpoints are checked first."""

    @staticmethod
    def install(server: Any, checks: dict[Any, Any]) -> None:
        ua = ua_module()
        from asyncua.server.address_space import AttributeService

        aspace = server.iserver.aspace
        class Checked(AttributeService):  # type: ignore[misc]
            async def write(self, params: Any, user: Any = None) -> list[Any]:
                results: list[Any] = [None] * len(params.NodesToWrite)
                passed: list[tuple[int, Any]] = []
                for i, wv in enumerate(params.NodesToWrite):
                    if wv.NodeId not in aspace:  # asyncua says BadUserAccessDenied
                        results[i] = ua.StatusCode(ua.StatusCodes.BadNodeIdUnknown)
                        continue
                    check = checks.get(wv.NodeId) if wv.AttributeId == ua.AttributeIds.Value \
                        else None
                    if check is not None:
                        code, value = check(wv.Value)
                        if code is not None:
                            results[i] = ua.StatusCode(code)
                            continue
                        wv = dataclasses.replace(wv, Value=value)
                    passed.append((i, wv))
                if passed:
                    sub = ua.WriteParameters()
                    sub.NodesToWrite = [wv for _, wv in passed]
                    codes = await (super().write(sub) if user is None
                                   else super().write(sub, user=user))
                    for (i, _), c in zip(passed, codes, strict=True):
                        results[i] = c
                return results

        server.iserver.attribute_service = Checked(server.iserver.aspace)


def setpoint_check(spec: NodeSpec) -> Any:
    """The check of writes to the setpoint ``spec``; it applies a good value.

    Parameters
    ----------
    spec : NodeSpec
        A writable node.

    Returns
    -------
    callable
        ``check(DataValue) -> (bad status code or None, DataValue to store)``.
    """
    ua = ua_module()

    from webtension.units import to_si

    def check(dv: Any) -> tuple[Any, Any]:
        variant = dv.Value
        if variant is None or variant.Value is None or variant.is_array or (
                dv.StatusCode is not None and not dv.StatusCode.is_good()):
            return ua.StatusCodes.BadTypeMismatch, None
        vt = variant.VariantType
        if spec.kind == "boolean":
            if vt != ua.VariantType.Boolean:
                return ua.StatusCodes.BadTypeMismatch, None
            value: Any = bool(variant.Value)
            out = ua.Variant(value, ua.VariantType.Boolean)
        else:
            if vt in (ua.VariantType.Double, ua.VariantType.Float):
                value = float(variant.Value)
            elif vt == ua.VariantType.String and spec.dimension is not None:
                try:
                    value = to_si(str(variant.Value), spec.dimension, "/".join(spec.path))
                except ParameterError:
                    return ua.StatusCodes.BadTypeMismatch, None
            else:
                return ua.StatusCodes.BadTypeMismatch, None
            out = ua.Variant(value, ua.VariantType.Double)
        assert spec.write is not None
        try:
            spec.write(value)
        except ParameterError as exc:
            _log.info("write refused: %s", exc)
            return ua.StatusCodes.BadOutOfRange, None
        now = datetime.now(UTC)
        return None, ua.DataValue(out, SourceTimestamp=now, ServerTimestamp=now)

    return check
