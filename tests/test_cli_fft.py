"""``webtension fft`` end to end on synthetic DAQ logs."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from webtension.cli.main import main


def _run(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as info:
        main(args)
        raise SystemExit(0)
    out = capsys.readouterr()
    return int(info.value.code or 0), out.out, out.err


def _log(path: Path, t: np.ndarray, x: np.ndarray, *, semicolon: bool = False) -> Path:
    sep = ";" if semicolon else ","
    rows = [f"{a:.6f}{sep}{b:.6f}" for a, b in zip(t, x, strict=True)]
    if semicolon:
        rows = [r.replace(".", ",") for r in rows]
    path.write_text(f"time [s]{sep}tension [N]\n" + "\n".join(rows) + "\n", encoding="utf-8")
    return path


FS, F0 = 100.0, 0.7437  # 0.7437 Hz lies between bins for every record length used here


def _signal(n: int, amp1: float, amp2: float) -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(n) / FS
    x = 36.5 + amp1 * np.sin(2 * np.pi * F0 * t) + amp2 * np.sin(2 * np.pi * 2 * F0 * t + 0.5)
    return t, x


def test_fft_json_between_bins_with_harmonics(tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    t, x = _signal(3333, 2.0, 0.7)
    path = _log(tmp_path / "a.csv", t, x, semicolon=True)
    code, out, _ = _run(["fft", str(path), "--column", "tension", "--fs", "100",
                         "--harmonics", "3", "--json"], capsys)
    assert code == 0
    data = json.loads(out)
    assert data["fundamental_hz"] == pytest.approx(F0, rel=1e-3)
    amps = [h["amplitude"] for h in data["harmonics"]]
    assert amps[0] == pytest.approx(2.0, rel=0.02) and amps[1] == pytest.approx(0.7, rel=0.03)
    assert data["harmonics"][1]["freq_hz"] == pytest.approx(2 * F0, rel=1e-3)
    assert data["unit"] == "N"
    assert "reduction_percent" not in data


def test_fft_compare_two_logs(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    before = _log(tmp_path / "locked.csv", *_signal(3000, 2.0, 0.3))
    after = _log(tmp_path / "passive.csv", *_signal(2700, 1.44, 0.3))
    code, out, _ = _run(["fft", str(before), "--column", "tension", "--time-column", "time",
                         "--compare", str(after), "--json"], capsys)
    assert code == 0
    assert json.loads(out)["reduction_percent"] == pytest.approx(28.0, abs=0.5)


def test_fft_switch_on_with_nan_gaps_and_jitter(tmp_path: Path,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    rng = np.random.default_rng(2)
    t = np.cumsum(np.full(3000, 0.01) * (1 + 0.1 * rng.uniform(-1, 1, 3000)))
    amp = np.where(t < 10.0, 2.0, 0.5)
    x = 66.7 + amp * np.sin(2 * np.pi * 5.53 * t)
    x[[100, 101, 2000]] = np.nan
    path = _log(tmp_path / "fife.csv", t, x)
    text = path.read_text().replace("nan", "")
    path.write_text(text)
    code, out, _ = _run(["fft", str(path), "--column", "tension", "--time-column", "time",
                         "--switch-on", "10", "--settle", "0.5", "--json"], capsys)
    assert code == 0
    data = json.loads(out)
    assert data["reduction_percent"] == pytest.approx(75.0, abs=2.0)
    assert any("resampled" in n for n in data["notes"])
    assert any("filled" in n for n in data["notes"])


def test_fft_text_output_and_plot(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = _log(tmp_path / "a.csv", *_signal(2000, 1.0, 0.0))
    plot = tmp_path / "spectrum.png"
    code, out, _ = _run(["fft", str(path), "--column", "tension", "--fs", "100",
                         "--plot", str(plot)], capsys)
    assert code == 0
    assert "fundamental 0.743" in out
    assert plot.stat().st_size > 1000
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_fft_malformed_line_exits_2_with_line_number(tmp_path: Path,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    path = _log(tmp_path / "bad.csv", *_signal(100, 1.0, 0.0))
    lines = path.read_text().splitlines()
    lines[41] = "0.400000,36.5x"
    path.write_text("\n".join(lines) + "\n")
    code, out, err = _run(["fft", str(path), "--column", "tension", "--fs", "100"], capsys)
    assert code == 2
    assert err.count("\n") == 1 and f"{path}:42" in err
    assert "Traceback" not in err


@pytest.mark.parametrize("extra", [[], ["--fs", "100", "--time-column", "time"]])
def test_fft_needs_exactly_one_of_fs_and_time_column(tmp_path: Path, extra: list[str],
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    path = _log(tmp_path / "a.csv", *_signal(100, 1.0, 0.0))
    code, _, err = _run(["fft", str(path), "--column", "tension", *extra], capsys)
    assert code == 2 and "exactly one" in err


def test_fft_unknown_column_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = _log(tmp_path / "a.csv", *_signal(100, 1.0, 0.0))
    code, _, err = _run(["fft", str(path), "--column", "force", "--fs", "100"], capsys)
    assert code == 2 and "tension" in err
