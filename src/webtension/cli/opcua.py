"""``webtension opcua serve LINE`` and ``webtension opcua record URL``: the line over OPC UA."""

from __future__ import annotations

import asyncio
import logging
import math
import os
import signal
from pathlib import Path
from typing import Annotated, Any

import typer

from webtension.cli._options import key_values
from webtension.errors import ParameterError, WebtensionError

opcua_app = typer.Typer(help="The simulated line as a live OPC UA server; record OPC UA "
                        "variables into a log.", no_args_is_help=True)


def _quiet_asyncua() -> None:
    """Check asyncua is installed (one line if not) and quiet its console logging."""
    try:
        import asyncua  # noqa: F401
    except ImportError:
        raise WebtensionError("webtension opcua needs asyncua: pip install "
                              "\"webtension[plant]\"") from None
    # asyncua logs every refused write and revised parameter as a warning; the server's own
    # answers (status codes) say it to the client, and the console stays readable.
    logging.getLogger("asyncua").setLevel(logging.ERROR)


@opcua_app.command("serve")
def serve_command(
    line: Annotated[str, typer.Argument(help="A line TOML file, or a built-in name (osu, fife).")],
    port: Annotated[int, typer.Option("--port", help="TCP port (0: any free port).")] = 4840,
    host: Annotated[str | None, typer.Option(
        "--host", help="Bind this address instead of 127.0.0.1; needs --user (Basic256Sha256, "
        "SignAndEncrypt, password in WEBTENSION_OPCUA_PASSWORD).")] = None,
    speedup: Annotated[float, typer.Option(
        "--speedup", help="Line seconds per wall-clock second (1: real time).")] = 1.0,
    publish_rate: Annotated[float, typer.Option(
        "--publish-rate", help="Publishing cycles per second, Hz (1 to 1000).")] = 50.0,
    controller: Annotated[str | None, typer.Option(
        "--controller", help="Built-in controller on the line's [control] loop (default pi).")
    ] = None,
    param: Annotated[list[str] | None, typer.Option(
        "--param", help="Controller parameter KEY=VALUE (repeatable; pi defaults kp=ki=0).")
    ] = None,
    external: Annotated[bool, typer.Option(
        "--external-controller", help="Take the dancer command from Setpoints/DancerCommand.")
    ] = False,
    disabled: Annotated[bool, typer.Option(
        "--disabled", help="Start with the controller off (Setpoints/DancerEnable false).")
    ] = False,
    accel: Annotated[float, typer.Option(
        "--accel", help="Ramp rate of line-speed setpoint changes, m/s^2.")] = 0.25,
    tension_rate: Annotated[float | None, typer.Option(
        "--tension-rate", help="Ramp rate of TensionReference changes, N/s (default: 0.15 x "
        "the line's reference per second).")] = None,
    dt: Annotated[float | None, typer.Option("--dt", help="Plant step, s.")] = None,
    seed: Annotated[int, typer.Option("--seed", help="Seed of the load-cell noise.")] = 0,
    duration: Annotated[float | None, typer.Option(
        "--duration", help="Stop after this many wall-clock seconds (default: Ctrl-C).")] = None,
    user: Annotated[str | None, typer.Option(
        "--user", help="User name accepted with --host (password: WEBTENSION_OPCUA_PASSWORD).")
    ] = None,
    cert: Annotated[Path | None, typer.Option(
        "--cert", help="Server certificate (DER/PEM) with --host (default: generated).")] = None,
    key: Annotated[Path | None, typer.Option("--key", help="Its private key (PEM).")] = None,
    pki: Annotated[Path | None, typer.Option(
        "--pki", help="Directory for the generated certificate and key.")] = None,
    trust: Annotated[Path | None, typer.Option(
        "--trust", help="Directory of trusted client certificates (default: any).")] = None,
) -> None:
    """Serve LINE over OPC UA: tensions, speeds, dancer positions, load cells, setpoints."""
    from webtension.opcua import LineServer, SecurityOptions, ServeOptions, build_nodes
    from webtension.sim import load_line
    from webtension.sim.stepper import LineStepper, StepperOptions

    _quiet_asyncua()
    if duration is not None and not (math.isfinite(duration) and 0 < duration <= MAX_SERVE_S):
        raise ParameterError("--duration", duration, f"a time in (0, {MAX_SERVE_S:g}] s "
                             "(leave it out to serve until Ctrl-C)")
    the_line = load_line(line)
    options = key_values(param or [])
    name = None
    ctrl = None
    if external and (controller is not None or options):
        raise ParameterError("--external-controller", True, "given without --controller/--param")
    if the_line.control is None and (controller or options or external):
        raise ParameterError("--controller", controller, "used with a line that has a "
                             "[control] table")
    if the_line.control is not None and not external:
        from webtension.control.registry import make_controller

        name = controller or "pi"
        if name == "pi":
            from webtension.opcua import command_limit

            options.setdefault("kp", 0.0)
            options.setdefault("ki", 0.0)
            # clipped at what the actuator can do, so saturation reaches Control/Flags
            c_max = command_limit(the_line)
            options.setdefault("output_limits", (-c_max, c_max))
        options.setdefault("sample_period", the_line.control.sample_period)
        try:
            ctrl = make_controller(name, **options)
        except TypeError as exc:
            raise ParameterError("--param", param, f"parameters of {name} ({exc})") from None
        except ParameterError as exc:  # an option out of its declared range: name it as typed
            if exc.field in options and not exc.source:
                raise ParameterError(f"--param {exc.field}", exc.value, exc.allowed) from None
            raise
    security = None
    if host is not None:
        security = SecurityOptions.from_environment(user, certificate=cert, private_key=key,
                                                    pki_dir=pki, trust_dir=trust)
    elif user or cert or key or trust:
        raise ParameterError("--user/--cert/--key/--trust", user or cert or key or trust,
                             "given with --host (loopback serves without security)")
    serve_opts = ServeOptions(host=host or "127.0.0.1", port=port, speedup=speedup,
                              publish_rate=publish_rate, security=security)
    stepper = LineStepper(the_line, ctrl, options=StepperOptions(
        dt=dt, seed=seed, acceleration=accel, enabled=not disabled, external=external))
    nodes = build_nodes(stepper, name, {k: v for k, v in options.items()
                                        if k != "sample_period"}, tension_rate=tension_rate)
    server = LineServer(stepper, nodes, serve_opts)
    stopped_by = asyncio.run(_serve(server, duration, name, options))
    if stopped_by is not None:  # Ctrl-C / SIGTERM: a clean stop, exit code as the CLI's
        if stopped_by != signal.SIGINT:  # (cli.main says 'aborted' for 130 itself)
            typer.echo("aborted", err=True)
        raise typer.Exit(128 + stopped_by)
    if server.diverged:
        raise typer.Exit(1)


