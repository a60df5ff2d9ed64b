"""Entry point of the ``webtension`` command line.

Each command group lives in its own module under ``webtension.cli`` and exposes
``register(app)``; this module only assembles them and decides the exit code (see
:data:`EXIT_CODES`): 0 success, 1 a run that diverged or an experiment that failed, 2 bad input
(one line on stderr naming the field), 130 interrupted by Ctrl-C and 143 by SIGTERM (``aborted``
printed), 70 an internal error (a bug: one line, the traceback only with ``WEBTENSION_DEBUG=1``).
"""

from __future__ import annotations

# Nothing is imported before the signal guard below but ``_signal``, the C module Python
# itself loaded at start-up (so importing it runs no code). ``signal`` builds its enums in
# Python, and a Ctrl-C that landed there, before the guard, gave Python's own
# KeyboardInterrupt traceback from inside this module (as ``traceback``'s imports of
# ``linecache`` and ``tokenize`` did before).
import _signal

#: Signals received while this module imports the commands (Ctrl-C right after start): recorded
#: here and answered by :func:`run` with exit code 130/143, instead of a KeyboardInterrupt
#: traceback from the middle of an import.
_received: list[int] = []


def _record(signum: int, _frame: object) -> None:
    _received.append(signum)


def _swap_handlers(handler: object) -> dict[int, object]:
    # A signal the parent ignores (SIGINT for a job a script starts with ``&``; ``nohup``'s
    # SIGHUP) stays ignored, as Python itself leaves it at start-up: taking it over here would
    # make the same signal ignored for the first 50 ms and an abort afterwards.
    previous: dict[int, object] = {}
    for sig in (_signal.SIGINT, _signal.SIGTERM):
        if _signal.getsignal(sig) == _signal.SIG_IGN:
            continue
        try:
            previous[sig] = _signal.signal(sig, handler)  # type: ignore[arg-type]
        except (ValueError, OSError, TypeError):  # not the main thread: keep the default
            pass
    return previous


_IMPORT_HANDLERS = _swap_handlers(_record)

import _thread  # noqa: E402 - after the import-time signal guard
import importlib  # noqa: E402
import os  # noqa: E402
import signal  # noqa: E402
import sys  # noqa: E402
import threading  # noqa: E402
import time  # noqa: E402
import traceback  # noqa: E402
from types import FrameType  # noqa: E402
from typing import Any  # noqa: E402

import typer  # noqa: E402
from typer.core import TyperGroup  # noqa: E402

from webtension.core import interrupts  # noqa: E402
from webtension.errors import ComputationFailedError, WebtensionError  # noqa: E402


def _exception_classes() -> tuple[tuple[type[BaseException], ...], ...]:
    """Exit, abort and usage-error classes of typer and of whichever click it runs on.

    Newer typer ships its own copy of click (and does not install click); older typer uses
    click itself. Catch the classes of both, importing only what is there.
    """
    exits: list[type[BaseException]] = [typer.Exit]
    aborts: list[type[BaseException]] = [typer.Abort]
    errors: list[type[BaseException]] = []
    for module_name in ("typer._click.exceptions", "click.exceptions"):
        try:
            module = importlib.import_module(module_name)
        except ImportError:
            continue
        for names, target in ((("Exit",), exits), (("Abort",), aborts),
                              (("ClickException",), errors)):
            for name in names:
                cls = getattr(module, name, None)
                if isinstance(cls, type) and issubclass(cls, BaseException):
                    target.append(cls)
    return tuple(exits), tuple(aborts), tuple(errors)


_EXIT, _ABORT, _CLICK_ERROR = _exception_classes()

#: Command modules, in the order their commands appear in ``webtension --help``.
COMMAND_MODULES = [
    "webtension.cli.analyze",
    "webtension.cli.simulate",
    "webtension.cli.lines",
    "webtension.cli.fft",
    "webtension.cli.design",
    "webtension.cli.sweep",
    "webtension.cli.reproduce",
    "webtension.cli.compare",
    "webtension.cli.app",
    "webtension.cli.export",
    "webtension.cli.opcua",
]

class _LazyGroup(TyperGroup):
    """The top-level group: a command's module is imported when that command is looked up.

    ``webtension simulate ...`` imports :mod:`webtension.cli.simulate` only (not the OPC UA,
    sweep or report commands and what they import); ``webtension --help`` looks every command
    up, so it imports them all. The command of module ``webtension.cli.X`` is named ``X``.
    """

    def list_commands(self, ctx: Any) -> list[str]:
        eager = list(super().list_commands(ctx))
        return eager + [name for name in _LAZY_COMMANDS if name not in eager]

    def get_command(self, ctx: Any, cmd_name: str) -> Any:
        if cmd_name not in self.commands and cmd_name in _LAZY_COMMANDS:
            self.add_command(_load_command(cmd_name), cmd_name)
        return super().get_command(ctx, cmd_name)


