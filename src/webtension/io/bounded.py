"""Reading a small input file a user names (line, sweep spec, spectrum): bounded, then parsed.

Every such file is checked before a parser sees it: a regular file (``/dev/zero``,
``/dev/urandom``, a FIFO or a directory never end or never start, and are refused from
``stat`` alone), at most :data:`MAX_INPUT_BYTES` by its size (a 2 GB sparse file is refused
without reading a byte) and by what is read (a file growing meanwhile), text (no NUL byte),
UTF-8 or UTF-16 with its byte-order mark, and, for TOML and JSON, nested at most
:data:`MAX_NESTING` levels (``tomllib`` and ``json`` recurse: 20 000 ``[`` ended in a
``RecursionError``). Logs, which may be gigabytes of columns, have their own reader
(:mod:`webtension.io.logs`: memory-mapped, the same refusal of special files).
"""

from __future__ import annotations

import json
import os
import stat
import tomllib
from pathlib import Path
from typing import Any

from webtension.errors import ParameterError

__all__ = ["MAX_INPUT_BYTES", "MAX_NESTING", "load_json", "load_toml", "nesting_depth",
           "read_input_text"]

#: Largest line file, sweep spec or spectrum read, bytes (the built-in lines are ~10 kB; a
#: line of hundreds of rollers stays far below).
MAX_INPUT_BYTES = 4 * 1024 * 1024
#: Deepest nesting of arrays and tables (inline or ``[[a.b.c]]`` headers are not nesting).
MAX_NESTING = 32

_KINDS = ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a FIFO (named pipe)"),
          (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
          (stat.S_ISSOCK, "a socket"))


