"""A signal whose KeyboardInterrupt Python lost or held back still stops the command (issue 21).

The late-report defect of ``reproduce``: the handler raises KeyboardInterrupt wherever the main
thread is; C code that clears every error (``PyObject_HasAttr`` over a lazy module, a dict
lookup) can drop it, and a signal the kernel gives to another thread does not end a blocking
wait in the main one. The run then went on and wrote its whole report (exit 130 after it) or
answered only when the wait ended (exit 143 seconds late). Now the signal is also a recorded
state (``webtension.core.interrupts``) that the commit of every output and every wait for a
worker check; these tests model each way of losing it.
"""

from __future__ import annotations

import concurrent.futures
import signal
import sys
import threading
from pathlib import Path

import pytest

from webtension.core import interrupts
from webtension.io.atomic import atomic_directory, atomic_files, write_text_atomic


@pytest.fixture(autouse=True)
def _no_recorded_signal() -> object:
    interrupts.clear()
    yield
    interrupts.clear()


def _leftovers(parent: Path) -> list[str]:
    return sorted(p.name for p in parent.iterdir() if ".new-" in p.name or ".tmp" in p.name)


def test_a_recorded_signal_stops_every_commit(tmp_path: Path) -> None:
    interrupts.note(signal.SIGTERM)
    with pytest.raises(interrupts.Interrupted) as caught:
        with atomic_directory(tmp_path / "report") as work:
            (work / "summary.json").write_text("{}")
    assert caught.value.signum == signal.SIGTERM
    with pytest.raises(interrupts.Interrupted):
        write_text_atomic(tmp_path / "one.txt", "x")
    with pytest.raises(interrupts.Interrupted):
        with atomic_files() as staging:
            staging.path(tmp_path / "a.csv").write_text("t\n")
    assert sorted(p.name for p in tmp_path.iterdir()) == []  # nothing committed, no staging


def test_without_a_signal_the_commit_goes_through(tmp_path: Path) -> None:
    with atomic_directory(tmp_path / "report") as work:
        (work / "summary.json").write_text("{}")
    assert (tmp_path / "report" / "summary.json").read_text() == "{}"
    assert _leftovers(tmp_path) == []


def test_deferred_holds_a_signal_even_with_other_threads_and_delivers_it_after() -> None:
    # A second thread that accepts signals: the kernel hands it a signal the main thread
    # blocks, and Python would still run the handler in the main thread mid-block.
    stop = threading.Event()
    other = threading.Thread(target=stop.wait, daemon=True)
    other.start()
    steps: list[str] = []

    def handler(signum: int, _frame: object) -> None:
        steps.append(f"handler {signum}")
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        with pytest.raises(KeyboardInterrupt):
            with interrupts.deferred():
                signal.raise_signal(signal.SIGTERM)
                for _ in range(10_000):  # bytecode: where the handler would have run
                    pass
                steps.append("body done")
    finally:
        signal.signal(signal.SIGTERM, previous)
        stop.set()
    assert steps == ["body done", f"handler {signal.SIGTERM}"]


def test_a_wait_for_a_worker_sees_a_signal_recorded_meanwhile() -> None:
    never = threading.Event()
    calls = [0]

    def ready(timeout: float) -> object:
        calls[0] += 1
        if calls[0] == 3:  # the handler ran (in another thread's stead) while we waited
            interrupts.note(signal.SIGINT)
        never.wait(min(timeout, 0.01))
        return True if calls[0] >= 10 else None  # "finished" only much later

    with pytest.raises(interrupts.Interrupted):
        interrupts.wait_for(ready, poll_s=0.01)
    assert calls[0] == 3


def test_a_pool_wait_returns_its_result_when_nothing_is_received() -> None:
    with concurrent.futures.ThreadPoolExecutor(1) as pool:
        future = pool.submit(sum, [1, 2, 3])
        done = interrupts.wait_for(lambda t: concurrent.futures.wait([future], t).done or None)
    assert [f.result() for f in done] == [6]


