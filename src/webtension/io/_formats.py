"""The table of log formats: what drives detection, dispatch and the error messages.

Each binary format is one :class:`LogFormat` row: the first bytes that identify it, the file
extensions that identify it when it has no signature (MATLAB v4), the optional package its
reader needs, and the reader. :func:`webtension.io.read_log` asks :func:`detect` which row a
file is, :func:`read_registered` checks the dependency and calls the reader, and every message
that lists the formats read is :func:`formats_sentence`. A text log (CSV/TSV) is what a file
matching no row is.

The built-in rows are registered by :mod:`webtension.io._binary`, next to their readers;
:func:`register_log_format` adds one (a plug-in, a test's toy format) to every command that
reads logs.
"""

from __future__ import annotations

import importlib.util
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from webtension.errors import ParameterError

from ._types import Log

__all__ = ["LogFormat", "detect", "format_labels", "formats_sentence", "log_formats",
           "read_registered", "register_log_format", "unregister_log_format"]

#: A reader: ``read(path, columns)`` -> :class:`Log` (``columns`` None: every column).
Reader = Callable[[str, Sequence[str | int] | None], Log]


@dataclass(frozen=True)
class LogFormat:
    """One log format: how it is recognised, what it needs, what reads it.

    Parameters
    ----------
    name : str
        The format's name (``Log.kind``).
    label : str
        How the messages name it (``".tdms"``); ``""`` keeps it out of the list of formats
        read (a format that is recognised only to be refused with advice, as MATLAB v7.3).
    read : callable
        ``read(path, columns)`` -> :class:`Log`.
    signatures : tuple of bytes
        First bytes of the file (at most 32 are examined).
    extensions : tuple of str
        Lower-case suffixes (``".mat"``) that identify it when no signature matches: only for
        a format whose files may have none (MATLAB v4); a file with a signature's extension
        but not its first bytes is read as text, and refused as such.
    requires : str, optional
        Import name of the optional package the reader needs (``"nptdms"``).
    package : str
        That package's name in the message when it is missing (``"npTDMS"``).
    what : str
        The message's subject: ``"<what> read with <package>, which is not installed (pip
        install <install>)"``.
    install : str
        What to install for it.
    """

    name: str
    label: str
    read: Reader
    signatures: tuple[bytes, ...] = ()
    extensions: tuple[str, ...] = ()
    requires: str | None = None
    package: str = ""
    what: str = ""
    install: str = "webtension[logs]"

    def missing(self, path: str) -> ParameterError:
        """The error for a file of this format when its optional package is not installed.

        Parameters
        ----------
        path : str
            The file.

        Returns
        -------
        ParameterError
            ``"<what> read with <package>, which is not installed (pip install <install>)"``.
        """
        return ParameterError("log", path, f"{self.what or self.name + ' files'} read with "
                              f"{self.package or self.requires}, which is not installed "
                              f"(pip install {self.install})")


#: Bytes :func:`detect` receives from the start of a file.
SIGNATURE_BYTES = 32

_FORMATS: dict[str, LogFormat] = {}


def register_log_format(fmt: LogFormat) -> None:
    """Add a format to detection, dispatch and the error messages of every log reader.

    Parameters
    ----------
    fmt : LogFormat
        The new row (a name not yet registered).

    Raises
    ------
    ParameterError
        When the name is taken or a signature is longer than :data:`SIGNATURE_BYTES`.
    """
    if fmt.name in _FORMATS or fmt.name == "text":
        raise ParameterError("format", fmt.name, "a name not yet registered (taken: text, "
                             + ", ".join(_FORMATS) + ")")
    for signature in fmt.signatures:
        if not 0 < len(signature) <= SIGNATURE_BYTES:
            raise ParameterError("signature", signature, f"1..{SIGNATURE_BYTES} bytes")
    _FORMATS[fmt.name] = fmt


def unregister_log_format(name: str) -> None:
    """Remove a format added by :func:`register_log_format`.

    Parameters
    ----------
    name : str
        The format's name.

    Raises
    ------
    ParameterError
        When no such format is registered.
    """
    if name not in _FORMATS:
        raise ParameterError("format", name, "one of " + ", ".join(_FORMATS))
    del _FORMATS[name]


def log_formats() -> tuple[LogFormat, ...]:
    """The registered formats, in registration order.

    Returns
    -------
    tuple of LogFormat
        The rows of the table.
    """
    return tuple(_FORMATS.values())


def detect(head: bytes, suffix: str) -> str:
    """The format of a file from its first bytes, else its extension, else ``"text"``.

    Parameters
    ----------
    head : bytes
        The file's first bytes (:data:`SIGNATURE_BYTES` of them, or fewer).
    suffix : str
        Its extension (``Path.suffix``), compared in lower case.

    Returns
    -------
    str
        A registered format's name, or ``"text"``.
    """
    for fmt in _FORMATS.values():
        if any(head.startswith(s) for s in fmt.signatures):
            return fmt.name
    low = suffix.lower()
    for fmt in _FORMATS.values():
        if low in fmt.extensions:
            return fmt.name
    return "text"


def format_labels() -> str:
    """``".tdms, .mat, .parquet or .xlsx"``: the labels of the binary formats read.

    Returns
    -------
    str
        The registered formats' labels, the last after ``"or"``.
    """
    labels = [f.label for f in _FORMATS.values() if f.label]
    return ", ".join(labels[:-1]) + " or " + labels[-1] if len(labels) > 1 else "".join(labels)


def formats_sentence() -> str:
    """``"a text log, .tdms, .mat, .parquet or .xlsx file"``: every format read, for messages.

    Returns
    -------
    str
        ``"a text log, "``, :func:`format_labels`, ``" file"``.
    """
    return f"a text log, {format_labels()} file"


def read_registered(path: str, kind: str, columns: Sequence[str | int] | None) -> Log:
    """Read ``path`` with the reader of format ``kind`` (its optional package checked first).

    Parameters
    ----------
    path : str
        The file.
    kind : str
        A registered format's name (:func:`detect`).
    columns : sequence of str or int, optional
        Only these columns are converted.

    Returns
    -------
    Log
        What the format's reader returns.

    Raises
    ------
    ParameterError
        An unknown format, or a missing optional package (naming what to install).
    """
    fmt = _FORMATS.get(kind)
    if fmt is None:
        raise ParameterError("log", path, formats_sentence())
    if fmt.requires is not None and importlib.util.find_spec(fmt.requires) is None:
        raise fmt.missing(path)
    return fmt.read(path, columns)
