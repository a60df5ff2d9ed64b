"""``webtension fft``: spectrum, fundamental, harmonics and reduction of measured tension logs."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import typer

from webtension.errors import ParameterError

#: Most harmonics reported (each costs a few coefficients; far more are never meaningful).
MAX_HARMONICS = 100


def _signal(path: Path, column: str, fs: float | None, time_column: str | None,
            gaps: str = "error") -> Any:
    from webtension.io.logs import read_log, uniform_signal

    # Only the columns analysed are converted: memory follows them, not the file's width.
    wanted = [column] + ([time_column] if time_column is not None else [])
    return uniform_signal(read_log(path, columns=wanted), column, fs=fs, time_column=time_column,
                          on_gap=gaps)


def _finite(out: dict[str, Any], source: str) -> None:
    """A result that is not finite is never printed as one."""
    numbers = [v for k, v in out.items() if isinstance(v, float)]
    numbers += [h["amplitude"] for h in out["harmonics"]] + [h["freq_hz"] for h in out["harmonics"]]
    if not all(np.isfinite(numbers)):
        raise ParameterError("log", source, "a log whose spectrum is finite (values of moderate "
                             "magnitude)")


def fft_command(
    log: Annotated[Path, typer.Argument(
        help="Log: CSV/TSV (comma/semicolon/tab, decimal commas), .tdms, .mat, .parquet, .xlsx.")],
    column: Annotated[str, typer.Option(
        "--column", help="Column to analyse, by name or 1-based number.")],
    fs: Annotated[float | None, typer.Option("--fs", help="Sample rate, Hz.")] = None,
    time_column: Annotated[str | None, typer.Option(
        "--time-column", help="Column of time stamps, s (non-uniform ones are resampled).")] = None,
    compare: Annotated[Path | None, typer.Option(
        "--compare", help="Second log (with the dancer): reduction relative to LOG.")] = None,
    switch_on: Annotated[float | None, typer.Option(
        "--switch-on", help="Time the dancer is switched on, s: after vs before.")] = None,
    settle: Annotated[float, typer.Option(
        "--settle", help="Seconds after --switch-on left out (transient).")] = 0.0,
    harmonics: Annotated[int, typer.Option("--harmonics", help="Harmonics reported.")] = 5,
    fundamental: Annotated[float | None, typer.Option(
        "--fundamental", help="Known fundamental, Hz (refined within one bin).")] = None,
    fmin: Annotated[float | None, typer.Option("--fmin", help="Search band low end, Hz.")] = None,
    fmax: Annotated[float | None, typer.Option("--fmax", help="Search band high end, Hz.")] = None,
    gaps: Annotated[str, typer.Option(
        "--gaps", help="A gap too long to bridge (> 2 % of the record): 'error', or 'longest' "
                       "to analyse the longest part between such gaps.")] = "error",
    plot: Annotated[Path | None, typer.Option("--plot", help="Save a spectrum plot.")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """Fundamental and harmonics (peak amplitudes in the column's unit) of a tension log."""
    # parse -> compute -> print
    _check_options(fs=fs, time_column=time_column, compare=compare, switch_on=switch_on,
                   settle=settle, harmonics=harmonics, fundamental=fundamental, fmin=fmin,
                   fmax=fmax, gaps=gaps)
    signal = _signal(log, column, fs, time_column, gaps)
    before = _before(signal, switch_on, log, column)
    _check_fundamental(fundamental, signal.fs, before.size, log)
    out, result, after, fs_after = _analyse(signal, before, log, column, fs, time_column, gaps,
                                            compare=compare, switch_on=switch_on, settle=settle,
                                            harmonics=harmonics, fundamental=fundamental,
                                            fmin=fmin, fmax=fmax)
    if plot is not None:
        from webtension.analysis import spectrum as sp

        _plot(result, signal.unit, plot, None if after is None else
              sp.amplitude_spectrum(after, fs_after))
        out["plot"] = str(plot)
    if as_json:
        typer.echo(json.dumps(out, indent=2))
        return
    _print_text(out, result, signal, before.size)


def _check_options(*, fs: float | None, time_column: str | None, compare: Path | None,
                   switch_on: float | None, settle: float, harmonics: int,
                   fundamental: float | None, fmin: float | None, fmax: float | None,
                   gaps: str) -> None:
    """Every option in its range, before the log is read."""
    if (fs is None) == (time_column is None):
        raise ParameterError("--fs/--time-column", None, "exactly one of --fs or --time-column")
    if compare is not None and switch_on is not None:
        raise ParameterError("--compare/--switch-on", None, "at most one of them")
    if not 1 <= harmonics <= MAX_HARMONICS:
        raise ParameterError("--harmonics", harmonics, f"between 1 and {MAX_HARMONICS}")
    for name, value in (("--fundamental", fundamental), ("--fmin", fmin), ("--fmax", fmax),
                        ("--switch-on", switch_on), ("--settle", settle)):
        if value is not None and not (np.isfinite(value) and abs(value) < 1e12):
            raise ParameterError(name, value, "a finite number below 1e12")
    if fundamental is not None and fundamental <= 0:
        raise ParameterError("--fundamental", fundamental, "> 0 Hz")
    for name, value in (("--fmin", fmin), ("--fmax", fmax)):
        if value is not None and value < 0:
            raise ParameterError(name, value, ">= 0 Hz")
    if fmin is not None and fmax is not None and not fmin < fmax:
        raise ParameterError("--fmin/--fmax", (fmin, fmax), "--fmin below --fmax")
    if fundamental is not None and not ((fmin or 0.0) <= fundamental <= (fmax or math.inf)):
        raise ParameterError("--fundamental", fundamental, f"inside the search band "
                             f"[{fmin or 0:g}, {fmax if fmax is not None else math.inf:g}] Hz")
    if settle < 0:
        raise ParameterError("--settle", settle, ">= 0 s")
    if gaps not in ("error", "longest"):
        raise ParameterError("--gaps", gaps, "'error' or 'longest'")


def _before(signal: Any, switch_on: float | None, log: Path, column: str) -> Any:
    """The samples analysed: the whole log, or its part before ``--switch-on``."""
    from webtension.analysis import spectrum as sp

    values = signal.values
    if values.size < sp.MIN_SAMPLES:  # named here: the analysis knows no file or column
        raise ParameterError("--column", f"{column} ({values.size} samples)",
                             f"a column of at least {sp.MIN_SAMPLES} samples", str(log))
    before = values
    if switch_on is not None:
        t = signal.t0 + np.arange(values.size) / signal.fs
        before = values[t < switch_on]
        if before.size < sp.MIN_SAMPLES:
            raise ParameterError("--switch-on", switch_on,
                                 f"a time after at least {sp.MIN_SAMPLES} samples "
                                 f"(log spans {t[0]:g} to {t[-1]:g} s)")
    return before


def _check_fundamental(fundamental: float | None, fs: float, n: int, log: Path) -> None:
    """``--fundamental`` within what the record resolves: one period at least, below Nyquist."""
    resolution = fs / n
    if fundamental is not None and fundamental < resolution:
        raise ParameterError("--fundamental", fundamental, f"at least the resolution 1/T = "
                             f"{resolution:g} Hz of the {n / fs:g} s record "
                             "(a tone needs one period in the record)", str(log))
    if fundamental is not None and fundamental >= fs / 2:
        raise ParameterError("--fundamental", fundamental,
                             f"below the Nyquist frequency {fs / 2:g} Hz", str(log))


def _analyse(signal: Any, before: Any, log: Path, column: str, fs: float | None,
             time_column: str | None, gaps: str, *, compare: Path | None,
             switch_on: float | None, settle: float, harmonics: int,
             fundamental: float | None, fmin: float | None, fmax: float | None
             ) -> tuple[dict[str, Any], Any, Any, float]:
    """The JSON result, the spectrum analysis, the part after (or None) and its rate."""
    from webtension.analysis import spectrum as sp

    values = signal.values
    notes = list(signal.notes)
    result = sp.analyze(before, signal.fs, n_harmonics=harmonics, fundamental_hz=fundamental,
                        fmin=fmin, fmax=fmax)
    out: dict[str, Any] = {
        "fundamental_hz": result.fundamental_hz,
        "harmonics": [h.as_dict() for h in result.harmonics],
        "unit": signal.unit,
        "fs_hz": signal.fs,
        "samples": int(before.size),
        "mean": result.mean,
        "resolution_hz": result.spectrum.resolution_hz,
    }
    after = None
    fs_after = signal.fs
    if compare is not None:
        second = _signal(compare, column, fs, time_column, gaps)
        if second.values.size < sp.MIN_SAMPLES:
            raise ParameterError("--column", f"{column} ({second.values.size} samples)",
                                 f"a column of at least {sp.MIN_SAMPLES} samples",
                                 str(compare))
        notes.extend(f"{compare.name}: {n}" for n in second.notes)
        after, fs_after = second.values, second.fs
    elif switch_on is not None:
        t = signal.t0 + np.arange(values.size) / signal.fs
        after = values[t >= switch_on + settle]
        if after.size < sp.MIN_SAMPLES:
            raise ParameterError("--switch-on", switch_on,
                                 f"a time leaving at least {sp.MIN_SAMPLES} samples after it "
                                 f"and --settle (log ends at {t[-1]:g} s)")
    if after is not None:
        if result.fundamental_hz < fs_after / after.size:
            raise ParameterError("--compare" if compare is not None else "--switch-on",
                                 str(compare or switch_on), f"a part after it longer than one "
                                 f"period of the fundamental ({1 / result.fundamental_hz:g} s)")
        a_after = sp.amplitude_at(after, fs_after, result.fundamental_hz)
        out["amplitude_before"] = result.fundamental_amplitude
        out["amplitude_after"] = a_after
        out["reduction_percent"] = 100.0 * (1.0 - a_after / result.fundamental_amplitude)
    out["notes"] = notes
    _finite(out, str(log))
    return out, result, after, fs_after


def _print_text(out: dict[str, Any], result: Any, signal: Any, n: int) -> None:
    """The text report: the fundamental, each harmonic, the reduction, the notes."""
    unit = f" {signal.unit}" if signal.unit else ""
    typer.echo(f"fundamental {result.fundamental_hz:.5g} Hz "
               f"({n} samples at {signal.fs:g} Hz)")
    for h in result.harmonics:
        typer.echo(f"  {h.order}x  {h.freq_hz:9.5g} Hz  amplitude {h.amplitude:.5g}{unit}")
    if "reduction_percent" in out:
        typer.echo(f"reduction at the fundamental: {out['reduction_percent']:.1f} % "
                   f"({out['amplitude_before']:.4g} -> {out['amplitude_after']:.4g}{unit})")
    for note in out["notes"]:
        typer.echo(f"note: {note}")


def _plot(result: Any, unit: str, path: Path, after: Any) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from webtension.io.atomic import save_figure_atomic

    fig, ax = plt.subplots(figsize=(7, 3.5))
    spec = result.spectrum
    ax.plot(spec.freq_hz[1:], spec.amplitude[1:], lw=1, label="log" if after is None else "before")
    if after is not None:
        ax.plot(after.freq_hz[1:], after.amplitude[1:], lw=1, label="after")
    for h in result.harmonics:
        ax.plot([h.freq_hz], [h.amplitude], "v", color="k", ms=5)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel(f"amplitude [{unit or '1'}]")
    ax.set_xlim(0, min(spec.fs / 2, 6 * result.harmonics[-1].freq_hz))
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    save_figure_atomic(fig, path, dpi=120)
    plt.close(fig)


def register(app: typer.Typer) -> None:
    """Add ``fft`` to the ``webtension`` app."""
    app.command("fft")(fft_command)
