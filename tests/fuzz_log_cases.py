"""Mutated tension logs for the fuzz tests: every format ``webtension fft`` reads, then broken.

A case starts from a valid log of a tone with harmonics (the way a DAQ writes one): text
(comma, semicolon with decimal commas, tab; with or without a units row, a BOM, CRLF), TDMS,
MATLAB v5 and v4, Parquet or .xlsx. Text logs are then mutated by line (a field replaced by a
token a real file holds -- ``nan``, ``1e400``, ``1.234,5``, a full-width digit, a NUL --, rows
dropped, duplicated or swapped so that time steps back, a short row, a blank line, a second
header) and every log by bytes (truncated, bytes flipped, garbage inserted, a region zeroed).
The command's options are drawn too: the column by name or number or one that is not there,
``--fs`` or ``--time-column`` (or both, or neither), harmonics, a search band, ``--gaps``.
"""

from __future__ import annotations

import functools
import io
from typing import Any

import numpy as np
from hypothesis import strategies as st

FS = 1000.0  # Hz: the DAQ's sample rate of every base log

#: Field tokens a mutated text log may hold (what real exports and hand edits contain).
TOKENS = ["nan", "NaN", "inf", "-inf", "1e400", "-1e400", "", " ", "abc", "1,2", "1.234,5",
          "1,234.5", "0x10", "1_000", "\uff11\uff12", "\x00", "1e-400", "--1", "1e", ".", ",",
          "9" * 400, "\"3\"", "'3'", "true", "2026-12-22T10:00:00", "1 N", "\u221e"]

FORMATS = ("csv", "semicolon", "tab", "tdms", "mat5", "mat4", "parquet", "xlsx")


def _tone(n: int, freq: float) -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(n) / FS
    x = 200.0 + 8.0 * np.sin(2 * np.pi * freq * t) + 2.0 * np.sin(4 * np.pi * freq * t + 0.3)
    return t, x


def _text(fmt: str, t: np.ndarray, x: np.ndarray, units: bool, bom: bool,
          crlf: bool) -> list[str]:
    sep = {"csv": ",", "semicolon": ";", "tab": "\t"}[fmt]
    lines = [sep.join(("time", "tension"))]
    if units:
        lines.append(sep.join(("s", "N")))
    for ti, xi in zip(t, x, strict=True):
        row = [f"{ti:.6f}", f"{xi:.6f}"]
        if fmt == "semicolon":  # a European export: decimal commas
            row = [v.replace(".", ",") for v in row]
        lines.append(sep.join(row))
    if bom:
        lines[0] = "\ufeff" + lines[0]
    if crlf:
        lines = [ln + "\r" for ln in lines]
    return lines


@functools.lru_cache(maxsize=64)
def _binary(fmt: str, n: int, freq: float) -> bytes:
    """A valid log of format ``fmt`` (the same bytes for the same arguments, in every run)."""
    t, x = _tone(n, freq)
    buffer = io.BytesIO()
    if fmt == "tdms":
        from nptdms import ChannelObject, TdmsWriter

        with TdmsWriter(buffer) as writer:
            writer.write_segment([ChannelObject("daq", "time", t),
                                  ChannelObject("daq", "tension", x,
                                                properties={"unit_string": "N"})])
    elif fmt in ("mat5", "mat4"):
        import scipy.io

        scipy.io.savemat(buffer, {"time": t[:, None], "tension": x[:, None]},
                         format="5" if fmt == "mat5" else "4")
    elif fmt == "parquet":
        import pyarrow as pa
        import pyarrow.parquet as pq

        pq.write_table(pa.table({"time": t, "tension": x}), buffer)
    else:
        import openpyxl

        book = openpyxl.Workbook()
        sheet = book.active
        assert sheet is not None
        sheet.append(["time", "tension"])
        for ti, xi in zip(t, x, strict=True):
            sheet.append([float(ti), float(xi)])
        book.save(buffer)
        return _fixed_zip(buffer.getvalue())
    data = buffer.getvalue()
    if fmt == "mat5":  # the header's text holds the time of writing
        data = _MAT5_HEADER + data[len(_MAT5_HEADER):]
    return data


#: A MATLAB 5 header text without a date (116 bytes, as scipy pads it).
_MAT5_HEADER = b"MATLAB 5.0 MAT-file, written by the webtension fuzz tests".ljust(116)


def _fixed_zip(data: bytes) -> bytes:
    """An .xlsx rewritten without the time it was written (entry times, core.xml dates), so
    that a seed draws the same bytes in every run."""
    import re
    import zipfile

    out = io.BytesIO()
    with zipfile.ZipFile(io.BytesIO(data)) as src, \
            zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as dst:
        for info in src.infolist():
            body = src.read(info)
            if info.filename == "docProps/core.xml":
                body = re.sub(rb"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ", b"2026-01-01T00:00:00Z", body)
            dst.writestr(zipfile.ZipInfo(info.filename, (2026, 1, 1, 0, 0, 0)), body,
                         zipfile.ZIP_DEFLATED)
    return out.getvalue()


#: File name suffix per format (the readers tell the format by the first bytes; MATLAB v4 has
#: no signature and is told by its extension).
SUFFIX = {"csv": ".csv", "semicolon": ".csv", "tab": ".tsv", "tdms": ".tdms", "mat5": ".mat",
          "mat4": ".mat", "parquet": ".parquet", "xlsx": ".xlsx"}


