"""Text logs (CSV, TSV, semicolon exports): the header found in Python, the bulk read vectorized.

The first lines are examined one by one — metadata, header, units row, delimiter, decimal mark,
what each column holds — and the rest of the file is handed whole to Arrow's CSV reader (or
pandas' C reader when pyarrow is not installed), which parses it in place from the memory map.
Only the columns asked for are converted. When the fast reader refuses something, the slow part
runs only to find *where*: the first bad row is located and reported as ``file:line``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from webtension.errors import ParameterError

from . import _stamps
from ._source import HEAD_BYTES, Source, open_text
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

#: Data lines examined to fix the decimal mark and what each column holds.
SAMPLE_ROWS = 50
#: Bytes examined first for the header (then :data:`HEAD_BYTES` if the data starts later).
SHORT_HEAD_BYTES = 1 << 14
#: First bytes of a blank, indented or comment line inside the data.
_ODD_STARTS = np.frombuffer(b"\n\r# \t", dtype=np.uint8)


def _have_pyarrow() -> bool:
    try:
        import pyarrow.csv  # noqa: F401
    except ImportError:
        return False
    return True


def read_text(path: str, columns: Sequence[str | int] | None = None) -> Log:
    """Read a text log; see :func:`webtension.io.logs.read_log`."""
    source = open_text(path)
    try:
        return _read(source, columns)
    finally:
        source.close()


def _head(source: Source, size: int = HEAD_BYTES) -> list[tuple[int, int, str]]:
    """(line number, byte offset, text) of the first lines that are not blank or comments."""
    raw = bytes(source.data[source.start:source.start + size])
    complete = source.start + len(raw) >= len(source.data)
    pieces = raw.split(b"\n")
    if not complete and len(pieces) > 1:
        pieces = pieces[:-1]  # possibly cut in the middle
    out = []
    offset = source.start
    codec = "utf-8" if source.encoding.startswith("utf") else source.encoding  # UTF-16: recoded
    for number, piece in enumerate(pieces, start=1):
        text = piece.decode(codec, errors="replace")
        if text.strip() and not text.lstrip().startswith("#"):
            out.append((number, offset, text.rstrip("\r")))
        offset += len(piece) + 1
    return out


def _delimiter(line: str) -> str:
    for delimiter in ("\t", ";"):
        if delimiter in line:
            return delimiter
    return ","


def _pattern(fields: list[str], decimal: str) -> tuple[str, ...]:
    kinds = [_stamps.kind(f, decimal) for f in fields]
    return tuple("n" if k == "number" else "d" if k.startswith("datetime") else
                 "?" if k == "missing" else "t" for k in kinds)


def _agrees(a: tuple[str, ...], b: tuple[str, ...]) -> bool:
    return len(a) == len(b) and all(x == y or "?" in (x, y) for x, y in zip(a, b, strict=True))


def _find_data(lines: list[tuple[int, int, str]]) -> tuple[int, str, str] | None:
    """Index of the first data line in ``lines``, its delimiter and the decimal mark."""
    for index, (_, _, line) in enumerate(lines):
        delimiter = _delimiter(line)
        fields = line.split(delimiter)
        sample = [ln.split(delimiter) for _, _, ln in lines[index:index + SAMPLE_ROWS]]
        decimal = "," if delimiter != "," and any(
            _stamps.has_decimal_comma(f) for row in sample for f in row) else "."
        pattern = _pattern(fields, decimal)
        if "n" not in pattern and "d" not in pattern:
            continue
        if "t" not in pattern:  # only numbers, date-times and gaps: data, not metadata
            return index, delimiter, decimal
        # Text beside numbers: data (a status column) or metadata (``Channels;3``)? Data is
        # followed by lines of the same shape, metadata by the header.
        ahead = sample[1:LOOKAHEAD + 1]
        if ahead and sum(_agrees(pattern, _pattern(row, decimal)) for row in ahead) \
                >= DATA_AGREEMENT * len(ahead):
            return index, delimiter, decimal
    return None


def _header(lines: list[tuple[int, int, str]], first: int, delimiter: str,
            width: int) -> tuple[list[str], list[str], int | None]:
    before = [(n, ln.split(delimiter)) for n, _, ln in lines[max(first - 2, 0):first]]
    before = [(n, f) for n, f in before if len(f) == width]
    if len(before) == 2 and is_units_row(before[1][1]):
        (number, fields), units_row = before[0], before[1][1]
    elif before:
        (number, fields), units_row = before[-1], None
    else:
        return [f"column{i + 1}" for i in range(width)], [""] * width, None
    split = [split_unit(f) for f in fields]
    names = [n or f"column{i + 1}" for i, (n, _) in enumerate(split)]
    units = [u for _, u in split]
    if units_row is not None:
        units = [_stamps.clean(u).strip("[]()").strip() or units[i]
                 for i, u in enumerate(units_row)]
    return names, units, number


def _select(names: list[str], wanted: Sequence[str | int] | None) -> list[int] | None:
    if wanted is None:
        return None
    indices = []
    for item in wanted:
        key = match_column(names, str(item))
        if key is None:
            raise ParameterError("--column", item, f"one of the columns {names} or a column "
                                 f"number 1..{len(names)}")
        indices.append(names.index(key))
    return sorted(set(indices))


def _read(source: Source, wanted: Sequence[str | int] | None) -> Log:
    name = source.name
    # A short head first (most headers are a few lines); the long one only when it must be.
    lines = _head(source, SHORT_HEAD_BYTES)
    found = _find_data(lines)
    complete = source.start + SHORT_HEAD_BYTES >= len(source.data)
    if not complete and (found is None or found[0] + SAMPLE_ROWS + LOOKAHEAD > len(lines)):
        lines = _head(source)
        found = _find_data(lines)
    if not lines:
        raise ParameterError("log", name, "a file with a header and data lines")
    if found is None:
        raise ParameterError("log", name, "a file with numeric data lines (a header, then rows "
                             "with at least one number or date-time column)")
    first, delimiter, decimal = found
    first_line, offset, first_text = lines[first]
    width = len(first_text.split(delimiter))
    names, units, header_line = _header(lines, first, delimiter, width)
    if len(set(names)) != len(names):
        dup = next(n for n in names if names.count(n) > 1)
        raise ParameterError("header", dup, "unique column names",
                             f"{name}:{header_line if header_line else 1}")
    sample = [(n, ln.split(delimiter)) for n, _, ln in lines[first:first + SAMPLE_ROWS]]
    kinds: list[str] = []
    text_columns: dict[str, str] = {}
    for col in range(width):
        seen = [(n, f[col], _stamps.kind(f[col], decimal)) for n, f in sample if len(f) == width]
        given = [(n, f, k) for n, f, k in seen if k != "missing"]
        kinds.append(given[0][2] if given else "number")
        if given and given[0][2] == "text":
            text_columns[names[col]] = f"{printable(_stamps.clean(given[0][1]), 30)!r} at " \
                                       f"{name}:{given[0][0]}"
    selected = _select(names, wanted)
    read = [i for i in (range(width) if selected is None else selected) if kinds[i] != "text"]
    args = (name, delimiter, decimal, names, read, kinds)
    raw: dict[int, Any] | None = None
    if _have_pyarrow():
        # Straight from the memory map. A blank, indented or comment line inside the data
        # makes Arrow refuse a row (empty lines are not skipped), so only then is the data
        # scanned for such lines, which are dropped with their line numbers kept.
        try:
            raw = _bulk_arrow(memoryview(source.data)[offset:],  # type: ignore[arg-type]
                              *args, np.empty(0, dtype=np.int64), first_line)
            line_numbers = np.empty(0, dtype=np.int64)
        except ParameterError:
            data, line_numbers = _data_region(source, offset, first_line)
            if line_numbers.size == 0:
                raise
    else:
        data, line_numbers = _data_region(source, offset, first_line)
    if raw is None:
        raw = _bulk(data, *args, line_numbers, first_line)
    if line_numbers.size == 0 or line_numbers.size != _rows(raw):
        line_numbers = first_line + np.arange(_rows(raw), dtype=np.int64)
    notes: list[str] = []
    if source.encoding not in ("utf-8", "utf-8-sig"):
        notes.append(f"decoded as {source.encoding.upper()}")
    values: dict[str, FloatArray] = {}
    for col in read:
        key = names[col]
        column = raw[col]
        if kinds[col].startswith("datetime"):
            style = kinds[col].split(":", 1)[1]
            fast = _stamps.arrow_seconds(column, style)
            if fast is None:
                if hasattr(column, "to_numpy"):
                    column = column.to_numpy(zero_copy_only=False)
                fast = _stamps.to_seconds(column, style, key, line_numbers, name)
            values[key], start = fast
            units[col] = "s"
            notes.append(f"column {key!r}: {style} date-times as seconds from {start}")
        else:
            numbers = np.ascontiguousarray(column, dtype=np.float64)
            if units[col].lower() in _stamps.EXCEL_DAY_UNITS:
                numbers = _stamps.excel_days_to_seconds(numbers)
                notes.append(f"column {key!r}: Excel serial days as seconds from the first row")
                units[col] = "s"
            values[key] = numbers
    return Log(name, tuple(names), dict(zip(names, units, strict=True)), values, line_numbers,
               delimiter, decimal, text_columns, "text", tuple(notes))


def _rows(raw: dict[int, Any]) -> int:
    return len(next(iter(raw.values()))) if raw else 0


def _data_region(source: Source, offset: int, first_line: int
                 ) -> tuple[bytes | memoryview, NDArray[np.int64]]:
    """The data lines as one buffer, and each row's line number (empty: consecutive lines)."""
    view = memoryview(source.data)[offset:]  # type: ignore[arg-type]
    arr = np.frombuffer(view, dtype=np.uint8)
    newlines = np.flatnonzero(arr == 10)
    following = arr[newlines[newlines + 1 < arr.size] + 1]
    if not np.isin(following, _ODD_STARTS).any():
        return view, np.empty(0, dtype=np.int64)
    starts = np.r_[0, newlines + 1]
    starts = starts[starts < arr.size]
    ends = np.r_[starts[1:], arr.size]
    head = arr[starts]
    keep = ~((head == 10) | (head == 13) | (head == ord("#")))
    for i in np.flatnonzero(keep & ((head == 32) | (head == 9))):
        text = bytes(arr[starts[i]:ends[i]]).strip()
        keep[i] = bool(text) and not text.startswith(b"#")
    if keep.all():
        return view, np.empty(0, dtype=np.int64)
    index = np.flatnonzero(keep)
    edges = np.flatnonzero(np.diff(index) != 1)
    run_starts = np.r_[index[0], index[edges + 1]] if index.size else np.empty(0, np.int64)
    run_ends = np.r_[index[edges], index[-1]] if index.size else np.empty(0, np.int64)
    joined = b"".join(bytes(view[starts[a]:ends[b]]) + (b"" if bytes(view[ends[b] - 1:ends[b]])
                                                         == b"\n" else b"\n")
                      for a, b in zip(run_starts, run_ends, strict=True))
    return joined, (first_line + index).astype(np.int64)


