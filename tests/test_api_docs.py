"""The API reference (docs/api, Sphinx + numpydoc + the PyData theme) builds without a warning.

The same command as documented in docs/architecture.md; docs/api/conf.py writes one page per
public module, so every module is in the build (and its docstrings must render cleanly).
"""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
API = ROOT / "docs" / "api"


#: A check of the pinned docs toolchain: CI's run against the newest runtime releases leaves it
#: out.
pytestmark = pytest.mark.lint


@pytest.mark.skipif(any(importlib.util.find_spec(m) is None
                        for m in ("sphinx", "numpydoc", "pydata_sphinx_theme")),
                    reason="the docs extra is not installed")
def test_api_reference_builds_with_warnings_as_errors(tmp_path: Path) -> None:
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    result = subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-b", "html", "-q",
         "-d", str(tmp_path / "doctrees"), str(API), str(tmp_path / "html")],
        capture_output=True, text=True, timeout=900, env=env, cwd=ROOT)
    assert result.returncode == 0, result.stderr[-4000:]
    page = (tmp_path / "html" / "modules" / "webtension.analysis.closed_loop.html").read_text()
    assert 'id="webtension.analysis.closed_loop.analyze_loop"' in page
