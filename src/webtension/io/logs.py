"""Reading tension logs written by real data-acquisition systems.

DAQ exports differ in every detail; :func:`read_log` handles the common ones and reports the
rest with the file and line number (a :class:`~webtension.errors.ParameterError`, which the CLI
prints as one line with exit code 2). Text logs:

- **Delimiter**: comma, semicolon or tab, detected from the first data line.
- **Decimal comma** (``36,5``) when the delimiter is a semicolon or a tab.
- **Preamble**: metadata lines before the header (``Sample rate: 1 kHz``, ``Channels;3``) and
  comment lines starting with ``#`` are skipped; the first data line is the first line whose
  following lines agree with it in field count and in which fields are numbers.
- **Header with units**: ``tension [N]``, ``tension (N)``, ``tension/N`` and ``tension in N`` give
  the column ``tension`` with unit ``N``; a second header row holding only units (``s;N``, or
  ``[s];[N]``) is read as the units row.
- **Text columns** (status, quality, channel name) beside the numbers are listed in
  :attr:`Log.text_columns` and not read; selecting one is an error naming it.
- **Gaps**: empty fields and ``NaN``/``NA``/``null``/``-`` read as NaN; :func:`uniform_signal`
  fills short NaN runs by linear interpolation and says how many samples it filled; more than
  :data:`MAX_MISSING_FRACTION` missing, or one gap longer than :data:`MAX_GAP_FRACTION` of the
  record, is an error (a bridged 6 s hole in a 10 s log would give a wrong frequency).
- **Time stamps**: numeric seconds (or ``ms``/``min``/``h`` by the column's unit), ISO 8601
  date-times (``2024-05-01T10:00:00.125``), locale date-times (``14.12.2026 10:00:00,123``), time
  of day, and Excel serial days (a column with unit ``d``/``days``), all converted to seconds
  from the first row. Time must increase; a step back or a repeated time stamp is reported with
  its line number. Non-uniform sampling (jitter, dropped samples) is resampled by linear
  interpolation onto a uniform grid at the median sample rate (:func:`uniform_signal`).
- **Encodings**: UTF-8 with or without a byte-order mark, UTF-16 (with or without a BOM),
  Windows-1252 headers; binary data in a text file is refused, never echoed.
- **Malformed lines**: a line with the wrong number of fields, or a field that is not a number
  in a numeric column, is an error naming the line (``log.csv:17``), never skipped silently.

Binary formats, each through its maintained reader: NI TDMS (npTDMS), MATLAB ``.mat`` v4–v7
(scipy.io), Parquet (pyarrow), Excel ``.xlsx`` (openpyxl); see :mod:`webtension.io._binary`.
Special files (``/dev/zero``, FIFOs, directories) are refused before anything is read.

Examples
--------
>>> import os, tempfile
>>> rows = ["0,00;36,5", "0,01;36,7", "0,02;NaN", "0,03;36,1", "0,04;36,2", "0,05;36,3"]
>>> text = "time [s];tension [N]\\n" + "\\n".join(rows) + "\\n"
>>> with tempfile.TemporaryDirectory() as d:
...     path = os.path.join(d, "log.csv")
...     _ = open(path, "w").write(text)
...     log = read_log(path)
>>> log.names, log.units["tension"], log.delimiter, log.decimal
(('time', 'tension'), 'N', ';', ',')
>>> signal = uniform_signal(log, "tension", time_column="time")
>>> round(signal.fs, 6), signal.values.round(2).tolist(), signal.filled
(100.0, [36.5, 36.7, 36.4, 36.1, 36.2, 36.3], 1)
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from webtension.errors import ParameterError

from . import _formats
from ._formats import LogFormat, unregister_log_format
from ._types import FloatArray, Log, UniformSignal

__all__ = ["Log", "LogFormat", "UniformSignal", "log_formats", "read_log", "register_log_format",
           "uniform_signal", "unregister_log_format", "MAX_MISSING_FRACTION",
           "MAX_GAP_FRACTION", "MAX_BRIDGED_SAMPLES", "GAP_FACTOR"]

def register_log_format(fmt: LogFormat) -> None:
    """Add a log format to :func:`read_log` (detection, dispatch and its error messages).

    The built-in rows (TDMS, MATLAB, Parquet, Excel) are registered first, so they keep their
    place in the table and in the messages.

    Parameters
    ----------
    fmt : LogFormat
        The new row: name, label, reader, signatures, extensions, optional package.

    See Also
    --------
    unregister_log_format : removes it again.

    Examples
    --------
    >>> from webtension.io.logs import log_formats
    >>> [f.name for f in log_formats()]
    ['tdms', 'mat', 'hdf5', 'parquet', 'zip']
    """
    from . import _binary  # noqa: F401 - the built-in rows, registered on import

    _formats.register_log_format(fmt)


def log_formats() -> tuple[LogFormat, ...]:
    """The rows of the log-format table, built-in ones first.

    Returns
    -------
    tuple of LogFormat
        In registration order.
    """
    from . import _binary  # noqa: F401 - the built-in rows, registered on import

    return _formats.log_formats()


#: Largest fraction of NaN samples :func:`uniform_signal` fills before refusing the column.
MAX_MISSING_FRACTION = 0.2
#: Longest single gap (a run of NaN samples, or missing time stamps) bridged by interpolation,
#: as a fraction of the record's duration; a longer one is an error.
MAX_GAP_FRACTION = 0.02
#: A gap of at most this many sample intervals is always bridged, however short the record.
MAX_BRIDGED_SAMPLES = 5
#: A sample interval longer than this many median intervals is reported as a gap.
GAP_FACTOR = 1.5
#: Largest magnitude of a time stamp, s (beyond it float64 cannot hold a millisecond).
MAX_TIME_S = 1e12
#: Intervals within this fraction of the median count as uniform (no resampling).
UNIFORM_TOLERANCE = 1e-6
#: Time units a time column may carry, and their factor to seconds.
TIME_UNITS = {"": 1.0, "s": 1.0, "sec": 1.0, "ms": 1e-3, "us": 1e-6, "µs": 1e-6, "min": 60.0,
              "h": 3600.0}

#: Unit suffixes of webtension's own result columns (``span6.tension_N``), longest first.
_SUFFIX_UNITS = (("_rad_s", "rad/s"), ("_m_s", "m/s"), ("_Nm", "N·m"), ("_Pa", "Pa"),
                 ("_rad", "rad"), ("_N", "N"), ("_m", "m"), ("_s", "s"))


def _suffix_unit(name: str) -> str:
    """The unit a webtension result column carries in its name, or ``""``."""
    for suffix, unit in _SUFFIX_UNITS:
        if name.endswith(suffix):
            return unit
    return ""


def read_log(path: str | Path, columns: Sequence[str | int] | None = None) -> Log:
    """Read a tension log (text, TDMS, .mat, Parquet or .xlsx) into named float columns.

    The format is told by the file's first bytes, not its name. Text logs are parsed in place
    by a vectorized reader (Arrow's, or pandas' when pyarrow is missing): a million rows take a
    fraction of a second, and memory grows with the columns read, not the file.

    Parameters
    ----------
    path : str or Path
        The file.
    columns : sequence of str or int, optional
        Only these columns are converted (names as :meth:`Log.resolve` accepts them, or
        1-based numbers); default: every numeric and date-time column.

    Returns
    -------
    Log

    Raises
    ------
    ParameterError
        A missing, empty or special file, no header, a line with the wrong number of fields or
        a field that is not a number, with ``path:line``.

    See Also
    --------
    uniform_signal : one column on a uniform time grid.
    """
    from ._formats import read_registered
    from ._source import sniff

    kind = sniff(path)  # the format table: signatures, then extensions (MATLAB v4 has none)
    if kind == "text":
        from ._text import read_text

        return read_text(str(path), columns)
    return read_registered(str(path), kind, columns)


def _fill_nans(values: FloatArray, source: str, column: str,
               max_gap: float) -> tuple[FloatArray, int]:
    return _fill_nans_in_time(np.arange(values.size, dtype=float), values, source, column,
                              max_gap, None)


def uniform_signal(log: Log, column: str, *, fs: float | None = None,
                   time_column: str | None = None,
                   max_gap_fraction: float = MAX_GAP_FRACTION,
                   on_gap: str = "error") -> UniformSignal:
    """Column ``column`` of ``log`` on a uniform time grid, NaN gaps filled.

    Give exactly one of ``fs`` (the samples are uniform at ``fs`` Hz) or ``time_column``.
    With a time column, rows with a missing time stamp are dropped, time must strictly increase
    (else the offending line is reported), and non-uniform stamps are resampled by linear
    interpolation onto ``t0 + k / fs`` with ``fs = 1 / median(dt)``; intervals longer than
    :data:`GAP_FACTOR` median intervals are reported in ``notes``. NaN samples of the column
    are filled by linear interpolation (in time) first. A single gap longer than both
    ``max_gap_fraction`` of the record and :data:`MAX_BRIDGED_SAMPLES` intervals is an error,
    not bridged.

    Parameters
    ----------
    log : Log
        From :func:`read_log`.
    column : str
        The column analysed (name, name with unit, or 1-based number).
    fs : float, optional
        Sample rate, Hz, when the rows are uniformly sampled.
    time_column : str, optional
        Column of time stamps, s (or in the unit its header gives: ms, min, h).
    max_gap_fraction : float
        Longest gap bridged, as a fraction of the record's duration.
    on_gap : {"error", "longest"}
        What a longer gap does: an error naming its line, or the analysis of the longest part
        of the record between such gaps (said in ``notes``).

    Examples
    --------
    >>> import numpy as np
    >>> log = Log("log.csv", ("t", "x"), {"t": "s", "x": "N"},
    ...           {"t": np.arange(5) * 0.1, "x": np.array([1.0, np.nan, 3.0, 4.0, 5.0])},
    ...           np.arange(2, 7), ",", ".")
    >>> uniform_signal(log, "x", time_column="t").values.tolist()
    [1.0, 2.0, 3.0, 4.0, 5.0]
    """
    if (fs is None) == (time_column is None):
        raise ParameterError("--fs/--time-column", None, "exactly one of them", log.path)
    if on_gap not in ("error", "longest"):
        raise ParameterError("--gaps", on_gap, "'error' or 'longest'", log.path)
    key = log.resolve(column)
    unit = log.units.get(key, "") or _suffix_unit(key)
    if fs is not None:
        return _rows_at_rate(log, key, unit, fs, max_gap_fraction, on_gap)
    assert time_column is not None
    stamps = _time_stamps(log, key, time_column)
    if on_gap == "longest":
        part = _longest_part(stamps.t, stamps.values, max_gap_fraction, stamps.step)
        if part is not None:
            sub = Log(log.path, log.names, log.units,
                      {key: stamps.values, stamps.key: stamps.t / stamps.factor}, stamps.lines,
                      log.delimiter, log.decimal, log.text_columns, log.format, log.notes)
            return _part_signal(sub, key, stamps.key, None, part, max_gap_fraction,
                                [n for n in stamps.notes if "converted" not in n])
    return _on_uniform_grid(stamps, log.path, key, unit, max_gap_fraction)


def _rows_at_rate(log: Log, key: str, unit: str, fs: float, max_gap_fraction: float,
                  on_gap: str) -> UniformSignal:
    """Rows uniformly sampled at ``fs`` Hz: NaN samples filled (or the longest part)."""
    fs_value = float(fs)
    if not (math.isfinite(fs_value) and 1e-9 < fs_value < 1e12):
        raise ParameterError("--fs", fs, "between 1e-9 and 1e12 Hz", log.path)
    values = log.columns[key]
    if on_gap == "longest":
        part = _longest_part(np.arange(values.size) / fs_value, values, max_gap_fraction)
        if part is not None:
            return _part_signal(log, key, None, fs_value, part, max_gap_fraction)
    filled_values, filled = _fill_nans(values, log.path, key, max_gap_fraction)
    notes = ([f"filled {filled} missing samples of {key!r} by linear interpolation"]
             if filled else [])
    return UniformSignal(filled_values, fs_value, 0.0, unit, filled, False, tuple(notes))


@dataclass(frozen=True)
class _Stamps:
    """The parsed time stamps (s, strictly increasing) and the column's samples at them."""

    key: str
    t: FloatArray
    values: FloatArray
    lines: Any
    factor: float
    step: float
    notes: list[str]


