"""The nonlinear line as a live OPC UA server (asyncua).

One asyncio task paces the line: every publishing cycle (``1 / publish_rate`` s of wall
time) it advances the line by ``speedup / publish_rate`` s of line time through
:class:`~webtension.sim.stepper.LineStepper` (internal step: the line's ``dt``, 1 ms on the
built-in lines), then writes every measured value with one source and server timestamp, so a
client's subscription gets rows that belong together. A cycle that starts late advances the
missed line time too (up to ``max_catchup`` cycles; beyond that the line time slips and the
slip is counted), so the line keeps time with the wall clock.

Client writes go through :class:`_CheckedAttributeService` before asyncua stores them: a
setpoint's value must be of its type (Double, or a string with a unit such as
``"300 fpm"``, or Boolean), finite and inside its EURange, or the write is answered with
``BadTypeMismatch`` / ``BadOutOfRange`` and nothing changes; the line runs on either way.
A diverged line (runaway tension) stops advancing, says why in ``Status/Diverged``, and the
server keeps answering; so does a line whose step raised an unexpected error (a bug), which
``Status/Diverged`` then names instead of the task dying silently.
"""

from __future__ import annotations

import asyncio
import logging
import math
from collections import deque
from dataclasses import dataclass
from datetime import UTC, datetime
from typing import Any

import numpy as np

from webtension.errors import ParameterError, SimulationDivergedError
from webtension.opcua._asyncua import ua_module
from webtension.opcua._diagnostics import ServerCounters, update_diagnostics
from webtension.opcua._metadata import describe_server, mark_two_state
from webtension.opcua._nodes import NodeSpec
from webtension.opcua._publisher import Publisher, convert, variant_type
from webtension.opcua._security import (
    SecurityOptions,
    apply_loopback,
    apply_security,
    user_manager,
)
from webtension.opcua._services import install_services, setpoint_check
from webtension.opcua._types import add_object_types, typed_path
from webtension.opcua._variables import add_variable, retype
from webtension.sim.stepper import LineStepper

__all__ = ["CycleStats", "LineServer", "ServeOptions", "NAMESPACE_URI"]

NAMESPACE_URI = "urn:webtension:line"
_log = logging.getLogger("webtension.opcua")

#: TrueState / FalseState of the Boolean variables (TwoStateDiscreteType).
_TWO_STATES = {"DancerEnable": ("controller on", "controller off (command 0)"),
               "Slack": ("a span is slack", "every span is taut")}


@dataclass(frozen=True)
class ServeOptions:
    """Options of :class:`LineServer`.

    Parameters
    ----------
    host : str
        Address to bind (127.0.0.1 by default; any other value needs ``security``).
    port : int
        TCP port (0: an ephemeral port; read :attr:`LineServer.url` after start).
    speedup : float
        Line seconds per wall-clock second (1: real time).
    publish_rate : float
        Publishing cycles per wall-clock second, Hz.
    max_catchup : int
        Most cycles of line time one late cycle may make up.
    security : SecurityOptions or None
        Basic256Sha256 with certificates and a user (required off loopback).
    """

    host: str = "127.0.0.1"
    port: int = 4840
    speedup: float = 1.0
    publish_rate: float = 50.0
    max_catchup: int = 10
    security: SecurityOptions | None = None

    def __post_init__(self) -> None:
        if not (math.isfinite(self.speedup) and 0.01 <= self.speedup <= 1000):
            raise ParameterError("--speedup", self.speedup, "0.01 to 1000")
        if not (math.isfinite(self.publish_rate) and 1 <= self.publish_rate <= 1000):
            raise ParameterError("--publish-rate", self.publish_rate, "1 to 1000 Hz")
        if not (isinstance(self.port, int) and 0 <= self.port <= 65535):
            raise ParameterError("--port", self.port, "0 to 65535")
        if self.max_catchup < 1:
            raise ParameterError("max_catchup", self.max_catchup, ">= 1")
        if self.host not in ("127.0.0.1", "localhost", "::1") and self.security is None:
            raise ParameterError("--host", self.host, "loopback, or given with security "
                                 "(--user and its password)")


