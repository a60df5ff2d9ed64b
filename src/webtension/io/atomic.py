"""The one way webtension writes files: atomically, with the permissions of a normal file.

Every file is written to a temporary sibling (same directory, so the same file system) and moved
onto its name with :func:`os.replace`: a reader sees the old file or the new one, never half of
one, and an interrupted write leaves the old file intact. A command that writes a whole output
directory (``simulate --out``, ``reproduce --out``) fills a temporary sibling directory and swaps
it in whole at the end (:func:`atomic_directory`), so an interrupted run leaves the previous
output untouched and a finished one never mixes its files with an earlier run's. Several files
that belong together (a sweep's CSV, NetCDF and heat map) are staged and moved in together
(:func:`atomic_files`).

Permission rule (one for every writer): files get ``0o666 & ~umask`` and directories
``0o777 & ~umask`` -- what ``open(path, "w")`` and ``mkdir`` would give -- never the ``0600`` /
``0700`` of :func:`tempfile.mkstemp` / :func:`tempfile.mkdtemp`.

The moves at the end run with SIGINT and SIGTERM held back (:func:`signals_deferred`, which is
:func:`webtension.core.interrupts.deferred`): a Ctrl-C arriving then takes effect right after,
when the outputs are consistent again. Before the moves, a signal the command line recorded
(:func:`webtension.core.interrupts.check`) stops the commit, even one whose KeyboardInterrupt
Python lost on its way up: an interrupted command never puts a complete output in place.

Examples
--------
>>> import os, tempfile
>>> with tempfile.TemporaryDirectory() as d:
...     path = os.path.join(d, "out.json")
...     _ = write_text_atomic(path, '{"ok": true}')
...     print(open(path).read(), sorted(os.listdir(d)))
{"ok": true} ['out.json']
"""

from __future__ import annotations

import errno
import glob
import os
import re
import shutil
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from webtension.core.interrupts import check as check_interrupt
from webtension.core.interrupts import deferred as signals_deferred
from webtension.errors import WebtensionError

__all__ = [
    "MARKER",
    "OutputError",
    "output_error",
    "atomic_directory",
    "atomic_files",
    "atomic_path",
    "check_output_directory",
    "current_umask",
    "save_figure_atomic",
    "signals_deferred",
    "write_bytes_atomic",
    "write_text_atomic",
    "write_with",
]

#: Name of the file :func:`atomic_directory` leaves in every output directory it writes: the
#: names that run wrote, so that the next run removes the stale ones and keeps a user's files.
MARKER = ".webtension-output"


#: What an :class:`OSError` of a write means, in the words of the one-line error.
_REASONS: dict[int, str] = {
    errno.EACCES: "permission denied",
    errno.EPERM: "permission denied",
    errno.ENOSPC: "no space left on device",
    errno.EDQUOT: "disk quota exceeded",
    errno.EROFS: "read-only file system",
    errno.ENOTDIR: "a part of the path is a file, not a folder",
    errno.EISDIR: "it is a folder",
    errno.ENAMETOOLONG: "file name too long",
    errno.EFBIG: "file too large",
}
#: Errors that only a write can give: named as a write wherever they come from.
WRITE_ERRNOS = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EFBIG})


class OutputError(WebtensionError):
    """An output could not be written: ``cannot write <path>: <cause in words>``.

    Parameters
    ----------
    path : str
        The output the user asked for (never the temporary sibling).
    reason : str
        The cause in words (``permission denied``, ``no space left on device``).
    """

    def __init__(self, path: str, reason: str) -> None:
        self.path = path
        self.reason = reason
        super().__init__(f"cannot write {path}: {reason}")


def output_error(exc: OSError, path: str | os.PathLike[str]) -> OutputError:
    """The :class:`OutputError` that says, in words, why writing ``path`` failed.

    Parameters
    ----------
    exc : OSError
        What the file system raised.
    path : path-like
        The output the user asked for.

    Returns
    -------
    OutputError
    """
    reason = _REASONS.get(exc.errno or 0) or (exc.strerror or str(exc) or type(exc).__name__)
    return OutputError(str(path), reason.lower())


