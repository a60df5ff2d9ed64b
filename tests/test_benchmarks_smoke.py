"""The benchmark scripts still run (tiny durations: seconds, not a measurement)."""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
import pytest

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"


@pytest.fixture(scope="module", autouse=True)
def _on_path():
    sys.path.insert(0, str(BENCH))
    yield
    sys.path.remove(str(BENCH))


def test_closed_loop_benchmark_agrees_across_implementations() -> None:
    import bench_closed_loop

    report = bench_closed_loop.run(0.3, pc_duration=0.1, repeat=1)
    text = bench_closed_loop.format_report(report)
    assert "python-control" in text and "dlsim" in text
    # every ratio is against webtension's run, except dlsim's (against webtension without
    # limits): the rows must divide back to one baseline each
    rows = {name: (seconds, ratio) for name, seconds, ratio, _diff, _note in report["rows"]}
    linear = rows.pop("scipy.signal.dlsim (closed linear loop)")
    baselines = [seconds / ratio for seconds, ratio in rows.values()]
    assert baselines == pytest.approx([baselines[0]] * len(baselines), rel=1e-9)
    assert linear[0] / linear[1] == pytest.approx(rows["webtension (numba, no limits)"][0])
    for _name, _seconds, _ratio, diff, _note in report["rows"]:
        assert diff <= 1e-9
    assert report["max_command_diff"] <= 1e-9


def test_plant_of_benchmark_is_eq9() -> None:
    import bench_closed_loop

    from webtension.model.paper_active import active_transfer_functions
    from webtension.model.presets import osu_section

    plant = bench_closed_loop.paper_active_plant()
    tfs = active_transfer_functions(osu_section())
    for f_hz in (0.1, 0.74, 5.0, 40.0):
        s = 2j * np.pi * f_hz
        g = plant.c @ np.linalg.solve(s * np.eye(4) - plant.a, plant.b) + plant.d
        assert g[0, 0] == pytest.approx(complex(tfs["T0_to_T2"](s)), rel=1e-9)
        assert g[0, 1] == pytest.approx(complex(tfs["U_to_T2"](s)), rel=1e-9)


def test_batch_and_line_benchmarks_and_run_all() -> None:
    import run_all

    start = time.perf_counter()
    report = run_all.run(quick=True)
    elapsed = time.perf_counter() - start
    text = run_all.format_report(report)
    assert "Targets:" in text and "M set-steps/s" in text
    # the user's edge, tiny: every figure printed with its target and baseline (no timing
    # is asserted)
    assert "User's-edge benchmark" in text and "target" in text and "baseline" in text
    edge = report["edge"]
    assert set(edge["files"]["formats"]) == {"default", "csv"}
    assert edge["files"]["formats"]["default"]["file"] == "result.parquet"
    formats = edge["files"]["formats"]
    assert formats["csv"]["shape"][1] == formats["default"]["shape"][1]
    assert edge["startup"]
    assert edge["logs"]["read_log_s"] < elapsed  # a part of the run's own time
    assert report["batch"]["diverged"] == 0
    pi = report["line"]["pi"]  # the loop is a part of the whole call
    assert pi["realtime"] >= pi["realtime_total"] > 0


def test_study_design_benchmark_compares_two_trees(capsys: pytest.CaptureFixture[str],
                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    import bench_study_design

    src = Path(__file__).resolve().parents[1] / "src"
    monkeypatch.setattr(sys, "argv", ["bench", "--baseline", str(src), "--lines", "1",
                                      "--rounds", "1"])
    bench_study_design.main()
    out = capsys.readouterr().out
    assert "same gains on all 1 lines: True" in out and "speed-up" in out