@st.composite
def _line_mutation(draw: st.DrawFn, lines: list[str], sep: str) -> str:
    """Mutate ``lines`` in place; the mutation's name."""
    first = 1
    k = draw(st.integers(first, max(first, len(lines) - 1)))
    kind = draw(st.sampled_from(["token", "drop", "duplicate", "swap", "short", "long",
                                 "blank", "header", "separator"]))
    if kind == "token" and k < len(lines):
        fields = lines[k].rstrip("\r").split(sep)
        fields[draw(st.integers(0, len(fields) - 1))] = draw(st.sampled_from(TOKENS))
        lines[k] = sep.join(fields)
    elif kind == "drop" and k < len(lines):
        del lines[k:k + draw(st.integers(1, 400))]
    elif kind == "duplicate" and k < len(lines):
        lines.insert(k, lines[k])
    elif kind == "swap" and k + 1 < len(lines):
        lines[k], lines[k + 1] = lines[k + 1], lines[k]
    elif kind == "short" and k < len(lines):
        lines[k] = lines[k].split(sep)[0]
    elif kind == "long" and k < len(lines):
        lines[k] = lines[k] + sep + "1"
    elif kind == "blank":
        lines.insert(k, "")
    elif kind == "header":
        lines.insert(k, lines[0])
    elif k < len(lines):
        lines[k] = lines[k].replace(sep, draw(st.sampled_from([";", "\t", " ", "|", ","])))
    return kind


@st.composite
def _byte_mutation(draw: st.DrawFn, data: bytearray) -> str:
    """Mutate ``data`` in place; the mutation's name."""
    if not data:
        return "none"
    kind = draw(st.sampled_from(["truncate", "flip", "insert", "zero"]))
    at = draw(st.integers(0, len(data) - 1))
    if kind == "truncate":
        del data[at:]
    elif kind == "flip":
        for _ in range(draw(st.integers(1, 16))):
            i = draw(st.integers(0, len(data) - 1))
            data[i] ^= draw(st.integers(1, 255))
    elif kind == "insert":
        data[at:at] = draw(st.binary(min_size=1, max_size=64))
    else:
        data[at:at + draw(st.integers(1, 4096))] = b"\0" * min(4096, len(data) - at)
    return kind


@st.composite
def mutated_logs(draw: st.DrawFn) -> tuple[str, bytes, list[str], list[str]]:
    """A mutated log: file suffix, bytes, the ``fft`` options, and the mutations done.

    Parameters
    ----------
    draw : callable
        Hypothesis' draw.

    Returns
    -------
    (str, bytes, list of str, list of str)
    """
    fmt = draw(st.sampled_from(FORMATS))
    n = draw(st.sampled_from([1, 2, 3, 16, 257, 1000, 3000]))
    freq = draw(st.sampled_from([3.7, 12.5, 55.0, 499.0]))
    done: list[str] = [fmt, f"n={n}"]
    if fmt in ("csv", "semicolon", "tab"):
        t, x = _tone(n, freq)
        lines = _text(fmt, t, x, draw(st.booleans()), draw(st.booleans()), draw(st.booleans()))
        sep = {"csv": ",", "semicolon": ";", "tab": "\t"}[fmt]
        for _ in range(draw(st.sampled_from([0, 1, 1, 2, 3]))):
            done.append(draw(_line_mutation(lines, sep)))
        data = bytearray("\n".join(lines).encode("utf-8"))
        if draw(st.integers(0, 4)) == 0:
            done.append(draw(_byte_mutation(data)))
    else:
        data = bytearray(_binary(fmt, n, freq))
        if draw(st.integers(0, 3)) > 0:
            done.append(draw(_byte_mutation(data)))
    # Valid choices weigh more (repeated): a fuzz that only reaches the option checks would
    # never read a mutated log.
    column = draw(st.sampled_from(["tension"] * 4 + ["2"] * 2 + [
        "1", "time", "Tension", "force", "0", "3", "-1", "99999999999999999999"]))
    options: list[str] = ["--column", column]
    clock = draw(st.sampled_from(["fs"] * 5 + ["time"] * 3 + ["both", "neither"]))
    if clock in ("fs", "both"):
        options += ["--fs", draw(st.sampled_from(["1000"] * 6 + [
            "1e-300", "0", "-5", "1e300", "nan", "2.5 kHz", "1000,0", "250"]))]
    if clock in ("time", "both"):
        options += ["--time-column", draw(st.sampled_from(["time"] * 4 + ["1", "tension",
                                                                           "nope"]))]
    if draw(st.integers(0, 2)) > 0:
        return SUFFIX[fmt], bytes(data), options, done
    extra: dict[str, Any] = draw(st.fixed_dictionaries({}, optional={
        "--harmonics": st.sampled_from(["0", "1", "5", "50", "-1"]),
        "--fmin": st.sampled_from(["0", "1", "100", "-1", "600"]),
        "--fmax": st.sampled_from(["5", "100", "499", "1e9", "0"]),
        "--fundamental": st.sampled_from(["3.7", "12.5", "0", "1e9"]),
        "--gaps": st.sampled_from(["error", "longest", "bridge"]),
        "--settle": st.sampled_from(["0", "1", "-1"]),
        "--switch-on": st.sampled_from(["0.5", "1e9", "-1"]),
    }))
    for key, value in extra.items():
        options += [key, value]
    if draw(st.booleans()):
        options.append("--json")
    return SUFFIX[fmt], bytes(data), options, done