@contextmanager
def _naming(target: Path, *roots: Path, folder: Path | None = None) -> Iterator[None]:
    """Turn an :class:`OSError` of writing ``target`` into an :class:`OutputError`.

    An error whose file is one of ``roots`` or lies below one (or of a kind only writes give,
    a full disk) is this output's; any other (a file the block reads) propagates unchanged.
    With no ``roots`` every error is this output's (the block only makes its folders and its
    temporary file). With ``folder`` (the temporary directory standing for the output
    directory ``target``) a file below it is named by its place in ``target``.
    """
    try:
        yield
    except OutputError as exc:
        # A file written (atomically) inside the temporary folder: name its final place.
        inner = Path(exc.path)
        if folder is not None and _inside(inner, folder):
            where = target / inner.absolute().relative_to(folder.absolute())
            raise OutputError(str(where), exc.reason) from None
        raise
    except OSError as exc:
        name = Path(os.fsdecode(exc.filename)) if exc.filename is not None else None
        if roots and not ((name is not None and any(_inside(name, r) for r in roots))
                          or exc.errno in WRITE_ERRNOS):
            raise
        where = target
        if name is not None and folder is not None and _inside(name, folder):
            where = target / name.absolute().relative_to(folder.absolute())
        raise output_error(exc, where) from None


def _inside(path: Path, root: Path) -> bool:
    try:
        path.absolute().relative_to(root.absolute())
    except ValueError:
        return False
    return True


def current_umask() -> int:
    """The process umask, read without changing it where the system allows.

    Returns
    -------
    int
        The umask (for example ``0o022``).
    """
    try:
        with open("/proc/self/status", encoding="ascii") as handle:
            for line in handle:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o022)  # elsewhere: set and restore (not thread-safe, but brief)
    os.umask(mask)
    return mask


def _file_mode() -> int:
    return 0o666 & ~current_umask()


def _dir_mode() -> int:
    return 0o777 & ~current_umask()


@contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success move it onto ``path``.

    The directory is created when missing. On any exception (also KeyboardInterrupt) the
    temporary file is removed and ``path`` is left as it was.

    Parameters
    ----------
    path : path-like
        The file finally written.

    Yields
    ------
    pathlib.Path
        Where to write the content.
    """
    target = Path(path)
    directory = target.parent if str(target.parent) else Path(".")
    with _naming(target):  # making the folders and the temporary file: all this output's
        directory.mkdir(parents=True, exist_ok=True)
        fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=directory)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        with _naming(target, tmp, target):
            yield tmp
            os.chmod(tmp, _file_mode())
            with signals_deferred():
                check_interrupt()  # a signal Python lost on its way up: still no commit
                os.replace(tmp, target)
    finally:
        if tmp.exists():
            tmp.unlink()


def write_bytes_atomic(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (flushed to disk before the move).

    Parameters
    ----------
    path : path-like
        Target file; its directory is created when missing.
    data : bytes
        Content.

    Returns
    -------
    pathlib.Path
        The target.
    """
    target = Path(path)
    with atomic_path(target) as tmp, open(tmp, "wb") as handle:
        handle.write(data)
        handle.flush()
        os.fsync(handle.fileno())
    return target


