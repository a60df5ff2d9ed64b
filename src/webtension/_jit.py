"""Optional compilation with numba, behind a plain-numpy fallback that gives the same results.

``njit`` compiles with numba when it is installed and ``WEBTENSION_NO_NUMBA`` does not ask for
the fallback; otherwise it returns the Python function unchanged.

``WEBTENSION_NO_NUMBA`` takes only the values of :data:`NO_NUMBA_VALUES`: unset, ``""`` or
``"0"`` compile with numba (when installed); ``"1"`` runs the Python fallback. Any other value
stops the import with a one-line :class:`~webtension.errors.ParameterError` naming the variable
and the allowed values (a typo such as ``"yes"`` or ``"false"`` must not silently pick a path).

Kernels are written once, in the subset of Python that numba compiles, so both paths run the
same code.

What webtension changes inside numba to start faster (the ``webtension`` command's lean import,
:func:`fast_flags`) lives in :mod:`webtension._numba_tweaks`, which applies it only to the numba
versions it was tested on and not at all with ``WEBTENSION_NUMBA_TWEAKS=0``.
"""

from __future__ import annotations

import contextlib
import gc
import os
from collections.abc import Callable, Iterator, Sequence
from typing import Any, TypeVar

# The start-up tweaks of numba's internals live in one private module with the numba versions
# they were tested on and their own switch (WEBTENSION_NUMBA_TWEAKS=0 turns them off).
from webtension._numba_tweaks import TWEAK_VALUES, fast_flags, import_numba, tweaks_requested

F = TypeVar("F", bound=Callable[..., Any])

__all__ = ["HAVE_NUMBA", "NO_NUMBA", "NO_NUMBA_VALUES", "TWEAK_VALUES", "drop_stale_cache",
           "fast_flags", "gc_paused", "inline_always", "njit", "njit_specializing", "njit_tracking",
           "python_function", "tweaks_requested"]

#: Allowed values of ``WEBTENSION_NO_NUMBA`` -> whether the Python fallback is used.
NO_NUMBA_VALUES: dict[str, bool] = {"": False, "0": False, "1": True}


def _fallback_requested() -> bool:
    """Whether ``WEBTENSION_NO_NUMBA`` asks for the Python fallback (refusing other values)."""
    raw = os.environ.get("WEBTENSION_NO_NUMBA", "")
    if raw.strip() not in NO_NUMBA_VALUES:
        from webtension.errors import ParameterError

        raise ParameterError("WEBTENSION_NO_NUMBA", raw, "unset, '' or '0' (compile with numba) "
                             "or '1' (pure-Python fallback)", "environment")
    return NO_NUMBA_VALUES[raw.strip()]


NO_NUMBA = _fallback_requested()

_numba: Any
try:  # pragma: no cover - depends on the environment
    if NO_NUMBA:
        raise ImportError("disabled by WEBTENSION_NO_NUMBA=1")
    _numba = import_numba()

    HAVE_NUMBA = True
except ImportError:  # pragma: no cover
    _numba = None
    HAVE_NUMBA = False


def njit(func: F) -> F:
    """Compile ``func`` in nopython mode (cached) when numba is available, else return it."""
    if _numba is None:
        return func
    compiled: F = _numba.njit(cache=True, fastmath=False, error_model="numpy")(func)
    return compiled


def njit_specializing(func: F) -> F:
    """Compile ``func`` like :func:`njit`, but without numba's on-disk cache.

    For loops that take a compiled controller step as an argument and specialise on it:
    numba's cache index pickles the dispatcher type of every step it has seen, and a step that
    no longer exists in the reading process (a kernel defined in a test, a closure) makes every
    later save fail with ``ReferenceError: underlying object has vanished``. Such loops compile
    once per process and controller type instead (about 2 s).
    """
    if _numba is None:
        return func
    compiled: F = _numba.njit(cache=False, fastmath=False)(func)
    return compiled


def njit_tracking(*sources: str) -> Callable[[F], F]:
    """:func:`njit` for a kernel that calls compiled functions of the files ``sources``.

    numba's on-disk cache of a kernel is keyed on the timestamp of the kernel's own file, but
    the cached machine code contains the compiled callees and the module constants they read
    (the controllers call the safeguards of ``control/robust.py`` and index its common
    parameter block). A change there left every controller's cached step stale: after the
    common block grew by one entry, a cached step read and wrote its state at the old offsets
    and corrupted the heap ("double free or corruption"). The decorator drops the kernel's
    cache entries whenever one of ``sources`` changed (:func:`drop_stale_cache`) before
    compiling as :func:`njit` does.

    Parameters
    ----------
    *sources : str
        Paths of the source files whose compiled functions or constants the kernel uses.

    Returns
    -------
    callable
        The decorator.
    """
    def decorate(func: F) -> F:
        if _numba is not None:
            module = func.__module__.rsplit(".", 1)[-1]
            prefix = f"{module}.{func.__qualname__.replace('<locals>', 'locals')}"
            drop_stale_cache(func, prefix, sources)
        return njit(func)

    return decorate


