"""Exit codes through the installed console script (README "Exit codes").

0 success, 1 a diverged run, 2 bad input, 130 Ctrl-C / 143 SIGTERM with ``aborted`` printed,
70 a last-resort internal error. Each case runs the real ``webtension`` script in a
subprocess, the way a shell or a CI job sees it.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import webtension
from webtension.cli.main import EXIT_CODES

SRC = str(Path(webtension.__file__).resolve().parent.parent)


def script() -> list[str]:
    """The ``webtension`` console script of this interpreter (``python -m`` as a fallback)."""
    candidate = Path(sys.executable).parent / "webtension"
    if candidate.exists():
        return [str(candidate)]
    return [sys.executable, "-m", "webtension"]  # pragma: no cover - no scripts dir


def env() -> dict[str, str]:
    """This checkout's sources first, so the script runs the code under test."""
    out = dict(os.environ)
    out["PYTHONPATH"] = SRC + (os.pathsep + out["PYTHONPATH"] if out.get("PYTHONPATH") else "")
    out.pop("WEBTENSION_DEBUG", None)
    return out


def before_the_cli(returncode: int, err: str) -> bool:
    """Whether a signal landed before ``webtension.cli.main`` took over the signals.

    That window (interpreter start-up and the ``site`` module; ``import webtension`` itself
    loads nothing heavy since its names became lazy, 58 ms -> 1 ms with ``-X importtime``) runs
    none of the command line's code: Python's default action applies (a
    ``KeyboardInterrupt`` traceback, or death by SIGTERM). Nothing is written then. Once
    ``webtension/cli/main.py`` has installed its handlers (its first statements, before it
    imports anything but ``signal``), no signal may produce a traceback.
    """
    if returncode not in (-signal.SIGINT, -signal.SIGTERM, 1):
        return False
    return "webtension/cli/" not in err and "aborted" not in err


def cli_has_the_signals(pid: int) -> bool:
    """Whether process ``pid`` catches SIGTERM: ``webtension.cli.main`` has taken over.

    Python installs its own SIGINT handler at start-up, but nothing in the interpreter catches
    SIGTERM; the CLI installs its handlers for SIGINT and then SIGTERM as its first statements.
    Read from ``/proc/PID/status`` (``SigCgt``, a hexadecimal mask, bit ``signum - 1``).
    """
    try:
        text = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return False
    for line in text.splitlines():
        if line.startswith("SigCgt:"):
            return bool(int(line.split()[1], 16) >> (signal.SIGTERM - 1) & 1)
    return False


def run(*args: str, cwd: Path | None = None, timeout: float = 120) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*script(), *args], capture_output=True, text=True, env=env(),
                          cwd=cwd, timeout=timeout)


def test_exit_codes_are_documented() -> None:
    readme = (Path(SRC).parent / "README.md")
    if not readme.exists():
        pytest.skip("README not beside the sources (installed package)")
    text = readme.read_text(encoding="utf-8")
    for code in EXIT_CODES:
        assert f"| {code} |" in text, code


def test_success_is_0(tmp_path: Path) -> None:
    result = run("simulate", "osu", "--duration", "0.2", "--no-progress", "--format", "csv",
                 "--out", str(tmp_path / "run"))
    assert result.returncode == 0, result.stderr
    assert (tmp_path / "run" / "result.csv").exists()


def test_diverged_run_is_1() -> None:
    # The case: a PI with absurd gains runs away; it printed "diverged" and exited 0.
    result = run("simulate", "osu", "--duration", "5", "--controller", "pi", "--param", "kp=1",
                 "--param", "ki=1", "--no-progress")
    assert result.returncode == 1, result.stderr
    assert "diverged: t = " in result.stdout
    assert "Traceback" not in result.stderr


@pytest.mark.parametrize("args", [
    ["analyze", "passive", "--L1", "-3"],
    ["simulate", "osu", "--duration", "-1"],
    ["no-such-command"],
    ["simulate", "no-such-line.toml"],
])
def test_bad_input_is_2_with_one_line(args: list[str]) -> None:
    result = run(*args)
    assert result.returncode == 2, (result.returncode, result.stderr)
    assert "Traceback" not in result.stderr
    assert result.stderr.strip()


