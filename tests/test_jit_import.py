"""How webtension._jit imports numba: lean in the ``webtension`` command, numba's own elsewhere.

Each case runs in a fresh interpreter (the choices are made once, when numba is imported).
"""

from __future__ import annotations

import os
import subprocess
import sys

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