async def _serve(server: Any, duration: float | None, name: str | None,
                 options: dict[str, Any]) -> int | None:
    """Serve until ``duration`` or a signal; returns the signal's number, or None."""
    try:
        await server.start()
    except OSError as exc:
        raise ParameterError("--port", server.options.port, f"a free port ({exc})") from None
    stepper = server.stepper
    try:
        opts = server.options
        secure = ", Basic256Sha256" if opts.security else ""
        typer.echo(f"serving {stepper.line.name} at {server.url} (speedup {opts.speedup:g}, "
                   f"publishing {opts.publish_rate:g} Hz, step {stepper.dt * 1e3:g} ms{secure})",
                   err=True)
        if name is not None:
            gains = ", ".join(f"{k}={v:g}" for k, v in options.items()
                              if k != "sample_period" and isinstance(v, float))
            typer.echo(f"controller {name}: {gains}", err=True)
        for path, node_id in server.node_ids.items():
            if path[0] == "Setpoints":
                typer.echo(f"  writable {node_id.to_string()}", err=True)
        stop = asyncio.Event()
        received: list[int] = []
        loop = asyncio.get_running_loop()
        previous = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}

        def on_signal(number: int) -> None:
            received.append(number)
            stop.set()

        for sig in previous:
            try:  # stop the server cleanly and print its timing (main thread only)
                loop.add_signal_handler(sig, on_signal, int(sig))
            except (NotImplementedError, RuntimeError, ValueError):
                pass
        try:
            await asyncio.wait_for(stop.wait(), duration)
        except TimeoutError:
            pass
        finally:
            for sig, handler in previous.items():
                try:
                    loop.remove_signal_handler(sig)
                    signal.signal(sig, handler)
                except (NotImplementedError, RuntimeError, ValueError, TypeError):
                    pass
        return int(received[0]) if received else None
    finally:
        await server.stop()
        st = server.stats
        p = st.percentiles()
        typer.echo(f"{stepper.time:.3f} s of line time; {st.cycles} cycles, {st.late} late, "
                   f"{st.slipped_cycles} slipped; start jitter p50 {p['p50'] * 1e3:.2f} ms, "
                   f"p99 {p['p99'] * 1e3:.2f} ms, max {p['p100'] * 1e3:.2f} ms", err=True)
        if server.diverged:
            typer.echo(f"diverged: {server.diverged}", err=True)