def _bulk(data: bytes | memoryview, name: str, delimiter: str, decimal: str, names: list[str],
          read: list[int], kinds: list[str], line_numbers: NDArray[np.int64],
          first_line: int) -> dict[int, Any]:
    """Column index → float64 array (numbers) or object array (date-time strings)."""
    reader = _bulk_arrow if _have_pyarrow() else _bulk_pandas
    return reader(data, name, delimiter, decimal, names, read, kinds, line_numbers, first_line)


def _line(line_numbers: NDArray[np.int64], row: int, first_line: int) -> int:
    """Line number of 0-based data row ``row``."""
    if line_numbers.size:
        return int(line_numbers[min(row, line_numbers.size - 1)])
    return first_line + row


def _width_error(name: str, text: str, width: int, found: int, delimiter: str,
                 line: int) -> ParameterError:
    return ParameterError("line", printable(text.strip()), f"{width} fields separated by "
                          f"{delimiter!r}, found {found}", f"{name}:{line}")


def _bulk_arrow(data: bytes | memoryview, name: str, delimiter: str, decimal: str,
                names: list[str], read: list[int], kinds: list[str],
                line_numbers: NDArray[np.int64], first_line: int) -> dict[int, Any]:
    import pyarrow as pa
    import pyarrow.csv as pacsv

    width = len(names)
    buffer = pa.py_buffer(data)
    labels = [f"c{i}" for i in range(width)]

    def attempt(as_text: bool, handler: Any = None) -> Any:
        types = {labels[i]: pa.string() if as_text or not kinds[i] == "number" else pa.float64()
                 for i in read}
        return pacsv.read_csv(
            pa.BufferReader(buffer),
            # One thread: on 2 shared cores Arrow's threads measured slower, not faster.
            read_options=pacsv.ReadOptions(column_names=labels, use_threads=False,
                                           block_size=1 << 22),
            parse_options=pacsv.ParseOptions(delimiter=delimiter, ignore_empty_lines=False,
                                             invalid_row_handler=handler),
            convert_options=pacsv.ConvertOptions(
                include_columns=[labels[i] for i in read] or [labels[0]], column_types=types,
                null_values=_stamps.MISSING_SPELLINGS, strings_can_be_null=True,
                quoted_strings_can_be_null=True, decimal_point=decimal))

    try:
        table = attempt(False)
    except pa.ArrowInvalid as exc:
        message = str(exc)
        if "Expected" in message and "columns" in message:
            bad: list[Any] = []

            def handler(row: Any) -> str:
                bad.append(row)
                return "error"

            try:
                attempt(True, handler=handler)
            except pa.ArrowInvalid:
                pass
            if bad:
                row = bad[0]
                line = _line(line_numbers, int(row.number or 1) - 1, first_line)
                raise _width_error(name, row.text, width, row.actual_columns, delimiter,
                                   line) from None
            raise ParameterError("log", name, f"a {delimiter!r}-separated text log "
                                 f"({printable(message, 80)})") from None
        table = attempt(True)
        strings = {i: table.column(labels[i]).to_numpy(zero_copy_only=False) for i in read}
        rows = table.num_rows
        del table
        lines = line_numbers if line_numbers.size else first_line + np.arange(rows)
        return {i: (_numbers(s, decimal, names[i], lines, name) if kinds[i] == "number" else s)
                for i, s in strings.items()}
    if not read:
        return {0: np.empty(table.num_rows)}
    # Date-time columns stay Arrow arrays: _stamps parses them in Arrow when it can.
    return {i: _float64(table.column(labels[i])) if kinds[i] == "number" else
            table.column(labels[i]) for i in read}


