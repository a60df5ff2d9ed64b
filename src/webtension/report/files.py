"""Atomic, deterministic file output for reports.

A report directory is read by people and by external checks while it is being rewritten, so
every file is written to a temporary file in the same directory and moved into place with
:func:`os.replace` (atomic on POSIX and Windows): a reader sees the old file or the new one,
never half of one. CSV output is deterministic: fixed float format, ``\\n`` line endings.

Examples
--------
>>> import tempfile, pathlib, pandas as pd
>>> with tempfile.TemporaryDirectory() as tmp:
...     path = write_csv(pathlib.Path(tmp) / "a.csv", pd.DataFrame({"t_s": [0.0, 0.5]}))
...     path.read_text()
't_s\\n0\\n0.5\\n'
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import pandas as pd

from webtension.io.atomic import write_bytes_atomic

__all__ = ["atomic_write_bytes", "atomic_write_text", "write_csv", "write_json"]

#: Float format of every CSV the report writes (round-trips float64 to 12 significant digits).
CSV_FLOAT_FORMAT = "%.12g"


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (temporary file + :func:`os.replace`).

    Parameters
    ----------
    path : path-like
        Destination; its directory is created when missing.
    data : bytes
        Content.

    Returns
    -------
    pathlib.Path
        The destination.

    See Also
    --------
    webtension.io.atomic.write_bytes_atomic : the one atomic writer this delegates to.
    """
    return write_bytes_atomic(path, data)


def atomic_write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Write UTF-8 ``text`` to ``path`` atomically.

    Parameters
    ----------
    path : path-like
        Destination.
    text : str
        Content.

    Returns
    -------
    pathlib.Path
        The destination.
    """
    return atomic_write_bytes(path, text.encode("utf-8"))


def write_csv(path: str | os.PathLike[str], frame: pd.DataFrame, *, index: bool = False) -> Path:
    """Write a DataFrame as CSV, deterministically and atomically.

    Parameters
    ----------
    path : path-like
        Destination.
    frame : pandas.DataFrame
        Data; column names should carry their unit (``tension_N``).
    index : bool
        Whether to write the index too.

    Returns
    -------
    pathlib.Path
        The destination.
    """
    text = frame.to_csv(index=index, float_format=CSV_FLOAT_FORMAT, lineterminator="\n")
    return atomic_write_text(path, text)


def write_json(path: str | os.PathLike[str], obj: Any) -> Path:
    """Write ``obj`` as indented JSON (NaN and infinity are refused), atomically.

    Parameters
    ----------
    path : path-like
        Destination.
    obj : object
        A JSON-serialisable object.

    Returns
    -------
    pathlib.Path
        The destination.
    """
    return atomic_write_text(path, json.dumps(obj, indent=2, allow_nan=False) + "\n")
