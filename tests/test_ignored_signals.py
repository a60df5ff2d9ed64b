"""A signal the parent ignores stays ignored by the CLI (as Python itself leaves it).

A job a shell script starts with ``&`` inherits SIGINT ignored; before, the CLI took SIGINT over
50 ms after start, so the same Ctrl-C was ignored or an abort depending on when it came.
"""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

from test_exit_codes import cli_has_the_signals, env, script


def _ignore_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _wait_for_cli(proc: subprocess.Popen[str], timeout: float = 60.0) -> None:
    end = time.monotonic() + timeout
    while not cli_has_the_signals(proc.pid):
        assert proc.poll() is None, "the command ended before the CLI took SIGTERM over"
        assert time.monotonic() < end, "the CLI never took SIGTERM over"
        time.sleep(0.01)


def test_an_ignored_sigint_stays_ignored_and_sigterm_still_aborts(tmp_path: Path) -> None:
    proc = subprocess.Popen([*script(), "simulate", "osu", "--duration", "30000",
                             "--no-progress", "--out", str(tmp_path / "out")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env(),
                            cwd=tmp_path, preexec_fn=_ignore_sigint)
    try:
        _wait_for_cli(proc)
        status = Path(f"/proc/{proc.pid}/status").read_text()
        ignored = next(int(line.split()[1], 16) for line in status.splitlines()
                       if line.startswith("SigIgn:"))
        assert ignored >> (signal.SIGINT - 1) & 1, "SIGINT is no longer ignored"
        proc.send_signal(signal.SIGINT)
        time.sleep(0.5)
        assert proc.poll() is None, "an ignored SIGINT stopped the command"
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:  # pragma: no cover - only when the test fails
            proc.kill()
    assert proc.returncode == 143, err
    assert "aborted" in err
    assert not (tmp_path / "out").exists()


def test_the_suite_runs_with_sigint_not_ignored() -> None:
    # conftest.py restores it for a suite started in the background; the interrupt tests rely
    # on it for every process they start.
    assert signal.getsignal(signal.SIGINT) is not signal.SIG_IGN
    code = "import signal; print(signal.getsignal(signal.SIGINT) is signal.SIG_IGN)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == "False"
