"""numba's start-up tweaks are fenced (webtension._numba_tweaks): a tested version range, a
switch with documented values only, and the same results with them off.

Each switch case runs in a fresh interpreter: the choices are made once, when numba is
imported.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from test_guards import _FIFE_2S, FALLBACK_RTOL
from webtension import _numba_tweaks as tweaks
from webtension._jit import HAVE_NUMBA

needs_numba = pytest.mark.skipif(not HAVE_NUMBA, reason="numba is not installed")

#: Prints whether the CLI's lean import ran (numba's BLAS probe skipped) and whether
#: fast_flags replaced numba's TargetConfig.__hash__.
PROBE = """
import webtension.cli.main
import webtension._jit as jit
import numba.np.arraymath as arraymath
from numba.core import targetconfig
own = targetconfig.TargetConfig.__hash__
with jit.fast_flags():
    replaced = targetconfig.TargetConfig.__hash__ is not own
print(arraymath._HAVE_BLAS, replaced)
"""


def _run(code: str, env_value: str | None, **extra: str) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items()
           if k not in ("WEBTENSION_NUMBA_TWEAKS", "WEBTENSION_NO_NUMBA")}
    if env_value is not None:
        env["WEBTENSION_NUMBA_TWEAKS"] = env_value
    env.update(extra)
    return subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                          text=True, timeout=900)


@pytest.mark.parametrize(("version", "inside"), [
    ("0.68.0", True), ("0.68.1", True), ("0.69.0", False), ("0.69.0rc1", False),
    ("0.67.9", False), ("1.0.0", False), ("0.68", True), ("dev", False), ("", False)])
def test_the_version_range(version: str, inside: bool) -> None:
    assert tweaks.version_in_range(version) is inside


def test_the_installed_numba_is_in_the_tested_range() -> None:
    # Fails on a numba release the tweaks have not been checked on: then test_jit_import's
    # equivalence tests must pass on it before TESTED_NUMBA is widened.
    numba = pytest.importorskip("numba")
    assert tweaks.version_in_range(numba.__version__), (numba.__version__, tweaks.TESTED_NUMBA)


@needs_numba
@pytest.mark.parametrize(("value", "lean"), [(None, True), ("", True), ("1", True),
                                             ("0", False)])
def test_the_switch_turns_both_tweaks_off(value: str | None, lean: bool) -> None:
    out = _run(PROBE, value)
    assert out.returncode == 0, out.stderr[-2000:]
    blas, replaced = out.stdout.split()
    assert blas == str(not lean)  # the BLAS probe ran: numba imported as it is
    assert replaced == str(lean)


@pytest.mark.parametrize("value", ["yes", "off", "2", "true", " no"])
def test_other_values_are_one_line_errors(value: str) -> None:
    out = _run("import webtension._jit", value)
    assert out.returncode != 0
    last = out.stderr.strip().splitlines()[-1]
    assert "WEBTENSION_NUMBA_TWEAKS" in last and repr(value) in last and "'0'" in last


def test_a_bad_value_is_exit_2_on_the_command_line() -> None:
    out = _run("import sys; from webtension.cli.main import run; sys.exit(run(['lines']))",
               "yes")
    assert out.returncode == 2, (out.stdout, out.stderr)
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "WEBTENSION_NUMBA_TWEAKS = 'yes'" in lines[0], out.stderr


@needs_numba
def test_outside_the_range_numba_is_left_alone(monkeypatch: pytest.MonkeyPatch) -> None:
    from numba.core import targetconfig

    cls: Any = targetconfig.TargetConfig
    own = cls.__hash__
    monkeypatch.setattr(tweaks, "TESTED_NUMBA", ((0, 1), (0, 2)))
    with tweaks.fast_flags():
        assert cls.__hash__ is own
    monkeypatch.undo()
    with tweaks.fast_flags():
        assert cls.__hash__ is not own
    assert cls.__hash__ is own


@needs_numba
def test_numba_without_the_tweaks_agrees_with_python_on_fife(tmp_path: Path) -> None:
    """The guard's numba-vs-Python agreement (tests/test_guards.py), with the tweaks off and a
    fresh numba cache, so the line kernel is compiled without them."""
    code = "import webtension.cli.main\n" + _FIFE_2S  # the command's (lean) import path
    off = _run(code, "0", NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    python = _run(code, None, WEBTENSION_NO_NUMBA="1")
    assert off.returncode == 0, off.stderr[-2000:]
    assert python.returncode == 0, python.stderr[-2000:]
    fast, slow = json.loads(off.stdout), json.loads(python.stdout)
    assert fast["numba"] is True and slow["numba"] is False
    assert fast["columns"] == slow["columns"]
    a, b = np.array(fast["data"], dtype=float), np.array(slow["data"], dtype=float)
    assert a.shape == b.shape and a.shape[0] > 1000 and np.all(np.isfinite(a))
    scale = np.max(np.abs(a), axis=0)
    err = np.abs(a - b) / np.maximum(np.abs(a), np.maximum(scale, 1e-300))
    assert np.max(err) <= FALLBACK_RTOL
