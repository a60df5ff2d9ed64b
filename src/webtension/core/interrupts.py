"""A received SIGINT or SIGTERM as a state every layer can check, not only as an exception.

The command line's handler (:mod:`webtension.cli.main`) raises :class:`KeyboardInterrupt`
wherever the main thread happens to be. Python does not always let that exception through:

- C code that clears every error drops it silently: ``PyObject_HasAttr`` over a module's
  ``__getattr__`` (the lazy loaders of scipy and of webtension), a dict lookup whose ``__eq__``
  runs Python code, and more; a ``__del__`` or a weakref callback prints and drops it;
- a signal the kernel hands to another thread (a progress display's refresh thread, a process
  pool's manager and feeder threads, BLAS threads) does not wake a main thread blocked in a
  lock wait such as ``future.result()``: the handler runs only when that wait ends, many seconds
  later, and by then the run may be writing its report.

Both were seen: a ``reproduce`` that wrote its whole report after a Ctrl-C and then exited 130,
and one that exited 143 seventeen seconds after SIGTERM. So the handler also records the signal
here (:func:`note`), and the places that commit work or wait for other processes check it
(:func:`check`, :func:`wait_for`): an interrupted command never commits its output, and a
wait returns to Python code at least every :data:`POLL_S`. Library use without the command
line never records anything, so nothing changes there.

Examples
--------
>>> clear()
>>> check()  # nothing received: returns
>>> note(2)
>>> try:
...     check()
... except Interrupted as exc:
...     print(exc.signum)
2
>>> clear()
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

__all__ = ["POLL_S", "Interrupted", "check", "clear", "deferred", "note", "pending", "wait_for"]

#: Longest time a wait of :func:`wait_for` stays in C code before it checks for a signal, s.
POLL_S = 0.2

#: The first signal received and not yet answered (empty: none).
_pending: list[int] = []


class Interrupted(KeyboardInterrupt):
    """A recorded signal, raised again where it had been lost.

    Parameters
    ----------
    signum : int
        The signal (``signal.SIGINT`` or ``signal.SIGTERM``).
    """

    def __init__(self, signum: int) -> None:
        super().__init__(f"signal {signum}")
        self.signum = int(signum)


def note(signum: int) -> None:
    """Record that ``signum`` arrived (the first one counts).

    Parameters
    ----------
    signum : int
        The signal number.

    See Also
    --------
    check : raise it where work would otherwise go on
    """
    if not _pending:
        _pending.append(int(signum))


def pending() -> int | None:
    """The recorded signal, or None.

    Returns
    -------
    int or None
    """
    return _pending[0] if _pending else None


def clear() -> None:
    """Forget the recorded signal (the command that received it has answered it)."""
    _pending.clear()


def check() -> None:
    """Raise :class:`Interrupted` if a signal was recorded; otherwise return.

    Called before output is committed and between units of work, so an interrupt that Python
    lost on its way up still stops the command there.

    Raises
    ------
    Interrupted
        If :func:`note` recorded a signal since the last :func:`clear`.
    """
    if _pending:
        raise Interrupted(_pending[0])


def wait_for(ready: Callable[[float], Any], poll_s: float = POLL_S) -> Any:
    """Call ``ready(timeout)`` until it returns something other than None, checking between.

    A wait that never returns to Python code cannot run a signal handler when the signal went
    to another thread; this one does every ``poll_s``.

    Parameters
    ----------
    ready : callable
        ``ready(timeout)``: waits at most ``timeout`` seconds; None when nothing is ready yet.
    poll_s : float
        Longest wait per call, s.

    Returns
    -------
    object
        The first value ``ready`` returned that is not None.

    Raises
    ------
    Interrupted
        If a signal was recorded meanwhile.

    Examples
    --------
    >>> import concurrent.futures
    >>> with concurrent.futures.ThreadPoolExecutor(1) as pool:
    ...     future = pool.submit(sum, [1, 2])
    ...     _ = wait_for(lambda t: concurrent.futures.wait([future], t).done or None)
    ...     print(future.result())
    3
    """
    while True:
        check()
        value = ready(poll_s)
        if value is not None:
            check()
            return value


@contextmanager
def deferred(block: tuple[int, ...] = (signal.SIGINT, signal.SIGTERM)) -> Iterator[None]:
    """Hold back SIGINT and SIGTERM for the duration (main thread); deliver them after.

    Used around the final moves of outputs and around starting a worker process, so a signal
    cannot land between two steps that belong together. Blocking the signals in this thread is
    not enough: the kernel then hands them to another thread, and Python still runs the handler
    here at the next bytecode. So the handlers are replaced by a recorder too, and a signal
    that came meanwhile goes to the real handler at the end.

    Parameters
    ----------
    block : tuple of int
        Signals also blocked in this thread's mask (a process started meanwhile inherits the
        mask: block only what it ignores anyway, so that it can still be terminated).

    Yields
    ------
    None
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    held: list[int] = []

    def hold(signum: int, _frame: Any) -> None:
        held.append(signum)

    previous: dict[int, Any] = {}
    mask: Any = getattr(signal, "pthread_sigmask", None)
    old = None
    try:
        # Inside the try: signal.signal() first runs a pending handler, which may raise;
        # the handlers swapped so far are put back all the same.
        for sig in (signal.SIGINT, signal.SIGTERM):
            try:
                previous[sig] = signal.signal(sig, hold)
            except (ValueError, OSError, TypeError):  # pragma: no cover - no signals here
                pass
        old = mask(signal.SIG_BLOCK, set(block)) if mask is not None and block else None
        yield
    finally:
        if old is not None:
            mask(signal.SIG_SETMASK, old)  # a blocked signal now reaches ``hold``
        for number, handler in previous.items():
            signal.signal(number, handler)
        if held:
            _deliver(held[0], previous.get(held[0]))


def _deliver(signum: int, handler: Any) -> None:
    """Give a held signal to the handler it would have reached."""
    if callable(handler):
        handler(signum, None)
    elif handler == signal.SIG_DFL:
        signal.raise_signal(signum)
