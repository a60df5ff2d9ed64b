"""A Dask scheduler address checked before a client waits on it.

``distributed.Client`` waits its whole timeout (10 s) on an address where nothing listens, and
once reported a refused connection as an internal ``MemoryError``; the sweeps and the study
engine both ask this one check first, so the user gets one line at once.
"""

from __future__ import annotations

from webtension.errors import ParameterError

__all__ = ["check_scheduler_reachable"]

#: Dask's default scheduler port, for a ``tcp://HOST`` without one.
DASK_SCHEDULER_PORT = 8786


def check_scheduler_reachable(address: str, *, require_tcp: bool = False) -> None:
    """Fail fast, with one line naming ``--scheduler``, when a tcp:// scheduler refuses.

    Parameters
    ----------
    address : str
        The scheduler's address as the user typed it.
    require_tcp : bool
        Refuse an address that is not ``tcp://HOST:PORT`` (the study engine accepts no other);
        otherwise such an address is left to ``distributed`` (``inproc://``, ``tls://``).

    Raises
    ------
    webtension.errors.ParameterError
        When nothing accepts a connection there within 5 s, or the address is not tcp:// and
        ``require_tcp`` is set.

    Examples
    --------
    >>> check_scheduler_reachable("inproc://nowhere")  # left to distributed
    """
    import socket
    from urllib.parse import urlsplit

    if not address.startswith("tcp://"):
        if require_tcp:
            raise ParameterError("--scheduler", address,
                                 "a Dask scheduler address tcp://HOST:PORT")
        return
    parts = urlsplit(address)
    try:
        with socket.create_connection((parts.hostname or "localhost",
                                       parts.port or DASK_SCHEDULER_PORT), timeout=5.0):
            pass
    except (OSError, ValueError) as exc:
        raise ParameterError("--scheduler", address,
                             f"the address of a running Dask scheduler ({exc})") from None