def _load_command(name: str) -> Any:
    """The click command (or group) that ``webtension.cli.<name>.register`` defines.

    Built once per process and reused by later runs (``run`` called again in process: the
    fuzz tests, a notebook): ``register`` adds its subcommands to module-level Typer apps,
    so calling it again would append them once more, and each run would convert every copy
    (a run took 0.04 s, after 120 runs 0.8 s).
    """
    if name not in _BUILT:
        holder = typer.Typer(add_completion=False, pretty_exceptions_enable=False)
        importlib.import_module(_LAZY_COMMANDS[name]).register(holder)
        from webtension.cli._options import plain_numbers

        built = plain_numbers(typer.main.get_command(holder))
        commands = getattr(built, "commands", None)  # a group holding it, or the command
        _BUILT[name] = commands[name] if commands is not None and name in commands else built
    return _BUILT[name]


#: Command name -> its built click command (see :func:`_load_command`).
_BUILT: dict[str, Any] = {}


#: Command name -> module, in ``--help`` order (``webtension.cli.X`` registers command ``X``).
_LAZY_COMMANDS = {module.rsplit(".", 1)[1]: module for module in COMMAND_MODULES}

app = typer.Typer(
    cls=_LazyGroup,
    name="webtension",
    help="Web-tension control for roll-to-roll lines: dancer models, simulation, control, "
    "design. Plain numbers are SI; strings with units ('56 fpm', '8.2 lbf') are converted.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


def _show_version(value: bool) -> None:
    if value:
        from webtension.core.version import __version__

        typer.echo(f"webtension {__version__}")
        raise typer.Exit()


# The callback makes typer build a group before any command is registered (they load
# lazily); its help is the Typer's. It also holds the options of ``webtension`` itself.
@app.callback()
def _root(
    version: bool = typer.Option(False, "--version", is_eager=True, callback=_show_version,
                                 help="Print the version and exit."),
    verbose: bool = typer.Option(False, "--verbose", "-v",
                                 help="Log progress: kernel compiles, sweep chunks, server "
                                 "requests (stderr)."),
) -> None:
    from webtension.core.log import configure_cli_logging

    configure_cli_logging(verbose)


for _sig, _handler in _IMPORT_HANDLERS.items():
    signal.signal(_sig, _handler)  # type: ignore[arg-type]


#: The exit codes of ``webtension``, documented in the README.
EXIT_CODES: dict[int, str] = {
    0: "success",
    1: "a run that diverged or an experiment that failed (the output says which)",
    2: "bad input: one line on stderr naming the field, the value and what is allowed",
    70: "internal error (a bug in webtension): one line; WEBTENSION_DEBUG=1 shows the traceback",
    130: "interrupted by Ctrl-C (SIGINT); 'aborted' printed, previous outputs left untouched",
    143: "stopped by SIGTERM; 'aborted' printed, previous outputs left untouched",
    141: "the reader of stdout went away (| head -1): output cut short, nothing printed",
}


#: Set while a swallowed KeyboardInterrupt is being delivered again (see :func:`_unraisable`).
_redelivering: list[bool] = []


def _on_signal(signum: int, _frame: FrameType | None) -> None:
    """First SIGINT/SIGTERM: unwind (cleanup runs, workers stop); a second one: leave now."""
    if _redelivering:
        if _inside_hook(_frame):
            _deliver_later(signum)  # still in the hook (or the thread start it waits on)
            return
        _redelivering.clear()
        raise KeyboardInterrupt
    if _received:
        print("aborted", file=sys.stderr, flush=True)
        os._exit(128 + _received[0])
    _received.append(signum)
    # Also a state, not only an exception: C code that clears every error (hasattr over a
    # lazy module, a dict lookup) can drop the KeyboardInterrupt; the commit of any output and
    # every wait for a worker check this (webtension.core.interrupts).
    interrupts.note(signum)
    raise KeyboardInterrupt


def _unraisable(hook_args: Any) -> None:
    """Deliver again a KeyboardInterrupt that Python swallowed; other errors as before.

    A signal handler runs wherever the main thread is, also inside a weakref callback (the
    import system's module locks have one) or a ``__del__``. Python cannot raise from there:
    it prints "Exception ignored in ..." with a traceback and goes on, and the interrupted run
    would finish before exiting 130/143 (seen in CI: a SIGTERM 0.25 s after start landed in
    ``importlib._bootstrap``'s lock callback). Instead, say nothing and simulate the same
    signal again from another thread, a moment later; the main thread raises it once it is back
    in ordinary code (if it lands in such a callback again, this repeats).

    Any other error of a finalizer after a signal is its consequence and is not printed: an
    object the signal left half-built fails in its ``__del__`` (seen in CI: SIGINT during a
    numba compilation, then llvmlite's ``ObjectRef.__del__``: "AttributeError: 'ValueRef'
    object has no attribute '_as_parameter_'" with a traceback above "aborted"). Without a
    signal every unraisable error is printed as before.
    """
    if isinstance(hook_args.exc_value, KeyboardInterrupt) and _received:
        _redelivering[:] = [True]
        _deliver_later(_received[0])
        return
    if _received or interrupts.pending() is not None:
        return  # the aborting run's half-built objects; "aborted" is the message
    _PREVIOUS_UNRAISABLE[0](hook_args)


def _quiet_finalizers(hook_args: Any) -> None:
    """``sys.unraisablehook`` for the exit of a run a signal aborted (see :func:`_unraisable`):
    the half-built objects it left are collected at interpreter shutdown."""
    del hook_args  # the process exits 130/143 with "aborted"; nothing more to say


def _inside_hook(frame: FrameType | None) -> bool:
    """Whether ``frame`` runs inside :func:`_unraisable` (which cannot raise either)."""
    while frame is not None:
        if frame.f_code is _unraisable.__code__:
            return True
        frame = frame.f_back
    return False


def _deliver_later(signum: int) -> None:
    def later() -> None:
        time.sleep(0.001)  # let the main thread leave the callback that swallowed the first
        if _redelivering:  # run() has not returned meanwhile (it clears the flag)
            # Simulated, so it ends no blocking wait there: the waits for workers poll
            # (webtension.core.interrupts.wait_for) and see it within their poll interval.
            _thread.interrupt_main(signal.Signals(signum))

    threading.Thread(target=later, name="webtension-redeliver-signal", daemon=True).start()


_PREVIOUS_UNRAISABLE = [sys.unraisablehook]


def _interrupted() -> int:
    print("aborted", file=sys.stderr, flush=True)
    return 128 + (_received[0] if _received else signal.SIGINT)


def _one_line(exc: BaseException) -> str:
    return (str(exc).strip().splitlines() or [""])[0]


def _os_error(exc: OSError) -> str:
    """An :class:`OSError` no writer named, in words: the path and the cause."""
    from webtension.io.atomic import WRITE_ERRNOS, output_error

    if exc.filename is None:
        if exc.errno in WRITE_ERRNOS:  # stdout on /dev/full, a full pipe buffer's disk
            return f"cannot write the output (stdout): {exc.strerror}"
        return f"{type(exc).__name__}: {_one_line(exc)}"
    if exc.errno in WRITE_ERRNOS:
        return str(output_error(exc, os.fsdecode(exc.filename)))
    reason = str(output_error(exc, "")).split(": ", 1)[1]  # the same words as a write's
    return f"cannot access {os.fsdecode(exc.filename)}: {reason}"


def run(argv: list[str] | None = None) -> int:
    """Run the CLI and return its exit code (see :data:`EXIT_CODES`) instead of exiting.

    Parameters
    ----------
    argv : list of str, optional
        Arguments after ``webtension``; default ``sys.argv[1:]``.

    Returns
    -------
    int
        The exit code.
    """
    previous = _swap_handlers(_on_signal)
    if _received:  # interrupted while the commands were imported
        _received[:] = _received[:1]
        code = _interrupted()
        _received.clear()
        return code
    _PREVIOUS_UNRAISABLE[0] = sys.unraisablehook
    sys.unraisablehook = _unraisable
    try:
        return _run(argv)
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)  # type: ignore[arg-type]
        sys.unraisablehook = _PREVIOUS_UNRAISABLE[0]
        _received.clear()
        _redelivering.clear()
        interrupts.clear()


