"""How webtension._jit imports numba (lean in the ``webtension`` command, numba's own elsewhere;
each case in a fresh interpreter: the choices are made once, when numba is imported), and its
faster hashing of numba's compile flags during the line kernel's compile.
"""

from __future__ import annotations

import os
import subprocess
import sys
from typing import Any

import pytest

from webtension._jit import HAVE_NUMBA

pytestmark = pytest.mark.skipif(not HAVE_NUMBA, reason="numba is not installed")

PLAIN = "NUMBA_DISABLE_ERROR_MESSAGE_HIGHLIGHTING"

PROBE = """
import os, sys
{first}
import numpy as np
import webtension._jit as jit
import numba.core.errors as errors
import numba.np.arraymath as arraymath
linalg_before = "scipy.linalg" in sys.modules

@jit._numba.njit
def dot(a, b):
    return np.dot(a, b)

print(jit.HAVE_NUMBA, arraymath._HAVE_BLAS, linalg_before, "{plain}" in os.environ,
      type(errors.termcolor()).__name__, dot(np.ones(3), np.ones(3)))
"""


def _probe(first: str) -> list[str]:
    env = {k: v for k, v in os.environ.items() if k != PLAIN}
    out = subprocess.run([sys.executable, "-c", PROBE.format(first=first, plain=PLAIN)],
                         env=env, capture_output=True, text=True, check=True)
    return out.stdout.split()


def test_the_command_line_skips_the_blas_probe_and_the_markup() -> None:
    have_numba, blas, linalg_before, plain_left, scheme, dot = _probe(
        "import webtension.cli.main")
    assert have_numba == "True"
    assert blas == "False" and linalg_before == "False"  # scipy.linalg not imported for numba
    assert scheme == "NOPColorScheme"
    assert plain_left == "False"  # not inherited by child processes
    assert float(dot) == 3.0  # compiled linear algebra imports scipy.linalg when it needs it


def test_a_library_process_keeps_numbas_own_choices() -> None:
    pytest.importorskip("scipy.linalg")
    have_numba, blas, linalg_before, plain_left, _scheme, dot = _probe("")
    assert have_numba == "True"
    assert blas == "True" and linalg_before == "True"
    assert plain_left == "False"
    assert float(dot) == 3.0


def test_fast_flags_answer_as_numba_does_and_are_put_back() -> None:
    from numba.core import compiler, targetconfig

    from webtension._jit import fast_flags

    TargetConfig: Any = targetconfig.TargetConfig  # Any: numba's option descriptors

    def some_flags() -> list[Any]:
        out: list[Any] = [compiler.Flags() for _ in range(4)]
        out[1].nrt = True
        out[2].nrt = True
        out[2].forceinline = True
        out[3].nrt = False  # set to its default: equal to an unset one
        return out

    def answers() -> tuple[list[int], list[bool]]:
        flags = some_flags()
        return ([hash(f) for f in flags], [a == b for a in flags for b in flags])

    numba_hash, numba_eq = TargetConfig.__hash__, TargetConfig.__eq__
    expected = answers()
    with fast_flags():
        assert TargetConfig.__hash__ is not numba_hash  # replaced (numba as expected)
        assert answers() == expected
    assert (TargetConfig.__hash__, TargetConfig.__eq__) == (numba_hash, numba_eq)


def test_fast_flags_nested_and_from_two_threads_put_numbas_methods_back() -> None:
    # Thread A opens, then B; A closes first, then B (the order that, without counting, left
    # A's replacement in place: B had saved it as numba's own).
    import threading

    from numba.core import targetconfig

    from webtension._jit import fast_flags

    cls: Any = targetconfig.TargetConfig
    own = (cls.__hash__, cls.__eq__)
    opened = {name: threading.Event() for name in "AB"}
    leave = {name: threading.Event() for name in "AB"}

    def compile_like(name: str) -> None:
        with fast_flags():
            opened[name].set()
            leave[name].wait(30)

    a = threading.Thread(target=compile_like, args=("A",))
    b = threading.Thread(target=compile_like, args=("B",))
    a.start()
    assert opened["A"].wait(30)
    b.start()
    assert opened["B"].wait(30)
    leave["A"].set()
    a.join(30)
    leave["B"].set()
    b.join(30)
    assert (cls.__hash__, cls.__eq__) == own
    with fast_flags(), fast_flags():
        assert cls.__hash__ is not own[0]
    assert (cls.__hash__, cls.__eq__) == own