def python_function(func: Callable[..., Any]) -> Callable[..., Any]:
    """The pure-Python version of a function returned by :func:`njit`."""
    return getattr(func, "py_func", func)


def inline_always(func: F) -> F:
    """Register ``func`` to be compiled inside the kernels that call it, inlined by LLVM.

    The physics kernel calls the actuators once per evaluation, and the loop the physics'
    parts once per stage; an ordinary call passes every array as an exploded struct and costs
    more than the callee's arithmetic. The function is compiled on its own when a compiled
    caller is typed (``forceinline`` marks it always-inline for LLVM) and without numba's
    reference counting (``_nrt=False``): it must not allocate arrays, and its array arguments
    then cost no atomic increments and decrements. numba's own IR-level inlining
    (``inline="always"``) gave the same machine code with reference counting, and cost more to
    compile: it copies the callee's IR block by block, each copy carrying the callee's whole
    scope (seconds for the physics kernel).

    It is registered as numba's ``register_jitable`` (an overload of itself): compiled code
    gets a build without the CPython and C entry points, which only a call from Python uses
    (and their code cost about 1 s of a first ``simulate fife``'s compile, ten functions
    with up to nine array arguments each), while a call from Python runs the Python function
    itself. A numba dispatcher compiled without its CPython entry point instead crashed the
    interpreter when Python called it (the Python body of a kernel calling these parts, as
    ``tests/test_sim_physics.py`` does). It is not cached on disk on its own: the compiled
    kernels that inline it are. Without numba (or with ``WEBTENSION_NO_NUMBA``) the Python
    function is returned unchanged, as it is with numba.
    """
    if _numba is None:
        return func
    from numba.extending import register_jitable

    register_jitable(forceinline=True, _nrt=False, no_cfunc_wrapper=True)(func)
    return func


@contextlib.contextmanager
def gc_paused() -> Iterator[None]:
    """Pause CPython's cyclic garbage collector for the block (restored as it was after).

    For a large numba compilation: it allocates about a million short-lived IR and typing
    objects, which trigger full collections over the whole heap, ~12 % of the line kernel's
    compile time. Memory peaks ~35 MB higher meanwhile; reference counting still frees
    everything that is not in a cycle.
    """
    was_enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was_enabled:
            gc.enable()


def drop_stale_cache(func: Callable[..., Any], prefix: str, sources: Sequence[str | None]
                     ) -> None:
    """Forget numba's cached ``func`` when files it inlines (``sources``) have changed.

    numba keys its on-disk cache on the timestamp of the function's own file only. A marker
    named after the hash of ``sources`` sits next to the cache; when it is missing, the cache
    entries ``<prefix>*`` are removed (the function compiles once more).

    Parameters
    ----------
    func : callable
        The Python function about to be compiled.
    prefix : str
        File-name prefix of its cache entries (``"<module>.<function>"``).
    sources : sequence of str
        Paths of the source files it inlines.
    """
    import hashlib
    import inspect
    from pathlib import Path

    try:
        from numba.core import caching

        source = inspect.getfile(func)
        locator: Any = None
        classes: list[Any] = list(caching.FunctionCache._impl_class._locator_classes)
        for cls in classes:
            locator = cls.from_function(func, source)
            if locator is not None:
                break
        if locator is None:
            return
        folder = Path(locator.get_cache_path())
        digest = hashlib.sha256()
        # This file holds the compile options (inline_always's flags): a change here makes
        # every cached kernel stale too (a cached part compiled without its CPython wrapper
        # crashed a later, wrapped build's Python calls).
        digest.update(Path(__file__).read_bytes())
        for path in sources:
            digest.update(Path(str(path)).read_bytes())
        marker = folder / f"{prefix}.deps-{digest.hexdigest()[:16]}"
        if marker.exists():
            return
        for old in folder.glob(f"{prefix}[-.]*"):
            if ".deps-" not in old.name:  # cache entries only: other callers' markers stay
                old.unlink(missing_ok=True)
        folder.mkdir(parents=True, exist_ok=True)
        marker.touch()
    except Exception:  # noqa: BLE001 - the cache is an optimisation; never fail on it
        return
