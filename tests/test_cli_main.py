"""The command line's error contract: one line, exit code 2, never a traceback."""

from __future__ import annotations

import subprocess
import sys

import pytest

from webtension.cli.main import main


@pytest.mark.parametrize("argv", [
    ["no-such-command"],
    ["analyze", "passive", "--no-such-option", "3"],
    ["analyze", "passive", "--L1", "-3"],
    ["analyze", "passive", "--speed", "3 kg"],
])
def test_bad_input_exits_2_without_traceback(argv: list[str],
                                             capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as excinfo:
        main(argv)
    assert excinfo.value.code == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    assert err.strip()


def test_help_exits_0(capsys: pytest.CaptureFixture[str]) -> None:
    try:
        main(["--help"])
    except SystemExit as exc:
        assert exc.code in (0, None)
    assert "analyze" in capsys.readouterr().out


def test_python_dash_m_entry_point() -> None:
    result = subprocess.run([sys.executable, "-m", "webtension", "--help"], capture_output=True,
                            text=True, timeout=120)
    assert result.returncode == 0
    assert "webtension" in result.stdout
