"""An output that cannot be written is one line naming the path and the cause (issue 11 item 8).

``simulate --out``, ``reproduce --out``, ``sweep --csv`` and ``fft --plot`` into a folder the
user may not write, and onto a full disk: exit 2, ``error: cannot write <path>: permission
denied`` (or ``no space left on device``), nothing left behind.
"""

from __future__ import annotations

import errno
import os
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from fuzzing import run_case
from webtension.io import atomic

SPEC = ('[sweep]\nmodel = "passive"\n[axes]\n"dancer.mass" = [1.0, 2.0]\n')


def unwritable_folder(tmp_path: Path) -> Path:
    """A folder this process cannot write: chmod 0500, or (as root, for whom a mode does not
    hold) a folder under ``/sys``, a file system no one may create files in."""
    locked = tmp_path / "locked"
    locked.mkdir(mode=0o500)
    if not os.access(locked, os.W_OK):
        return locked
    sysfs = Path("/sys/webtension-test-output")
    if Path("/sys").is_dir():
        try:  # root passes os.access everywhere: try for real, and undo if it worked
            sysfs.mkdir()
        except OSError:
            return sysfs
        sysfs.rmdir()
    pytest.skip("no folder this process cannot write")


def commands(folder: Path, tmp_path: Path) -> dict[str, tuple[list[str], Path]]:
    """Each command with the output it is asked to write into ``folder``."""
    spec = tmp_path / "grid.toml"
    spec.write_text(SPEC)
    log = tmp_path / "tone.csv"
    t = np.arange(0, 20, 0.01)
    np.savetxt(log, np.column_stack([t, 2 * np.sin(2 * np.pi * 0.74 * t)]), delimiter=",",
               header="time_s,tension_N", comments="")
    return {
        "simulate": (["simulate", "osu", "--duration", "0.1", "--out", str(folder / "run")],
                     folder / "run"),
        "reproduce": (["reproduce", "--quick", "--out", str(folder / "report")],
                      folder / "report"),
        "sweep": (["sweep", str(spec), "--no-progress", "--csv", str(folder / "grid.csv")],
                  folder / "grid.csv"),
        "fft": (["fft", str(log), "--column", "tension_N", "--time-column", "time_s",
                 "--plot", str(folder / "spectrum.png")],
                folder / "spectrum.png"),
    }


@pytest.mark.parametrize("command", ["simulate", "reproduce", "sweep", "fft"])
def test_unwritable_folder_names_the_path_and_the_cause(command: str, tmp_path: Path) -> None:
    folder = unwritable_folder(tmp_path)
    argv, target = commands(folder, tmp_path)[command]
    outcome = run_case(argv)
    assert outcome.code == 2, (outcome.code, outcome.err)
    assert not outcome.problems, outcome.problems
    lines = outcome.err.strip().splitlines()
    assert lines == [f"error: cannot write {target}: permission denied"], outcome.err
    assert not target.exists()


@pytest.mark.parametrize("command", ["simulate", "sweep", "fft"])
def test_full_disk_names_the_path_and_the_cause(command: str, tmp_path: Path,
                                                monkeypatch: pytest.MonkeyPatch) -> None:
    out = tmp_path / "out"
    out.mkdir()
    argv, target = commands(out, tmp_path)[command]
    real_replace = os.replace

    def disk_full(src: Any, dst: Any) -> None:
        # The moment the output is put in place: as if its last block found no room.
        if str(dst).startswith(str(out)):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(src))
        real_replace(src, dst)

    monkeypatch.setattr(atomic.os, "replace", disk_full)
    outcome = run_case(argv)
    monkeypatch.undo()
    assert outcome.code == 2, (outcome.code, outcome.err)
    lines = outcome.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: cannot write {target}"), outcome.err
    assert ".new-" not in lines[0] and ".tmp" not in lines[0], outcome.err  # not a staging name
    assert lines[0].endswith(": no space left on device"), outcome.err
    assert sorted(p.name for p in out.iterdir()) == []  # no temporary or partial file left


def test_an_error_reading_a_file_is_not_called_a_write(tmp_path: Path) -> None:
    # The words are the same; the verb is not: an unreadable input is "cannot access".
    message = atomic.output_error(PermissionError(errno.EACCES, "Permission denied", "x"), "x")
    assert str(message) == "cannot write x: permission denied"
    from webtension.cli.main import _os_error

    assert _os_error(PermissionError(errno.EACCES, "Permission denied", "in.csv")) \
        == "cannot access in.csv: permission denied"
    assert _os_error(OSError(errno.ENOSPC, "No space left on device", "o.csv")) \
        == "cannot write o.csv: no space left on device"


def test_missing_folders_under_an_unwritable_one_name_the_output(tmp_path: Path) -> None:
    folder = unwritable_folder(tmp_path)
    argv, _ = commands(folder, tmp_path)["sweep"]
    target = folder / "a" / "b" / "grid.csv"
    outcome = run_case([*argv[:-1], str(target)])
    assert outcome.code == 2 and not outcome.problems, (outcome.err, outcome.problems)
    assert outcome.err.strip() == f"error: cannot write {target}: permission denied"