def _time_stamps(log: Log, key: str, time_column: str) -> _Stamps:
    """Parse the time column: its unit, rows without a stamp dropped, every stamp checked."""
    tkey = log.resolve(time_column)
    if tkey == key:
        raise ParameterError("--time-column", time_column, "a column other than --column",
                             log.path)
    t, values, lines = log.columns[tkey], log.columns[key], log.line_numbers
    notes: list[str] = []
    tunit = log.units.get(tkey, "")
    factor = TIME_UNITS.get(tunit, TIME_UNITS.get(tunit.lower()))
    if factor is None:
        raise ParameterError(f"{tkey} unit", tunit, f"a time unit: one of "
                             f"{sorted(u for u in TIME_UNITS if u)}", log.path)
    if factor != 1.0:
        t = t * factor
        notes.append(f"time column {tkey!r} in {tunit} converted to s")
    infinite = np.flatnonzero(np.isinf(t))
    if infinite.size:  # an empty stamp is a gap; "inf" is no time at all
        raise ParameterError(tkey, float(t[infinite[0]]), "a finite time stamp (or an empty "
                             "field for a missing one)", f"{log.path}:{lines[infinite[0]]}")
    keep = np.isfinite(t)
    if not keep.all():
        notes.append(f"dropped {int((~keep).sum())} rows without a time stamp")
        t, values, lines = t[keep], values[keep], lines[keep]
    if t.size < 2:
        raise ParameterError(tkey, f"{t.size} time stamps", "at least 2", log.path)
    _check_increasing(t, tkey, lines, log.path)
    return _Stamps(tkey, t, values, lines, factor, float(np.median(np.diff(t))), notes)