def _float64(column: Any) -> FloatArray:
    """An Arrow float64 column as one NumPy array, nulls as NaN.

    Read from the Arrow buffers directly: ``to_numpy`` would import pandas (a second of start-up
    on a loaded machine) for nothing.
    """
    parts = []
    for chunk in column.chunks:
        validity, data = chunk.buffers()[:2]
        start, size = chunk.offset, len(chunk)
        values = np.frombuffer(data, dtype=np.float64)[start:start + size] if size else \
            np.empty(0)
        if chunk.null_count:
            bits = np.unpackbits(np.frombuffer(validity, dtype=np.uint8), bitorder="little")
            values = np.where(bits[start:start + size].astype(bool), values, np.nan)
        parts.append(values)
    return np.concatenate(parts) if len(parts) != 1 else parts[0].copy()


def _numbers(strings: Any, decimal: str, column: str, lines: NDArray[np.int64],
             name: str) -> FloatArray:
    """Strings → float64 with the reader's tolerance (spaces, quotes, gaps); else file:line."""
    import pandas as pd

    text = pd.Series(strings, dtype=object).str.strip().str.strip('"').str.strip()
    missing = (text.isna() | text.str.lower().isin(_stamps.MISSING)).to_numpy()
    if decimal == ",":
        point = np.flatnonzero(text.str.contains(".", regex=False, na=False).to_numpy())
        if point.size:  # "0.5" in a decimal-comma file: a thousands mark, or a mixed export
            i = int(point[0])
            raise ParameterError(column, printable(strings[i]), "a number with a decimal comma "
                                 "like the rest of the file (points and commas are mixed)",
                                 f"{name}:{lines[i]}")
        text = text.str.replace(",", ".", regex=False)
    values = pd.to_numeric(text.where(~missing), errors="coerce").to_numpy(dtype=np.float64,
                                                                           na_value=np.nan)
    bad = np.flatnonzero(np.isnan(values) & ~missing)
    if bad.size:
        i = int(bad[0])
        raise ParameterError(column, printable(strings[i]),
                             "a number (or empty/NaN for a gap)", f"{name}:{lines[i]}")
    return values


