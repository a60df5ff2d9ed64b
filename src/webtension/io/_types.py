"""The result types of :mod:`webtension.io.logs` (one module, shared by the format readers)."""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from webtension.core.types import FloatArray
from webtension.errors import ParameterError

__all__ = ["DATA_AGREEMENT", "LOOKAHEAD", "FloatArray", "Log", "UniformSignal", "is_units_row",
           "match_column", "printable", "split_unit"]

#: Content lines after a candidate first data line that must agree with it (field count and
#: which fields are numbers): a few ``key;value`` metadata lines are not mistaken for data.
#: Shared by the text and the spreadsheet readers.
LOOKAHEAD = 8
#: Fraction of those lines that must agree for the candidate to be data (a status column or a
#: gap may make a line or two differ).
DATA_AGREEMENT = 0.75

_UNIT_ONLY = re.compile(r"^[\[(]?\s*[A-Za-z°%µ][A-Za-z0-9°%µ/*^.·\- ]*\s*[\])]?$")
_UNIT_PATTERNS = (
    re.compile(r"^(?P<name>.*?)\s*\[(?P<unit>[^\]]*)\]$"),
    re.compile(r"^(?P<name>.*?)\s*\((?P<unit>[^)]*)\)$"),
    re.compile(r"^(?P<name>[^/]*?)\s*/\s*(?P<unit>[^/\s]+)$"),
    re.compile(r"^(?P<name>.*?)\s+in\s+(?P<unit>\S+)$"),
)


def split_unit(header: str) -> tuple[str, str]:
    """``"tension [N]"`` → ``("tension", "N")``; a header without a unit → ``(header, "")``."""
    text = header.strip().strip("\ufeff").strip().strip('"').strip()
    for pattern in _UNIT_PATTERNS:
        match = pattern.match(text)
        if match and match.group("name").strip():
            return match.group("name").strip(), match.group("unit").strip()
    return text, ""


def is_units_row(fields: list[str]) -> bool:
    """Whether a header row holds only units (``s;N``, ``[s];[N]``, empty cells allowed)."""
    tokens = [f.strip().strip('"').strip() for f in fields]
    return any(tokens) and all(not t or _UNIT_ONLY.match(t) for t in tokens) and all(
        len(t) <= 12 for t in tokens)


def printable(value: object, limit: int = 60) -> str:
    """``value`` as text safe for a terminal: non-printable characters escaped, cut at ``limit``."""
    text = value.decode("latin-1") if isinstance(value, bytes | bytearray) else str(value)
    if len(text) > limit:
        text = text[:limit] + "..."
    if text.isprintable():
        return text
    return text.encode("unicode_escape").decode("ascii")


@dataclass(frozen=True)
class Log:
    """A log read by :func:`~webtension.io.logs.read_log`.

    Attributes
    ----------
    path : str
        The file read.
    names : tuple of str
        All column names in file order, without their units (text columns included).
    units : dict
        Unit of each column (``""`` when the file gives none).
    columns : dict
        Values of each numeric column read (float64; NaN where missing; date-times and Excel
        serial days as seconds from the first row).
    line_numbers : ndarray
        1-based line number in the file of each data row (the row number for binary formats).
    delimiter, decimal : str
        What was detected (``""`` for binary formats).
    text_columns : dict
        Columns holding text (status, channel names), not read as numbers: name → where the first
        text value was found (``"'OK' at log.csv:5"``).
    format : str
        ``"text"``, ``"tdms"``, ``"mat"``, ``"parquet"`` or ``"xlsx"``.
    notes : tuple of str
        What the reader did (encoding, date-time conversion), in words.
    """

    path: str
    names: tuple[str, ...]
    units: dict[str, str]
    columns: dict[str, FloatArray]
    line_numbers: NDArray[np.int64]
    delimiter: str
    decimal: str
    text_columns: dict[str, str] = field(default_factory=dict)
    format: str = "text"
    notes: tuple[str, ...] = ()

    def column(self, name: str) -> FloatArray:
        """The values of column ``name`` (see :meth:`resolve` for the names accepted)."""
        return self.columns[self.resolve(name)]

    def resolve(self, name: str) -> str:
        """The numeric column matching ``name``.

        Accepted: the exact name, the name case-insensitively, the name with its unit
        (``"Tension [N]"``), or the 1-based column number (``"3"``). A text column or an unknown
        name is a :class:`~webtension.errors.ParameterError` listing the columns.
        """
        found = self._find(str(name))
        if found is None:
            raise ParameterError("--column", name, f"one of the columns {list(self.names)} "
                                 f"or a column number 1..{len(self.names)}", self.path)
        if found in self.text_columns:
            raise ParameterError("--column", name, f"a numeric column (column {found!r} holds "
                                 f"text: {self.text_columns[found]})", self.path)
        if found not in self.columns:
            raise ParameterError("--column", name, f"one of the columns read "
                                 f"{list(self.columns)}", self.path)
        return found

    def _find(self, name: str) -> str | None:
        if name in self.columns:
            return name
        return match_column(self.names, name)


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


def match_column(names: Sequence[str], name: str) -> str | None:
    """The column of ``names`` that ``name`` asks for, or None.

    ``name`` is a column's name as written, the name in any case with or without a unit
    suffix (``"tension [N]"`` for the column ``"Tension"``), or its number counted from 1.

    Parameters
    ----------
    names : sequence of str
        The columns, in the file's order.
    name : str
        What the user asked for (``--column``).

    Returns
    -------
    str or None
        The matching entry of ``names``; None when nothing matches.

    Examples
    --------
    >>> match_column(["time", "Tension"], "tension [N]")
    'Tension'
    >>> match_column(["time", "Tension"], "2")
    'Tension'
    """
    if name in names:
        return name
    wanted = split_unit(name)[0].strip().lower()
    for candidate in names:
        if candidate.lower() == wanted:
            return candidate
    text = name.strip()
    if text.isdigit() and 1 <= int(text) <= len(names):
        return names[int(text) - 1]
    return None