def _check_increasing(t: FloatArray, tkey: str, lines: Any, path: str) -> None:
    """Every stamp finite, at most :data:`MAX_TIME_S`, and after the one before."""
    # Reductions first, index searches only when they find something (10 M rows are common).
    big = np.flatnonzero(np.abs(t) > MAX_TIME_S) if max(-t.min(), t.max()) > MAX_TIME_S \
        else np.empty(0, dtype=np.int64)
    if big.size:
        raise ParameterError(tkey, float(t[big[0]]), f"a time stamp of at most {MAX_TIME_S:g} s",
                             f"{path}:{lines[big[0]]}")
    dt = np.diff(t)
    bad = np.flatnonzero(dt <= 0) if float(dt.min()) <= 0 else np.empty(0, dtype=np.int64)
    if bad.size:
        i = int(bad[0]) + 1
        what = "repeats" if dt[bad[0]] == 0 else "goes back in"
        raise ParameterError(tkey, float(t[i]), f"a time stamp after {t[i - 1]:g} "
                             f"(time {what} time)", f"{path}:{lines[i]}")


def _on_uniform_grid(stamps: _Stamps, path: str, key: str, unit: str,
                     max_gap_fraction: float) -> UniformSignal:
    """Bridge the gaps, fill NaN samples and resample onto ``t0 + k / fs`` where needed."""
    t, step, lines, notes = stamps.t, stamps.step, stamps.lines, list(stamps.notes)
    dt = np.diff(t)
    low, high = float(dt.min()), float(dt.max())
    duration = float(t[-1] - t[0])
    gaps = np.flatnonzero(dt > GAP_FACTOR * step) if high > GAP_FACTOR * step else \
        np.empty(0, dtype=np.int64)
    if gaps.size:
        longest = int(gaps[np.argmax(dt[gaps])])
        if dt[longest] - step > max(max_gap_fraction * duration, MAX_BRIDGED_SAMPLES * step):
            raise ParameterError(stamps.key, f"a gap of {dt[longest]:g} s after {t[longest]:g} s",
                                 f"gaps of at most {max_gap_fraction:.0%} of the record "
                                 f"({duration:g} s); analyse the parts on either side "
                                 "separately", f"{path}:{lines[longest + 1]}")
    filled_values, filled = _fill_nans_in_time(t, stamps.values, path, key, max_gap_fraction,
                                               lines)
    if filled:
        notes.append(f"filled {filled} missing samples of {key!r} by linear interpolation")
    fs_value = 1.0 / step
    if gaps.size:
        first = int(gaps[0])
        notes.append(f"{gaps.size} gaps in the time stamps (first after line {lines[first]}, "
                     f"{dt[first]:g} s); bridged by linear interpolation")
    # (plus 1e-12 s: stamps printed to picoseconds are exact to their last digit)
    if max(high - step, step - low) <= UNIFORM_TOLERANCE * step + 1e-12:
        return UniformSignal(filled_values, fs_value, float(t[0]), unit, filled, False,
                             tuple(notes))
    n = int(math.floor(duration * fs_value + 1e-9)) + 1  # 1e-9: a whole number of steps
    resampled = np.interp(t[0] + np.arange(n) / fs_value, t, filled_values)
    notes.append(f"non-uniform time stamps resampled to {fs_value:g} Hz (median interval) "
                 f"by linear interpolation")
    return UniformSignal(resampled, fs_value, float(t[0]), unit, filled, True, tuple(notes))


