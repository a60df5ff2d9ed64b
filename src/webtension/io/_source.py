"""Opening a log file: regular files only, the format from its first bytes, text decoded to UTF-8.

Special files are refused before anything is read (``/dev/zero`` or a FIFO would never end), a
regular file is memory-mapped (the bulk reader parses it in place, so memory stays proportional
to the columns read, not to the file), and UTF-16 (with or without its byte-order mark) is
transcoded to UTF-8 because the vectorized CSV readers read UTF-8.
"""

from __future__ import annotations

import mmap
import os
import stat
from dataclasses import dataclass
from pathlib import Path

from webtension.errors import ParameterError

#: Bytes examined to tell text from binary and to find the header.
HEAD_BYTES = 1 << 18
_KINDS = ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a FIFO (named pipe)"),
          (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
          (stat.S_ISSOCK, "a socket"))


@dataclass
class Source:
    """An opened text log: ``data[start:]`` is UTF-8 (or a legacy 8-bit code page)."""

    name: str
    data: bytes | mmap.mmap
    start: int
    encoding: str
    _map: mmap.mmap | None = None

    def close(self) -> None:
        """Release the memory map (views still held elsewhere keep it open until collected)."""
        if self._map is not None:
            try:
                self._map.close()
            except BufferError:  # an exported view is still alive; the collector closes it
                pass
            self._map = None


def regular_file(path: str | Path) -> int:
    """Size of ``path`` in bytes; anything but a readable regular file is a ParameterError."""
    name = str(path)
    try:
        info = os.stat(path)
    except OSError as exc:
        raise ParameterError("log", name, f"a readable file ({exc.strerror})") from None
    for test, what in _KINDS:
        if test(info.st_mode):
            raise ParameterError("log", name, f"a regular file, not {what}")
    if not stat.S_ISREG(info.st_mode):
        raise ParameterError("log", name, "a regular file")
    return int(info.st_size)


def sniff(path: str | Path) -> str:
    """``"text"`` or the format of the file's first bytes, else of its extension (the format
    table, :mod:`webtension.io._formats`)."""
    from . import _binary  # noqa: F401 - registers the built-in rows of the format table
    from ._formats import SIGNATURE_BYTES, detect

    regular_file(path)
    try:
        with open(path, "rb") as handle:
            head = handle.read(SIGNATURE_BYTES)
    except OSError as exc:
        raise ParameterError("log", str(path), f"a readable file ({exc.strerror})") from None
    return detect(head, Path(path).suffix)


def open_text(path: str | Path) -> Source:
    """Open a text log; UTF-16 transcoded, binary content and undecodable text refused."""
    name = str(path)
    size = regular_file(path)
    if size == 0:
        return Source(name, b"", 0, "utf-8")
    try:
        with open(path, "rb") as handle:
            mapped = mmap.mmap(handle.fileno(), 0, access=mmap.ACCESS_READ)
    except (OSError, ValueError) as exc:
        raise ParameterError("log", name, f"a readable file ({exc})") from None
    head = mapped[:HEAD_BYTES]
    utf16 = _utf16(head)
    if utf16:
        raw = mapped[:]
        mapped.close()
        try:
            text = raw.decode(utf16)
        except UnicodeDecodeError as exc:
            raise ParameterError("log", name, f"valid {utf16.upper()} text (undecodable bytes at "
                                 f"offset {exc.start})") from None
        return Source(name, text.lstrip("\ufeff").encode("utf-8"), 0, utf16)
    start = 3 if head.startswith(b"\xef\xbb\xbf") else 0
    nul = head.find(b"\x00")
    if nul >= 0:
        mapped.close()
        from ._formats import format_labels

        raise ParameterError("log", name, f"a text log (CSV/TSV) or a {format_labels()} file; "
                             f"found binary data (a NUL byte at offset {nul})")
    encoding = "utf-8-sig" if start else "utf-8"
    try:
        head[start:].decode("utf-8")
    except UnicodeDecodeError as exc:
        if exc.start < len(head) - 4:  # not just a character cut by the end of the head
            encoding = "cp1252"
    return Source(name, mapped, start, encoding, mapped)


def _utf16(head: bytes) -> str:
    if head.startswith(b"\xff\xfe"):
        return "utf-16"
    if head.startswith(b"\xfe\xff"):
        return "utf-16"
    sample = head[:4096]
    if len(sample) >= 4:
        even, odd = sample[0::2], sample[1::2]
        if odd.count(0) > 0.4 * len(odd) and even.count(0) < 0.05 * len(even):
            return "utf-16-le"
        if even.count(0) > 0.4 * len(even) and odd.count(0) < 0.05 * len(odd):
            return "utf-16-be"
    return ""
