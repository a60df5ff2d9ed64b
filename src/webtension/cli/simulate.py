"""``webtension simulate LINE``: run the nonlinear line simulator, save the result, summarize."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any

import typer

from webtension.errors import ParameterError


def parse_params(items: list[str]) -> dict[str, Any]:
    """``--param KEY=VALUE`` items as a dict: numbers as float, anything else as text.

    Parameters
    ----------
    items : list of str
        The ``KEY=VALUE`` strings, in the order given.

    Returns
    -------
    dict
        See :func:`webtension.cli._options.key_values`.
    """
    from webtension.cli._options import key_values

    return key_values(items)


def _parse_profile(text: str) -> tuple[tuple[float, float], ...]:
    from webtension.model.params import in_range
    from webtension.sim.engine import MAX_DURATION
    from webtension.units import to_si

    allowed = "TIME:SPEED pairs separated by commas, e.g. '2:56 fpm,5:200 fpm'"
    points: list[tuple[float, float]] = []
    for item in text.split(","):
        when, sep, speed = item.partition(":")
        if not sep or ":" in speed:
            raise ParameterError("--speed-profile", text, allowed)
        t = to_si(when.strip(), "time", "--speed-profile")
        if not 0 <= t <= MAX_DURATION:
            raise ParameterError("--speed-profile", item, f"a time in [0, {MAX_DURATION:g}] s")
        if points and not t > points[-1][0]:
            raise ParameterError("--speed-profile", item, "times that increase")
        points.append((t, in_range("--speed-profile", speed.strip(), "speed")))
    return tuple(points)


def _parse_signals(text: str) -> tuple[str, ...]:
    names = tuple(item.strip() for item in text.split(",") if item.strip())
    if not names:
        raise ParameterError("--signals", text, "column names or glob patterns separated by "
                             "commas (e.g. 'span*.tension_N,control.*')")
    return names


def _check_options(*, dt: float | None, seed: int, record_every: int | None,
                   switch_on: float) -> None:
    """The numeric options in their finite ranges, before the line is even read."""
    from webtension.model.params import in_range
    from webtension.sim.engine import MAX_DT, MAX_DURATION, MAX_STEPS, MIN_DT

    if dt is not None:
        in_range("--dt", dt, "time", lo=MIN_DT, hi=MAX_DT)
    if not 0 <= seed < 2**63:
        raise ParameterError("--seed", seed, f"an integer in [0, {2**63 - 1}]")
    if record_every is not None and not 1 <= record_every <= MAX_STEPS:
        raise ParameterError("--record-every", record_every, f"an integer in [1, {MAX_STEPS}]")
    if not (math.isfinite(switch_on) and 0 <= switch_on <= MAX_DURATION):
        raise ParameterError("--switch-on", switch_on, f"a time in [0, {MAX_DURATION:g}] s")


def _staging(out: Path | None) -> Any:
    """``atomic_directory(out)``, or a context that yields None when there is no ``--out``."""
    import contextlib

    from webtension.io.atomic import atomic_directory

    return atomic_directory(out) if out is not None else contextlib.nullcontext(None)


class _Sink:
    """Streams the records to the result file (if any) and keeps the tension summary.

    The summary (mean, std, peak-to-peak of every span tension) is merged chunk by chunk
    (Chan's parallel variance), so nothing but the current chunk is held in memory.
    """

    def __init__(self, path: Path | None, chosen: tuple[str, ...] | None) -> None:
        self.path = path
        self.chosen = chosen
        self.writer: Any = None
        self.n_file = 0
        self.stats: dict[str, list[float]] = {}
        self.rows: list[int] = []

    def begin(self, columns: tuple[str, ...]) -> None:
        from webtension.sim.engine import select_columns
        from webtension.sim.result_files import ResultWriter

        names = columns
        if self.chosen is not None:  # the file gets the chosen columns, not the extra tensions
            names, self.rows = select_columns(columns, list(range(len(columns))), self.chosen)
        else:
            self.rows = list(range(len(columns)))
        self.tension_rows = [(i, c) for i, c in enumerate(columns) if c.endswith(".tension_N")]
        self.contiguous = self.rows == list(range(len(self.rows)))
        if self.path is not None:
            self.writer = ResultWriter(self.path, names)

    def write(self, time: Any, data: Any) -> None:
        import numpy as np

        if self.writer is not None:
            chunk = data[:len(self.rows)] if self.contiguous else data[self.rows]
            self.writer.write(time, chunk)
        n = time.shape[0]
        for i, name in self.tension_rows:
            v = data[i]
            mean, m2 = float(np.mean(v)), float(np.var(v)) * n
            lo, hi = float(np.min(v)), float(np.max(v))
            if name not in self.stats:
                self.stats[name] = [n, mean, m2, lo, hi]
                continue
            s = self.stats[name]
            total = s[0] + n
            delta = mean - s[1]
            s[2] += m2 + delta * delta * s[0] * n / total
            s[1] += delta * n / total
            s[0] = total
            s[3], s[4] = min(s[3], lo), max(s[4], hi)

    def summary(self) -> dict[str, float]:
        out: dict[str, float] = {}
        for name, (n, mean, m2, lo, hi) in self.stats.items():
            out[f"{name} mean"] = mean
            out[f"{name} std"] = math.sqrt(m2 / n)
            out[f"{name} p2p"] = hi - lo
        return out

    def close(self) -> Path | None:
        return self.writer.close() if self.writer is not None else None

    def abort(self) -> None:
        if self.writer is not None:
            self.writer.abort()


def simulate_command(
    line: Annotated[str, typer.Argument(help="A line TOML file, or a built-in name (osu, fife).")],
    duration: Annotated[float, typer.Option("--duration", help="Simulated time, s.")] = 30.0,
    out: Annotated[Path | None, typer.Option(
        "--out", help="Directory for result.parquet (or .csv) and line.toml.")] = None,
    fmt: Annotated[str | None, typer.Option(
        "--format", help="parquet (default when pyarrow is installed) or csv.")] = None,
    signals: Annotated[str | None, typer.Option(
        "--signals", help="Columns to write, names or globs separated by commas "
        "(e.g. 'span*.tension_N,control.*'; default: all).")] = None,
    dt: Annotated[float | None, typer.Option("--dt", help="Plant step, s.")] = None,
    seed: Annotated[int, typer.Option("--seed", help="Seed of the load-cell noise.")] = 0,
    record_every: Annotated[int | None, typer.Option(
        "--record-every", help="Record every N steps (default: every 1 ms, 1 kHz: the "
        "controller's rate, 10x the fastest sensor; coarser beyond 200 s).")] = None,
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
    event: Annotated[list[str] | None, typer.Option(
        "--event", help="A splice, as the keys of an [[event]] table separated by ';' "
        "(e.g. 'type = splice; time = 20 s; modulus = 5 GPa').")] = None,
) -> None:
    """Simulate a line and print a summary of its tensions (N)."""
    # parse -> compute -> print
    from webtension.sim import SimOptions
    from webtension.sim.engine import MAX_DURATION

    if not (math.isfinite(duration) and 0 < duration <= MAX_DURATION):
        raise ParameterError("--duration", duration, f"a time in (0, {MAX_DURATION:g}] s")
    from webtension.sim.result_files import default_format

    fmt = fmt or default_format()
    if fmt not in ("csv", "parquet"):
        raise ParameterError("--format", fmt, "csv or parquet")
    chosen = _parse_signals(signals) if signals is not None else None
    if out is not None:
        from webtension.io.atomic import check_output_directory

        if str(out) in ("", ".") or out.expanduser().absolute() == Path.cwd():
            # The output folder is replaced as a whole: never the folder the user is in.
            raise ParameterError("--out", str(out), "a folder of its own for the results (not "
                                 "the current folder, not empty)")
        check_output_directory(out)
    _check_options(dt=dt, seed=seed, record_every=record_every, switch_on=switch_on)
    the_line = _configured_line(line, lock=lock, lock_all=lock_all, speed=speed)
    if event:
        import dataclasses

        from webtension.sim.schema_event import event_toml, parse_event_option

        the_line = the_line.with_events(*(
            parse_event_option(text, the_line.web, the_line.elements,
                               the_line.settings.topology, number)
            for number, text in enumerate(event, start=1)))
        if the_line.source:  # the line.toml of --out reproduces the run
            the_line = dataclasses.replace(the_line, source=the_line.source.rstrip("\n")
                                           + "\n\n" + "".join(map(event_toml, event)))
    ctrl = _named_controller(the_line, controller, param)
    profile = _parse_profile(speed_profile) if speed_profile else None
    # the span tensions are recorded for the summary even when --signals leaves them out
    recorded = None if chosen is None else (*chosen, "*.tension_N")
    opts = SimOptions(dt=dt, seed=seed, record_every=record_every, switch_on_time=switch_on,
                      progress=progress, on_divergence="warn", speed_profile=profile,
                      signals=recorded)
    result, sink, target = _run_to_files(the_line, ctrl, duration, opts, out, fmt, chosen)
    _print_summary(the_line, result, sink, out, target)
    if result.diverged is not None:
        raise typer.Exit(1)


def _configured_line(line: str, *, lock: list[str] | None, lock_all: bool,
                     speed: str | None) -> Any:
    """The line file or built-in line, with ``--lock``/``--lock-all`` and ``--speed`` applied."""
    from webtension.sim import load_line

    the_line = load_line(line)
    if lock_all:
        the_line = the_line.with_locked()
    elif lock:
        try:
            the_line = the_line.with_locked(*lock)
        except ParameterError as exc:
            raise ParameterError("--lock", exc.value, exc.allowed) from None
    if speed is not None:
        from webtension.model.params import in_range

        the_line = the_line.with_settings(speed=in_range("--speed", speed, "speed"))
    return the_line


def _named_controller(the_line: Any, controller: str | None, param: list[str] | None) -> Any:
    """``--controller`` with its ``--param`` options (None: the line's own control, if any)."""
    if controller is None:
        if param:
            raise ParameterError("--param", param, "given with --controller")
        return None
    from webtension.control.registry import make_controller

    options = parse_params(param or [])
    if the_line.control is None:
        raise ParameterError("--controller", controller, "used with a line that has a "
                             "[control] table")
    options.setdefault("sample_period", the_line.control.sample_period)
    try:
        return make_controller(controller, **options)
    except TypeError as exc:
        raise ParameterError("--param", param, f"parameters of {controller} ({exc})") from None
    except ParameterError as exc:  # an option out of its declared range: name it as typed
        if exc.field in options and not exc.source:
            raise ParameterError(f"--param {exc.field}", exc.value, exc.allowed) from None
        raise


def _run_to_files(the_line: Any, ctrl: Any, duration: float, opts: Any, out: Path | None,
                  fmt: str, chosen: Any) -> tuple[Any, Any, Any]:
    """Simulate, streaming the records to ``out`` (when given); the result, sink and file."""
    from webtension.sim import simulate

    # The output directory is filled in a staging sibling and swapped in whole at the end: an
    # interrupted run leaves the previous output as it was (webtension.io.atomic).
    with _staging(out) as staging:
        sink = _Sink(staging / f"result.{fmt}" if staging is not None else None, chosen)
        try:
            result = simulate(the_line, ctrl, duration=duration, options=opts, sink=sink)
            target = sink.close()
        except BaseException:
            sink.abort()
            raise
        if staging is not None and target is not None and the_line.source:
            (staging / "line.toml").write_text(the_line.source, encoding="utf-8")
    return result, sink, target


def _print_summary(the_line: Any, result: Any, sink: Any, out: Path | None,
                   target: Any) -> None:
    """The run's speed, each span's tension statistics (N), its events, what was written."""
    typer.echo(f"{the_line.name}: {result.simulated_time:g} s simulated in "
               f"{result.wall_time:.3g} s ({result.realtime_factor:.0f}x real time), "
               f"dt = {result.dt:g} s")
    summary = sink.summary()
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
    if out is not None and target is not None:
        typer.echo(f"wrote {out / Path(target).name}")


def register(app: typer.Typer) -> None:
    app.command("simulate")(simulate_command)
