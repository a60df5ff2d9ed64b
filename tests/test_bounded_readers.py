"""Every file the CLI reads is checked before it is parsed (issue 21 item 5): ``/dev/zero``,
``/dev/urandom``, a FIFO, a 2 GB sparse file, a 50 MB TOML, binary data, UTF-16 and deep
nesting end in exit 2 with one line naming the option, never a hang, a kill or a traceback.
"""

from __future__ import annotations

import contextlib
import io
import os
import subprocess
from pathlib import Path

import pytest

from test_exit_codes import env, script
from webtension.cli.main import run
from webtension.errors import ParameterError
from webtension.io.bounded import MAX_NESTING, load_json, load_toml, nesting_depth


def _cli(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = run(argv)
    return code, out.getvalue(), err.getvalue()


def _inputs(folder: Path) -> dict[str, str]:
    fifo = folder / "pipe.toml"
    os.mkfifo(fifo)
    sparse = folder / "sparse.toml"
    with open(sparse, "wb") as handle:
        handle.truncate(2 * 1024**3)  # 2 GB of holes: no disk used
    big = folder / "big.toml"
    big.write_text("# padding\n" * (5 * 1024 * 1024), encoding="utf-8")  # 50 MB
    binary = folder / "binary.toml"
    binary.write_bytes(b"[line]\x00\x01\x02" * 100)
    deep = folder / "deep.toml"
    deep.write_text("a = " + "[" * 20000 + "]" * 20000 + "\n", encoding="utf-8")
    latin = folder / "latin.toml"
    latin.write_bytes("name = 'caf\xe9'\n".encode("latin-1"))
    return {"/dev/zero": "/dev/zero", "/dev/urandom": "/dev/urandom", "fifo": str(fifo),
            "sparse": str(sparse), "50 MB": str(big), "binary": str(binary),
            "deep": str(deep), "latin-1": str(latin), "folder": str(folder)}


def _commands(path: str) -> dict[str, tuple[list[str], str]]:
    """Command -> (arguments reading ``path``, the word its error must name)."""
    return {
        "simulate": (["simulate", path, "--duration", "0.01", "--no-progress"], "line"),
        "export": (["export", "plc", "--from-line", path, "--out", "plc"], "line"),
        "sweep": (["sweep", path], "spec"),
        "design passive": (["design", "passive", "--spectrum", path],
                           "--spectrum"),
        "fft": (["fft", path, "--column", "1", "--fs", "100"], "log"),
    }


@pytest.mark.parametrize("kind", ["/dev/zero", "/dev/urandom", "fifo", "sparse", "50 MB",
                                  "binary", "deep", "latin-1", "folder"])
@pytest.mark.parametrize("command", ["simulate", "export", "sweep", "design passive", "fft"])
def test_a_hostile_input_file_is_refused_in_one_line(tmp_path: Path, monkeypatch:
                                                     pytest.MonkeyPatch, command: str,
                                                     kind: str) -> None:
    monkeypatch.chdir(tmp_path)
    path = _inputs(tmp_path)[kind]
    argv, word = _commands(path)[command]
    if command == "fft" and kind in ("deep", "latin-1"):
        pytest.skip("a text log: read as one (latin-1 logs are decoded as cp1252)")
    code, out, err = _cli(argv)
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert code == 2 and len(lines) == 1, (code, err[-800:])
    named = word.lower() in lines[0].lower() or Path(path).name in lines[0]
    assert named and "Traceback" not in err, lines[0]


@pytest.mark.parametrize("kind", ["/dev/zero", "fifo", "sparse"])
def test_the_console_script_refuses_them_too(tmp_path: Path, kind: str) -> None:
    path = _inputs(tmp_path)[kind]
    done = subprocess.run([*script(), "simulate", path, "--no-progress"], capture_output=True,
                          text=True, env=env(), cwd=tmp_path, timeout=60)
    assert done.returncode == 2 and len(done.stderr.strip().splitlines()) == 1, done.stderr


def test_nesting_is_measured_outside_strings_and_comments() -> None:
    assert nesting_depth('[a]\nb = "[[[[" # [[[[\n[[c.d]]\n') == 2
    assert nesting_depth("x = " + "[" * 40 + "]" * 40) == 40


@pytest.mark.parametrize("loader", [load_toml, load_json])
def test_deep_documents_are_refused_before_the_parser_recurses(loader: object) -> None:
    text = ("a = " if loader is load_toml else "") + "[" * 100_000 + "]" * 100_000
    with pytest.raises(ParameterError, match=f"at most {MAX_NESTING} levels"):
        loader(text, "x")  # type: ignore[operator]


def test_an_fft_json_is_read_back_by_design_passive(tmp_path: Path) -> None:
    import json

    import numpy as np

    t = np.arange(0, 60, 0.01)
    tension = 36.5 + 2 * np.sin(2 * np.pi * 0.74 * t) + 0.0004 * np.sin(2 * np.pi * 2.22 * t)
    log = tmp_path / "log.csv"
    log.write_text("t,tension\n" + "\n".join(f"{a:.3f},{b:.6f}" for a, b in
                                             zip(t, tension, strict=True)), encoding="utf-8")
    code, out, err = _cli(["fft", str(log), "--column", "tension", "--time-column", "t",
                           "--json"])
    assert code == 0, err
    spectrum = tmp_path / "spectrum.json"
    spectrum.write_text(out, encoding="utf-8")
    assert min(h["amplitude"] for h in json.loads(out)["harmonics"]) < 1e-3  # the tiny one
    code, out, err = _cli(["design", "passive", "--spectrum",
                           str(spectrum)])
    assert code == 0, err