def _bulk_pandas(data: bytes | memoryview, name: str, delimiter: str, decimal: str,
                 names: list[str], read: list[int], kinds: list[str],
                 line_numbers: NDArray[np.int64], first_line: int) -> dict[int, Any]:
    import io

    import pandas as pd

    width = len(names)
    arr = np.frombuffer(data, dtype=np.uint8)
    ends = np.flatnonzero(arr == 10)
    if arr.size and arr[-1] != 10:
        ends = np.r_[ends, arr.size]
    starts = np.r_[0, ends[:-1] + 1]
    counts = np.add.reduceat((arr == ord(delimiter)).astype(np.int64), starts) \
        if starts.size else np.empty(0, np.int64)
    counts[starts >= ends] = 0
    wrong = np.flatnonzero(counts != width - 1)
    if wrong.size:
        i = int(wrong[0])
        text = bytes(arr[starts[i]:ends[i]]).decode("utf-8", "replace")
        raise _width_error(name, text, width, int(counts[i]) + 1, delimiter,
                           _line(line_numbers, i, first_line))
    labels = [f"c{i}" for i in range(width)]

    def attempt(as_text: bool) -> Any:
        return pd.read_csv(io.BytesIO(bytes(data)), sep=delimiter, header=None, names=labels,
                           usecols=[labels[i] for i in read] or [labels[0]],
                           dtype={labels[i]: str if as_text or kinds[i] != "number" else
                                  np.float64 for i in read},
                           na_values=_stamps.MISSING_SPELLINGS, keep_default_na=False,
                           decimal=decimal, skipinitialspace=True, skip_blank_lines=False,
                           engine="c")

    try:
        frame = attempt(False)
        return {i: frame[labels[i]].to_numpy() for i in read} if read else \
            {0: np.empty(len(frame))}
    except (ValueError, TypeError):
        frame = attempt(True)
        lines = line_numbers if line_numbers.size else first_line + np.arange(len(frame))
        return {i: (_numbers(frame[labels[i]].to_numpy(dtype=object), decimal, names[i], lines,
                             name)
                    if kinds[i] == "number" else frame[labels[i]].to_numpy(dtype=object))
                for i in read}
