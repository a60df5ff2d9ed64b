"""Binary log formats (TDMS, MATLAB .mat, Parquet, Excel .xlsx) — filled in below."""

from __future__ import annotations

from collections.abc import Sequence

from webtension.errors import ParameterError

from ._types import Log


def read_binary(path: str, kind: str, columns: Sequence[str | int] | None = None) -> Log:
    """Read a binary log of format ``kind`` (see :data:`webtension.io._source.MAGIC`)."""
    raise ParameterError("log", path, f"a supported format (not {kind})")
