"""The counters of ServerDiagnosticsSummary, counted from hooks on one asyncua server.

asyncua sets up the ``ServerDiagnostics`` nodes but counts nothing: every field of the summary
stays 0. :class:`ServerCounters` counts what the summary reports and
:func:`update_diagnostics` writes it (the served line does once a second):

- sessions: a client session counts once its first ActivateSession succeeds
  (``CumulatedSessionCount``; ``CurrentSessionCount`` until it is closed) and as rejected when
  its activation fails (``RejectedSessionCount``; ``SecurityRejectedSessionCount`` when the
  status is one of :data:`SECURITY_CODES`: an identity token the endpoint does not offer, a
  user the user manager refuses). The hooks: ``register_external_session`` and
  ``unregister_external_session`` of the internal server, and ``activate_session`` of each
  session it registers, wrapped on those instances;
- subscriptions: ``CurrentSubscriptionCount``, ``CumulatedSubscriptionCount`` (the
  subscription service's ``create_subscription``, wrapped on that instance) and
  ``PublishingIntervalCount`` (distinct publishing intervals of the current subscriptions);
- requests: ``RejectedRequestsCount`` (every request answered with a ServiceFault, except a
  Publish request that expired, ``BadTimeout``, or came with no subscription left,
  ``BadNoSubscription``: both are how the Publish mechanism works, not a refusal) and
  ``SecurityRejectedRequestsCount`` (those refused for access, identity or security: the
  status codes of :data:`SECURITY_CODES`); as Part 5 defines them, the rejected counts include
  the security-rejected ones. The ServiceFaults are seen where asyncua sends a response
  (``UaProcessor.send_response``), wrapped once per process and passed through unchanged; the
  wrapper counts only for servers registered here.

``SessionTimeoutCount``, ``SessionAbortCount`` and ``ServerViewCount`` stay 0: asyncua closes
a timed-out or aborted session through the same call as a closed one, and this server has no
views.
"""

from __future__ import annotations

import weakref
from typing import Any

from webtension.opcua._asyncua import ua_module

__all__ = ["SECURITY_CODES", "ServerCounters", "update_diagnostics"]

#: Names of the status codes that mean a request was refused for security reasons.
SECURITY_CODES = ("BadUserAccessDenied", "BadSecurityChecksFailed", "BadIdentityTokenInvalid",
                  "BadIdentityTokenRejected", "BadSecurityPolicyRejected",
                  "BadCertificateInvalid", "BadCertificateUntrusted", "BadUserSignatureInvalid",
                  "BadApplicationSignatureInvalid", "BadNoValidCertificates")

#: ServiceFaults that are part of the Publish mechanism, not a rejected request.
_NOT_REJECTED = ("BadTimeout", "BadNoSubscription")

#: Internal server -> its counters (the response hook is process-wide, the counts are not).
_REGISTRY: weakref.WeakKeyDictionary[Any, ServerCounters] = weakref.WeakKeyDictionary()


