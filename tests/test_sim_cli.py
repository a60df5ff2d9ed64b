"""``webtension lines`` and ``webtension simulate``."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pandas as pd
import pytest

from webtension.cli.main import main
from webtension.sim import builtin_line_path


def run(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    code = 0
    try:
        main(args)
    except SystemExit as exc:
        code = int(exc.code or 0)
    out, err = capsys.readouterr()
    return code, out, err


def test_lines_lists_the_builtin_lines(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(["lines"], capsys)
    assert code == 0
    names = [line.split()[0] for line in out.splitlines()]
    assert {"osu", "fife"} <= set(names)


def test_lines_show_prints_the_toml(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(["lines", "show", "fife"], capsys)
    assert code == 0
    assert out == builtin_line_path("fife").read_text()
    assert tomllib.loads(out)["line"]["name"] == "fife"
    code, _, err = run(["lines", "show", "nope"], capsys)
    assert code == 2 and "built-in" in err and len(err.strip().splitlines()) == 1


def test_simulate_builtin_writes_csv_and_summary(tmp_path: Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    out_dir = tmp_path / "run"
    code, out, err = run(["simulate", "osu", "--duration", "0.3", "--out", str(out_dir),
                          "--format", "csv", "--lock", "passive", "--controller", "pi", "--param", "kp=2e-3",
                          "--param", "ki=6e-3", "--no-progress"], capsys)
    assert code == 0, err
    assert "span6" in out and "mean N" in out and "x real time" in out
    frame = pd.read_csv(out_dir / "result.csv", index_col="time_s")
    assert frame["span6.tension_N"].iloc[0] == pytest.approx(36.5)
    assert frame["passive.position_m"].nunique() == 1  # locked
    assert (out_dir / "line.toml").read_text() == builtin_line_path("osu").read_text()


def test_simulate_file_with_parquet_and_speed(tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "my_line.toml"
    path.write_text(builtin_line_path("osu").read_text())
    code, out, err = run(["simulate", str(path), "--duration", "0.2", "--out", str(tmp_path),
                          "--format", "parquet", "--speed", "200 fpm", "--lock-all"], capsys)
    assert code == 0, err
    frame = pd.read_parquet(tmp_path / "result.parquet")
    assert frame["master.speed_m_s"].iloc[0] == pytest.approx(1.016)


@pytest.mark.parametrize(("args", "needle"), [
    (["simulate", "osu", "--duration", "-1"], "--duration"),
    (["simulate", "osu", "--duration", "0.1", "--format", "xls"], "--format"),
    (["simulate", "osu", "--duration", "0.1", "--controller", "pid"], "controller"),
    (["simulate", "osu", "--duration", "0.1", "--param", "kp=1"], "--param"),
    (["simulate", "osu", "--duration", "0.1", "--lock", "master"], "dancer"),
    (["simulate", "osu", "--duration", "0.1", "--dt", "0.05"], "dt"),
])
def test_simulate_bad_input_exits_2_with_one_line(args: list[str], needle: str,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run(args, capsys)
    assert code == 2
    assert needle in err and len(err.strip().splitlines()) == 1


def test_simulate_reports_the_file_line_of_a_bad_value(tmp_path: Path,
                                                       capsys: pytest.CaptureFixture[str]
                                                       ) -> None:
    text = builtin_line_path("osu").read_text().replace('length = "1.2 m"',
                                                       'length = "-1.2 m"', 1)
    path = tmp_path / "bad.toml"
    path.write_text(text)
    number = next(i for i, ln in enumerate(text.splitlines(), 1) if '"-1.2 m"' in ln)
    code, _, err = run(["simulate", str(path), "--duration", "0.1"], capsys)
    assert code == 2
    assert f"bad.toml:{number} [span 'span3'] length" in err


def test_simulate_speed_profile(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run(["simulate", "osu", "--duration", "3", "--out", str(tmp_path),
                        "--format", "csv", "--lock-all", "--speed-profile", "0.5:56 fpm,1.5:200 fpm"], capsys)
    assert code == 0, err
    frame = pd.read_csv(tmp_path / "result.csv", index_col="time_s")
    assert frame["master.speed_m_s"].iloc[0] == pytest.approx(0.2845, abs=1e-3)
    assert frame["master.speed_m_s"].iloc[-500:].mean() == pytest.approx(1.016, abs=5e-3)
    code, _, err = run(["simulate", "osu", "--duration", "1", "--speed-profile", "2"], capsys)
    assert code == 2 and "--speed-profile" in err
