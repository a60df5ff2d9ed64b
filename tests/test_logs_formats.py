"""Plant log formats: each binary format on files its own library writes, and DAQ text exports."""

from __future__ import annotations

import datetime as dt
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from webtension.errors import ParameterError
from webtension.io.logs import read_log, uniform_signal

FS, F0 = 200.0, 1.37


def _tone(n: int) -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(n) / FS
    return t, 36.5 + 2.0 * np.sin(2 * np.pi * F0 * t)


# --- binary formats, written by their own libraries ------------------------------------------


def _write_tdms(path: Path, channels: dict[str, np.ndarray], *, unit: str = "N",
                increment: float | None = None) -> Path:
    from nptdms import ChannelObject, TdmsWriter

    with TdmsWriter(str(path)) as writer:
        objects = []
        for name, data in channels.items():
            props: dict[str, object] = {"unit_string": unit}
            if increment is not None:
                props.update(wf_increment=increment, wf_start_offset=0.0)
            objects.append(ChannelObject("Measurements", name, data, properties=props))
        writer.write_segment(objects)
    return path


def test_tdms_waveform_channels_with_units_and_time(tmp_path: Path) -> None:
    t, x = _tone(800)
    path = _write_tdms(tmp_path / "line.tdms", {"tension": x, "speed": np.full(800, 1.5)},
                       increment=1 / FS)
    log = read_log(path)
    assert log.format == "tdms"
    assert log.names == ("tension", "speed", "time")
    assert log.units["tension"] == "N" and log.units["time"] == "s"
    assert np.array_equal(log.column("tension"), x)
    signal = uniform_signal(log, "tension", time_column="time")
    assert signal.fs == pytest.approx(FS) and signal.unit == "N"
    only = read_log(path, columns=["tension"])
    assert list(only.columns) == ["tension"]


def test_tdms_string_channel_is_a_text_column(tmp_path: Path) -> None:
    _, x = _tone(50)
    path = _write_tdms(tmp_path / "s.tdms", {"tension": x,
                                             "status": np.array(["OK"] * 50, dtype=object)})
    log = read_log(path)
    assert "status" in log.text_columns
    with pytest.raises(ParameterError, match="holds text"):
        log.column("status")


def test_mat_vectors_and_matrix_columns(tmp_path: Path) -> None:
    import scipy.io

    t, x = _tone(600)
    path = tmp_path / "run.mat"
    scipy.io.savemat(path, {"t": t[:, None], "tension": x, "both": np.column_stack([x, 2 * x]),
                            "label": "locked dancer", "fs": FS})
    log = read_log(path)
    assert log.format == "mat"
    assert set(log.names) == {"t", "tension", "both_1", "both_2"}
    assert np.array_equal(log.column("both_2"), 2 * x)
    assert uniform_signal(log, "tension", time_column="t").fs == pytest.approx(FS)
    assert any("label" in note for note in log.notes)


def test_mat_v4_is_read_by_its_extension(tmp_path: Path) -> None:
    import scipy.io

    t, x = _tone(100)
    path = tmp_path / "old.mat"
    scipy.io.savemat(path, {"t": t, "x": x}, format="4")
    assert np.array_equal(read_log(path).column("x"), x)


def test_parquet_numeric_timestamp_and_string_columns(tmp_path: Path) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    t, x = _tone(400)
    stamps = np.datetime64("2026-12-14T10:00:00") + (t * 1e9).astype("timedelta64[ns]")
    table = pa.table({"stamp": pa.array(stamps), "tension [N]": x,
                      "status": ["OK"] * 400, "count": np.arange(400, dtype=np.int32)})
    path = tmp_path / "log.parquet"
    pq.write_table(table, path)
    log = read_log(path)
    assert log.format == "parquet" and log.units["tension"] == "N"
    assert "status" in log.text_columns
    assert np.allclose(log.column("stamp"), t, atol=1e-9) and log.units["stamp"] == "s"
    assert uniform_signal(log, "tension", time_column="stamp").fs == pytest.approx(FS)
    assert log.column("count").dtype == np.float64


