"""``webtension --version`` and ``webtension.__version__`` come from pyproject.toml; messages go
through :mod:`logging` (the library is silent unless told, the CLI shows them with --verbose)."""

from __future__ import annotations

import logging
import tomllib
from pathlib import Path

import pytest

import webtension
from webtension.cli import main as cli_main
from webtension.sweep import parse_spec, run_sweep

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT_VERSION = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]

SPEC = """
[sweep]
model = "passive"
name = "tiny"
[base]
"section.speed" = "56 fpm"
[axes]
"dancer.mass" = [1.0, 2.0]
"""


def test_one_version_everywhere(capsys: pytest.CaptureFixture[str]) -> None:
    assert webtension.__version__ == PYPROJECT_VERSION
    assert cli_main.run(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"webtension {PYPROJECT_VERSION}"


def test_library_is_silent_by_default(caplog: pytest.LogCaptureFixture) -> None:
    assert any(isinstance(h, logging.NullHandler)
               for h in logging.getLogger("webtension").handlers)
    spec = parse_spec({"sweep": {"model": "passive", "name": "tiny"},
                       "axes": {"dancer.mass": [1.0, 2.0]}})
    with caplog.at_level(logging.INFO, logger="webtension"):
        run_sweep(spec)
    messages = [r.getMessage() for r in caplog.records if r.name == "webtension.sweep"]
    assert any("2 points of model 'passive'" in m for m in messages), messages
    assert any(m.startswith("sweep tiny: 2 points in") for m in messages), messages


def test_cli_verbose_shows_sweep_progress(tmp_path: Path,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    spec = tmp_path / "tiny.toml"
    spec.write_text(SPEC)
    out = ["--csv", str(tmp_path / "out.csv"), "--no-progress"]
    try:
        assert cli_main.run(["--verbose", "sweep", str(spec), *out]) == 0
        err = capsys.readouterr().err
        assert "webtension: sweep tiny: 2 points of model 'passive'" in err
        assert cli_main.run(["sweep", str(spec), *out]) == 0
        assert "webtension: sweep" not in capsys.readouterr().err
    finally:
        logging.getLogger("webtension").setLevel(logging.NOTSET)
        for handler in list(logging.getLogger("webtension").handlers):
            if getattr(handler, "_webtension_cli", False):
                logging.getLogger("webtension").removeHandler(handler)
