"""A signal at any moment of a long command is never an exit 0 (issue 21 item 3, interrupts).

For each command, 20 moments drawn once (a fixed seed) between the interpreter's start and
well into the work; SIGINT or SIGTERM alternately, to the installed console script. The
``reproduce`` case was an expected failure until the late-report defect was fixed (a signal
whose KeyboardInterrupt Python lost, or that did not wake a wait for the second process, let
the run write its whole report; see tests/test_lost_interrupts.py). Every
trial ends in 130/143 with ``aborted`` (or, for a signal before ``webtension.cli.main`` took
over the signals, Python's own default, see ``test_exit_codes.before_the_cli``), within a
bounded time, and leaves no output folder and no staging folder behind.
"""

from __future__ import annotations

import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from fuzz_counts import case_key, record
from test_exit_codes import before_the_cli, env, script

MOMENTS = 20
#: Trials run at once (each mostly sleeps until its moment, then waits for the exit).
AT_ONCE = 5

COMMANDS = {
    # 150 s simulated take ~0.5 s here: 3000 s (~10 s of work) outlast every moment.
    "simulate": ["simulate", "osu", "--duration", "3000", "--no-progress", "--format", "csv",
                 "--signals", "span6.tension_N"],
    "reproduce": ["reproduce", "--quick"],
}


#: The latest moment per command, s: ``reproduce`` (minutes of work) also gets signals while
#: its worker process runs and its first experiments compute, not only while it starts.
LATEST = {"simulate": 4.0, "reproduce": 10.0}


def _moments(command: str) -> list[float]:
    rng = np.random.default_rng(sorted(COMMANDS).index(command) + 21)
    return [float(m) for m in rng.uniform(0.05, LATEST[command], MOMENTS)]


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_a_signal_at_any_moment_is_never_a_success(command: str, tmp_path: Path) -> None:
    moments = _moments(command)
    results = []
    signalled: set[int] = set()
    for first in range(0, MOMENTS, AT_ONCE):
        batch = []
        for k in range(first, min(first + AT_ONCE, MOMENTS)):
            out = tmp_path / f"out{k}"
            proc = subprocess.Popen([*script(), *COMMANDS[command], "--out", str(out)],
                                    stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                    env=env(), cwd=tmp_path)
            batch.append((k, proc, time.monotonic(), out))
        pending = sorted(batch, key=lambda item: moments[item[0]])
        for k, proc, started, _ in pending:
            delay = moments[k] - (time.monotonic() - started)
            if delay > 0:
                time.sleep(delay)
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT if k % 2 == 0 else signal.SIGTERM)
                signalled.add(k)
        for k, proc, _, out in batch:
            try:
                _, err = proc.communicate(timeout=120)
            except subprocess.TimeoutExpired:
                proc.kill()
                _, err = proc.communicate()
                record("interrupts", case_key(command, k, moments[k]), "hang", command)
                pytest.fail(f"{command} at {moments[k]:.2f} s: still running 120 s after")
            results.append((k, proc.returncode, err, out))
    for k, code, err, out in results:
        sig = signal.SIGINT if k % 2 == 0 else signal.SIGTERM
        fine = code == 128 + sig and "aborted" in err and not out.exists()
        record("interrupts", case_key(command, k, moments[k]),
               "ok" if fine or before_the_cli(code, err) else
               "wrong" if code == 0 or out.exists() else
               "traceback" if "Traceback" in err else "other", f"{command}, {sig.name}")
    assert len(signalled) == MOMENTS, f"finished before its signal: {MOMENTS - len(signalled)}"
    for k, code, err, out in results:
        sig = signal.SIGINT if k % 2 == 0 else signal.SIGTERM
        where = f"{command}, signal {sig.name} at {moments[k]:.2f} s"
        assert code != 0, (f"{where}: exit 0", err[-3000:])
        if before_the_cli(code, err):
            continue
        assert code == 128 + sig and "aborted" in err, (where, code, err[-500:])
        assert "Traceback" not in err, (where, err[-3000:])
        assert not out.exists(), f"{where}: {out} written"
    assert not list(tmp_path.glob(".out*")), "staging folders left behind"
