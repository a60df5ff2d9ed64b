"""Binary log formats, each through its maintained reader.

- **NI TDMS**, npTDMS (``webtension[logs]``): each channel (``group/channel`` when a name
  repeats), its unit from ``unit_string``, a ``time`` column from the waveform properties.
- **MATLAB .mat v4-v7**, scipy.io: each numeric vector of the common length; an N×k matrix
  gives ``name_1 .. name_k``. (v7.3 files are HDF5: refused with how to re-save them.)
- **Parquet**, pyarrow: each numeric or timestamp column; strings are text columns.
- **Excel .xlsx**, openpyxl (``webtension[logs]``): the first sheet, metadata, header and units
  rows found as in text logs.

Only the columns asked for are converted. Rows are numbered from 1 (the sheet's row number for
Excel), and errors name ``file:row``. Date-times become seconds from the first row.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import logging
import struct
from collections.abc import Iterator, Sequence
from typing import Any

import numpy as np

from webtension.errors import ParameterError

from ._formats import LogFormat, read_registered, register_log_format
from ._stamps import EXCEL_DAY_UNITS, excel_days_to_seconds
from ._types import (
    DATA_AGREEMENT,
    LOOKAHEAD,
    FloatArray,
    Log,
    is_units_row,
    match_column,
    printable,
    split_unit,
)

#: Header rows and leading rows of an Excel sheet examined to find the data.
XLSX_HEAD_ROWS = 200


def _missing(package: str, what: str, path: str) -> ParameterError:
    return ParameterError("log", path, f"{what} read with {package}, which is not installed "
                          "(pip install webtension[logs])")


def read_binary(path: str, kind: str, columns: Sequence[str | int] | None = None) -> Log:
    """Read a binary log of format ``kind``: the reader its row of the format table names
    (:mod:`webtension.io._formats`; the rows are at the end of this module)."""
    return read_registered(path, kind, columns)


def _refuse_hdf5(path: str, wanted: Sequence[str | int] | None) -> Log:
    raise ParameterError("log", path, "a MATLAB file saved as v7 or older (this is HDF5 / "
                         "MATLAB v7.3: save it with save(file, '-v7'), or export Parquet)")


def _chosen(names: list[str], wanted: Sequence[str | int] | None, path: str) -> list[str]:
    if wanted is None:
        return list(names)
    out = []
    for item in wanted:
        key = match_column(names, str(item))
        if key is None:
            raise ParameterError("--column", item, f"one of the columns {names} or a column "
                                 f"number 1..{len(names)}", path)
        if key not in out:  # one column asked twice (--column time --time-column 1)
            out.append(key)
    return out


def _as_float(values: Any, name: str, path: str) -> tuple[FloatArray, str]:
    """Numbers → float64; datetime64 → seconds from the first; anything else refused."""
    array = np.asarray(values)
    if np.issubdtype(array.dtype, np.datetime64):
        ns = array.astype("datetime64[ns]")
        ok = ~np.isnat(ns)
        seconds = np.full(ns.shape, np.nan)
        if ok.any():
            stamps = ns.view(np.int64)
            seconds[ok] = (stamps[ok] - stamps[ok][0]).astype(np.float64) * 1e-9
        return seconds, "s"
    if array.dtype.kind in "biuf":
        return np.ascontiguousarray(array, dtype=np.float64).reshape(-1), ""
    raise ParameterError(name, f"values of type {array.dtype}", "numbers or date-times", path)


def _log(path: str, kind: str, names: list[str], units: dict[str, str],
         values: dict[str, FloatArray], text: dict[str, str], notes: list[str]) -> Log:
    lengths = {k: v.size for k, v in values.items()}
    if len(set(lengths.values())) > 1:
        raise ParameterError("--column", sorted(lengths), "columns of equal length (their "
                             f"lengths: {lengths}; select the channels of one group)", path)
    rows = next(iter(lengths.values()), 0)
    for key, column in list(values.items()):
        if units.get(key, "").lower() in EXCEL_DAY_UNITS:
            values[key] = excel_days_to_seconds(column)
            units[key] = "s"
    return Log(path, tuple(names), units, values, np.arange(1, rows + 1, dtype=np.int64), "", "",
               text, kind, tuple(notes))


#: What the third-party decoders raise on corrupt bytes (a flipped length field, a truncated
#: segment): each is the file's fault, reported as an unreadable file with the decoder's words.
_CORRUPT: tuple[type[BaseException], ...] = (
    OSError, ValueError, KeyError, IndexError, TypeError, NotImplementedError, EOFError,
    ZeroDivisionError, OverflowError, MemoryError, struct.error, UnicodeDecodeError)


#: Decoder warnings kept as notes (a damaged file can warn once per segment).
_MAX_DECODER_NOTES = 3


@contextlib.contextmanager
def _decoder_warnings(into: list[str]) -> Iterator[None]:
    """npTDMS's warnings (it prints them to stderr through its own handler) into ``into``.

    A command's stderr holds its one error line, and a warning about the file belongs with the
    log's notes, which every command prints with its result.
    """
    try:
        from nptdms.log import log_manager

        handler = log_manager.console_handler
    except (ImportError, AttributeError):  # another npTDMS layout: leave its output alone
        yield
        return

    def keep(record: logging.LogRecord) -> bool:
        into.append(printable(record.getMessage(), 120))
        return False

    handler.addFilter(keep)
    try:
        yield
    finally:
        handler.removeFilter(keep)


def _tdms(path: str, wanted: Sequence[str | int] | None) -> Log:
    try:
        from nptdms import TdmsFile
    except ImportError:
        raise _missing("npTDMS", "TDMS files are", path) from None
    warned: list[str] = []
    try:
        with _decoder_warnings(warned), TdmsFile.open(path) as tdms:
            channels = [(g.name, c) for g in tdms.groups() for c in g.channels()]
            counts: dict[str, int] = {}
            for _, channel in channels:
                counts[channel.name] = counts.get(channel.name, 0) + 1
            named = {(c.name if counts[c.name] == 1 else f"{g}/{c.name}"): c for g, c in channels}
            names = list(named)
            waveform = next((c for c in named.values() if "wf_increment" in c.properties), None)
            if waveform is not None and not any(n.lower() == "time" for n in names):
                names.append("time")
            units: dict[str, str] = {}
            values: dict[str, FloatArray] = {}
            text: dict[str, str] = {}
            for key in _chosen(names, wanted, path):
                if key == "time" and key not in named:
                    assert waveform is not None
                    values[key], units[key] = np.asarray(waveform.time_track(), float), "s"
                    continue
                channel = named[key]
                data = channel[:]
                units[key] = str(channel.properties.get("unit_string", ""))
                if np.asarray(data).dtype.kind in "OUS":
                    first = next((v for v in data if v), "")
                    text[key] = f"{printable(first, 30)!r} at {path}:1"
                    continue
                values[key], unit = _as_float(data, key, path)
                units[key] = unit or units[key]
    except ParameterError:
        raise  # a column refused by name, not a corrupt file
    except _CORRUPT as exc:
        raise ParameterError("log", path, f"a readable TDMS file ({printable(exc, 80)})") \
            from None
    notes = [] if waveform is None else [f"time from the waveform properties of "
                                         f"{waveform.name!r}"]
    notes += [f"npTDMS: {w}" for w in dict.fromkeys(warned)][:_MAX_DECODER_NOTES]
    for name in names:
        units.setdefault(name, "")
    return _log(path, "tdms", names, units, values, text, notes)


def _mat(path: str, wanted: Sequence[str | int] | None) -> Log:
    import scipy.io
    from scipy.io.matlab import MatReadError

    try:
        listing = scipy.io.whosmat(path)
    except (*_CORRUPT, MatReadError) as exc:
        raise ParameterError("log", path, f"a MATLAB v4-v7 .mat file ({printable(exc, 80)})") \
            from None
    numeric = [(n, s) for n, s, cls in listing
               if cls in ("double", "single", "int8", "int16", "int32", "int64", "uint8",
                          "uint16", "uint32", "uint64", "logical") and len(s) <= 2 and min(s) > 0]
    lengths = [max(s) if min(s) == 1 else s[0] for _, s in numeric]
    if not lengths:
        raise ParameterError("log", path, "a .mat file with numeric vectors (found "
                             f"{[(n, cls) for n, _, cls in listing]})")
    rows = max(set(lengths), key=lambda n: (lengths.count(n), n))
    layout: dict[str, tuple[str, int | None]] = {}
    for (name, shape), length in zip(numeric, lengths, strict=True):
        if length != rows:
            continue
        if min(shape) == 1:
            layout[name] = (name, None)
        else:
            for j in range(shape[1]):
                layout[f"{name}_{j + 1}"] = (name, j)
    names = list(layout)
    chosen = _chosen(names, wanted, path)
    variables = sorted({layout[k][0] for k in chosen})
    try:
        data = scipy.io.loadmat(path, variable_names=variables)
    except (*_CORRUPT, MatReadError) as exc:
        raise ParameterError("log", path, f"a readable .mat file ({printable(exc, 80)})") \
            from None
    values = {}
    for key in chosen:
        var, part = layout[key]
        array = np.asarray(data[var])
        column = array.reshape(-1) if part is None else array[:, part]
        values[key], _ = _as_float(column, key, path)
    skipped = [n for n, _, _ in listing if n not in {v for v, _ in layout.values()}]
    notes = [f"variables not read (not numeric vectors of {rows} rows): {skipped}"] if skipped \
        else []
    return _log(path, "mat", names, dict.fromkeys(names, ""), values, {}, notes)


def _parquet(path: str, wanted: Sequence[str | int] | None) -> Log:
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise ParameterError("log", path, "Parquet files read with pyarrow, which is not "
                             "installed (pip install pyarrow)") from None
    try:
        schema = pq.read_schema(path)
    except (*_CORRUPT, pa.ArrowException) as exc:
        raise ParameterError("log", path, f"a readable Parquet file ({printable(exc, 80)})") \
            from None
    raw_names = list(schema.names)
    twice = sorted({n for n in raw_names if raw_names.count(n) > 1})
    if twice:  # columns are chosen by name: two of one name cannot be told apart
        raise ParameterError("log", path, f"a Parquet file with distinct column names "
                             f"({twice} appear more than once)")
    split = [split_unit(n) for n in raw_names]
    names = [n for n, _ in split]
    units = {n: u for n, u in split}
    text = {names[i]: f"{field.type} values" for i, field in enumerate(schema)
            if not (pa.types.is_integer(field.type) or pa.types.is_floating(field.type)
                    or pa.types.is_boolean(field.type) or pa.types.is_timestamp(field.type)
                    or pa.types.is_date(field.type))}
    chosen = [k for k in _chosen(names, wanted, path) if k not in text]
    try:
        table = pq.read_table(path, columns=[raw_names[names.index(k)] for k in chosen])
    except (*_CORRUPT, pa.ArrowException) as exc:
        raise ParameterError("log", path, f"a readable Parquet file ({printable(exc, 80)})") \
            from None
    values = {}
    for key in chosen:
        column = table.column(raw_names[names.index(key)])
        if pa.types.is_timestamp(column.type) or pa.types.is_date(column.type):
            values[key], units[key] = _as_float(column.to_numpy(), key, path)
        else:
            values[key] = column.cast(pa.float64()).to_numpy(zero_copy_only=False)
            values[key] = np.ascontiguousarray(values[key], dtype=np.float64)
    return _log(path, "parquet", names, units, values, text, [])


def _cell_kind(value: Any) -> str:
    if value is None or (isinstance(value, str) and not value.strip()):
        return "?"
    if isinstance(value, bool):
        return "n"
    if isinstance(value, int | float):
        return "n"
    if isinstance(value, _dt.datetime | _dt.date | _dt.time):
        return "d"
    return "t"


def _xlsx(path: str, wanted: Sequence[str | int] | None) -> Log:
    try:
        import openpyxl
    except ImportError:
        raise _missing("openpyxl", "Excel files are", path) from None
    try:
        book = openpyxl.load_workbook(path, read_only=True, data_only=True)
    except Exception as exc:  # openpyxl raises zipfile, KeyError, InvalidFileException ...
        raise ParameterError("log", path, f"a readable .xlsx workbook ({printable(exc, 80)})") \
            from None
    try:
        sheet = book.worksheets[0]
        rows = sheet.iter_rows(values_only=True)
        head: list[tuple[Any, ...]] = []
        for row in rows:
            head.append(row)
            if len(head) >= XLSX_HEAD_ROWS:
                break
        first = _xlsx_first_data(head)
        if first is None:
            raise ParameterError("log", path, "a sheet with a header and rows of numbers")
        width = len(head[first])
        header = [r for r in head[max(first - 2, 0):first] if any(v is not None for v in r)]
        names, units = _xlsx_header(header, width)
        kinds = []
        text: dict[str, str] = {}
        for col in range(width):
            given = [(i, r[col]) for i, r in enumerate(head[first:], start=first + 1)
                     if col < len(r) and _cell_kind(r[col]) != "?"]
            kinds.append(_cell_kind(given[0][1]) if given else "n")
            if kinds[-1] == "t":
                text[names[col]] = f"{printable(given[0][1], 30)!r} at {path}:{given[0][0]}"
        chosen = [names.index(k) for k in _chosen(names, wanted, path)
                  if k not in text]
        collected: dict[int, list[Any]] = {c: [] for c in chosen}
        number = first
        for row in [*head[first:], *rows]:
            number += 1
            for c in chosen:
                value = row[c] if c < len(row) else None
                kind = _cell_kind(value)
                if kind not in ("?", kinds[c]):
                    raise ParameterError(names[c], printable(value, 40), "a number (or an empty "
                                         "cell for a gap)" if kinds[c] == "n" else "a date-time",
                                         f"{path}:{number}")
                collected[c].append(value)
    finally:
        book.close()
    values: dict[str, FloatArray] = {}
    unit_of = dict(zip(names, units, strict=True))
    for c, cells in collected.items():
        if kinds[c] == "d":
            stamps = np.array([np.datetime64(v) if v is not None else np.datetime64("NaT")
                               for v in cells], dtype="datetime64[ns]")
            values[names[c]], unit_of[names[c]] = _as_float(stamps, names[c], path)
        else:
            values[names[c]] = np.array([np.nan if v is None else float(v) for v in cells])
    log = _log(path, "xlsx", names, unit_of, values, text, [])
    return Log(log.path, log.names, log.units, log.columns,
               np.arange(first + 1, first + 1 + len(next(iter(collected.values()), [])),
                         dtype=np.int64), "", "", text, "xlsx", log.notes)


def _xlsx_first_data(head: list[tuple[Any, ...]]) -> int | None:
    for index, row in enumerate(head):
        pattern = [_cell_kind(v) for v in row]
        if "n" not in pattern and "d" not in pattern:
            continue
        if "t" not in pattern:
            return index
        ahead = head[index + 1:index + LOOKAHEAD + 1]
        agree = sum(all(a == b or "?" in (a, b) for a, b in
                        zip(pattern, [_cell_kind(v) for v in r], strict=False)) for r in ahead)
        if ahead and agree >= DATA_AGREEMENT * len(ahead):
            return index
    return None


def _xlsx_header(header: list[tuple[Any, ...]], width: int) -> tuple[list[str], list[str]]:
    if not header:
        return [f"column{i + 1}" for i in range(width)], [""] * width
    cells = [["" if v is None else str(v) for v in r] for r in header]
    with_units = len(header) == 2 and is_units_row(cells[1])
    first = header[0] if with_units else header[-1]
    split = [split_unit("" if v is None else str(v)) for v in list(first) + [None] * width]
    names = [n or f"column{i + 1}" for i, (n, _) in enumerate(split[:width])]
    units = [u for _, u in split[:width]]
    if with_units:
        row = list(header[1]) + [None] * width
        units = [str(row[i]).strip().strip("[]()").strip() if row[i] is not None else units[i]
                 for i in range(width)]
    return names, units


# The format table's built-in rows: signature, extension, optional package, reader. Adding a
# format is adding a row (register_log_format), here or in a plug-in.
for _fmt in (
        LogFormat("tdms", ".tdms", _tdms, signatures=(b"TDSm",), requires="nptdms",
                  package="npTDMS", what="TDMS files are"),
        LogFormat("mat", ".mat", _mat, signatures=(b"MATLAB 5.0 MAT-file",),
                  extensions=(".mat",)),  # MATLAB v4 files have no signature
        LogFormat("hdf5", "", _refuse_hdf5, signatures=(b"\x89HDF\r\n\x1a\n",)),
        LogFormat("parquet", ".parquet", _parquet, signatures=(b"PAR1",), requires="pyarrow",
                  package="pyarrow", what="Parquet files", install="pyarrow"),
        LogFormat("zip", ".xlsx", _xlsx, signatures=(b"PK\x03\x04",), requires="openpyxl",
                  package="openpyxl", what="Excel files are"),
):
    register_log_format(_fmt)
