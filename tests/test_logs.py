"""Reading real DAQ tension logs: delimiters, decimal commas, unit headers, gaps, time stamps."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from webtension.errors import ParameterError
from webtension.io.logs import read_log, uniform_signal


@pytest.fixture(autouse=True, params=["arrow", "pandas"])
def engine(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> str:
    """Every test runs on both bulk readers: Arrow's, and pandas' when pyarrow is missing."""
    if request.param == "pandas":
        monkeypatch.setattr("webtension.io._text._have_pyarrow", lambda: False)
    return str(request.param)


def _write(tmp_path: Path, text: str, name: str = "log.csv") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_comma_csv_with_bracket_units(tmp_path: Path) -> None:
    path = _write(tmp_path, "time [s],tension [N],speed (m/s)\n0,36.5,1.0\n0.01,36.6,1.0\n"
                  "0.02,36.4,1.01\n")
    log = read_log(path)
    assert log.names == ("time", "tension", "speed")
    assert log.units == {"time": "s", "tension": "N", "speed": "m/s"}
    assert log.delimiter == "," and log.decimal == "."
    assert log.column("tension").tolist() == [36.5, 36.6, 36.4]
    assert log.column("Tension [N]").tolist() == [36.5, 36.6, 36.4]
    assert log.line_numbers.tolist() == [2, 3, 4]


def test_semicolon_decimal_comma_preamble_and_units_row(tmp_path: Path) -> None:
    text = ("# exported by DAQ 5.1\nSample rate: 100 Hz\nChannel;Zeit;Zugkraft\n"
            "Zeit;Zugkraft\ns;N\n0,00;36,50\n0,01;-1,25e1\n0,02;36,70\n")
    log = read_log(_write(tmp_path, text))
    assert log.delimiter == ";" and log.decimal == ","
    assert log.names == ("Zeit", "Zugkraft")
    assert log.units == {"Zeit": "s", "Zugkraft": "N"}
    assert log.column("zugkraft").tolist() == [36.5, -12.5, 36.7]
    assert log.line_numbers.tolist() == [6, 7, 8]


def test_tab_delimited_slash_units_and_no_header(tmp_path: Path) -> None:
    log = read_log(_write(tmp_path, "t/s\tT/N\n0\t1\n1\t2\n"))
    assert log.units == {"t": "s", "T": "N"}
    bare = read_log(_write(tmp_path, "0;1\n1;2\n", "bare.csv"))
    assert bare.names == ("column1", "column2")


def test_missing_values_read_as_nan_and_are_filled(tmp_path: Path) -> None:
    rows = [f"{i * 0.01:.2f},{'' if i in (3, 4) else ('NaN' if i == 7 else 36.0 + i)}"
            for i in range(20)]
    log = read_log(_write(tmp_path, "time [s],tension [N]\n" + "\n".join(rows) + "\n"))
    assert int(np.isnan(log.column("tension")).sum()) == 3
    signal = uniform_signal(log, "tension", time_column="time")
    assert signal.filled == 3
    assert signal.values[3] == pytest.approx(39.0) and signal.values[7] == pytest.approx(43.0)
    assert any("filled 3" in note for note in signal.notes)
    by_rate = uniform_signal(log, "tension", fs=100.0)
    assert np.allclose(by_rate.values, signal.values)


def test_too_many_missing_is_an_error(tmp_path: Path) -> None:
    rows = [f"{i},{'nan' if i % 2 else 1.0}" for i in range(20)]
    log = read_log(_write(tmp_path, "t,x\n" + "\n".join(rows) + "\n"))
    with pytest.raises(ParameterError, match="missing"):
        uniform_signal(log, "x", fs=1.0)


def test_non_uniform_timestamps_are_resampled(tmp_path: Path) -> None:
    rng = np.random.default_rng(1)
    t = np.cumsum(0.01 * (1 + 0.2 * rng.uniform(-1, 1, 3000)))
    x = 2.0 * np.sin(2 * np.pi * 1.7 * t)
    text = "time [s];tension [N]\n" + "\n".join(
        f"{a:.6f};{b:.6f}".replace(".", ",") for a, b in zip(t, x, strict=True)) + "\n"
    signal = uniform_signal(read_log(_write(tmp_path, text)), "tension", time_column="time")
    assert signal.resampled
    assert signal.fs == pytest.approx(100.0, rel=0.02)
    grid = signal.t0 + np.arange(signal.values.size) / signal.fs
    assert np.max(np.abs(signal.values - 2.0 * np.sin(2 * np.pi * 1.7 * grid))) < 0.01
    assert any("resampled" in note for note in signal.notes)


def test_time_gap_is_reported(tmp_path: Path) -> None:
    t = np.r_[np.arange(50), np.arange(53, 100)] * 0.1  # 3 samples missing: bridged
    text = "t,x\n" + "\n".join(f"{a:.1f},{np.sin(a):.5f}" for a in t) + "\n"
    signal = uniform_signal(read_log(_write(tmp_path, text)), "x", time_column="t")
    assert signal.resampled
    assert signal.values.size == 100
    assert any("gaps" in note and "line 51" in note for note in signal.notes)


def test_iso_datetime_time_column(tmp_path: Path) -> None:
    text = ("timestamp,tension\n2024-05-01 10:00:00.000,1\n2024-05-01 10:00:00.500,2\n"
            "2024-05-01 10:00:01.000,3\n")
    log = read_log(_write(tmp_path, text))
    assert log.column("timestamp").tolist() == [0.0, 0.5, 1.0]
    assert log.units["timestamp"] == "s"
    assert uniform_signal(log, "tension", time_column="timestamp").fs == pytest.approx(2.0)


@pytest.mark.parametrize(("text", "line", "match"), [
    ("t,x\n0,1\n1,2\n2,abc\n", 4, "number"),
    ("t,x\n0,1\n1,2,3\n", 3, "2 fields"),
    ("t;x\n0;1\n1;2\n2\n", 4, "2 fields"),
])
def test_malformed_line_is_reported_with_its_number(tmp_path: Path, text: str, line: int,
                                                    match: str) -> None:
    path = _write(tmp_path, text)
    with pytest.raises(ParameterError, match=match) as info:
        read_log(path)
    assert f"{path}:{line}:" in str(info.value)


def test_time_going_back_is_reported_with_its_line(tmp_path: Path) -> None:
    path = _write(tmp_path, "t,x\n0,1\n1,2\n0.5,3\n2,4\n")
    with pytest.raises(ParameterError, match="goes back") as info:
        uniform_signal(read_log(path), "x", time_column="t")
    assert f"{path}:4" in str(info.value)
    path = _write(tmp_path, "t,x\n0,1\n1,2\n1,3\n", "dup.csv")
    with pytest.raises(ParameterError, match="repeats"):
        uniform_signal(read_log(path), "x", time_column="t")


def test_unknown_column_lists_the_columns(tmp_path: Path) -> None:
    log = read_log(_write(tmp_path, "t,x\n0,1\n"))
    with pytest.raises(ParameterError, match=r"\['t', 'x'\]"):
        log.column("tension")


@pytest.mark.parametrize("text", ["", "# only a comment\n", "a,b\nc,d\n"])
def test_files_without_data_are_errors(tmp_path: Path, text: str) -> None:
    with pytest.raises(ParameterError, match="log"):
        read_log(_write(tmp_path, text))


def test_missing_file_is_an_error(tmp_path: Path) -> None:
    with pytest.raises(ParameterError, match="readable"):
        read_log(tmp_path / "nope.csv")


def test_fs_and_time_column_are_exclusive(tmp_path: Path) -> None:
    log = read_log(_write(tmp_path, "t,x\n0,1\n1,2\n"))
    with pytest.raises(ParameterError, match="exactly one"):
        uniform_signal(log, "x")
    with pytest.raises(ParameterError, match="exactly one"):
        uniform_signal(log, "x", fs=1.0, time_column="t")


@given(values=st.lists(st.floats(-1e6, 1e6, allow_nan=False), min_size=2, max_size=40),
       style=st.sampled_from([(",", "."), (";", "."), (";", ","), ("\t", ","), ("\t", ".")]),
       header=st.sampled_from(["tension [N]", "tension (N)", "tension/N", "tension in N"]))
def test_round_trip_of_random_files(values: list[float], style: tuple[str, str],
                                    header: str) -> None:
    import tempfile

    sep, dec = style
    rows = [f"{i * 0.5!r}{sep}{v!r}".replace(".", dec) if dec == "," else f"{i * 0.5!r}{sep}{v!r}"
            for i, v in enumerate(values)]
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "log.csv"
        path.write_text(f"time [s]{sep}{header}\n" + "\n".join(rows) + "\n")
        log = read_log(path)
    assert log.names == ("time", "tension") and log.units["tension"] == "N"
    assert log.column("tension").tolist() == values
    assert log.delimiter == sep


def test_unit_from_webtension_column_suffix(tmp_path) -> None:  # type: ignore[no-untyped-def]
    from webtension.io.logs import read_log, uniform_signal

    path = tmp_path / "result.csv"
    rows = ["time_s,span6.tension_N,active.velocity_m_s"]
    rows += [f"{i / 100},{36.5 + 0.1 * (i % 7)},{0.001 * i}" for i in range(50)]
    path.write_text("\n".join(rows) + "\n")
    log = read_log(path)
    assert uniform_signal(log, "span6.tension_N", time_column="time_s").unit == "N"
    assert uniform_signal(log, "active.velocity_m_s", time_column="time_s").unit == "m/s"


def test_blank_and_comment_lines_inside_the_data_keep_line_numbers(tmp_path: Path) -> None:
    text = "t,x\n0,1\n\n1,2\n# operator note\n   \n2,3\n3,oops\n"
    path = _write(tmp_path, text)
    with pytest.raises(ParameterError, match="number") as info:
        read_log(path)
    assert f"{path}:8:" in str(info.value)
    log = read_log(_write(tmp_path, text.replace("3,oops\n", "3,4\n"), "ok.csv"))
    assert log.column("x").tolist() == [1.0, 2.0, 3.0, 4.0]
    assert log.line_numbers.tolist() == [2, 4, 7, 8]