def _longest_part(t: FloatArray, values: FloatArray, max_gap: float,
                  step: float | None = None) -> tuple[int, int, float] | None:
    """``(start, stop, left_out_s)`` of the longest part between gaps too long to bridge (time
    gaps, or runs of NaN samples), or ``None`` when there are none."""
    n = values.size
    if n < 2:
        return None
    step = float(t[1] - t[0]) if step is None else step
    duration = float(t[-1] - t[0])
    limit = max(max_gap * duration, MAX_BRIDGED_SAMPLES * step)
    keep = np.isfinite(values)
    cut = np.zeros(n, dtype=bool)  # a cut before sample i
    cut[1:] = np.diff(t) - step > limit
    good = np.flatnonzero(keep)
    if good.size >= 2:
        span = np.diff(t[good]) - step
        for j in np.flatnonzero((np.diff(good) > 1) & (span > limit)):
            cut[good[j] + 1:good[j + 1] + 1] = True
            keep[good[j] + 1:good[j + 1]] = False
    if not cut.any():
        return None
    starts = np.flatnonzero(cut | np.r_[True, np.zeros(n - 1, dtype=bool)])
    stops = np.r_[starts[1:], n]
    best, best_len = None, -1.0
    for a, b in zip(starts, stops, strict=True):
        idx = np.flatnonzero(keep[a:b])
        if idx.size < 2:
            continue
        length = float(t[a + idx[-1]] - t[a + idx[0]])
        if length > best_len:
            best, best_len = (int(a + idx[0]), int(a + idx[-1] + 1)), length
    if best is None:
        return None
    return best[0], best[1], duration - best_len


