"""Atomic file writes: write to a temporary file next to the target, then ``os.replace``.

A reader never sees a half-written file, and an interrupted write leaves the old file intact.

Examples
--------
>>> import os, tempfile
>>> with tempfile.TemporaryDirectory() as d:
...     path = os.path.join(d, "out.json")
...     write_text_atomic(path, '{"ok": true}')
...     print(open(path).read(), sorted(os.listdir(d)))
{"ok": true} ['out.json']
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

__all__ = ["atomic_path", "write_text_atomic", "save_figure_atomic", "write_with"]


@contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path in the target's directory; on success move it onto ``path``.

    Parameters
    ----------
    path : str or Path
        The file finally written.
    """
    target = Path(path)
    directory = target.parent if str(target.parent) else Path(".")
    directory.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=target.suffix,
                                    dir=directory)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
        os.replace(tmp, target)
    finally:
        if tmp.exists():
            tmp.unlink()


def write_text_atomic(path: str | Path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically.

    Parameters
    ----------
    path : str or Path
        Target file.
    text : str
        Content.
    """
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


def save_figure_atomic(figure: Any, path: str | Path, **savefig: Any) -> None:
    """Save a matplotlib ``figure`` to ``path`` atomically (format from the suffix).

    Parameters
    ----------
    figure : matplotlib.figure.Figure
        The figure.
    path : str or Path
        Target image file.
    **savefig : Any
        Passed to ``figure.savefig``.
    """
    fmt = Path(path).suffix.lstrip(".") or "png"
    with atomic_path(path) as tmp:
        figure.savefig(tmp, format=fmt, **savefig)


def write_with(path: str | Path, writer: Callable[[Path], None]) -> None:
    """Call ``writer(tmp_path)`` and move the result onto ``path`` atomically.

    Parameters
    ----------
    path : str or Path
        Target file.
    writer : callable
        Writes the content to the temporary path it is given.
    """
    with atomic_path(path) as tmp:
        writer(tmp)
