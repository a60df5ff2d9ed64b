"""Guards of the log reader and ``webtension fft``: special files, binary input, long gaps,
frequencies below the resolution, huge values — each a one-line error naming the file."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import numpy as np
import pytest

from webtension.cli.main import main
from webtension.errors import ParameterError
from webtension.io.logs import read_log, uniform_signal


def _run(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as info:
        main(args)
        raise SystemExit(0)
    out = capsys.readouterr()
    return int(info.value.code or 0), out.out, out.err


def _csv(path: Path, t: np.ndarray, x: np.ndarray) -> Path:
    path.write_text("time [s],tension [N]\n" + "\n".join(
        f"{a:.6f},{b:.6f}" for a, b in zip(t, x, strict=True)) + "\n")
    return path


@pytest.mark.skipif(not Path("/dev/zero").exists(), reason="no /dev/zero")
def test_dev_zero_is_refused_at_once() -> None:
    with pytest.raises(ParameterError, match="regular file, not a character device"):
        read_log("/dev/zero")


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs on this platform")
def test_fifo_is_refused_without_blocking(tmp_path: Path,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    fifo = tmp_path / "pipe.csv"
    os.mkfifo(fifo)  # opening it for reading would block until a writer appears
    code, _, err = _run(["fft", str(fifo), "--column", "x", "--fs", "100"], capsys)
    assert code == 2 and "FIFO" in err and err.count("\n") == 1


def test_directory_is_refused(tmp_path: Path) -> None:
    with pytest.raises(ParameterError, match="directory"):
        read_log(tmp_path)


def test_binary_garbage_is_refused_and_never_echoed(tmp_path: Path,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "image.csv"
    path.write_bytes(b"\x1b[31mred\x07" + bytes(range(256)) * 40)
    code, out, err = _run(["fft", str(path), "--column", "x", "--fs", "100"], capsys)
    assert code == 2 and err.count("\n") == 1
    assert "\x1b" not in err and "\x07" not in err and "binary" in err


def test_control_characters_in_a_field_are_escaped(tmp_path: Path) -> None:
    path = tmp_path / "c.csv"
    path.write_text("t,x\n0,1\n1,2\n2,\x1b[2J\n")
    with pytest.raises(ParameterError) as info:
        read_log(path)
    message = str(info.value)
    assert "\x1b" not in message and "\\x1b" in message and f"{path}:4" in message


def test_undecodable_utf16_names_the_file(tmp_path: Path) -> None:
    path = tmp_path / "u.csv"
    path.write_bytes(b"\xff\xfe" + "t,x\n0,1\n".encode("utf-16-le") + b"\x00\xd8")  # lone half
    with pytest.raises(ParameterError, match="UTF-16") as info:
        read_log(path)
    assert str(path) in str(info.value)


def test_long_gap_is_refused_not_bridged(tmp_path: Path,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    # The case: 6 s missing of a 10 s log; bridging it gave 0.151 Hz for a 0.74 Hz tone.
    t = np.arange(0, 10, 0.01)
    keep = (t < 2) | (t >= 8)
    t = t[keep]
    path = _csv(tmp_path / "gap.csv", t, 36.5 + 2 * np.sin(2 * np.pi * 0.74 * t))
    code, _, err = _run(["fft", str(path), "--column", "tension", "--time-column", "time"],
                        capsys)
    assert code == 2 and "gap" in err and f"{path}:202" in err and err.count("\n") == 1


def test_long_nan_run_is_refused(tmp_path: Path) -> None:
    t = np.arange(2000) * 0.01
    x = np.sin(t)
    x[500:600] = np.nan  # 1 s of 20 s: 5 % > 2 %
    log = read_log(_csv(tmp_path / "nan.csv", t, x))
    with pytest.raises(ParameterError, match="missing samples in a row"):
        uniform_signal(log, "tension", time_column="time")
    with pytest.raises(ParameterError, match="in a row"):
        uniform_signal(log, "tension", fs=100.0)
    # The same hole is accepted when the caller states a larger limit.
    signal = uniform_signal(log, "tension", fs=100.0, max_gap_fraction=0.1)
    assert signal.filled == 100


def test_fundamental_below_resolution_is_refused(tmp_path: Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    # The case: --fundamental 0.05 on a 20 s log reported 1.29e7 N for a 2 N tone.
    t = np.arange(0, 20, 0.01)[:-50]  # 19.5 s: resolution 0.0513 Hz
    path = _csv(tmp_path / "a.csv", t, 36.5 + 2 * np.sin(2 * np.pi * 0.7437 * t))
    code, _, err = _run(["fft", str(path), "--column", "tension", "--fs", "100",
                         "--fundamental", "0.05"], capsys)
    assert code == 2 and "--fundamental" in err and "resolution" in err
    code, out, _ = _run(["fft", str(path), "--column", "tension", "--fs", "100",
                         "--fundamental", "0.74", "--json"], capsys)
    assert code == 0
    assert json.loads(out)["harmonics"][0]["amplitude"] == pytest.approx(2.0, rel=0.01)


def test_values_near_1e300_are_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    t = np.arange(500) * 0.01
    path = tmp_path / "big.csv"
    path.write_text("t,x\n" + "\n".join(f"{a:.2f},{2e300 + b * 1e299:.6e}"
                                        for a, b in zip(t, np.sin(t), strict=True)) + "\n")
    code, out, err = _run(["fft", str(path), "--column", "x", "--fs", "100", "--json"], capsys)
    assert code == 2 and "magnitude" in err and out == ""


def test_text_column_selected_by_number_in_the_cli(tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    t = np.arange(3000) / 100.0
    x = 36.5 + 2 * np.sin(2 * np.pi * 0.7437 * t)
    path = tmp_path / "s.csv"
    path.write_text("time [s];status;tension [N]\n" + "\n".join(
        f"{a:.2f};OK;{b:.5f}".replace(".", ",") for a, b in zip(t, x, strict=True)) + "\n",
        encoding="utf-16")
    code, out, _ = _run(["fft", str(path), "--column", "3", "--time-column", "1", "--json"],
                        capsys)
    assert code == 0 and '"unit": "N"' in out
    code, _, err = _run(["fft", str(path), "--column", "status", "--fs", "100"], capsys)
    assert code == 2 and "holds text" in err


def test_memory_follows_the_columns_read(tmp_path: Path) -> None:
    """Reading one column of a wide file converts that column only (NumPy-side allocations,
    which tracemalloc sees: converting all 12 columns would triple the bound)."""
    import tracemalloc

    rows, width = 50_000, 12
    data = np.random.default_rng(0).standard_normal((rows, width))
    path = tmp_path / "wide.csv"
    header = ",".join(f"c{i}" for i in range(width))
    np.savetxt(path, data, fmt="%.6f", delimiter=",", header=header, comments="")
    tracemalloc.start()
    log = read_log(path, columns=["c3"])
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert list(log.columns) == ["c3"]
    assert np.allclose(log.column("c3"), data[:, 3], atol=1e-6)
    from webtension.io._source import HEAD_BYTES

    assert peak < 4 * 8 * rows + 2 * HEAD_BYTES, peak


if sys.platform == "win32":  # pragma: no cover
    pytestmark = pytest.mark.skip("POSIX special files")


def test_gaps_longest_analyses_the_longest_part(tmp_path: Path,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    # 2 s, a 6 s hole, then 10 s: the longest part is the last 10 s.
    t = np.arange(0, 18, 0.01)
    t = t[(t < 2) | (t >= 8)]
    path = _csv(tmp_path / "gap.csv", t, 36.5 + 2 * np.sin(2 * np.pi * 0.74 * t))
    code, out, _ = _run(["fft", str(path), "--column", "tension", "--time-column", "time",
                         "--gaps", "longest", "--json"], capsys)
    assert code == 0
    data = json.loads(out)
    assert data["fundamental_hz"] == pytest.approx(0.74, rel=1e-3)
    assert data["harmonics"][0]["amplitude"] == pytest.approx(2.0, rel=0.01)
    assert data["samples"] == 1000
    assert any("longest part" in note and "lines 202-1201" in note for note in data["notes"])


def test_gaps_longest_with_a_nan_run_and_a_sample_rate(tmp_path: Path) -> None:
    t = np.arange(3000) * 0.01
    x = 36.5 + np.sin(2 * np.pi * 1.3 * t)
    x[1000:1400] = np.nan  # 4 s of 30 s
    log = read_log(_csv(tmp_path / "nan.csv", t, x))
    signal = uniform_signal(log, "tension", fs=100.0, on_gap="longest")
    assert signal.values.size == 1600 and signal.t0 == pytest.approx(14.0)
    assert np.all(np.isfinite(signal.values))
    with pytest.raises(ParameterError, match="--gaps"):
        uniform_signal(log, "tension", fs=100.0, on_gap="bridge")