def test_xlsx_metadata_header_units_text_and_datetimes(tmp_path: Path) -> None:
    import openpyxl

    t, x = _tone(120)
    book = openpyxl.Workbook()
    sheet = book.active
    sheet.append(["Line 3 unwind export"])
    sheet.append(["Zeit", "Zugkraft", "Status"])
    sheet.append(["", "N", ""])
    start = dt.datetime(2026, 12, 14, 10, 0, 0)
    for a, b in zip(t, x, strict=True):
        sheet.append([start + dt.timedelta(seconds=float(a)), float(b), "OK"])
    path = tmp_path / "export.xlsx"
    book.save(path)
    log = read_log(path)
    assert log.format == "xlsx"
    assert log.names == ("Zeit", "Zugkraft", "Status")
    assert log.units["Zugkraft"] == "N" and "Status" in log.text_columns
    assert np.allclose(log.column("Zugkraft"), x)
    assert np.allclose(log.column("Zeit"), t, atol=1e-3)
    assert log.line_numbers[0] == 4
    assert uniform_signal(log, "Zugkraft", time_column="Zeit").fs == pytest.approx(FS, rel=1e-3)


def test_xlsx_bad_cell_names_its_row(tmp_path: Path) -> None:
    import openpyxl

    book = openpyxl.Workbook()
    sheet = book.active
    sheet.append(["t", "x"])
    for i in range(20):
        sheet.append([i * 0.1, "broken" if i == 12 else float(i)])
    path = tmp_path / "bad.xlsx"
    book.save(path)
    with pytest.raises(ParameterError) as info:
        read_log(path)
    assert f"{path}:14" in str(info.value)


@pytest.mark.parametrize("module", ["nptdms", "openpyxl"])
def test_missing_optional_reader_is_one_line_with_the_extra(tmp_path: Path, module: str,
                                                            monkeypatch: pytest.MonkeyPatch
                                                            ) -> None:
    import sys

    if module == "nptdms":
        path = _write_tdms(tmp_path / "a.tdms", {"x": np.arange(10.0)})
    else:
        import openpyxl

        book = openpyxl.Workbook()
        book.active.append(["x"])
        book.active.append([1.0])
        path = tmp_path / "a.xlsx"
        book.save(path)
    monkeypatch.setitem(sys.modules, module, None)  # import now raises ImportError
    with pytest.raises(ParameterError, match=r"pip install webtension\[logs\]") as info:
        read_log(path)
    assert "\n" not in str(info.value)


@settings(max_examples=25, deadline=None)
@given(values=st.lists(st.floats(-1e9, 1e9, allow_nan=False), min_size=2, max_size=60),
       fmt=st.sampled_from(["tdms", "mat", "parquet", "xlsx"]))
def test_binary_round_trip(values: list[float], fmt: str) -> None:
    x = np.array(values)
    t = np.arange(x.size) / FS
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / f"log.{fmt}"
        if fmt == "tdms":
            _write_tdms(path, {"t": t, "x": x})
        elif fmt == "mat":
            import scipy.io

            scipy.io.savemat(path, {"t": t, "x": x})
        elif fmt == "parquet":
            import pyarrow as pa
            import pyarrow.parquet as pq

            pq.write_table(pa.table({"t": t, "x": x}), path)
        else:
            import openpyxl

            book = openpyxl.Workbook()
            book.active.append(["t", "x"])
            for a, b in zip(t, x, strict=True):
                book.active.append([float(a), float(b)])
            book.save(path)
        log = read_log(path)
    if fmt == "xlsx":  # Excel (and openpyxl writing it) keeps 15 significant digits
        assert np.allclose(log.column("x"), values, rtol=1e-14, atol=0)
        assert np.allclose(log.column("t"), t, rtol=1e-14, atol=0)
    else:
        assert log.column("x").tolist() == values
        assert log.column("t").tolist() == t.tolist()


# --- text exports -------------------------------------------------------------------------


def _write(path: Path, text: str, encoding: str = "utf-8") -> Path:
    path.write_bytes(text.encode(encoding))
    return path