def test_simulate_whose_interrupt_a_library_swallowed_writes_nothing(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    """End to end in process: the handler runs inside library code that drops the exception."""
    import webtension.sim as sim
    from webtension.cli import main as cli_main

    real = sim.simulate

    def simulate_then_lose_a_ctrl_c(*args: object, **kwargs: object) -> object:
        result = real(*args, **kwargs)
        try:  # what PyObject_HasAttr or a __del__ does to a KeyboardInterrupt
            cli_main._on_signal(signal.SIGINT, None)
        except KeyboardInterrupt:
            pass
        return result

    monkeypatch.setattr(sim, "simulate", simulate_then_lose_a_ctrl_c)
    out = tmp_path / "out"
    code = cli_main.run(["simulate", "osu", "--duration", "2", "--no-progress", "--format",
                         "csv", "--out", str(out)])
    assert code == 130
    assert "aborted" in capsys.readouterr().err
    assert not out.exists() and _leftovers(tmp_path) == []
    assert interrupts.pending() is None  # answered: the next in-process run starts clean


def test_an_interrupt_a_library_turned_into_another_error_exits_as_interrupted(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    """numba's dispatcher, hit by Ctrl-C while it resolves a call, raised ``TypeError:
    _get_wrapper_address() missing 1 required positional argument`` in place of the
    KeyboardInterrupt (a CI run: exit 70, "internal error"). The signal is the cause."""
    import webtension.sim as sim
    from webtension.cli import main as cli_main

    def interrupted_inside_a_library(*args: object, **kwargs: object) -> object:
        try:
            cli_main._on_signal(signal.SIGINT, None)
        except KeyboardInterrupt:
            raise TypeError("_get_wrapper_address() missing 1 required positional argument: "
                            "'sig'") from None
        raise AssertionError("the handler raises")

    monkeypatch.setattr(sim, "simulate", interrupted_inside_a_library)
    out = tmp_path / "out"
    code = cli_main.run(["simulate", "osu", "--duration", "2", "--no-progress", "--format",
                         "csv", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 130, err
    assert "aborted" in err and "internal error" not in err
    assert not out.exists() and _leftovers(tmp_path) == []


def test_without_a_signal_a_library_error_is_still_an_internal_error(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    import webtension.sim as sim
    from webtension.cli import main as cli_main

    def broken(*args: object, **kwargs: object) -> object:
        raise TypeError("a bug")

    monkeypatch.setattr(sim, "simulate", broken)
    code = cli_main.run(["simulate", "osu", "--duration", "2", "--no-progress", "--format",
                         "csv", "--out", str(tmp_path / "out")])
    assert code == 70
    assert "internal error TypeError: a bug" in capsys.readouterr().err


class _HookArgs:
    """What Python passes ``sys.unraisablehook`` (the fields the hooks read)."""

    def __init__(self, exc: BaseException) -> None:
        self.exc_type, self.exc_value, self.exc_traceback = type(exc), exc, None
        self.err_msg, self.object = "Exception ignored in", None


def test_a_finalizer_failing_after_a_signal_is_not_printed(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """CI: SIGINT during a numba compilation, then llvmlite's ``ObjectRef.__del__`` failed on
    the half-built object and Python printed its traceback above "aborted"."""
    from webtension.cli import main as cli_main

    seen: list[BaseException] = []
    monkeypatch.setattr(cli_main, "_PREVIOUS_UNRAISABLE", [lambda a: seen.append(a.exc_value)])
    broken = AttributeError("'ValueRef' object has no attribute '_as_parameter_'")
    monkeypatch.setattr(cli_main, "_received", [signal.SIGINT])
    cli_main._unraisable(_HookArgs(broken))
    assert seen == []
    monkeypatch.setattr(cli_main, "_received", [])
    cli_main._unraisable(_HookArgs(broken))  # without a signal: printed as before
    assert seen == [broken]


@pytest.mark.parametrize(("code", "quiet"), [(130, True), (143, True), (0, False), (70, False)])
def test_an_aborted_run_exits_with_finalizers_quiet(monkeypatch: pytest.MonkeyPatch,
                                                    code: int, quiet: bool) -> None:
    from webtension.cli import main as cli_main

    monkeypatch.setattr(cli_main, "run", lambda argv=None: code)
    monkeypatch.setattr(sys, "unraisablehook", sys.unraisablehook)  # put back after the test
    with pytest.raises(SystemExit) as exited:
        cli_main.main([])
    assert exited.value.code == code
    assert (sys.unraisablehook is cli_main._quiet_finalizers) is quiet
