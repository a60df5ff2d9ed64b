"""Record OPC UA variables into a tension log that ``webtension fft`` reads directly.

Each ``--node`` is a NodeId string (``ns=2;s=fife.Spans.span11.Tension``, ``i=2258``) or a
browse path from the Objects folder (``fife/Spans/span11/Tension``, each part optionally
``N:Name`` with its namespace index). Every node is monitored in one subscription; each
notification is filed under the server's timestamp of its value (the source timestamp when the
server sends none), rows are the distinct timestamps in order, and a column without a new
value in a row keeps its last one (OPC UA reports changes, not samples). Rows before every
column has a value are left out. ``time_s`` is seconds since the first row, or the value of a
``time_node`` (a served line's ``SimulatedTime``: the log is then in line time, whatever the
``--speedup``). Columns are named by the node's path with its EngineeringUnits in brackets
(``fife.Spans.span11.Tension [N]``), which :func:`webtension.io.logs.read_log` reads as a unit.
"""

from __future__ import annotations

import asyncio
import math
import re
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import Any

import numpy as np

from webtension.errors import ParameterError, WebtensionError

__all__ = ["Recording", "record", "write_log"]

_NODEID = re.compile(r"^(ns=\d+;|nsu=[^;]+;)?[isgb]=.+$")


@dataclass(frozen=True)
class Recording:
    """Recorded values on a common time axis.

    Parameters
    ----------
    time : ndarray
        Seconds since the first row (or the time node's values).
    columns : tuple of str
        One name per recorded node, with its unit in brackets when the server gives one.
    values : ndarray
        ``(len(time), len(columns))``.
    notifications : int
        Data-change notifications received.
    """

    time: np.ndarray
    columns: tuple[str, ...]
    values: np.ndarray
    notifications: int


async def _resolve(client: Any, text: str) -> Any:
    """The node named by a NodeId string or a browse path from Objects."""
    from asyncua import ua

    if _NODEID.match(text):
        try:
            node = client.get_node(text)
            await node.read_browse_name()
        except (ValueError, ua.UaError) as exc:
            raise ParameterError("--node", text, f"a node of the server ({exc})") from None
        return node
    node = client.nodes.objects
    parts = [p for p in text.strip("/").split("/") if p]
    if parts and parts[0].split(":")[-1] == "Objects":
        parts = parts[1:]
    if not parts:
        raise ParameterError("--node", text, "a NodeId (ns=2;s=...) or a browse path such as "
                             "fife/Spans/span11/Tension")
    for part in parts:
        ns, sep, name = part.rpartition(":")
        found = None
        for child in await node.get_children():
            bname = await child.read_browse_name()
            if bname.Name == name and (not sep or str(bname.NamespaceIndex) == ns):
                found = child
                break
        if found is None:
            raise ParameterError("--node", text, f"a browse path of the server ('{part}' not "
                                 f"found)")
        node = found
    return node


async def _column_name(node: Any, text: str) -> str:
    ident = node.nodeid.Identifier
    if _NODEID.match(text):
        name = ident if isinstance(ident, str) else (await node.read_browse_name()).Name
    else:
        name = ".".join(p.rpartition(":")[2] for p in text.strip("/").split("/")
                        if p.rpartition(":")[2] != "Objects")
    name = re.sub(r"[,;\t\"\[\]()]", "_", str(name))
    unit = ""
    for prop in await node.get_properties():
        if (await prop.read_browse_name()).Name == "EngineeringUnits":
            eu = await prop.read_value()
            unit = getattr(getattr(eu, "DisplayName", None), "Text", "") or ""
    unit = re.sub(r"[,;\t\"\[\]]", "_", unit)
    return f"{name} [{unit}]" if unit else name


