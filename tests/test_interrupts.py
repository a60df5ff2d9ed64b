"""Interrupt-safe outputs: one atomic writer, whole-directory swaps, signals that stop workers.

An interrupted ``simulate --out``, ``reproduce --out`` or ``sweep`` leaves the previous output
byte for byte as it was (no half-written file, no new file beside stale ones); a finished run
leaves exactly its own files. SIGINT and SIGTERM are sent at several moments: while Python
imports the commands, while the simulation runs, while the files are written, and while the
reproduction's second process works.
"""

from __future__ import annotations

import hashlib
import os
import signal
import stat
import subprocess
import time
from pathlib import Path

import numpy as np
import pandas as pd
import psutil
import pytest

from test_exit_codes import before_the_cli, env, script
from webtension.io.atomic import (
    MARKER,
    atomic_directory,
    atomic_files,
    current_umask,
    write_bytes_atomic,
    write_text_atomic,
)


def snapshot(directory: Path) -> dict[str, str]:
    """Name -> SHA-256 of every file below ``directory``."""
    return {str(p.relative_to(directory)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(directory.rglob("*")) if p.is_file()}


def leftovers(parent: Path) -> list[str]:
    """Temporary siblings an interrupted write could leave."""
    return sorted(p.name for p in parent.iterdir() if ".new-" in p.name or ".old-" in p.name
                  or p.name.endswith(".tmp") or ".tmp." in p.name)


# ------------------------------------------------------------------ the writer, in process

def test_one_permission_rule_for_every_writer(tmp_path: Path) -> None:
    import numpy as np

    from webtension.report.files import atomic_write_text
    from webtension.sim import load_line, simulate

    old = os.umask(0o027)
    try:
        expected = 0o666 & ~0o027
        assert current_umask() == 0o027
        paths = [write_text_atomic(tmp_path / "a.txt", "a"),
                 write_bytes_atomic(tmp_path / "b.bin", b"b"),
                 atomic_write_text(tmp_path / "c.html", "c")]
        result = simulate(load_line("osu"), duration=0.05)
        paths.append(result.save(tmp_path / "r.csv"))
        with atomic_files() as staging:
            staging.path(tmp_path / "d.csv").write_text("d")
        paths.append(tmp_path / "d.csv")
        with atomic_directory(tmp_path / "out") as work:
            (work / "e.txt").write_text("e")
        paths += [tmp_path / "out" / "e.txt", tmp_path / "out" / MARKER]
        for path in paths:
            assert stat.S_IMODE(path.stat().st_mode) == expected, path
        assert stat.S_IMODE((tmp_path / "out").stat().st_mode) == 0o777 & ~0o027
        assert np.isfinite(pd.read_csv(tmp_path / "r.csv").to_numpy(dtype=float)).all()
    finally:
        os.umask(old)


def test_directory_swap_keeps_old_output_on_failure(tmp_path: Path) -> None:
    out = tmp_path / "report"
    with atomic_directory(out) as work:
        (work / "summary.json").write_text("old")
        (work / "old-only.csv").write_text("stale")
    before = snapshot(out)
    with pytest.raises(KeyboardInterrupt), atomic_directory(out) as work:
        (work / "summary.json").write_text("new")
        raise KeyboardInterrupt
    assert snapshot(out) == before
    assert leftovers(tmp_path) == []


def test_directory_swap_drops_stale_files_and_keeps_the_users(tmp_path: Path) -> None:
    out = tmp_path / "report"
    with atomic_directory(out) as work:
        (work / "summary.json").write_text("old")
        (work / "old-only.csv").write_text("stale")
    (out / "my-notes.txt").write_text("mine")  # a user's file, not written by webtension
    with atomic_directory(out) as work:
        (work / "summary.json").write_text("new")
    assert sorted(p.name for p in out.iterdir()) == [MARKER, "my-notes.txt", "summary.json"]
    assert (out / "summary.json").read_text() == "new"
    assert leftovers(tmp_path) == []


def test_staged_files_move_in_together_or_not_at_all(tmp_path: Path) -> None:
    (tmp_path / "a.csv").write_text("old a")
    with pytest.raises(RuntimeError), atomic_files() as staging:
        staging.path(tmp_path / "a.csv").write_text("new a")
        staging.path(tmp_path / "b.png").write_text("new b")
        raise RuntimeError("disk full")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.csv"]
    assert (tmp_path / "a.csv").read_text() == "old a"


def test_output_directory_that_is_a_file_is_bad_input(tmp_path: Path) -> None:
    from webtension.errors import ParameterError

    (tmp_path / "f").write_text("x")
    with pytest.raises(ParameterError, match="--out"), atomic_directory(tmp_path / "f"):
        pass


# ------------------------------------------------------------------ simulate, real signals

def _previous_run(tmp_path: Path) -> tuple[Path, dict[str, str]]:
    out = tmp_path / "run"
    done = subprocess.run([*script(), "simulate", "osu", "--duration", "0.2", "--no-progress",
                           "--format", "csv", "--out", str(out)], capture_output=True, text=True, env=env(),
                          timeout=120)
    assert done.returncode == 0, done.stderr
    return out, snapshot(out)


def _wait_for_staging(parent: Path, proc: subprocess.Popen[str], timeout: float = 90) -> bool:
    """Until the run's staging directory holds a file being written."""
    end = time.monotonic() + timeout
    while time.monotonic() < end and proc.poll() is None:
        for staging in parent.glob(".run.new-*"):
            if any(p.name.startswith(".result.csv") for p in staging.iterdir()):
                return True
        time.sleep(0.005)
    return False


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
@pytest.mark.parametrize("moment", ["import", "simulating", "writing"])
def test_interrupted_simulate_leaves_previous_output(tmp_path: Path, sig: int,
                                                     moment: str) -> None:
    out, before = _previous_run(tmp_path)
    # 20 s simulated, every step recorded: seconds of work and a CSV of 20 000 rows.
    proc = subprocess.Popen([*script(), "simulate", "osu", "--duration", "20", "--record-every",
                             "1", "--no-progress", "--format", "csv", "--out", str(out)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env())
    if moment == "import":
        time.sleep(0.25)
    elif moment == "simulating":
        time.sleep(2.0)
    else:
        assert _wait_for_staging(tmp_path, proc), "the run never started writing"
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    assert "Traceback" not in err or before_the_cli(proc.returncode, err), err
    if proc.returncode == 0:  # finished before the signal: then the new output is whole
        assert (out / "result.csv").exists() and snapshot(out) != before
    else:
        assert proc.returncode in (128 + sig, -sig, 1), (proc.returncode, err)
        if snapshot(out) != before:
            # The signal came after the swap: the new output is whole (never a mix of runs).
            frame = pd.read_csv(out / "result.csv")
            assert len(frame) == 20000 and np.isfinite(frame.to_numpy(dtype=float)).all()
            assert sorted(p.name for p in out.iterdir()) == sorted(before)
    assert leftovers(tmp_path) == []


# ------------------------------------------------------------------ reproduce, real signals

@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_signal_stops_reproduces_second_process(tmp_path: Path, sig: int) -> None:
    out = tmp_path / "report"
    with atomic_directory(out) as work:
        (work / "summary.json").write_text('{"old": true}\n')
    before = snapshot(out)
    proc = subprocess.Popen([*script(), "reproduce", "--quick", "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env(),
                            start_new_session=True)
    parent = psutil.Process(proc.pid)
    end = time.monotonic() + 90
    children: list[psutil.Process] = []
    while time.monotonic() < end and proc.poll() is None:
        children = [c for c in parent.children(recursive=True)
                    if "resource_tracker" not in " ".join(c.cmdline())]
        if children:
            break
        time.sleep(0.05)
    assert children, "reproduce never started its second process"
    time.sleep(1.0)  # let the worker get into its experiments
    if sig == signal.SIGINT:
        os.killpg(proc.pid, sig)  # Ctrl-C in a terminal reaches the whole process group
    else:
        proc.send_signal(sig)  # a service manager signals the main process only
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + sig, err
    assert "aborted" in err and "Traceback" not in err
    gone, alive = psutil.wait_procs(children, timeout=10)
    assert not alive, f"worker processes still running: {alive}"
    assert snapshot(out) == before
    assert leftovers(tmp_path) == []


def test_reproduce_interrupted_while_writing_leaves_old_report(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    import webtension.experiments.reproduce as repro
    from webtension.cli.main import run
    from webtension.experiments.results import ExperimentResult

    out = tmp_path / "report"
    tables = {f"table{i}": pd.DataFrame({"x": [float(i)]}) for i in range(5)}
    fake = [ExperimentResult(key="calibration", title="t", tables=tables)]
    monkeypatch.setattr(repro, "_run_parallel", lambda ctx: fake)
    monkeypatch.setattr(repro, "run_experiments", lambda ctx, **kw: fake)
    assert run(["reproduce", "--quick", "--out", str(out)]) in (0, 1)
    before = snapshot(out)
    assert "summary.json" in before and "table3.csv" in before
    real_write = repro.write_csv
    calls: list[Path] = []

    def write_then_signal(path: Path, frame: pd.DataFrame, **kw: object) -> Path:
        calls.append(Path(path))
        if len(calls) == 3:
            os.kill(os.getpid(), signal.SIGINT)  # the user presses Ctrl-C mid-write
        return real_write(path, frame, **kw)

    monkeypatch.setattr(repro, "write_csv", write_then_signal)
    tables["table9"] = pd.DataFrame({"x": [9.0]})
    assert run(["reproduce", "--quick", "--out", str(out)]) == 130
    assert "aborted" in capsys.readouterr().err
    assert len(calls) == 3
    assert snapshot(out) == before
    assert leftovers(tmp_path) == []