def write_text_atomic(path: str | os.PathLike[str], text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically.

    Parameters
    ----------
    path : path-like
        Target file.
    text : str
        Content.

    Returns
    -------
    pathlib.Path
        The target.
    """
    return write_bytes_atomic(path, text.encode("utf-8"))


def save_figure_atomic(figure: Any, path: str | os.PathLike[str], **savefig: Any) -> Path:
    """Save a matplotlib ``figure`` to ``path`` atomically (format from the suffix).

    Parameters
    ----------
    figure : matplotlib.figure.Figure
        The figure.
    path : path-like
        Target image file.
    **savefig : Any
        Passed to ``figure.savefig``.

    Returns
    -------
    pathlib.Path
        The target.
    """
    fmt = Path(path).suffix.lstrip(".") or "png"
    with atomic_path(path) as tmp:
        figure.savefig(tmp, format=fmt, **savefig)
    return Path(path)


def write_with(path: str | os.PathLike[str], writer: Callable[[Path], object]) -> Path:
    """Call ``writer(tmp_path)`` and move the result onto ``path`` atomically.

    Parameters
    ----------
    path : path-like
        Target file.
    writer : callable
        Writes the content to the temporary path it is given.

    Returns
    -------
    pathlib.Path
        The target.
    """
    with atomic_path(path) as tmp:
        writer(tmp)
    return Path(path)


def remove_stale_staging(target: str | os.PathLike[str]) -> list[Path]:
    """Remove the staging folders of ``target`` that a killed run left behind.

    :func:`atomic_directory` stages into ``.NAME.new-PID-XXXX`` (and moves the old content
    to ``.NAME.old-PID-XXXX``) beside ``NAME``; an interrupt removes them, but SIGKILL or a
    power cut cannot. The next run to the same output removes every such folder whose
    process ``PID`` no longer runs (a live concurrent run keeps its own).

    Parameters
    ----------
    target : path-like
        The output directory.

    Returns
    -------
    list of pathlib.Path
        The folders removed.

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as d:
    ...     _ = (Path(d) / ".out.new-999999999-abcd").mkdir()
    ...     [p.name for p in remove_stale_staging(Path(d) / "out")]
    ['.out.new-999999999-abcd']
    """
    target = Path(target)
    removed = []
    try:
        siblings = list(target.parent.glob(f".{glob.escape(target.name)}.*-*"))
    except OSError:
        return []
    for folder in siblings:
        match = _STAGING.fullmatch(folder.name[len(target.name) + 1:])
        if match is None or not folder.is_dir() or folder.is_symlink():
            continue
        if _alive(int(match.group(1))):
            continue
        shutil.rmtree(folder, ignore_errors=True)
        removed.append(folder)
    return removed


_STAGING = re.compile(r"\.(?:new|old)-(\d{1,10})-[A-Za-z0-9_]+")


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True  # a run of this process (another thread): it removes its own
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError, OSError):
        return True  # another user's live process, or unknown: keep it
    return True


def _manifest(directory: Path) -> list[str]:
    """The names an earlier run listed in ``directory``'s :data:`MARKER` (none if absent)."""
    try:
        text = (directory / MARKER).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
        return []
    return [name for name in text.splitlines()
            if name and name not in (".", "..") and "/" not in name and name != MARKER]


def check_output_directory(path: str | os.PathLike[str], field: str = "--out") -> Path:
    """Refuse an output directory that is an existing file or cannot be written; return it
    as an absolute path.

    Parameters
    ----------
    path : path-like
        The intended output directory.
    field : str
        The option or key to name in the error.

    Returns
    -------
    pathlib.Path

    Raises
    ------
    webtension.errors.ParameterError
        If ``path`` exists and is not a directory.
    OutputError
        If the folder it would be made in cannot be written (named with the cause).
    """
    from webtension.errors import ParameterError

    target = Path(path).expanduser().absolute()
    if target.exists() and not target.is_dir():
        raise ParameterError(field, str(path), "a directory (it is an existing file)")
    # Try the nearest existing folder for real (root passes os.access everywhere): a folder
    # that cannot be written is said before a run, not after it.
    existing = target.parent
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    # Held back around the probe: a signal between making and removing it left the probe
    # folder behind (seen in the interrupt-moments test once the check ran first).
    with _naming(target), signals_deferred():
        os.rmdir(tempfile.mkdtemp(prefix=f".{target.name}.probe-", dir=existing))
    return target


@contextmanager
def atomic_directory(path: str | os.PathLike[str], field: str = "--out") -> Iterator[Path]:
    """Fill a temporary sibling directory, then put its content in place of ``path``'s whole.

    After success ``path`` holds exactly what this run wrote, plus files that were there and
    that no webtension run wrote (a user's own files are kept); files an earlier run wrote
    and this one did not are removed, so two runs never mix. After an exception or an
    interrupt ``path`` holds exactly what it held before and the temporary sibling is gone.

    Parameters
    ----------
    path : path-like
        The output directory (missing, empty, an earlier output, or a folder of other files).
    field : str
        The option or key to name in errors.

    Yields
    ------
    pathlib.Path
        The temporary directory to write into.

    Raises
    ------
    webtension.errors.ParameterError
        If ``path`` is an existing file.

    Notes
    -----
    The names written are listed in :data:`MARKER` inside the directory. When ``path`` does
    not exist the temporary directory is renamed onto it (one atomic rename); otherwise each
    entry is moved in with :func:`os.replace`. The moves run with SIGINT and SIGTERM held back
    (:func:`signals_deferred`), so only a crash of the machine can land between two of them.
    """
    target = check_output_directory(path, field)
    with _naming(target):
        target.parent.mkdir(parents=True, exist_ok=True)
        remove_stale_staging(target)
        tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.new-{os.getpid()}-",
                                    dir=target.parent))
    trash: Path | None = None
    try:
        with _naming(target, tmp, folder=tmp):
            os.chmod(tmp, _dir_mode())
            yield tmp
        with _naming(target, tmp, target, folder=tmp):
            names = sorted(entry.name for entry in tmp.iterdir() if entry.name != MARKER)
            marker = tmp / MARKER
            marker.write_text("".join(f"{name}\n" for name in names), encoding="utf-8")
            os.chmod(marker, _file_mode())
            with signals_deferred():
                check_interrupt()  # a signal Python lost on its way up: still no commit
                if not target.exists():
                    os.replace(tmp, target)
                else:
                    trash = Path(tempfile.mkdtemp(
                        prefix=f".{target.name}.old-{os.getpid()}-", dir=target.parent))
                    stale = set(_manifest(target)) - set(names)
                    for name in [*stale, *names]:
                        old = target / name
                        if old.is_dir() and not old.is_symlink():
                            os.replace(old, trash / name)
                        elif name in stale and (old.exists() or old.is_symlink()):
                            os.replace(old, trash / name)
                    for name in [*names, MARKER]:
                        os.replace(tmp / name, target / name)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
        if trash is not None:
            shutil.rmtree(trash, ignore_errors=True)


