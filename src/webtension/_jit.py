"""Optional compilation with numba, behind a plain-numpy fallback that gives the same results.

``njit`` compiles with numba when it is installed and ``WEBTENSION_NO_NUMBA`` does not ask for
the fallback; otherwise it returns the Python function unchanged.

``WEBTENSION_NO_NUMBA`` takes only the values of :data:`NO_NUMBA_VALUES`: unset, ``""`` or
``"0"`` compile with numba (when installed); ``"1"`` runs the Python fallback. Any other value
stops the import with a one-line :class:`~webtension.errors.ParameterError` naming the variable
and the allowed values (a typo such as ``"yes"`` or ``"false"`` must not silently pick a path).

Kernels are written once, in the subset of Python that numba compiles, so both paths run the
same code.
"""

from __future__ import annotations

import contextlib
import gc
import os
import threading
from collections.abc import Callable, Iterator, Sequence
from typing import Any, TypeVar

F = TypeVar("F", bound=Callable[..., Any])

__all__ = ["HAVE_NUMBA", "NO_NUMBA", "NO_NUMBA_VALUES", "drop_stale_cache", "fast_flags",
           "gc_paused", "inline_always", "njit", "njit_specializing", "python_function"]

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



def _import_numba() -> Any:
    """``import numba``; in the ``webtension`` command, without two costs of its own.

    The command line (``webtension.cli.main`` imported) runs no user code, so there two
    process-wide choices numba makes at import can be made for the command's sake; a library
    user's process keeps numba's own.

    - numba checks for a BLAS by importing ``scipy.linalg`` (~0.1 s, a fifth of numba's
      import and target set-up), only to choose how its compiled ``np.convolve`` and
      ``np.correlate`` take inner products (BLAS or a plain loop); no webtension kernel calls
      them, and the linear algebra numba compiles imports ``scipy.linalg`` itself when it is
      compiled. ``scipy.linalg`` is marked missing while numba and the module that probes
      (``numba.np.arraymath``, else imported at the first compile) import, and importable
      again right after.
    - With colorama installed, numba marks up the text of every typing failure it meets
      while it resolves a call, even the thousands it discards (each markup wraps and unwraps
      ``sys.stdout``): ~80 ms of a first ``simulate fife``'s compile.
      ``NUMBA_DISABLE_ERROR_MESSAGE_HIGHLIGHTING``, which numba reads once at import, is set
      during the import (unless given) and removed after, so child processes do not inherit
      it.

    Should numba fail to import that way, it is imported again, normally.
    """
    import sys

    lean = "webtension.cli.main" in sys.modules and "numba" not in sys.modules
    no_probe = lean and "scipy.linalg" not in sys.modules
    plain = "NUMBA_DISABLE_ERROR_MESSAGE_HIGHLIGHTING"
    set_plain = lean and plain not in os.environ
    if no_probe:
        sys.modules["scipy.linalg"] = None  # type: ignore[assignment]
    if set_plain:
        os.environ[plain] = "1"
    try:
        import numba
        import numba.np.arraymath  # noqa: F401 - where the probe runs
    except ImportError:
        if not no_probe:
            raise
        for name in [n for n in sys.modules if n == "numba" or n.startswith("numba.")]:
            del sys.modules[name]  # a half-imported numba: start again
        no_probe = False
        sys.modules.pop("scipy.linalg", None)
        import numba
        import numba.np.arraymath  # noqa: F401
    finally:
        if no_probe and sys.modules.get("scipy.linalg", 0) is None:
            del sys.modules["scipy.linalg"]
        if set_plain:
            os.environ.pop(plain, None)
    return numba


_numba: Any
try:  # pragma: no cover - depends on the environment
    if NO_NUMBA:
        raise ImportError("disabled by WEBTENSION_NO_NUMBA=1")
    _numba = _import_numba()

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


