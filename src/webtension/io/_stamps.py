"""What a field holds (number, gap, date-time, text) and date-times converted to seconds.

Date-times are parsed column-wise by pandas (vectorized, nanosecond integers) and returned as
float seconds from the first stamp of the column, so a 1 kHz log keeps its 1 ms steps exactly
(a float of seconds since 1970 would keep only ~0.2 µs).
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from webtension.errors import ParameterError

from ._types import FloatArray, printable

#: Tokens read as a gap (NaN), compared case-insensitively after stripping spaces and quotes.
MISSING = frozenset({"", "nan", "na", "n/a", "null", "none", "-", "--", "#n/a", "nan(ind)",
                     "-nan(ind)", "-nan", "#nv", "#value!", "#div/0!"})
#: The same tokens in the spellings the vectorized readers match exactly.
MISSING_SPELLINGS = sorted({v for m in MISSING for v in (m, m.upper(), m.title())} - {"-Nan"})

_NUMBER = re.compile(r"^[+-]?(\d+([.]\d*)?|[.]\d+)([eE][+-]?\d+)?$")
_NUMBER_COMMA = re.compile(r"^[+-]?(\d+(,\d*)?|,\d+)([eE][+-]?\d+)?$")
_INF = frozenset({"inf", "-inf", "+inf", "infinity", "-infinity", "+infinity"})
_TIME = r"\d{1,2}:\d{2}(:\d{2}([.,]\d+)?)?"
_ZONE = r"(Z|[+-]\d{2}(:?\d{2})?)?"
#: Date-time styles: ISO 8601 (also with ``/``), German/European locale, time of day only.
DATETIME_STYLES = (
    ("ISO 8601", re.compile(rf"^\d{{4}}[-/]\d{{2}}[-/]\d{{2}}([T ]{_TIME})?{_ZONE}$")),
    ("locale (day.month.year)", re.compile(rf"^\d{{2}}\.\d{{2}}\.\d{{4}}[T ]{_TIME}$")),
    ("time of day", re.compile(rf"^{_TIME}$")),
)
#: Units that mark a numeric column as Excel serial days (days since 1899-12-30).
EXCEL_DAY_UNITS = frozenset({"d", "day", "days", "excel", "excel days", "serial days", "oadate"})


def clean(token: str) -> str:
    """A field without surrounding spaces and double quotes."""
    return token.strip().strip('"').strip()


def kind(token: str, decimal: str) -> str:
    """``"missing"``, ``"number"``, ``"datetime:<style>"`` or ``"text"``."""
    text = clean(token)
    low = text.lower()
    if low in MISSING:
        return "missing"
    pattern = _NUMBER_COMMA if decimal == "," else _NUMBER
    if pattern.match(text) or low in _INF or (decimal == "," and _NUMBER.match(text)):
        return "number"
    for style, regex in DATETIME_STYLES:
        if regex.match(text):
            return f"datetime:{style}"
    return "text"


def has_decimal_comma(token: str) -> bool:
    """Whether ``token`` is a number written with a decimal comma (``36,5``)."""
    text = clean(token)
    return "," in text and bool(_NUMBER_COMMA.match(text))


def to_seconds(values: Sequence[str] | NDArray[np.object_], style: str, column: str,
               lines: NDArray[np.int64], source: str) -> tuple[FloatArray, str]:
    """Date-time strings → float seconds from the first stamp, and the first stamp as text.

    A stamp that does not parse in the column's style is a ParameterError naming its line.
    """
    import pandas as pd

    series = pd.Series(np.asarray(values, dtype=object), dtype=object)
    text = series.str.strip().str.strip('"').str.strip()
    missing = text.isna() | text.str.lower().isin(MISSING)
    text = text.where(~missing)
    if style.startswith("locale"):
        text = text.str.replace(r"^(\d{2})\.(\d{2})\.(\d{4})[T ]", r"\3-\2-\1 ", regex=True)
    elif style == "time of day":
        text = "1970-01-01 " + text
    else:
        text = text.str.replace("/", "-", regex=False)
    text = text.str.replace(",", ".", regex=False)
    stamps = pd.to_datetime(text, format="ISO8601", errors="coerce", utc=True)
    bad = np.flatnonzero(stamps.isna().to_numpy() & ~missing.to_numpy())
    if bad.size:
        i = int(bad[0])
        raise ParameterError(column, printable(values[i]), f"a {style} date-time like the "
                             "column's first stamp", f"{source}:{lines[i]}")
    ns = stamps.to_numpy(dtype="datetime64[ns]").view(np.int64)
    ok = np.flatnonzero(~missing.to_numpy())
    if ok.size == 0:
        return np.full(len(series), np.nan), ""
    first = ns[ok[0]]
    seconds = (ns - first).astype(np.float64) * 1e-9
    seconds[missing.to_numpy()] = np.nan
    return seconds, str(stamps.iloc[int(ok[0])])


def arrow_seconds(column: Any, style: str) -> tuple[FloatArray, str] | None:
    """Like :func:`to_seconds` on an Arrow string column, parsed in Arrow (C++); ``None`` when
    Arrow refuses a value (then :func:`to_seconds` finds and reports it) or is not at hand."""
    try:
        import pyarrow as pa
        import pyarrow.compute as pc
    except ImportError:
        return None
    if not isinstance(column, pa.ChunkedArray | pa.Array):
        return None
    def normalised() -> Any:
        text = pc.utf8_trim_whitespace(column)
        if style.startswith("locale"):
            text = pc.replace_substring_regex(
                text, pattern=r"^(\d{2})\.(\d{2})\.(\d{4})[T ]", replacement=r"\3-\2-\1 ")
        elif style == "time of day":
            text = pc.binary_join_element_wise("1970-01-01 ", text, "")
        else:
            text = pc.replace_substring(text, pattern="/", replacement="-")
        return pc.replace_substring(text, pattern=",", replacement=".")

    stamps = None
    # Plain ISO 8601 casts as it is; only other spellings pay for the string rewriting.
    for text in ([column] if style == "ISO 8601" else []) + [None]:
        source = normalised() if text is None else text
        for kind in (pa.timestamp("ns"), pa.timestamp("ns", tz="UTC")):
            try:
                stamps = source.cast(kind)
                break
            except (pa.ArrowInvalid, pa.ArrowNotImplementedError):
                continue
        if stamps is not None:
            break
    if stamps is None:
        return None
    as_int = stamps.cast(pa.int64())
    valid = _valid(as_int)
    ns = _int64(as_int)  # null slots hold anything: masked below (fill_null imports pandas)
    ok = np.flatnonzero(valid)
    if ok.size == 0:
        return np.full(ns.size, np.nan), ""
    first = ns[ok[0]]
    seconds = (ns - first).astype(np.float64) * 1e-9
    seconds[~valid] = np.nan
    return seconds, str(np.datetime64(int(first), "ns"))


def _valid(column: Any) -> NDArray[np.bool_]:
    """The validity (not null) of an Arrow column as NumPy booleans, from its bitmaps."""
    chunks = column.chunks if hasattr(column, "chunks") else [column]
    parts = []
    for c in chunks:
        if c.null_count == 0:
            parts.append(np.ones(len(c), dtype=bool))
        else:
            bits = np.unpackbits(np.frombuffer(c.buffers()[0], dtype=np.uint8), bitorder="little")
            parts.append(bits[c.offset:c.offset + len(c)].astype(bool))
    return np.concatenate(parts) if parts else np.empty(0, dtype=bool)


def _int64(column: Any) -> NDArray[np.int64]:
    """An Arrow int64 column as NumPy from its buffers (no pandas import); nulls undefined."""
    chunks = column.chunks if hasattr(column, "chunks") else [column]
    parts = [np.frombuffer(c.buffers()[1], dtype=np.int64)[c.offset:c.offset + len(c)]
             for c in chunks if len(c)]
    return np.concatenate(parts) if parts else np.empty(0, dtype=np.int64)


def excel_days_to_seconds(days: FloatArray) -> FloatArray:
    """Excel serial days → seconds from the first finite day."""
    finite = np.flatnonzero(np.isfinite(days))
    if finite.size == 0:
        return days.copy()
    return (days - days[finite[0]]) * 86400.0
