"""Result files: streamed Parquet/CSV equal the in-memory result; --signals; atomic writes."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest

from webtension.cli.main import main
from webtension.errors import ParameterError
from webtension.sim import SimOptions, load_line, simulate
from webtension.sim.result_files import ResultWriter, default_format, round_to_resolution


def run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    try:
        main(argv)
        code = 0
    except SystemExit as exc:
        code = int(exc.code or 0)
    out, err = capsys.readouterr()
    return code, out, err


class _Collect:
    def begin(self, columns: tuple[str, ...]) -> None:
        self.columns = columns
        self.chunks: list[tuple[Any, Any]] = []

    def write(self, time: Any, data: Any) -> None:
        self.chunks.append((time.copy(), data.copy()))


def test_streamed_chunks_equal_the_in_memory_records() -> None:
    line = load_line("osu")
    opts = SimOptions(seed=3, record_every=1)
    whole = simulate(line, duration=45.0, options=opts)  # > 2 chunks of 20 000 steps
    sink = _Collect()
    start = time.perf_counter()
    streamed = simulate(line, duration=45.0, options=opts, sink=sink)
    elapsed = time.perf_counter() - start
    assert len(sink.chunks) == 3 and streamed.data.shape == (0, len(whole.columns))
    assert streamed.n_records == whole.n_records == len(whole.time) == 45000
    assert sink.columns == whole.columns
    assert np.array_equal(np.concatenate([t for t, _ in sink.chunks]), whole.time)
    assert np.array_equal(np.concatenate([d for _, d in sink.chunks], axis=1), whole.data.T)
    assert streamed.simulated_time == pytest.approx(45.0)
    assert 0 < streamed.wall_time < elapsed  # the loop's time is a part of the call's
    assert streamed.realtime_factor == pytest.approx(45.0 / streamed.wall_time, rel=1e-3)


def test_signals_select_columns_in_the_order_given() -> None:
    line = load_line("osu")
    full = simulate(line, duration=0.2)
    part = simulate(line, duration=0.2,
                    options=SimOptions(signals=("span6.tension_N", "control.*")))
    assert part.columns == ("span6.tension_N", "control.measurement_N", "control.command_m_s",
                            "control.flags")
    for c in part.columns:
        assert np.array_equal(part[c], full[c])
    with pytest.raises(ParameterError, match="signals"):
        simulate(line, duration=0.1, options=SimOptions(signals=("nope*",)))
    with pytest.raises(ParameterError, match="signals"):
        SimOptions(signals="span6.tension_N")  # type: ignore[arg-type]


def test_round_to_resolution_keeps_ten_digits_of_the_column() -> None:
    rng = np.random.default_rng(0)
    for scale in (1e-6, 1.0, 66.7, 3.6e3, 1e7):
        x = scale * rng.standard_normal(1000)
        r = round_to_resolution(x)
        assert np.max(np.abs(r - x)) <= 0.5e-9 * np.max(np.abs(x)) * (1 + 1e-6)
        assert max(len(repr(float(v)).lstrip("-").replace("e", "")) for v in r) <= 18
    assert round_to_resolution(np.zeros(3)).tolist() == [0.0, 0.0, 0.0]
    nan = round_to_resolution(np.array([np.nan, 1.23456789012]))
    assert np.isnan(nan[0]) and nan[1] == 1.23456789


@pytest.mark.parametrize("suffix", ["csv", "parquet"])
def test_writer_round_trip_nan_and_atomic_abort(tmp_path: Path, suffix: str) -> None:
    path = tmp_path / f"r.{suffix}"
    time = np.arange(5) * 1e-3
    data = np.vstack([66.7 + np.arange(5) * 1e-4, [np.nan, 1, 2, 3, 4]])
    with ResultWriter(path, ("a.tension_N", "b.x")) as w:
        w.write(time[:2], data[:, :2])
        w.write(time[2:], data[:, 2:])
        assert not path.exists()  # appears only when closed
    back = (pd.read_csv(path, index_col="time_s") if suffix == "csv"
            else pd.read_parquet(path))
    assert list(back.columns) == ["a.tension_N", "b.x"] and back.index.name == "time_s"
    assert np.allclose(back.to_numpy(), data.T, rtol=1e-9, equal_nan=True)
    assert np.isnan(back["b.x"].iloc[0])
    before = path.read_bytes()
    with pytest.raises(KeyboardInterrupt):
        with ResultWriter(path, ("a.tension_N", "b.x")) as w:
            w.write(time, data * 2)
            raise KeyboardInterrupt
    assert path.read_bytes() == before and sorted(p.name for p in tmp_path.iterdir()) == [
        path.name]
    with pytest.raises(ParameterError, match="path"):
        ResultWriter(tmp_path / "r.xlsx", ("a",))


def test_cli_default_format_signals_and_exact_parquet(tmp_path: Path,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(["simulate", "osu", "--duration", "0.3", "--out", str(tmp_path / "a"),
                          "--no-progress"], capsys)
    assert code == 0, err
    name = f"result.{default_format()}"
    assert f"wrote {tmp_path / 'a' / name}" in out
    if name.endswith(".parquet"):
        frame = pd.read_parquet(tmp_path / "a" / name)
        result = simulate(load_line("osu"), duration=0.3)
        assert np.array_equal(frame.to_numpy(), result.data)  # every value exactly
        assert np.array_equal(frame.index.to_numpy(), result.time)
    code, out, err = run(["simulate", "osu", "--duration", "0.3", "--out", str(tmp_path / "b"),
                          "--format", "csv", "--signals", "control.command_m_s,lcB.*",
                          "--no-progress"], capsys)
    assert code == 0, err
    assert "span6" in out and "mean N" in out  # the summary still covers every span
    head = (tmp_path / "b" / "result.csv").read_text().splitlines()[0]
    assert head == "time_s,control.command_m_s,lcB.filtered_N"
    code, _, err = run(["simulate", "osu", "--duration", "0.1", "--signals", "nope"], capsys)
    assert code == 2 and "signals" in err and len(err.strip().splitlines()) == 1
