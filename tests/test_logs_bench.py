"""benchmarks/bench_logs.py still runs and measures what it says (small files; no timing asserted)."""

from __future__ import annotations

import sys
import time
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"


def test_bench_logs_quick_run_reports_baselines_and_consistent_results(
        monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.syspath_prepend(str(BENCH))
    import bench_logs

    start = time.perf_counter()
    results = bench_logs.run(quick=True)
    elapsed = time.perf_counter() - start
    text = bench_logs.report(results)
    assert "pandas.read_csv" in text and "ratio" in text and "peak RSS" in text
    assert results["read_log"]["same_values"]
    # each timing is a part of the run's own wall time, and the ratio is the one of the two
    read = results["read_log"]
    assert 0 < read["read_log_s"] < elapsed and 0 < read["pandas_s"] < elapsed
    assert read["ratio"] == pytest.approx(read["read_log_s"] / read["pandas_s"], rel=1e-12)
    assert 0 < results["fft"]["pandas_process_s"] < elapsed
    # The end-to-end run analysed the generated tone: 0.7437 Hz, 2 N.
    assert results["fft"]["fundamental_hz"] == pytest.approx(bench_logs.F0, rel=1e-3)
    assert results["fft"]["amplitude"] == pytest.approx(2.0, rel=0.01)
    assert results["analysis"]["amplitude"] == pytest.approx(2.0, rel=0.01)
    assert results["memory"]["rows"] == 100_000
    assert results["memory"]["peak_rss_mb"] >= results["memory"]["imports_rss_mb"] * 0.5
    sys.modules.pop("bench_logs", None)