def _run(argv: list[str] | None) -> int:
    try:
        code = app(args=argv, standalone_mode=False)
    except _EXIT as exc:
        code = getattr(exc, "exit_code", 0)
    except _ABORT:
        return _interrupted()
    except KeyboardInterrupt:
        return _interrupted()
    except BaseException as exc:  # noqa: BLE001 - every other way out, in words
        if _signalled() and not isinstance(exc, SystemExit):
            # A library that caught our KeyboardInterrupt and raised its own error instead
            # (numba's dispatcher answers one with a TypeError): the signal is the cause.
            return _interrupted()
        return _failed(exc)
    if _signalled() or code == 130:
        # A signal that reached us, even one some library swallowed on its way up, is never
        # an exit 0.
        return _interrupted()
    if not isinstance(code, int) or isinstance(code, bool):
        return 0
    return code


def _signalled() -> bool:
    """Whether a SIGINT/SIGTERM reached this process during the command."""
    return bool(_received) or interrupts.pending() is not None


def _failed(exc: BaseException) -> int:
    """The exit code of a command that raised ``exc``, its one line said on stderr."""
    try:
        raise exc
    except _CLICK_ERROR as exc:
        exc.show()  # type: ignore[attr-defined]
        code = getattr(exc, "exit_code", 2)
        return 2 if code in (1, 2) else int(code)
    except ComputationFailedError as exc:
        print(f"failed: {exc}", file=sys.stderr)
        return 1
    except WebtensionError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        return _pipe_closed()
    except SystemExit as exc:
        # click answers a broken pipe (EPIPE) itself: it wraps stdout in a PacifyFlushWrapper
        # and exits 1 (inside its ``except OSError``), which would read as "the run failed".
        if isinstance(exc.__context__, BrokenPipeError):
            return _pipe_closed()
        return exc.code if isinstance(exc.code, int) else 1
    except OSError as exc:
        print(f"error: {_os_error(exc)}", file=sys.stderr)
        return 2
    except (ValueError, ImportError) as exc:
        # A library error we did not anticipate: still one line, never a traceback.
        print(f"error: {type(exc).__name__}: {_one_line(exc)}", file=sys.stderr)
        return 2
    except Exception as exc:  # noqa: BLE001 - the last resort: a bug, said in one line
        if os.environ.get("WEBTENSION_DEBUG"):
            traceback.print_exc()
        print(f"error: internal error {type(exc).__name__}: {_one_line(exc)} (a bug in "
              "webtension; WEBTENSION_DEBUG=1 shows the traceback)", file=sys.stderr)
        return 70