@contextlib.contextmanager
def fast_flags() -> Iterator[None]:
    """Hash and compare numba's compile flags faster during the block (the same answers).

    numba's overload templates look their compiled implementations up in a cache keyed on the
    current compile flags (a ``TargetConfig``), whose ``__hash__`` and ``__eq__`` rebuild a
    dict of every option through its property each time: the line kernel's first compile makes
    ~14 000 such lookups, ~0.35 s. During the block they are replaced by equivalents that
    read the option values directly: numba's hash is that of the sorted option *names*
    (``sorted`` of a dict), one value per flags class, and equality compares the same values.
    numba's own methods are put back after. Should numba's ``TargetConfig`` not be as this
    expects (another numba version), nothing is replaced.
    """
    # Counted under a lock: two threads compiling at once (the page's jobs) must not save
    # each other's replacement as "numba's own" and leave it in place.
    with _FLAGS_LOCK:
        if _FLAGS_STATE["depth"] == 0:
            patch = _flag_methods()
            if patch is not None:
                cls, saved, fast = patch
                for name, method in fast.items():
                    setattr(cls, name, method)
                _FLAGS_STATE["restore"] = (cls, saved)
        _FLAGS_STATE["depth"] += 1
    try:
        yield
    finally:
        with _FLAGS_LOCK:
            _FLAGS_STATE["depth"] -= 1
            restore = _FLAGS_STATE.get("restore")
            if _FLAGS_STATE["depth"] == 0 and restore is not None:
                cls, saved = restore
                for name, method in saved.items():
                    setattr(cls, name, method)
                _FLAGS_STATE["restore"] = None


_FLAGS_LOCK = threading.Lock()
#: ``depth``: blocks of :func:`fast_flags` open now; ``restore``: numba's class and methods.
_FLAGS_STATE: dict[str, Any] = {"depth": 0, "restore": None}


def _flag_methods() -> tuple[type, dict[str, Any], dict[str, Any]] | None:
    """numba's ``TargetConfig``, its ``__hash__``/``__eq__`` and their fast equivalents, or
    None when numba is missing or its flags are not built as :func:`fast_flags` expects."""
    if _numba is None:
        return None
    try:
        from numba.core import compiler, targetconfig

        Flags: Any = compiler.Flags  # Any: numba's option descriptors confuse mypy
        TargetConfig: Any = targetconfig.TargetConfig

        classes, todo = [], [TargetConfig]
        while todo:
            cls = todo.pop()
            classes.append(cls)
            todo.extend(cls.__subclasses__())
        for cls in classes:  # every option read by numba's generated property, nothing else
            if any(vars(cls).get(k) is not None for k in ("__hash__", "__eq__", "values")
                   if cls is not TargetConfig):
                return None
            for name in cls.options:
                getter = getattr(cls, name).fget
                if not getter.__qualname__.endswith("make_prop.<locals>.getter"):
                    return None
    except Exception:  # noqa: BLE001 - an optimisation only
        return None
    hashes: dict[type, int] = {}

    def values(self: Any) -> dict[str, Any]:
        get = self._values.get
        return {k: get(k, option._default) for k, option in self.options.items()}

    def fast_hash(self: Any) -> int:
        cls = type(self)
        if cls not in hashes:
            hashes[cls] = hash(tuple(sorted(cls.options)))
        return hashes[cls]

    def fast_eq(self: Any, other: Any) -> Any:
        if isinstance(other, TargetConfig):
            # the same options set to the same values: the same values() (defaults alike)
            if self is other or (self.options is other.options
                                 and self._values == other._values):
                return True
            return values(self) == values(other)
        return NotImplemented

    probe, other = Flags(), Flags()
    other.nrt = not probe.nrt
    saved: dict[str, Any] = {"__hash__": TargetConfig.__hash__, "__eq__": TargetConfig.__eq__}
    if (fast_hash(probe) != saved["__hash__"](probe) or values(probe) != probe.values()
            or fast_eq(probe, other) != saved["__eq__"](probe, other)):
        return None
    return TargetConfig, saved, {"__hash__": fast_hash, "__eq__": fast_eq}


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