class ServerCounters:
    """What ServerDiagnosticsSummary reports about one server, counted as it happens.

    Examples
    --------
    >>> c = ServerCounters()
    >>> c.summary_fields(subscriptions={})["CurrentSessionCount"]
    0
    """

    def __init__(self) -> None:
        self.cumulated_sessions = 0
        self.rejected_sessions = 0
        self.security_rejected_sessions = 0
        self.cumulated_subscriptions = 0
        self.rejected_requests = 0
        self.security_rejected_requests = 0
        self._open: set[Any] = set()
        ua = ua_module()
        self._security = {getattr(ua.StatusCodes, n) for n in SECURITY_CODES
                          if hasattr(ua.StatusCodes, n)}
        self._benign = {getattr(ua.StatusCodes, n) for n in _NOT_REJECTED
                        if hasattr(ua.StatusCodes, n)}

    def install(self, server: Any) -> None:
        """Hook the counters into ``server`` (before it starts).

        Parameters
        ----------
        server : asyncua.Server
            An initialised server.
        """
        iserver = server.iserver
        register, unregister = (iserver.register_external_session,
                                iserver.unregister_external_session)

        def registered(session: Any) -> None:
            self._watch_activation(session)
            register(session)

        def unregistered(session: Any) -> None:
            self._open.discard(id(session))
            unregister(session)

        iserver.register_external_session = registered
        iserver.unregister_external_session = unregistered
        service = iserver.subscription_service
        create = service.create_subscription

        async def created(*args: Any, **kwargs: Any) -> Any:
            result = await create(*args, **kwargs)
            self.cumulated_subscriptions += 1
            return result

        service.create_subscription = created
        _REGISTRY[iserver] = self
        _hook_service_faults()

    def _watch_activation(self, session: Any) -> None:
        """Count ``session`` once its first activation succeeds, or as rejected if it fails."""
        activate = session.activate_session

        def activated(*args: Any, **kwargs: Any) -> Any:
            try:
                result = activate(*args, **kwargs)
            except Exception as exc:
                if id(session) not in self._open:
                    self.rejected_sessions += 1
                    code = getattr(exc, "code", None)
                    if code in self._security:
                        self.security_rejected_sessions += 1
                raise
            if id(session) not in self._open:
                self._open.add(id(session))
                self.cumulated_sessions += 1
            return result

        session.activate_session = activated

    def count_fault(self, status: Any) -> None:
        """Count a ServiceFault sent with ``status``.

        Parameters
        ----------
        status : asyncua StatusCode
            Its ServiceResult.
        """
        value = getattr(status, "value", status)
        if value in self._benign:
            return
        self.rejected_requests += 1
        if value in self._security:
            self.security_rejected_requests += 1

    def summary_fields(self, subscriptions: dict[Any, Any]) -> dict[str, int]:
        """The summary's fields now.

        Parameters
        ----------
        subscriptions : dict
            The subscription service's current subscriptions (id -> subscription).

        Returns
        -------
        dict
            Field name of ServerDiagnosticsSummaryDataType -> count.
        """
        intervals = {getattr(getattr(s, "data", None), "RevisedPublishingInterval", None)
                     for s in subscriptions.values()}
        intervals.discard(None)
        return {"CurrentSessionCount": len(self._open),
                "CumulatedSessionCount": self.cumulated_sessions,
                "RejectedSessionCount": self.rejected_sessions,
                "SecurityRejectedSessionCount": self.security_rejected_sessions,
                "CurrentSubscriptionCount": len(subscriptions),
                "CumulatedSubscriptionCount": self.cumulated_subscriptions,
                "PublishingIntervalCount": len(intervals),
                "RejectedRequestsCount": self.rejected_requests,
                "SecurityRejectedRequestsCount": self.security_rejected_requests}


def _hook_service_faults() -> None:
    """Wrap asyncua's ``UaProcessor.send_response`` once, to see the ServiceFaults it sends."""
    ua = ua_module()
    from asyncua.server.uaprocessor import UaProcessor

    original = UaProcessor.send_response
    if getattr(original, "_webtension_counting", False):
        return

    def send_response(self: Any, requesthandle: Any, seqhdr: Any, response: Any,
                      *args: Any, **kwargs: Any) -> Any:
        iserver = getattr(self, "iserver", None)
        counters = _REGISTRY.get(iserver) if iserver is not None else None
        if counters is not None and isinstance(response, ua.ServiceFault):
            counters.count_fault(response.ResponseHeader.ServiceResult)
        return original(self, requesthandle, seqhdr, response, *args, **kwargs)

    send_response._webtension_counting = True  # type: ignore[attr-defined]
    UaProcessor.send_response = send_response  # type: ignore[method-assign]


async def update_diagnostics(server: Any, counters: ServerCounters) -> None:
    """Write the ServerDiagnosticsSummary and its component variables.

    Parameters
    ----------
    server : asyncua.Server
        The running server.
    counters : ServerCounters
        Its counters (installed with :meth:`ServerCounters.install`).
    """
    ua = ua_module()
    fields = counters.summary_fields(server.iserver.subscription_service.subscriptions)
    summary = ua.ServerDiagnosticsSummaryDataType(**fields)
    write = server.iserver.aspace.write_attribute_value
    name = "Server_ServerDiagnostics_ServerDiagnosticsSummary"
    await write(ua.NodeId(getattr(ua.ObjectIds, name)), ua.AttributeIds.Value,
                ua.DataValue(ua.Variant(summary)))
    for field, value in fields.items():  # its components, which tools read one by one
        await write(ua.NodeId(getattr(ua.ObjectIds, f"{name}_{field}")), ua.AttributeIds.Value,
                    ua.DataValue(ua.Variant(value, ua.VariantType.UInt32)))