def test_text_columns_are_ignored_unless_selected(tmp_path: Path) -> None:
    rows = "\n".join(f"{i * 0.01:.2f},{'OK' if i % 3 else 'WARN'},ch{i % 2},{36 + i}"
                     for i in range(30))
    path = _write(tmp_path / "a.csv", "time [s],status,channel,tension [N]\n" + rows + "\n")
    log = read_log(path)
    assert log.names == ("time", "status", "channel", "tension")
    assert set(log.text_columns) == {"status", "channel"}
    assert list(log.columns) == ["time", "tension"]
    assert log.resolve("4") == "tension"
    with pytest.raises(ParameterError, match="holds text") as info:
        log.column("2")
    assert "'WARN'" in str(info.value) and f"{path}:2" in str(info.value)


def test_column_selection_reads_only_those(tmp_path: Path) -> None:
    path = _write(tmp_path / "a.csv", "a,b,c\n" + "\n".join(f"{i},{2 * i},{3 * i}"
                                                          for i in range(10)) + "\n")
    log = read_log(path, columns=["c", 1])
    assert sorted(log.columns) == ["a", "c"]
    with pytest.raises(ParameterError, match="columns"):
        read_log(path, columns=["zzz"])


def test_locale_datetimes_with_decimal_commas_and_metadata(tmp_path: Path) -> None:
    start = dt.datetime(2026, 12, 14, 10, 0, 0)
    rows = []
    for i in range(40):
        stamp = start + dt.timedelta(milliseconds=5 * i)
        value = f"{36.5 + 0.1 * i:.3f}".replace(".", ",")
        rows.append(f"{stamp:%d.%m.%Y %H:%M:%S},{stamp.microsecond // 1000:03d};{value}")
    text = ("Anlage;Wickler 2\nAbtastrate;200 Hz\nKanäle;2\n\nZeitstempel;Zugkraft\n;N\n"
            + "\n".join(rows) + "\n")
    log = read_log(_write(tmp_path / "de.csv", text))
    assert log.delimiter == ";" and log.decimal == ","
    assert log.names == ("Zeitstempel", "Zugkraft") and log.units["Zugkraft"] == "N"
    assert np.allclose(log.column("Zeitstempel"), np.arange(40) * 0.005, atol=1e-9)
    assert log.column("Zugkraft")[3] == pytest.approx(36.8)
    assert uniform_signal(log, "Zugkraft", time_column="Zeitstempel").fs == pytest.approx(200.0)
    assert any("locale" in note for note in log.notes)


def test_iso_8601_with_t_and_zone(tmp_path: Path) -> None:
    rows = "\n".join(f"2026-12-14T10:00:0{i}.500Z,{i}" for i in range(8))
    log = read_log(_write(tmp_path / "iso.csv", "stamp,x\n" + rows + "\n"))
    assert log.column("stamp").tolist() == [float(i) for i in range(8)]


def test_excel_serial_days(tmp_path: Path) -> None:
    days = 46005.25 + np.arange(20) / 86400.0  # one row per second
    rows = "\n".join(f"{float(d)!r}\t{i}" for i, d in enumerate(days))
    log = read_log(_write(tmp_path / "x.txt", "Time [d]\ttension [N]\n" + rows + "\n"))
    assert np.allclose(log.column("Time"), np.arange(20), atol=1e-5)
    assert log.units["Time"] == "s"
    assert uniform_signal(log, "tension", time_column="Time").fs == pytest.approx(1.0, rel=1e-6)


@pytest.mark.parametrize("encoding", ["utf-8", "utf-8-sig", "utf-16", "utf-16-le", "utf-16-be",
                                      "cp1252"])
def test_encodings(tmp_path: Path, encoding: str) -> None:
    text = "Zeit [s];Temperatur [°C];Zugkraft [N]\n" + "\n".join(
        f"{i},0;{20 + i},5;{36 + i},25" for i in range(12)) + "\n"
    log = read_log(_write(tmp_path / "e.csv", text, encoding))
    assert log.names == ("Zeit", "Temperatur", "Zugkraft")
    assert log.units["Temperatur"] == "°C"
    assert log.column("Zugkraft")[2] == pytest.approx(38.25)


def test_millisecond_time_column(tmp_path: Path) -> None:
    rows = "\n".join(f"{i * 5},{np.sin(i / 3):.6f}" for i in range(100))
    log = read_log(_write(tmp_path / "ms.csv", "t [ms],x\n" + rows + "\n"))
    signal = uniform_signal(log, "x", time_column="t")
    assert signal.fs == pytest.approx(200.0)
    assert any("ms" in note for note in signal.notes)


