"""Reading tension logs written by real data-acquisition systems.

DAQ exports differ in every detail; :func:`read_log` handles the common ones and reports the
rest with the file and line number (a :class:`~webtension.errors.ParameterError`, which the CLI
prints as one line with exit code 2):

- **Delimiter**: comma, semicolon or tab, detected from the first data line.
- **Decimal comma** (``36,5``) when the delimiter is a semicolon or a tab.
- **Preamble**: lines before the header with a different number of fields (``Sample rate: 1 kHz``)
  and comment lines starting with ``#`` are skipped.
- **Header with units**: ``tension [N]``, ``tension (N)``, ``tension/N`` and ``tension in N`` give
  the column ``tension`` with unit ``N``; a second header row holding only units (``s;N``, or
  ``[s];[N]``) is read as the units row.
- **Gaps**: empty fields and ``NaN``/``NA``/``null``/``-`` read as NaN; :func:`uniform_signal`
  fills NaN runs by linear interpolation and says how many samples it filled; more than
  :data:`MAX_MISSING_FRACTION` missing is an error.
- **Time stamps**: numeric seconds or ISO date-times (``2024-05-01 10:00:00.125``). Time must
  increase; a step back or a repeated time stamp is reported with its line number. Non-uniform
  sampling (jitter, dropped samples) is resampled by linear interpolation onto a uniform grid at
  the median sample rate (:func:`uniform_signal`).
- **Malformed lines**: a line with the wrong number of fields, or a field that is not a number,
  is an error naming the line (``log.csv:17``), never skipped silently.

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
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from webtension.errors import ParameterError

__all__ = ["Log", "UniformSignal", "read_log", "uniform_signal", "MAX_MISSING_FRACTION"]

FloatArray = NDArray[np.float64]

#: Largest fraction of NaN samples :func:`uniform_signal` fills before refusing the column.
MAX_MISSING_FRACTION = 0.2
#: A sample interval longer than this many median intervals is reported as a gap.
GAP_FACTOR = 1.5

_MISSING = {"", "nan", "na", "n/a", "null", "none", "-", "--", "#n/a", "nan(ind)"}
_UNIT_PATTERNS = (
    re.compile(r"^(?P<name>.*?)\s*\[(?P<unit>[^\]]*)\]$"),
    re.compile(r"^(?P<name>.*?)\s*\((?P<unit>[^)]*)\)$"),
    re.compile(r"^(?P<name>[^/]*?)\s*/\s*(?P<unit>[^/\s]+)$"),
    re.compile(r"^(?P<name>.*?)\s+in\s+(?P<unit>\S+)$"),
)
_UNIT_ONLY = re.compile(r"^[\[(]?\s*[A-Za-z°%µ][A-Za-z0-9°%µ/*^.·\- ]*\s*[\])]?$")
_NUMBER = re.compile(r"^[+-]?(\d+([.]\d*)?|[.]\d+)([eE][+-]?\d+)?$")
_NUMBER_COMMA = re.compile(r"^[+-]?(\d+(,\d*)?|,\d+)([eE][+-]?\d+)?$")
_DATETIME = re.compile(r"^\d{4}-\d{2}-\d{2}[T ]\d{2}:\d{2}(:\d{2}([.,]\d+)?)?$")


@dataclass(frozen=True)
class Log:
    """A log read by :func:`read_log`.

    Attributes
    ----------
    path : str
        The file read.
    names : tuple of str
        Column names without their units.
    units : dict
        Unit of each column (``""`` when the file gives none).
    columns : dict
        Values of each column (float64; NaN where missing; date-times as seconds from the first).
    line_numbers : ndarray
        1-based line number in the file of each data row.
    delimiter, decimal : str
        What was detected.
    """

    path: str
    names: tuple[str, ...]
    units: dict[str, str]
    columns: dict[str, FloatArray]
    line_numbers: NDArray[np.int64]
    delimiter: str
    decimal: str

    def column(self, name: str) -> FloatArray:
        """The values of column ``name`` (exact name, or case-insensitive, or with its unit)."""
        return self.columns[self.resolve(name)]

    def resolve(self, name: str) -> str:
        """The column name matching ``name``; a :class:`ParameterError` lists the columns."""
        if name in self.columns:
            return name
        wanted = _split_unit(name)[0].strip().lower()
        for candidate in self.names:
            if candidate.lower() == wanted:
                return candidate
        raise ParameterError("--column", name, f"one of the columns {list(self.names)}",
                             self.path)


@dataclass(frozen=True)
class UniformSignal:
    """A column on a uniform time grid, ready for spectral analysis.

    Attributes
    ----------
    values : ndarray
        Samples, finite.
    fs : float
        Sample rate, Hz.
    t0 : float
        Time of the first sample, s.
    unit : str
        Unit of the column.
    filled : int
        Samples that were NaN and were filled by linear interpolation.
    resampled : bool
        Whether the time stamps were non-uniform and the column was resampled.
    notes : tuple of str
        What was done, in words (gaps, fills, resampling), for the user.
    """

    values: FloatArray
    fs: float
    t0: float
    unit: str
    filled: int = 0
    resampled: bool = False
    notes: tuple[str, ...] = field(default_factory=tuple)


def _split_unit(header: str) -> tuple[str, str]:
    text = header.strip().strip('"').strip()
    for pattern in _UNIT_PATTERNS:
        match = pattern.match(text)
        if match and match.group("name").strip():
            return match.group("name").strip(), match.group("unit").strip()
    return text, ""


#: Unit suffixes of webtension's own result columns (``span6.tension_N``), longest first.
_SUFFIX_UNITS = (("_rad_s", "rad/s"), ("_m_s", "m/s"), ("_Nm", "N·m"), ("_Pa", "Pa"),
                 ("_rad", "rad"), ("_N", "N"), ("_m", "m"), ("_s", "s"))


def _suffix_unit(name: str) -> str:
    """The unit a webtension result column carries in its name, or ``""``."""
    for suffix, unit in _SUFFIX_UNITS:
        if name.endswith(suffix):
            return unit
    return ""


def _detect_delimiter(line: str) -> str:
    for delimiter in ("\t", ";"):
        if delimiter in line:
            return delimiter
    return ","


def _is_number(text: str, decimal: str) -> bool:
    token = text.strip().strip('"').strip()
    if token.lower() in _MISSING:
        return True
    pattern = _NUMBER_COMMA if decimal == "," else _NUMBER
    return bool(pattern.match(token)) or token.lower() in {"inf", "-inf", "+inf"}


def _is_data(fields: list[str], decimal: str) -> bool:
    tokens = [f.strip().strip('"').strip() for f in fields]
    numeric = [t for t in tokens if t.lower() not in _MISSING]
    if not numeric:
        return False
    return all(_is_number(t, decimal) or _DATETIME.match(t) for t in numeric)


def _is_units_row(fields: list[str]) -> bool:
    tokens = [f.strip().strip('"').strip() for f in fields]
    return any(tokens) and all(not t or _UNIT_ONLY.match(t) for t in tokens) and all(
        len(t) <= 12 for t in tokens)


def _parse_value(token: str, decimal: str, where: str, column: str) -> float:
    text = token.strip().strip('"').strip()
    if text.lower() in _MISSING:
        return math.nan
    if decimal == ",":
        text = text.replace(",", ".")
    try:
        return float(text)
    except ValueError:
        raise ParameterError(column, token.strip(), "a number (or empty/NaN for a gap)",
                             where) from None


def read_log(path: str | Path) -> Log:
    """Read a DAQ tension log (CSV-like) into named float columns.

    Parameters
    ----------
    path : str or Path
        The file.

    Returns
    -------
    Log

    Raises
    ------
    ParameterError
        A missing or empty file, no header, a line with the wrong number of fields or a field
        that is not a number, with ``path:line``.
    """
    file = Path(path)
    name = str(path)
    try:
        raw = file.read_text(encoding="utf-8-sig", errors="replace")
    except OSError as exc:
        raise ParameterError("log", name, f"a readable file ({exc.strerror})") from None
    lines = raw.splitlines()
    content = [(i + 1, line) for i, line in enumerate(lines)
               if line.strip() and not line.lstrip().startswith("#")]
    if not content:
        raise ParameterError("log", name, "a file with a header and data lines")

    # The first data line fixes the delimiter, the decimal mark and the number of fields.
    first_data = None
    for index, (_, line) in enumerate(content):
        delimiter = _detect_delimiter(line)
        fields = line.split(delimiter)
        decimal = "," if delimiter != "," and any(
            _NUMBER_COMMA.match(f.strip()) and "," in f for f in fields) else "."
        if len(fields) >= 1 and _is_data(fields, decimal):
            first_data = index
            break
    if first_data is None:
        raise ParameterError("log", name, "a file with numeric data lines")
    width = len(content[first_data][1].split(delimiter))
    header_rows = [(n, line.split(delimiter)) for n, line in content[:first_data]
                   if len(line.split(delimiter)) == width]
    if not header_rows:
        names = [f"column{i + 1}" for i in range(width)]
        units = [""] * width
    else:
        split = [_split_unit(f) for f in header_rows[0][1]]
        names = [n or f"column{i + 1}" for i, (n, _) in enumerate(split)]
        units = [u for _, u in split]
        if len(header_rows) > 1 and _is_units_row(header_rows[1][1]):
            units = [u.strip().strip('"').strip().strip("[]()").strip() or units[i]
                     for i, u in enumerate(header_rows[1][1])]
    if len(set(names)) != len(names):
        dup = next(n for n in names if names.count(n) > 1)
        raise ParameterError("header", dup, "unique column names",
                             f"{name}:{header_rows[0][0] if header_rows else 1}")

    rows: list[list[float]] = []
    numbers: list[int] = []
    datetime_columns: set[int] = set()
    for line_no, line in content[first_data:]:
        where = f"{name}:{line_no}"
        fields = line.split(delimiter)
        if len(fields) != width:
            raise ParameterError("line", line.strip()[:60],
                                 f"{width} fields separated by {delimiter!r}, "
                                 f"found {len(fields)}", where)
        row = []
        for col, token in enumerate(fields):
            text = token.strip().strip('"').strip()
            if _DATETIME.match(text):
                datetime_columns.add(col)
                stamp = np.datetime64(text.replace(" ", "T").replace(",", "."), "ns")
                row.append(float(stamp.astype(np.int64)) * 1e-9)
            else:
                row.append(_parse_value(token, decimal, where, names[col]))
        rows.append(row)
        numbers.append(line_no)
    data = np.asarray(rows, dtype=float)
    for col in datetime_columns:
        finite = data[np.isfinite(data[:, col]), col]
        if finite.size:
            data[:, col] -= finite[0]
        units[col] = units[col] or "s"
    columns = {n: np.ascontiguousarray(data[:, i]) for i, n in enumerate(names)}
    return Log(name, tuple(names), dict(zip(names, units, strict=True)), columns,
               np.asarray(numbers, dtype=np.int64), delimiter, decimal)


def _fill_nans(values: FloatArray, source: str, column: str) -> tuple[FloatArray, int]:
    return _fill_nans_in_time(np.arange(values.size, dtype=float), values, source, column)


def uniform_signal(log: Log, column: str, *, fs: float | None = None,
                   time_column: str | None = None) -> UniformSignal:
    """Column ``column`` of ``log`` on a uniform time grid, NaN gaps filled.

    Give exactly one of ``fs`` (the samples are uniform at ``fs`` Hz) or ``time_column``.
    With a time column, rows with a missing time stamp are dropped, time must strictly increase
    (else the offending line is reported), and non-uniform stamps are resampled by linear
    interpolation onto ``t0 + k / fs`` with ``fs = 1 / median(dt)``; intervals longer than
    :data:`GAP_FACTOR` median intervals are reported in ``notes``. NaN samples of the column
    are filled by linear interpolation (in time) first.

    Parameters
    ----------
    log : Log
        From :func:`read_log`.
    column : str
        The column analysed.
    fs : float, optional
        Sample rate, Hz, when the rows are uniformly sampled.
    time_column : str, optional
        Column of time stamps, s.
    """
    if (fs is None) == (time_column is None):
        raise ParameterError("--fs/--time-column", None, "exactly one of them", log.path)
    key = log.resolve(column)
    unit = log.units.get(key, "") or _suffix_unit(key)
    values = log.columns[key]
    notes: list[str] = []
    if fs is not None:
        fs_value = float(fs)
        if not (math.isfinite(fs_value) and fs_value > 0):
            raise ParameterError("--fs", fs, "> 0 Hz", log.path)
        filled_values, filled = _fill_nans(values, log.path, key)
        if filled:
            notes.append(f"filled {filled} missing samples of {key!r} by linear interpolation")
        return UniformSignal(filled_values, fs_value, 0.0, unit, filled, False, tuple(notes))

    assert time_column is not None
    tkey = log.resolve(time_column)
    if tkey == key:
        raise ParameterError("--time-column", time_column, "a column other than --column",
                             log.path)
    t = log.columns[tkey]
    lines = log.line_numbers
    keep = np.isfinite(t)
    if not keep.all():
        notes.append(f"dropped {int((~keep).sum())} rows without a time stamp")
    t, values, lines = t[keep], values[keep], lines[keep]
    if t.size < 2:
        raise ParameterError(tkey, f"{t.size} time stamps", "at least 2", log.path)
    dt = np.diff(t)
    bad = np.flatnonzero(dt <= 0)
    if bad.size:
        i = int(bad[0]) + 1
        what = "repeats" if dt[bad[0]] == 0 else "goes back in"
        raise ParameterError(tkey, float(t[i]), f"a time stamp after {t[i - 1]:g} "
                             f"(time {what} time)", f"{log.path}:{lines[i]}")
    filled_values, filled = _fill_nans_in_time(t, values, log.path, key)
    if filled:
        notes.append(f"filled {filled} missing samples of {key!r} by linear interpolation")
    step = float(np.median(dt))
    fs_value = 1.0 / step
    uniform = bool(np.all(np.abs(dt - step) <= 1e-6 * step + 1e-12))
    gaps = np.flatnonzero(dt > GAP_FACTOR * step)
    if gaps.size:
        first = int(gaps[0])
        notes.append(f"{gaps.size} gaps in the time stamps (first after line {lines[first]}, "
                     f"{dt[first]:g} s); bridged by linear interpolation")
    if uniform:
        return UniformSignal(filled_values, fs_value, float(t[0]), unit, filled, False,
                             tuple(notes))
    n = int(math.floor((t[-1] - t[0]) * fs_value + 1e-9)) + 1
    grid = t[0] + np.arange(n) / fs_value
    resampled = np.interp(grid, t, filled_values)
    notes.append(f"non-uniform time stamps resampled to {fs_value:g} Hz (median interval) "
                 f"by linear interpolation")
    return UniformSignal(resampled, fs_value, float(t[0]), unit, filled, True, tuple(notes))


def _fill_nans_in_time(t: FloatArray, values: FloatArray, source: str,
                       column: str) -> tuple[FloatArray, int]:
    missing = ~np.isfinite(values)
    count = int(missing.sum())
    if count == 0:
        return values, 0
    if count > MAX_MISSING_FRACTION * values.size or count > values.size - 2:
        raise ParameterError(column, f"{count} of {values.size} samples missing",
                             f"at most {MAX_MISSING_FRACTION:.0%} missing", source)
    filled = values.copy()
    filled[missing] = np.interp(t[missing], t[~missing], values[~missing])
    return filled, count