class _Staging:
    """The files of one :func:`atomic_files` transaction (target -> temporary sibling)."""

    def __init__(self) -> None:
        self.staged: dict[Path, Path] = {}

    def path(self, target: str | os.PathLike[str]) -> Path:
        """A temporary path that becomes ``target`` when the transaction commits.

        Parameters
        ----------
        target : path-like
            The final file.

        Returns
        -------
        pathlib.Path
        """
        final = Path(target)
        if final in self.staged:
            return self.staged[final]
        directory = final.parent if str(final.parent) else Path(".")
        with _naming(final):
            directory.mkdir(parents=True, exist_ok=True)
            fd, name = tempfile.mkstemp(prefix=f".{final.name}.", suffix=f".tmp{final.suffix}",
                                        dir=directory)
        os.close(fd)
        self.staged[final] = Path(name)
        return self.staged[final]


@contextmanager
def atomic_files() -> Iterator[_Staging]:
    """Stage several files and move them onto their names together at the end.

    Yields
    ------
    staging
        ``staging.path(target)`` gives the temporary path to write ``target`` to.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> with tempfile.TemporaryDirectory() as d:
    ...     with atomic_files() as staging:
    ...         _ = staging.path(pathlib.Path(d) / "a.csv").write_text("t\\n")
    ...         _ = staging.path(pathlib.Path(d) / "b.csv").write_text("u\\n")
    ...     print(sorted(p.name for p in pathlib.Path(d).iterdir()))
    ['a.csv', 'b.csv']
    """
    staging = _Staging()
    try:
        try:
            yield staging
            mode = _file_mode()
            for tmp in staging.staged.values():
                os.chmod(tmp, mode)
            with signals_deferred():
                check_interrupt()  # a signal Python lost on its way up: still no commit
                for final, tmp in staging.staged.items():
                    os.replace(tmp, final)
        except OutputError as exc:
            # A staged file written atomically itself: name the output, not the staging file.
            for final, tmp in staging.staged.items():
                if _inside(Path(exc.path), tmp):
                    raise OutputError(str(final), exc.reason) from None
            raise
        except OSError as exc:  # name the output the user asked for, not its staging file
            name = Path(os.fsdecode(exc.filename)) if exc.filename is not None else None
            for final, tmp in staging.staged.items():
                if name is not None and (_inside(name, tmp) or _inside(name, final)):
                    raise output_error(exc, final) from None
            if exc.errno in WRITE_ERRNOS and staging.staged:
                raise output_error(exc, next(iter(staging.staged))) from None
            raise
    finally:
        for tmp in staging.staged.values():
            if tmp.exists():
                tmp.unlink()