def read_input_text(path: str | Path, field: str, *,
                    max_bytes: int = MAX_INPUT_BYTES) -> str:
    """The text of the input file ``path``, after the checks of this module.

    Parameters
    ----------
    path : str or Path
        The file.
    field : str
        The option or key that named it (``"--spectrum"``, ``"line"``), for errors.
    max_bytes : int
        Largest size accepted.

    Returns
    -------
    str
        The decoded text.

    Raises
    ------
    ParameterError
        Not a readable regular file, too large, binary, or not UTF-8/UTF-16 text.

    Examples
    --------
    >>> try:
    ...     read_input_text("/dev/zero", "line")
    ... except ParameterError as exc:
    ...     print(exc.allowed)
    a regular file, not a character device
    """
    name = os.fspath(path)
    try:
        info = os.stat(name)
    except OSError as exc:
        raise ParameterError(field, name, f"a readable file ({exc.strerror})") from None
    for test, what in _KINDS:
        if test(info.st_mode):
            raise ParameterError(field, name, f"a regular file, not {what}")
    if not stat.S_ISREG(info.st_mode):
        raise ParameterError(field, name, "a regular file")
    too_big = f"a file of at most {max_bytes // 1024} kB"
    if info.st_size > max_bytes:
        raise ParameterError(field, name, f"{too_big} (it has {info.st_size} bytes)")
    try:
        # O_NONBLOCK: if the path was swapped for a FIFO after the stat, open does not wait.
        fd = os.open(name, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
        with os.fdopen(fd, "rb") as handle:
            if not stat.S_ISREG(os.fstat(handle.fileno()).st_mode):
                raise ParameterError(field, name, "a regular file")
            data = handle.read(max_bytes + 1)
    except OSError as exc:
        raise ParameterError(field, name, f"a readable file ({exc.strerror})") from None
    if len(data) > max_bytes:
        raise ParameterError(field, name, f"{too_big} (it grew while read)")
    return _decode(data, field, name)


def _decode(data: bytes, field: str, name: str) -> str:
    if data.startswith((b"\xff\xfe", b"\xfe\xff")):
        try:
            return data.decode("utf-16").lstrip("\ufeff")
        except UnicodeDecodeError as exc:
            raise ParameterError(field, name, f"valid UTF-16 text (undecodable bytes at offset "
                                 f"{exc.start})") from None
    nul = data.find(b"\x00")
    if nul >= 0:
        raise ParameterError(field, name, f"a text file; found binary data (a NUL byte at "
                             f"offset {nul})")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ParameterError(field, name, f"UTF-8 text (an undecodable byte at offset "
                             f"{exc.start}; save the file as UTF-8)") from None


def nesting_depth(text: str) -> int:
    """Deepest nesting of ``[``/``{`` in a TOML or JSON text, outside strings and comments.

    Parameters
    ----------
    text : str
        The document.

    Returns
    -------
    int
        0 for no brackets. A TOML table header ``[a]`` or ``[[a]]`` counts 1 or 2 (it closes
        at once), so an ordinary file stays at 2 or 3.

    Examples
    --------
    >>> nesting_depth('a = [1, {b = "[[["}]  # [[[[')
    2
    """
    depth = deepest = 0
    quote = ""
    escaped = comment = False
    for char in text:
        if comment:
            comment = char != "\n"
        elif quote:
            if escaped:
                escaped = False
            elif char == "\\" and quote == '"':
                escaped = True
            elif char == quote:
                quote = ""
        elif char in "\"'":
            quote = char
        elif char == "#":
            comment = True
        elif char in "[{":
            depth += 1
            deepest = max(deepest, depth)
        elif char in "]}":
            depth -= 1
    return deepest


def _check_depth(text: str, field: str, source: str | None) -> None:
    depth = nesting_depth(text)
    if depth > MAX_NESTING:
        raise ParameterError(field, f"nested {depth} levels deep",
                             f"at most {MAX_NESTING} levels of arrays and tables", source)


def load_toml(text: str, field: str, source: str | None = None) -> dict[str, Any]:
    """``tomllib.loads(text)`` after the size and depth checks; errors as ParameterError.

    Parameters
    ----------
    text : str
        The TOML document.
    field : str
        What it is (``"toml"``, ``"spec"``), for errors.
    source : str, optional
        The file name, for errors.

    Returns
    -------
    dict
        The parsed document.

    Raises
    ------
    ParameterError
        Too long, too deep, or not TOML (the message keeps tomllib's line and column).

    Examples
    --------
    >>> load_toml("a = 1", "toml")
    {'a': 1}
    """
    if len(text) > MAX_INPUT_BYTES:
        raise ParameterError(field, f"{len(text)} characters",
                             f"at most {MAX_INPUT_BYTES // 1024} k characters", source)
    _check_depth(text, field, source)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(field, source, f"valid TOML ({exc})", source) from None
    except RecursionError:  # pragma: no cover - the depth check comes first
        raise ParameterError(field, source, f"at most {MAX_NESTING} levels", source) from None


def load_json(text: str, field: str, source: str | None = None) -> Any:
    """``json.loads(text)`` after the size and depth checks, ``NaN``/``Infinity`` refused.

    Parameters
    ----------
    text : str
        The JSON document.
    field : str
        The option that named it, for errors.
    source : str, optional
        The file name, for errors.

    Returns
    -------
    object
        The parsed document.

    Raises
    ------
    ParameterError
        Too long, too deep, or not JSON.

    Examples
    --------
    >>> load_json('{"a": [1, 2]}', "--spectrum")
    {'a': [1, 2]}
    """
    if len(text) > MAX_INPUT_BYTES:
        raise ParameterError(field, f"{len(text)} characters",
                             f"at most {MAX_INPUT_BYTES // 1024} k characters", source)
    _check_depth(text, field, source)

    def refuse(name: str) -> Any:
        raise ValueError(f"{name} is not a JSON number")

    try:
        return json.loads(text, parse_constant=refuse)
    except (ValueError, RecursionError) as exc:
        raise ParameterError(field, source, f"valid JSON ({exc})", source) from None