def main(argv: list[str] | None = None) -> None:
    """Run the CLI and exit with its code (see :data:`EXIT_CODES`).

    Parameters
    ----------
    argv : list of str, optional
        Arguments after ``webtension``; default ``sys.argv[1:]``.
    """
    if sys.stdout is None:  # started with stdout closed (``webtension ... >&-``)
        if sys.stderr is not None:
            print("error: cannot write the output: stdout is closed", file=sys.stderr)
        sys.exit(2)
    _ascii_fallbacks()
    try:
        code = run(argv)
        if code in (128 + signal.SIGINT, 128 + signal.SIGTERM):
            sys.unraisablehook = _quiet_finalizers
        sys.stdout.flush()
    except BrokenPipeError:
        code = _pipe_closed()
    except OSError as exc:  # /dev/full: the output could not be written
        _quiet_stdout()
        print(f"error: cannot write the output (stdout): {exc.strerror}", file=sys.stderr)
        code = 2
    sys.exit(code)


#: Plain-ASCII spellings of the symbols webtension prints, for an output encoding that lacks
#: them (``PYTHONIOENCODING=ascii``, a cp1252 console): ``√`` is ``sqrt``, never a crash.
ASCII_FALLBACKS = {"\u221a": "sqrt", "\u00b5": "u", "\u03bc": "u", "\u00b1": "+/-",
                   "\u2264": "<=", "\u2265": ">=", "\u00b0": " deg", "\u00b7": "*",
                   "\u2212": "-", "\u00d7": "x", "\u00b2": "^2", "\u00b3": "^3",
                   "\u2248": "~", "\u2192": "->", "\u2013": "-", "\u2014": "--",
                   "\u03c9": "omega", "\u03b6": "zeta", "\u03c4": "tau", "\u0394": "delta",
                   "\u2026": "...", "\u2030": " per mille", "\u00bd": "1/2"}


def _fallback(error: UnicodeError) -> tuple[str, int]:
    """Codec error handler: each unencodable character as its ASCII spelling (else ``?``)."""
    assert isinstance(error, UnicodeEncodeError)
    bad = error.object[error.start:error.end]
    return "".join(ASCII_FALLBACKS.get(c, "?") for c in bad), error.end


def _ascii_fallbacks() -> None:
    """Make stdout and stderr write the ASCII spelling of what their encoding cannot hold."""
    import codecs

    codecs.register_error("webtension-ascii", _fallback)
    for stream in (sys.stdout, sys.stderr):
        reconfigure = getattr(stream, "reconfigure", None)
        if reconfigure is not None and (getattr(stream, "errors", "") or "strict") == "strict":
            try:
                reconfigure(errors="webtension-ascii")
            except (ValueError, OSError):  # a stream that cannot change: left as it is
                pass


def _quiet_stdout() -> None:
    """Point stdout at /dev/null, so the interpreter's final flush raises nothing more."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError, AttributeError):
        pass


def _pipe_closed() -> int:
    """Exit code when the reader of stdout went away (``| head -1``): 141, like a Unix tool.

    The reader chose to stop reading; nothing else went wrong, so nothing is printed.
    """
    _quiet_stdout()
    return 128 + int(getattr(signal, "SIGPIPE", 13))
