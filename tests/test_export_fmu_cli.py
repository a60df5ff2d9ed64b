"""``webtension export fmu``: writes the FMU, or exits 2 with one line and writes nothing."""

from __future__ import annotations

import shutil
import zipfile
from pathlib import Path

import pytest

from webtension.cli.main import run as cli_run

pytestmark = pytest.mark.skipif(shutil.which("cc") is None, reason="needs a C compiler")


def run(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    code = cli_run(args)
    out, err = capsys.readouterr()
    return code, out, err


def test_export_fmu_writes_an_fmi3_fmu_with_sources_and_binary(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    target = tmp_path / "line.fmu"
    code, out, err = run(["export", "fmu", "osu", "--out", str(target), "--controller", "pi",
                          "--param", "kp=0.002", "--param", "ki=0.05", "--step", "1ms"], capsys)
    assert code == 0, err
    assert "FMI 3.0 co-simulation" in out and "binaries/x86_64-linux/osu.so" in out
    with zipfile.ZipFile(target) as z:
        names = set(z.namelist())
        md = z.read("modelDescription.xml").decode()
    assert {"modelDescription.xml", "sources/model.c", "sources/fmi3.c", "sources/model.h",
            "sources/fmi3Functions.h", "sources/buildDescription.xml",
            "binaries/x86_64-linux/osu.so"} <= names
    assert 'fmiVersion="3.0"' in md and 'name="controller.kp"' in md


def test_export_fmu_fmi2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    target = tmp_path / "line.fmu"
    code, out, err = run(["export", "fmu", "fife", "--out", str(target), "--fmi", "2"], capsys)
    assert code == 0, err
    with zipfile.ZipFile(target) as z:
        assert "binaries/linux64/fife.so" in z.namelist()
        assert 'fmiVersion="2.0"' in z.read("modelDescription.xml").decode()


@pytest.mark.parametrize(("args", "env", "says"), [
    (["nosuch"], {}, "line = 'nosuch'"),
    (["osu", "--controller", "pid"], {}, "controller = 'pid'"),
    (["osu", "--controller", "stc"], {}, "--param"),
    (["osu", "--param", "kp=1"], {}, "--param"),
    (["osu", "--fmi", "4"], {}, "--fmi"),
    (["osu", "--step", "0"], {}, "--step"),
    (["osu"], {"CC": "/nonexistent/cc"}, "install gcc"),
    (["osu"], {"PATH": "EMPTY"}, "install gcc"),
])
def test_bad_input_exits_2_with_one_line_and_leaves_no_file(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch,
        args: list[str], env: dict[str, str], says: str) -> None:
    monkeypatch.delenv("CC", raising=False)
    for key, value in env.items():
        if value == "EMPTY":
            value = str(tmp_path / "empty")
            Path(value).mkdir()
        monkeypatch.setenv(key, value)
    target = tmp_path / "line.fmu"
    code, out, err = run(["export", "fmu", args[0], "--out", str(target), *args[1:]], capsys)
    assert code == 2
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and says in lines[0], err
    assert not target.exists()
    assert list(tmp_path.glob("*.fmu*")) == []  # no staging file left behind either


def test_a_failed_export_leaves_an_existing_fmu_as_it_was(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
        ) -> None:
    target = tmp_path / "line.fmu"
    target.write_bytes(b"previous")
    monkeypatch.setenv("CC", "/nonexistent/cc")
    code, _, _ = run(["export", "fmu", "osu", "--out", str(target)], capsys)
    assert code == 2 and target.read_bytes() == b"previous"