@opcua_app.command("record")
def record_command(
    url: Annotated[str, typer.Argument(help="Server URL, opc.tcp://host:port/path.")],
    node: Annotated[list[str], typer.Option(
        "--node", help="NodeId (ns=2;s=...) or browse path (fife/Spans/span11/Tension); "
        "repeatable.")],
    duration: Annotated[float, typer.Option("--duration", help="Seconds to record.")],
    out: Annotated[Path, typer.Option("--out", help="CSV log to write (atomically).")],
    interval: Annotated[float, typer.Option(
        "--interval", help="Requested publishing/sampling interval, s.")] = 0.01,
    time_node: Annotated[str | None, typer.Option(
        "--time-node", help="Node whose value is time_s (e.g. fife/SimulatedTime) instead of "
        "the server timestamps.")] = None,
    user: Annotated[str | None, typer.Option(
        "--user", help="User name (password: WEBTENSION_OPCUA_PASSWORD).")] = None,
    security: Annotated[str | None, typer.Option(
        "--security", help="asyncua security string, e.g. "
        "'Basic256Sha256,SignAndEncrypt,client_cert.der,client_key.pem'.")] = None,
    application_uri: Annotated[str | None, typer.Option(
        "--application-uri", help="This client's ApplicationUri (default: the URI in the "
        "client certificate of --security).")] = None,
    server_cert: Annotated[Path | None, typer.Option(
        "--server-cert", help="Pin the server: refuse it unless it presents this certificate "
        "(with --security).")] = None,
) -> None:
    """Record OPC UA variables into a log that ``webtension fft`` reads (time_s + columns)."""
    from webtension.opcua import PASSWORD_ENV, record, write_log

    _quiet_asyncua()
    if not url.startswith("opc.tcp://"):
        raise ParameterError("URL", url, "an opc.tcp:// address")
    if out.suffix.lower() != ".csv":
        raise ParameterError("--out", str(out), "a file name ending in .csv")
    if not (math.isfinite(duration) and 0 < duration <= MAX_SERVE_S):
        raise ParameterError("--duration", duration, f"a time in (0, {MAX_SERVE_S:g}] s")
    if security is not None:
        _check_security(security)
    password = os.environ.get(PASSWORD_ENV) if user else None
    recording = asyncio.run(record(url, list(node), duration, interval=interval,
                                   time_node=time_node, user=user, password=password,
                                   security=security, application_uri=application_uri,
                                   server_certificate=str(server_cert) if server_cert else None))
    target = write_log(recording, out)
    span = recording.time[-1] - recording.time[0]
    typer.echo(f"wrote {target}: {len(recording.time)} rows over {span:.3f} s, "
               f"{len(recording.columns)} columns, {recording.notifications} notifications")


#: Longest ``--duration`` of ``opcua serve`` / ``record``: a year (1e300 s never stopped).
MAX_SERVE_S = 365 * 24 * 3600.0
#: Security policies and modes asyncua's security string accepts.
SECURITY_POLICIES = ("Basic128Rsa15", "Basic256", "Basic256Sha256", "Aes128Sha256RsaOaep",
                     "Aes256Sha256RsaPss")
SECURITY_MODES = ("Sign", "SignAndEncrypt")


def _check_security(text: str) -> None:
    """Refuse a ``--security`` string asyncua would fail on (it raised deep inside: exit 70)."""
    parts = [p.strip() for p in text.split(",")]
    allowed = ("POLICY,MODE,CERTIFICATE,PRIVATE_KEY with POLICY one of "
               + ", ".join(SECURITY_POLICIES) + " and MODE Sign or SignAndEncrypt")
    if len(parts) not in (4, 5) or parts[0] not in SECURITY_POLICIES \
            or parts[1] not in SECURITY_MODES:
        raise ParameterError("--security", text, allowed)
    for path in parts[2:4]:
        if not Path(path).is_file():
            raise ParameterError("--security", path, "an existing certificate / key file")


def register(app: typer.Typer) -> None:
    app.add_typer(opcua_app, name="opcua")