def test_help_is_0() -> None:
    result = run("--help")
    assert result.returncode == 0
    assert "simulate" in result.stdout


def _start_long_run(tmp_path: Path) -> subprocess.Popen[str]:
    # 30 000 s of line time: tens of seconds even with a fast engine (3 000 s took ~2.5 s and a
    # run once ended before the signal at 1.5 s arrived, with exit 0).
    return subprocess.Popen([*script(), "simulate", "osu", "--duration", "30000", "--no-progress"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env(),
                            cwd=tmp_path)


@pytest.mark.parametrize(("sig", "code"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
@pytest.mark.parametrize("delay", [0.0, 0.25, 1.5])
def test_interrupt_is_130_or_143_with_aborted(tmp_path: Path, sig: int, code: int,
                                              delay: float) -> None:
    # 0 s lands at once (often before the CLI has its handlers), 0.25 s while the commands are
    # imported (or, on a slow machine, while Python itself starts), 1.5 s inside the simulation.
    # Whether the CLI had taken over is read from the process at the moment of sending, not
    # guessed from its output: a signal before that gets Python's default action.
    proc = _start_long_run(tmp_path)
    time.sleep(delay)
    ready = cli_has_the_signals(proc.pid)
    proc.send_signal(sig)
    try:
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:  # pragma: no cover - only when the test fails
            proc.kill()
    if not ready and proc.returncode in (-signal.SIGINT, -signal.SIGTERM, 1):
        # Python's default action; the handlers may also have arrived between the read and
        # the signal, and then the CLI's answer below holds.
        assert not out
        return
    assert proc.returncode == code, (ready, proc.returncode, err)
    assert "aborted" in err
    assert "Traceback" not in err


@pytest.mark.parametrize(("sig", "code"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_once_the_cli_is_ready_is_always_answered(tmp_path: Path, sig: int,
                                                           code: int) -> None:
    # The moment the handlers are in place, every signal is the CLI's to answer.
    proc = _start_long_run(tmp_path)
    deadline = time.monotonic() + 30
    while not cli_has_the_signals(proc.pid) and time.monotonic() < deadline:
        time.sleep(0.001)
    assert cli_has_the_signals(proc.pid), "the CLI never installed its signal handlers"
    proc.send_signal(sig)
    try:
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:  # pragma: no cover - only when the test fails
            proc.kill()
    assert proc.returncode == code, (proc.returncode, err)
    assert "aborted" in err and "Traceback" not in err
    assert not out


@pytest.mark.parametrize(("sig", "code"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_inside_a_callback_still_stops_the_run(sig: int, code: int) -> None:
    # CI once saw a SIGTERM land in the import system's weakref callback: Python swallowed the
    # KeyboardInterrupt there ("Exception ignored in ...", a traceback) and the run went on to
    # its end. A __del__ is the same kind of place; the signal is raised inside it.
    source = ("import signal, sys, time\nimport webtension.cli.main as m\n"
              "class Bomb:\n    def __del__(self):\n"
              f"        signal.raise_signal({int(sig)})\n"
              "def boom():\n    Bomb()\n    for _ in range(300):\n        time.sleep(0.01)\n"
              "    print('not interrupted')\n"
              "m.app.command('boom')(boom)\nsys.exit(m.run(['boom']))\n")
    result = subprocess.run([sys.executable, "-c", source], capture_output=True, text=True,
                            env=env(), timeout=120)
    assert result.returncode == code, (result.returncode, result.stderr)
    assert "not interrupted" not in result.stdout
    assert "aborted" in result.stderr
    assert "Traceback" not in result.stderr and "Exception ignored" not in result.stderr


def test_internal_error_is_one_line() -> None:
    # The last resort: an exception no code path expects is one line and code 70, not a
    # traceback (the fuzz tests assert that no input reaches it).
    code = ("import sys; import webtension.cli.main as m\n"
            "def boom():\n    raise RuntimeError('boom')\n"
            "m.app.command('boom')(boom)\nsys.exit(m.run(['boom']))\n")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            env=env(), timeout=120)
    assert result.returncode == 70
    assert "Traceback" not in result.stderr
    assert "internal error RuntimeError: boom" in result.stderr