async def _secure(client: Any, security: str, application_uri: str | None,
                  server_certificate: str | None) -> None:
    """Set the client's security from an asyncua security string, its ApplicationUri and an
    optional pinned server certificate."""
    parts = security.split(",")
    if len(parts) < 4:
        raise ParameterError("--security", security, "Policy,Mode,client_cert,client_key")
    for name, path in (("--security", parts[2]), ("--security", parts[3].split("::")[0]),
                       ("--server-cert", server_certificate)):
        if path is not None and not Path(path).is_file():
            raise ParameterError(name, path, "an existing certificate or key file")
    client.application_uri = application_uri or _certificate_uri(Path(parts[2])) or \
        client.application_uri
    if server_certificate:
        # a wrong pinned certificate would only show as a channel the server cannot decrypt
        # (a timeout); compare it with what the server's endpoints present first
        from asyncua import ua
        from cryptography.hazmat.primitives.serialization import Encoding

        pinned = _certificate(Path(server_certificate), "--server-cert").public_bytes(
            Encoding.DER)
        endpoints = await client.connect_and_get_server_endpoints()
        presented = {bytes(e.ServerCertificate or b"")[:len(pinned)] for e in endpoints
                     if e.SecurityMode != ua.MessageSecurityMode.None_}
        if pinned not in presented:
            raise ParameterError("--server-cert", server_certificate, f"the certificate the "
                                 f"server at {client.server_url.geturl()} presents (it "
                                 f"presents another)")
        parts = [*parts[:4], server_certificate]
    await client.set_security_string(",".join(parts))


def _certificate(path: Path, option: str) -> Any:
    """The X.509 certificate in a DER or PEM file."""
    from cryptography import x509

    data = path.read_bytes()
    try:
        return x509.load_der_x509_certificate(data)
    except ValueError:
        try:
            return x509.load_pem_x509_certificate(data)
        except ValueError:
            raise ParameterError(option, str(path), "a DER or PEM certificate") from None


def _certificate_uri(path: Path) -> str | None:
    """The first URI in a certificate's SubjectAltName (an OPC UA ApplicationUri), or None."""
    from cryptography import x509

    cert = _certificate(path, "--security")
    try:
        san = cert.extensions.get_extension_for_class(x509.SubjectAlternativeName)
    except x509.ExtensionNotFound:
        return None
    uris = san.value.get_values_for_type(x509.UniformResourceIdentifier)
    return str(uris[0]) if uris else None


class _Collector:
    def __init__(self) -> None:
        self.by_node: dict[Any, int] = {}
        self.rows: dict[datetime, dict[int, float]] = {}
        self.count = 0
        self.bad: str | None = None

    def datachange_notification(self, node: Any, val: Any, data: Any) -> None:
        dv = data.monitored_item.Value
        stamp = dv.ServerTimestamp or dv.SourceTimestamp
        col = self.by_node.get(node.nodeid)
        if col is None or stamp is None:
            return
        if isinstance(val, bool | int | float | np.floating | np.integer):
            value = float(val)
        else:
            self.bad = f"{node.nodeid.to_string()} sent {type(val).__name__}, not a number"
            return
        self.count += 1
        self.rows.setdefault(stamp, {})[col] = value