class CycleStats:
    """Timing of the publishing cycles: lateness of each start, work time, late cycles.

    Parameters
    ----------
    keep : int
        How many of the latest cycles are kept for the percentiles.
    """

    def __init__(self, keep: int = 200_000) -> None:
        self.lateness: deque[float] = deque(maxlen=keep)
        self.work: deque[float] = deque(maxlen=keep)
        self.cycles = 0
        self.late = 0
        self.slipped_cycles = 0

    def percentiles(self, q: tuple[float, ...] = (50, 90, 99, 99.9, 100)) -> dict[str, float]:
        """Start-lateness percentiles (s) of the kept cycles, keyed ``"p50"``... ``"p100"``.

        Parameters
        ----------
        q : tuple of float
            Percentiles, 0 to 100.
        """
        data = np.asarray(self.lateness, dtype=float)
        if data.size == 0:
            return {f"p{v:g}": math.nan for v in q}
        return {f"p{v:g}": float(np.percentile(data, v)) for v in q}


class LineServer:
    """A line served over OPC UA (see the module's description).

    Parameters
    ----------
    stepper : LineStepper
        The line to run.
    nodes : list of NodeSpec
        Its variables (:func:`webtension.opcua._nodes.build_nodes`).
    options : ServeOptions, optional
        Address, pacing, security.

    Examples
    --------
    >>> import asyncio
    >>> from webtension.sim import load_line
    >>> from webtension.opcua import LineServer, ServeOptions, build_nodes
    >>> from webtension.sim.stepper import LineStepper
    >>> async def main():
    ...     stepper = LineStepper(load_line("osu"))
    ...     server = LineServer(stepper, build_nodes(stepper),
    ...                         ServeOptions(port=0, speedup=10))
    ...     await server.start()
    ...     await asyncio.sleep(0.3)
    ...     await server.stop()
    ...     return stepper.time > 0.5
    >>> asyncio.run(main())
    True
    """

    def __init__(self, stepper: LineStepper, nodes: list[NodeSpec],
                 options: ServeOptions | None = None) -> None:
        self.stepper = stepper
        self.options = options or ServeOptions()
        self.stats = CycleStats()
        self.nodes = list(nodes) + self._status_nodes()
        self.server: Any = None
        self._task: asyncio.Task[None] | None = None
        self._published: list[tuple[Any, NodeSpec]] = []
        self._publisher: Publisher | None = None
        self.node_ids: dict[tuple[str, ...], Any] = {}
        self.diverged = ""
        self._wall0 = 0.0
        self._initial = stepper.snapshot()
        self._good = self._initial
        self._rebase = False
        self._ticking = [spec for spec in nodes if spec.tick is not None]
        plant = stepper.plant
        self._tensions = [plant.aux_names.index(f"{s}.tension_N") for s in plant.span_names]
        #: index of :data:`NAMESPACE_URI` in the server's namespace array (after start)
        self.namespace_index = 0
        self._users: Any = None
        self._counters: ServerCounters | None = None
        self._types: dict[str, Any] = {}

    def _status_nodes(self) -> list[NodeSpec]:
        st = self.stats
        nan = math.nan
        return [
            NodeSpec(("Status", "Cycles"), "", nan, nan, "uint32", "publishing cycles so far",
                     lambda: st.cycles),
            NodeSpec(("Status", "LateCycles"), "", nan, nan, "uint32",
                     "cycles published after the next cycle's deadline", lambda: st.late),
            NodeSpec(("Status", "SlippedCycles"), "", nan, nan, "uint32",
                     "cycles of line time dropped to keep up with the wall clock",
                     lambda: st.slipped_cycles),
            NodeSpec(("Status", "Diverged"), "", nan, nan, "string",
                     "why the line stopped ('' while it runs; Reset or Restart clears it)",
                     lambda: self.diverged),
            NodeSpec(("Status", "Slack"), "", nan, nan, "boolean",
                     "a span of the line is slack (its values are published Uncertain)",
                     lambda: self.health == "slack"),
        ]

    @property
    def health(self) -> str:
        """``"diverged"``, ``"slack"`` (a span at zero tension) or ``"good"``."""
        if self.diverged:
            return "diverged"
        aux = self.stepper.aux
        if any(aux[i] <= 0.0 for i in self._tensions):
            return "slack"
        return "good"

    def reset(self) -> None:
        """Clear a fault: the controller back to its initial state (latched flags and
        integral cleared); a diverged line also goes back to its last good state, with its
        controller switched off (``DancerEnable`` false: the operator switches it on again,
        bumplessly, once the cause is fixed). The line time runs on."""
        stepper = self.stepper
        if self.diverged or stepper.diverged:
            stepper.restore(self._good)
            stepper.enabled = False
        stepper.c_state[:] = stepper.kernel.initial_state
        self.diverged = ""
        self._rebase = True

    def restart(self) -> None:
        """Put the line, its controller and every setpoint back to their initial state (the
        line time runs on from where it is)."""
        self.stepper.restore(self._initial)
        for spec in self.nodes:
            if spec.restart is not None:
                spec.restart()
        self.diverged = ""
        self._rebase = True

    @property
    def url(self) -> str:
        """``opc.tcp://host:port/webtension/`` with the port actually bound."""
        port = self.options.port
        if self.server is not None and self.server.bserver is not None:
            port = self.server.bserver.port
        return f"opc.tcp://{self.options.host}:{port}/webtension/"

    async def start(self) -> None:
        """Build the address space, start listening and start the line."""
        from asyncua import Server

        ua = ua_module()

        sec = self.options.security
        self._users = user_manager(sec)
        server = Server(user_manager=self._users)
        await server.init()
        self._counters = ServerCounters()
        self._counters.install(server)
        server.set_endpoint(f"opc.tcp://{self.options.host}:{self.options.port}/webtension/")
        server.set_server_name(f"webtension line {self.stepper.line.name}")
        if sec is not None:
            await apply_security(server, sec)
        else:
            apply_loopback(server)
        idx = self.namespace_index = await server.register_namespace(NAMESPACE_URI)
        await describe_server(server)
        self._types = await add_object_types(server, idx, self.nodes)
        root = await server.nodes.objects.add_object(
            ua.NodeId(self.stepper.line.name, idx), ua.QualifiedName(self.stepper.line.name, idx))
        folders: dict[tuple[str, ...], Any] = {(): root}
        checks: dict[Any, Any] = {}
        for spec in self.nodes:
            parent = await self._folder(folders, spec.path[:-1], idx)
            node = await self._add_variable(parent, spec, idx)
            self.node_ids[spec.path] = node.nodeid
            # values change once per publishing cycle: sampling faster finds nothing new
            await node.write_attribute(ua.AttributeIds.MinimumSamplingInterval, ua.DataValue(
                ua.Variant(1e3 / self.options.publish_rate, ua.VariantType.Double)))
            if spec.kind == "boolean":
                await mark_two_state(node, idx, *_TWO_STATES.get(spec.path[-1],
                                                                 ("TRUE", "FALSE")))
            if spec.writable:
                await node.set_writable(True)
                checks[node.nodeid] = setpoint_check(spec)
            else:
                self._published.append((node.nodeid, spec))
        await self._add_methods(root, idx)
        install_services(server, checks)
        self._publisher = Publisher(server.iserver.aspace, self._published)
        await server.start()
        self.server = server
        self._task = asyncio.get_running_loop().create_task(self._run(), name="line")

    async def _add_methods(self, root: Any, idx: int) -> None:
        ua = ua_module()
        name = self.stepper.line.name

        def method(action: Any) -> Any:
            async def call(parent: Any) -> list[Any]:
                action()
                await self._refresh_setpoints()  # the server changed them, not a client
                return []
            return call

        for label, action, text in (
                ("Reset", self.reset, "clear a fault: controller to its initial state; a "
                 "diverged line back to its last good state, controller off"),
                ("Restart", self.restart, "line, controller and setpoints back to their "
                 "initial state")):
            node = await root.add_method(ua.NodeId(f"{name}.{label}", idx),
                                         ua.QualifiedName(label, idx), method(action), [], [])
            await node.write_attribute(ua.AttributeIds.Description, ua.DataValue(
                ua.Variant(ua.LocalizedText(text), ua.VariantType.LocalizedText)))

    async def _refresh_setpoints(self) -> None:
        ua = ua_module()
        write = self.server.iserver.aspace.write_attribute_value
        now = datetime.now(UTC)
        for spec in self.nodes:
            if spec.writable:
                value = ua.Variant(convert(spec.kind, spec.read()), variant_type(spec.kind))
                await write(self.node_ids[spec.path], ua.AttributeIds.Value,
                            ua.DataValue(value, SourceTimestamp=now, ServerTimestamp=now))

    async def _folder(self, folders: dict[tuple[str, ...], Any], path: tuple[str, ...],
                      idx: int) -> Any:
        ua = ua_module()

        if path in folders:
            return folders[path]
        parent = await self._folder(folders, path[:-1], idx)
        node_id = ua.NodeId(".".join((self.stepper.line.name, *path)), idx)
        name = ua.QualifiedName(path[-1], idx)
        folder = typed_path(path)
        kind = self._types.get(folder) if folder is not None else None
        if kind is not None:  # an object of its ObjectType (not instantiated: _types says why)
            folders[path] = await parent.add_object(node_id, name)
            await retype(folders[path], ua.ObjectIds.BaseObjectType, kind)
        else:
            folders[path] = await parent.add_folder(node_id, name)
        return folders[path]

    async def _add_variable(self, parent: Any, spec: NodeSpec, idx: int) -> Any:
        ua = ua_module()

        node_id = ua.NodeId(".".join((self.stepper.line.name, *spec.path)), idx)
        node, _ = await add_variable(parent, node_id, ua.QualifiedName(spec.path[-1], idx), spec,
                                     convert(spec.kind, spec.read()))
        return node

    async def stop(self) -> None:
        """Stop the line and the server."""
        if self._task is not None:
            self._task.cancel()
            try:
                await self._task
            except asyncio.CancelledError:
                pass
            self._task = None
        if self.server is not None:
            await self.server.stop()

    async def _publish(self) -> None:
        assert self._publisher is not None
        await self._publisher.publish(self.health)

    async def _run(self) -> None:
        loop = asyncio.get_running_loop()
        opts = self.options
        period = 1.0 / opts.publish_rate
        line_per_cycle = opts.speedup * period
        st = self.stats
        start = loop.time()
        self._wall0 = start
        k = 0  # cycles of line time done
        t_line0 = self.stepper.time
        while True:
            deadline = start + k * period
            delay = deadline - loop.time()
            if delay > 0:
                await asyncio.sleep(delay)
            began = loop.time()
            due = int((began - start) / period) - k + 1
            if due > opts.max_catchup:
                st.slipped_cycles += due - opts.max_catchup
                k += due - opts.max_catchup
                due = opts.max_catchup
            if self._rebase:  # the line runs on from here after a reset or restart
                t_line0 = self.stepper.time - k * line_per_cycle
                self._rebase = False
            if not self.diverged:
                try:
                    target = t_line0 + (k + due) * line_per_cycle
                    seconds = max(0.0, target - self.stepper.time)
                    for spec in self._ticking:
                        assert spec.tick is not None
                        spec.tick(seconds)
                    self.stepper.advance(seconds)
                    if np.isfinite(self.stepper.x).all():  # the last good state, for Reset
                        self._good = self.stepper.snapshot()
                except SimulationDivergedError as exc:
                    self.diverged = str(exc)
                    _log.error("the line diverged: %s", exc)
                except Exception as exc:  # noqa: BLE001 - a bug must not silently stop the line
                    self.diverged = f"internal error {type(exc).__name__}: {exc}"
                    _log.exception("the line stopped")
            try:
                await self._publish()
                if st.cycles % max(1, int(opts.publish_rate)) == 0 and self._counters is not None:
                    await update_diagnostics(self.server, self._counters)  # once a second
            except Exception:  # noqa: BLE001 - keep cycling; the next cycle publishes again
                _log.exception("publishing failed")
            k += due
            done = loop.time()
            st.cycles += 1
            st.lateness.append(began - deadline)
            st.work.append(done - began)
            st.late += (due - 1) + int(done > start + k * period)
