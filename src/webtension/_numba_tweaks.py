"""numba's start-up tweaks, fenced: a tested version range and a switch to turn them off.

Two places where webtension reaches into numba to make a first ``webtension simulate`` start
faster (the measured costs are in ``docs/architecture.md``, "Compiled kernels"):

- :func:`import_numba`, in the ``webtension`` command only: numba imported without its BLAS
  probe (which imports ``scipy.linalg``) and without colorama's markup of typing failures;
- :func:`fast_flags`, around the line kernel's compile: numba's ``TargetConfig.__hash__`` and
  ``__eq__`` replaced by equivalents that do not rebuild a dict of every option each time.

Both rely on how numba is built inside, which a numba release may change. So they run only

- for the numba versions of :data:`TESTED_NUMBA` (where ``tests/test_jit_import.py`` checks
  that the replacements answer exactly as numba's own methods do); outside it numba runs as
  it is, and
- unless ``WEBTENSION_NUMBA_TWEAKS=0``. The variable takes only the values of
  :data:`TWEAK_VALUES`: unset, ``""`` or ``"1"`` (the tweaks, within the range) or ``"0"``
  (numba's own behaviour everywhere); anything else stops the import with a one-line
  :class:`~webtension.errors.ParameterError`, as ``WEBTENSION_NO_NUMBA`` does.

Neither changes a result: ``tests/test_guards.py`` runs the numba-vs-Python agreement with the
tweaks off too.
"""

from __future__ import annotations

import contextlib
import os
import threading
from collections.abc import Iterator
from typing import Any

#: Allowed values of ``WEBTENSION_NUMBA_TWEAKS`` -> whether the tweaks are asked for.
TWEAK_VALUES: dict[str, bool] = {"": True, "1": True, "0": False}

#: numba versions the tweaks are tested on: ``low <= (major, minor) < high``.
TESTED_NUMBA: tuple[tuple[int, int], tuple[int, int]] = ((0, 68), (0, 69))


def tweaks_requested() -> bool:
    """Whether ``WEBTENSION_NUMBA_TWEAKS`` allows the tweaks (refusing undocumented values).

    Returns
    -------
    bool
        False for ``"0"``; True when unset, ``""`` or ``"1"``.

    Raises
    ------
    ParameterError
        For any other value (``"no"``, ``"false"``, ``"2"``, ...).
    """
    raw = os.environ.get("WEBTENSION_NUMBA_TWEAKS", "")
    if raw.strip() not in TWEAK_VALUES:
        from webtension.errors import ParameterError

        raise ParameterError("WEBTENSION_NUMBA_TWEAKS", raw, "unset, '' or '1' (numba's start-up "
                             "tweaks on, for tested numba versions) or '0' (off)", "environment")
    return TWEAK_VALUES[raw.strip()]


def version_in_range(version: str) -> bool:
    """Whether a numba version string is within :data:`TESTED_NUMBA`.

    Parameters
    ----------
    version : str
        numba's ``__version__`` (``"0.68.1"``, ``"0.69.0rc1"``).

    Returns
    -------
    bool
        True when its (major, minor) is in the tested range.

    Examples
    --------
    >>> version_in_range("0.68.1"), version_in_range("0.69.0rc1"), version_in_range("0.59.0")
    (True, False, False)
    """
    try:
        major, minor = (int(part) for part in version.split(".")[:2])
    except ValueError:
        return False
    low, high = TESTED_NUMBA
    return low <= (major, minor) < high


#: Read once, at import: the switch is a process-wide choice (as WEBTENSION_NO_NUMBA is).
REQUESTED = tweaks_requested()


def _installed_version() -> str | None:
    """numba's version from its installed metadata, without importing it."""
    from importlib import metadata

    try:
        return metadata.version("numba")
    except metadata.PackageNotFoundError:
        return None


def _numba_in_range() -> bool:
    """Whether the tweaks apply: asked for, and numba imported with a tested version."""
    import sys

    numba = sys.modules.get("numba")
    return REQUESTED and numba is not None and version_in_range(getattr(numba, "__version__", ""))


def import_numba() -> Any:
    """``import numba``: lean in the ``webtension`` command when the tweaks apply, else plain.

    Returns
    -------
    module
        The numba module.

    Raises
    ------
    ImportError
        When numba is not installed.
    """
    import sys

    if "webtension.cli.main" in sys.modules and "numba" not in sys.modules and REQUESTED:
        version = _installed_version()
        if version is not None and version_in_range(version):
            return _lean_import()
    import numba

    return numba


def _lean_import() -> Any:
    """``import numba`` in the ``webtension`` command, without two costs of its own.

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

    no_probe = "scipy.linalg" not in sys.modules
    plain = "NUMBA_DISABLE_ERROR_MESSAGE_HIGHLIGHTING"
    set_plain = plain not in os.environ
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
    expects, or outside :data:`TESTED_NUMBA` or with ``WEBTENSION_NUMBA_TWEAKS=0``, nothing is
    replaced (numba's own methods run).
    """
    # Counted under a lock: two threads compiling at once (the page's jobs) must not save
    # each other's replacement as "numba's own" and leave it in place.
    with _FLAGS_LOCK:
        if _FLAGS_STATE["depth"] == 0:
            patch = _flag_methods() if _numba_in_range() else None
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