async def record(url: str, nodes: list[str], duration: float, *, interval: float = 0.01,
                 time_node: str | None = None, user: str | None = None,
                 password: str | None = None, security: str | None = None,
                 application_uri: str | None = None, server_certificate: str | None = None,
                 timeout: float = 30.0) -> Recording:
    """Subscribe to ``nodes`` on the server at ``url`` for ``duration`` seconds.

    Parameters
    ----------
    url : str
        ``opc.tcp://host:port/path``.
    nodes : list of str
        NodeId strings or browse paths.
    duration : float
        Wall-clock seconds to record.
    interval : float
        Requested publishing and sampling interval, s.
    time_node : str, optional
        A node whose value is the time axis (``time_s``) instead of the timestamps.
    user, password : str, optional
        User identity.
    security : str, optional
        asyncua security string ``"Basic256Sha256,SignAndEncrypt,cert.der,key.pem"``.
    application_uri : str, optional
        The client's ApplicationUri (default: the URI in its certificate, which a server
        checking certificates requires it to be).
    server_certificate : str, optional
        The server's certificate file: the session is refused unless the server presents
        exactly this certificate (pinning; needs ``security``).
    timeout : float
        Seconds to wait for the server.

    Returns
    -------
    Recording
        The rows.
    """
    from asyncua import Client, ua

    if not nodes:
        raise ParameterError("--node", nodes, "at least one node")
    if not (math.isfinite(duration) and 0 < duration <= 7 * 86400):
        raise ParameterError("--duration", duration, "0 to 604800 s")
    if not (math.isfinite(interval) and 1e-3 <= interval <= 60):
        raise ParameterError("--interval", interval, "0.001 to 60 s")
    client = Client(url, timeout=timeout)
    if user:
        client.set_user(user)
    if password:
        client.set_password(password)
    if server_certificate and not security:
        raise ParameterError("--server-cert", server_certificate, "given with --security")
    try:
        if security:
            await _secure(client, security, application_uri, server_certificate)
        elif application_uri:
            client.application_uri = application_uri
        await client.connect()
    except (TimeoutError, OSError, ua.UaError) as exc:
        if server_certificate and "certificate mismatch" in str(exc).lower():
            raise ParameterError("--server-cert", server_certificate, f"the certificate the "
                                 f"server at {url} presents (it presents another)") from None
        raise ParameterError("URL", url, f"a reachable OPC UA server ({type(exc).__name__}: "
                             f"{exc})") from None
    collector = _Collector()
    try:
        names = list(nodes) + ([time_node] if time_node else [])
        resolved = [await _resolve(client, n) for n in names]
        columns = [await _column_name(n, t) for n, t in zip(resolved, names, strict=True)]
        for i, node in enumerate(resolved):
            if node.nodeid in collector.by_node:
                raise ParameterError("--node", names[i], "each node once")
            collector.by_node[node.nodeid] = i
        sub: Any = await client.create_subscription(interval * 1e3, collector,
                                                    queue_maxsize=100_000)
        handles = await sub.subscribe_data_change(resolved, queuesize=1000,
                                                  sampling_interval=interval * 1e3)
        for name, h in zip(names, handles, strict=True):
            if isinstance(h, ua.StatusCode):
                raise ParameterError("--node", name, f"a variable that can be monitored ({h})")
        await asyncio.sleep(duration)
        await sub.delete()
    finally:
        try:
            await client.disconnect()
        except (TimeoutError, OSError, ua.UaError):
            pass
    if collector.bad:
        raise ParameterError("--node", collector.bad, "numeric or Boolean variables")
    return _assemble(collector, columns, len(nodes), time_node is not None)


def _assemble(collector: _Collector, columns: list[str], n_nodes: int,
              use_time_node: bool) -> Recording:
    n_cols = len(columns)
    last = np.full(n_cols, np.nan)
    times: list[float] = []
    rows: list[np.ndarray] = []
    t0: datetime | None = None
    for stamp in sorted(collector.rows):
        for col, value in collector.rows[stamp].items():
            last[col] = value
        if np.isnan(last).any():
            continue
        if t0 is None:
            t0 = stamp
        t = last[n_nodes] if use_time_node else (stamp - t0).total_seconds()
        if times and t <= times[-1]:
            if t == times[-1]:
                rows[-1] = last[:n_nodes].copy()
            continue
        times.append(float(t))
        rows.append(last[:n_nodes].copy())
    if len(rows) < 2:
        raise WebtensionError(f"fewer than 2 rows recorded ({collector.count} notifications); "
                              f"do the nodes change, and is --duration long enough?")
    return Recording(time=np.array(times), columns=tuple(columns[:n_nodes]),
                     values=np.vstack(rows), notifications=collector.count)


def write_log(recording: Recording, path: str | Path) -> Path:
    """Write ``time_s`` and one column per node as CSV, atomically.

    Parameters
    ----------
    recording : Recording
        What :func:`record` returned.
    path : str or Path
        Target ``.csv`` file.
    """
    from webtension.io.atomic import write_text_atomic

    target = Path(path)
    if target.suffix.lower() != ".csv":
        raise ParameterError("--out", str(path), "a file name ending in .csv")
    lines = [",".join(["time_s", *(f'"{c}"' if "," in c else c for c in recording.columns)])]
    for t, row in zip(recording.time, recording.values, strict=True):
        lines.append(",".join([f"{t:.9g}", *(f"{v:.10g}" for v in row)]))
    target.parent.mkdir(parents=True, exist_ok=True)
    write_text_atomic(target, "\n".join(lines) + "\n")
    return target
