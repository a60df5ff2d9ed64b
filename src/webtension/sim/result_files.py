"""Result files written at engine speed: Parquet or CSV, streamed chunk by chunk, atomically.

A :class:`ResultWriter` receives the records of a simulation in chunks (the engine hands it
each chunk as it is computed, see ``simulate(..., sink=...)``), so memory stays bounded for a
run of any length; the file appears under its name only when :meth:`ResultWriter.close`
succeeds (an interrupted run leaves nothing half-written).

Formats
-------
Parquet (``.parquet``, needs pyarrow)
    Every value exactly (float64), one row group per chunk, byte-stream-split encoding with
    snappy compression (about half the size of the CSV, written about ten times faster);
    ``time_s`` is the index ``pandas.read_parquet`` restores.
CSV (``.csv``)
    Header ``time_s,<column>,...``; values to 10 significant digits of each column's largest
    magnitude in the chunk (the resolution ``%.10g`` gave before, without writing digits below
    it), written by Arrow's CSV writer when pyarrow is installed, else by pandas. NaN is an
    empty field.

Examples
--------
>>> import tempfile, pathlib, numpy as np, pandas as pd
>>> folder = pathlib.Path(tempfile.mkdtemp())
>>> with ResultWriter(folder / "r.csv", ("a.tension_N",)) as w:
...     w.write(np.array([0.0, 0.001]), np.array([[66.7, 66.70000000004]]))
>>> pd.read_csv(folder / "r.csv", index_col="time_s")["a.tension_N"].tolist()
[66.7, 66.7]
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np

from webtension.errors import ParameterError
from webtension.io.atomic import atomic_path

__all__ = ["FORMATS", "ResultWriter", "default_format", "round_to_resolution"]

#: File formats by suffix.
FORMATS = ("parquet", "csv")
#: Significant digits of a column's largest magnitude kept in CSV files.
CSV_DIGITS = 10


def _pyarrow() -> Any:
    try:
        import pyarrow
    except ImportError:  # pragma: no cover - depends on the install
        return None
    return pyarrow


def default_format() -> str:
    """``"parquet"`` when pyarrow is installed, else ``"csv"``.

    Examples
    --------
    >>> default_format() in FORMATS
    True
    """
    from importlib.util import find_spec

    # find_spec, not an import: a run that writes no file should not pay for loading pyarrow
    return "parquet" if find_spec("pyarrow") is not None else "csv"


def round_to_resolution(values: np.ndarray, digits: int = CSV_DIGITS) -> np.ndarray:
    """``values`` rounded to ``digits`` significant digits of their largest magnitude.

    The result is the float nearest to a decimal with that many digits, so a shortest-repr
    writer prints no digit below the resolution.

    Parameters
    ----------
    values : ndarray
        One column of a chunk.
    digits : int
        Significant digits of ``max(|values|)`` to keep.

    Examples
    --------
    >>> round_to_resolution(np.array([66.70000000004, 0.123456789012])).tolist()
    [66.7, 0.12345679]
    """
    finite = values[np.isfinite(values)]
    peak = float(np.max(np.abs(finite))) if finite.size else 0.0
    if peak == 0.0:
        return values
    decimals = digits - 1 - math.floor(math.log10(peak))
    if decimals > 22:  # 10**decimals is no longer exact: leave the values as they are
        return values
    if decimals >= 0:
        scale = 10.0 ** decimals
        return np.round(values * scale) / scale
    scale = 10.0 ** -decimals
    return np.round(values / scale) * scale


def _csv_header(columns: Sequence[str]) -> str:
    def quote(name: str) -> str:
        if any(c in name for c in ',"\n\r'):
            return '"' + name.replace('"', '""') + '"'
        return name

    return ",".join(quote(c) for c in ("time_s", *columns)) + "\n"


class ResultWriter:
    """Write a simulation's records to ``path`` chunk by chunk; the suffix picks the format.

    Parameters
    ----------
    path : str or Path
        Target file, ``.parquet`` or ``.csv``.
    columns : sequence of str
        Column names, in the order of the rows of every chunk's ``data``.

    See Also
    --------
    webtension.sim.SimResult.save : writes a result held in memory through this class.

    Notes
    -----
    Use it as a context manager, or call :meth:`close` (commit) or :meth:`abort` (discard).
    """

    def __init__(self, path: str | Path, columns: Sequence[str]) -> None:
        target = Path(path)
        suffix = target.suffix.lower().lstrip(".")
        if suffix not in FORMATS:
            raise ParameterError("path", str(path), "a file name ending in .csv or .parquet")
        self.pa = _pyarrow()
        if suffix == "parquet" and self.pa is None:
            raise ParameterError("format", "parquet", "csv (Parquet needs pyarrow: "
                                 "pip install pyarrow)")
        self.path = target
        self.format = suffix
        self.columns = tuple(columns)
        self.rows = 0
        self._atomic = atomic_path(target)
        self._tmp: Path = self._atomic.__enter__()
        self._writer: Any = None
        self._file: Any = None
        if suffix == "csv":
            self._file = open(self._tmp, "wb")  # noqa: SIM115 - closed by close()/abort()
            self._file.write(_csv_header(self.columns).encode())
        else:
            import pyarrow.parquet

            self._writer = pyarrow.parquet.ParquetWriter(
                str(self._tmp), self._parquet_schema(), compression="snappy",
                use_dictionary=False, column_encoding="BYTE_STREAM_SPLIT")

    def _parquet_schema(self) -> Any:
        import json

        pa = self.pa
        names = [*self.columns, "time_s"]
        fields = [pa.field(n, pa.float64()) for n in names]
        # pandas metadata: read_parquet restores time_s as the index, as to_parquet wrote it
        meta = {"index_columns": ["time_s"], "column_indexes": [], "pandas_version": "2",
                "columns": [{"name": n, "field_name": n, "pandas_type": "float64",
                             "numpy_type": "float64", "metadata": None} for n in names],
                "creator": {"library": "webtension"}}
        return pa.schema(fields, metadata={b"pandas": json.dumps(meta).encode()})

    def write(self, time: np.ndarray, data: np.ndarray) -> None:
        """Append a chunk.

        Parameters
        ----------
        time : ndarray
            ``(n,)`` record times, s.
        data : ndarray
            ``(len(columns), n)`` values, one row per column (rows are contiguous in the
            engine's recording buffer).
        """
        n = int(time.shape[0])
        if data.shape != (len(self.columns), n):
            raise ParameterError("data", data.shape, f"shape ({len(self.columns)}, {n})")
        if n == 0:
            return
        self.rows += n
        if self.format == "parquet":
            pa = self.pa
            arrays = [pa.array(np.ascontiguousarray(row)) for row in data]
            arrays.append(pa.array(np.ascontiguousarray(time)))
            self._writer.write_table(pa.Table.from_arrays(arrays, schema=self._writer.schema))
        elif self.pa is not None:
            import pyarrow.csv as pcsv

            pa = self.pa
            arrays = [pa.array(round_to_resolution(np.asarray(time)), from_pandas=True)]
            arrays += [pa.array(round_to_resolution(row), from_pandas=True) for row in data]
            table = pa.Table.from_arrays(arrays, names=["time_s", *self.columns])
            pcsv.write_csv(table, self._file, pcsv.WriteOptions(include_header=False))
        else:  # pragma: no cover - without pyarrow
            import pandas as pd

            frame = pd.DataFrame(data.T, columns=list(self.columns),
                                 index=pd.Index(time, name="time_s"))
            self._file.write(frame.to_csv(header=False, float_format="%.10g").encode())

    def close(self) -> Path:
        """Finish the file and move it onto its name; returns the path."""
        if self._writer is not None:
            self._writer.close()
            self._writer = None
        if self._file is not None:
            self._file.close()
            self._file = None
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(self._tmp, 0o666 & ~umask)
        self._atomic.__exit__(None, None, None)
        return self.path

    def abort(self) -> None:
        """Discard what was written (the target is left as it was)."""
        for handle in (self._writer, self._file):
            if handle is not None:
                try:
                    handle.close()
                except Exception:  # noqa: BLE001, S110 - discarding anyway
                    pass
        self._writer = self._file = None
        try:
            self._atomic.__exit__(RuntimeError, RuntimeError("aborted"), None)
        except RuntimeError:
            pass

    def __enter__(self) -> ResultWriter:
        return self

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if kind is None:
            self.close()
        else:
            self.abort()