_STYLES = [(",", "."), (";", ","), ("\t", ","), ("\t", "."), (";", ".")]


@settings(max_examples=60, deadline=None)
@given(values=st.lists(st.floats(-1e6, 1e6, allow_nan=False), min_size=3, max_size=40),
       style=st.sampled_from(_STYLES), encoding=st.sampled_from(["utf-8", "utf-8-sig",
                                                                 "utf-16"]),
       units_row=st.booleans(), metadata=st.integers(0, 3), status=st.booleans(),
       time_style=st.sampled_from(["seconds", "iso", "locale"]))
def test_text_round_trip(values: list[float], style: tuple[str, str], encoding: str,
                         units_row: bool, metadata: int, status: bool, time_style: str) -> None:
    sep, dec = style
    start = dt.datetime(2026, 12, 14, 10, 0, 0)

    def stamp(i: int) -> str:
        when = start + dt.timedelta(milliseconds=250 * i)
        if time_style == "seconds":
            text = f"{i * 0.25!r}"
            return text.replace(".", dec)
        if time_style == "iso":
            return f"{when:%Y-%m-%dT%H:%M:%S}.{when.microsecond // 1000:03d}"
        return f"{when:%d.%m.%Y %H:%M:%S}{dec}{when.microsecond // 1000:03d}"

    def number(v: float) -> str:
        return repr(v).replace(".", dec)

    lines = [f"Meta {k}: value" for k in range(metadata)]
    lines.append(sep.join(["time", *(["status"] if status else []), "tension"]))
    if units_row:
        lines.append(sep.join(["s", *([""] if status else []), "N"]))
    for i, v in enumerate(values):
        lines.append(sep.join([stamp(i), *(["OK"] if status else []), number(v)]))
    with tempfile.TemporaryDirectory() as d:
        path = _write(Path(d) / "log.csv", "\n".join(lines) + "\n", encoding)
        log = read_log(path)
    assert log.column("tension").tolist() == values
    assert np.allclose(log.column("time"), 0.25 * np.arange(len(values)), atol=1e-9)
    assert log.delimiter == sep
    assert ("status" in log.text_columns) == status
    if units_row:
        assert log.units["tension"] == "N"


def test_time_of_day_stamps_with_a_missing_one(tmp_path: Path) -> None:
    rows = [f"10:00:{i // 10:02d}.{i % 10}00\t{i}" if i != 7 else f"\t{i}" for i in range(50)]
    log = read_log(_write(tmp_path / "tod.tsv", "Uhrzeit\tx\n" + "\n".join(rows) + "\n"))
    stamps = log.column("Uhrzeit")
    assert np.isnan(stamps[7]) and stamps[49] == pytest.approx(4.9)
    signal = uniform_signal(log, "x", time_column="Uhrzeit")
    assert signal.fs == pytest.approx(10.0)
    assert any("dropped 1 rows" in note for note in signal.notes)


@pytest.mark.parametrize("bad", ["2026-13-45T10:00:00", "yesterday", "14.12.2026 25:99:00"])
def test_a_bad_date_time_names_its_line(tmp_path: Path, bad: str) -> None:
    rows = [f"2026-12-14T10:00:{i:02d},{i}" for i in range(30)]
    rows[20] = f"{bad},20"
    path = _write(tmp_path / "bad.csv", "stamp,x\n" + "\n".join(rows) + "\n")
    with pytest.raises(ParameterError, match="date-time") as info:
        read_log(path)
    assert f"{path}:22" in str(info.value)


def test_a_long_metadata_block_before_the_header(tmp_path: Path) -> None:
    meta = "\n".join(f"Parameter {i}: value {i}" for i in range(1500))  # > 16 KiB
    rows = "\n".join(f"{i * 0.1:.1f};{i}" for i in range(80))
    log = read_log(_write(tmp_path / "m.csv", meta + "\nZeit [s];Kraft [N]\n" + rows + "\n"))
    assert log.names == ("Zeit", "Kraft") and log.line_numbers[0] == 1502
    assert log.column("Kraft")[-1] == 79.0
