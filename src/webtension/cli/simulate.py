"""``webtension simulate LINE``: run the nonlinear line simulator, save the result, summarize."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any

import typer

from webtension.errors import ParameterError


def _parse_params(items: list[str]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ParameterError("--param", item, "KEY=VALUE (for example kp=0.002)")
        text = value.strip()
        try:
            out[key.strip()] = float(text)
        except ValueError:
            out[key.strip()] = text
    return out


def _parse_profile(text: str) -> tuple[tuple[float, float], ...]:
    from webtension.units import to_si

    points = []
    for item in text.split(","):
        when, sep, speed = item.partition(":")
        if not sep:
            raise ParameterError("--speed-profile", text, "TIME:SPEED pairs separated by "
                                 "commas, e.g. '2:56 fpm,5:200 fpm'")
        points.append((to_si(when.strip(), "time", "--speed-profile"),
                       to_si(speed.strip(), "speed", "--speed-profile")))
    return tuple(points)


def simulate_command(
    line: Annotated[str, typer.Argument(help="A line TOML file, or a built-in name (osu, fife).")],
    duration: Annotated[float, typer.Option("--duration", help="Simulated time, s.")] = 30.0,
    out: Annotated[Path | None, typer.Option(
        "--out", help="Directory for result.csv (or .parquet) and line.toml.")] = None,
    fmt: Annotated[str, typer.Option("--format", help="csv or parquet.")] = "csv",
    dt: Annotated[float | None, typer.Option("--dt", help="Plant step, s.")] = None,
    seed: Annotated[int, typer.Option("--seed", help="Seed of the load-cell noise.")] = 0,
    record_every: Annotated[int | None, typer.Option(
        "--record-every", help="Record every N steps (default: 1 ms).")] = None,
    controller: Annotated[str | None, typer.Option(
        "--controller", help="Outer controller by name (pi, imc, stc, ...).")] = None,
    param: Annotated[list[str] | None, typer.Option(
        "--param", help="Controller parameter KEY=VALUE (repeatable).")] = None,
    switch_on: Annotated[float, typer.Option(
        "--switch-on", help="Time the controller is enabled, s.")] = 0.0,
    lock: Annotated[list[str] | None, typer.Option(
        "--lock", help="Lock this dancer (repeatable).")] = None,
    lock_all: Annotated[bool, typer.Option("--lock-all", help="Lock every dancer.")] = False,
    speed: Annotated[str | None, typer.Option(
        "--speed", help="Line speed ('200 fpm', '1.016 m/s').")] = None,
    speed_profile: Annotated[str | None, typer.Option(
        "--speed-profile", help="Line speed ramp TIME:SPEED,... (e.g. '2:56 fpm,5:200 fpm').")
    ] = None,
    progress: Annotated[bool, typer.Option(
        "--progress/--no-progress", help="Progress bar for runs longer than a second.")] = True,
) -> None:
    """Simulate a line and print a summary of its tensions (N)."""
    from webtension.sim import SimOptions, load_line, simulate
    from webtension.units import to_si

    if not (math.isfinite(duration) and duration > 0):
        raise ParameterError("--duration", duration, "a time > 0 s")
    if fmt not in ("csv", "parquet"):
        raise ParameterError("--format", fmt, "csv or parquet")
    the_line = load_line(line)
    if lock_all:
        the_line = the_line.with_locked()
    elif lock:
        the_line = the_line.with_locked(*lock)
    if speed is not None:
        the_line = the_line.with_settings(speed=to_si(speed, "speed", "--speed"))
    ctrl = None
    if controller is not None:
        from webtension.control.registry import make_controller

        options = _parse_params(param or [])
        if the_line.control is None:
            raise ParameterError("--controller", controller, "used with a line that has a "
                                 "[control] table")
        options.setdefault("sample_period", the_line.control.sample_period)
        try:
            ctrl = make_controller(controller, **options)
        except TypeError as exc:
            raise ParameterError("--param", param, f"parameters of {controller} ({exc})") from None
    elif param:
        raise ParameterError("--param", param, "given with --controller")
    profile = _parse_profile(speed_profile) if speed_profile else None
    opts = SimOptions(dt=dt, seed=seed, record_every=record_every, switch_on_time=switch_on,
                      progress=progress, on_divergence="warn", speed_profile=profile)
    result = simulate(the_line, ctrl, duration=duration, options=opts)
    typer.echo(f"{the_line.name}: {result.time[-1] + result.dt:g} s simulated in "
               f"{result.wall_time:.3g} s ({result.realtime_factor:.0f}x real time), "
               f"dt = {result.dt:g} s")
    summary = result.summary()
    spans = [c[:-len(" mean")] for c in summary if c.endswith(" mean")]
    typer.echo(f"{'span':<12}{'mean N':>10}{'std N':>10}{'p2p N':>10}")
    for c in spans:
        typer.echo(f"{c.split('.')[0]:<12}{summary[c + ' mean']:>10.3f}"
                   f"{summary[c + ' std']:>10.3f}{summary[c + ' p2p']:>10.3f}")
    for event in result.events:
        typer.echo(f"event: {event.message}")
    if result.diverged is not None:
        typer.echo(f"diverged: t = {result.diverged.time:.6g} s, {result.diverged.element}: "
                   f"{result.diverged.message}")
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        target = result.save(out / f"result.{fmt}")
        if the_line.source:
            (out / "line.toml").write_text(the_line.source, encoding="utf-8")
        typer.echo(f"wrote {target}")
    if result.diverged is not None:
        raise typer.Exit(1)


def register(app: typer.Typer) -> None:
    app.command("simulate")(simulate_command)
