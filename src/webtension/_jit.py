"""Optional compilation with numba, behind a plain-numpy fallback that gives the same results.

``njit`` compiles with numba when it is installed and ``WEBTENSION_NO_NUMBA`` is not set;
otherwise it returns the Python function unchanged. Kernels are written once, in the subset of
Python that numba compiles, so both paths run the same code.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any, TypeVar

F = TypeVar("F", bound=Callable[..., Any])

_numba: Any
try:  # pragma: no cover - depends on the environment
    if os.environ.get("WEBTENSION_NO_NUMBA"):
        raise ImportError("disabled by WEBTENSION_NO_NUMBA")
    import numba as _numba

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