def _part_signal(log: Log, key: str, tkey: str | None, fs: float | None,
                 part: tuple[int, int, float], max_gap: float,
                 notes: list[str] | None = None) -> UniformSignal:
    start, stop, left_out = part
    columns = {k: v[start:stop] for k, v in log.columns.items() if k in (key, tkey)}
    lines = log.line_numbers[start:stop]
    sub = Log(log.path, log.names, log.units, columns, lines, log.delimiter, log.decimal,
              log.text_columns, log.format, log.notes)
    inner = uniform_signal(sub, key, fs=fs, time_column=tkey, max_gap_fraction=max_gap,
                           on_gap="longest")
    said = f"gaps too long to bridge: analysed the longest part, lines {lines[0]}-{lines[-1]} " \
           f"({left_out:g} s of the record left out)"
    t0 = inner.t0 if fs is None else start / fs
    return UniformSignal(inner.values, inner.fs, t0, inner.unit, inner.filled,
                         inner.resampled, (*(notes or []), said, *inner.notes))


def _fill_nans_in_time(t: FloatArray, values: FloatArray, source: str, column: str,
                       max_gap: float, lines: np.ndarray | None) -> tuple[FloatArray, int]:
    missing = ~np.isfinite(values)
    count = int(missing.sum())
    if count == 0:
        return values, 0
    if count > MAX_MISSING_FRACTION * values.size or count > values.size - 2:
        raise ParameterError(column, f"{count} of {values.size} samples missing",
                             f"at most {MAX_MISSING_FRACTION:.0%} missing", source)
    # The longest run of missing samples, in time: from the last good sample before it to the
    # first good one after it.
    good = np.flatnonzero(~missing)
    spans = np.diff(t[good])
    steps = np.diff(good)
    if spans.size and (steps > MAX_BRIDGED_SAMPLES + 1).any():
        worst = int(np.argmax(np.where(steps > 1, spans, -np.inf)))
        duration = float(t[-1] - t[0])
        step = duration / max(values.size - 1, 1)
        if spans[worst] - step > max(max_gap * duration, MAX_BRIDGED_SAMPLES * step):
            where = source if lines is None else f"{source}:{lines[good[worst] + 1]}"
            raise ParameterError(column, f"{int(steps[worst]) - 1} missing samples in a row",
                                 f"gaps of at most {max_gap:.0%} of the record", where)
    filled = values.copy()
    filled[missing] = np.interp(t[missing], t[good], values[good])
    return filled, count
