"""The page's presets show the report's numbers: page = report, by construction (issue 18).

The report's rows are produced here, at the quick setting, by the report's own code path
(the calibration and the endless-platform experiment, then ``build_summary``); nothing below
compares against a number written into the test.
"""

from __future__ import annotations

import functools
import json
import math
import time
import urllib.request
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from webtension.app.experiments import ExperimentPresets, read_summary
from webtension.app.server import DesignerServer
from webtension.design.study import Prior, SampleOutcome, run_study
from webtension.errors import ParameterError
from webtension.experiments import calibration, endless, presets
from webtension.experiments.context import RunContext
from webtension.experiments.ensemble import (
    CONCLUSION_TESTS,
    Ensemble,
    EnsembleSettings,
    conclusion_fields,
)
from webtension.experiments.ensemble_fife import FIFE_TESTS
from webtension.experiments.reproduce import build_summary

OSU_KEYS = [k for k, p in presets.PRESETS.items() if p.line == "osu"]


def _fake(params: dict[str, float], noise_seed: int, *, tests: tuple[str, ...]
          ) -> SampleOutcome:
    """Every metric a preset reads, as a function of the sampled x (and the seed)."""
    x = params["x"]
    metrics = {"passive_56_percent": 20.0 + 16.0 * x, "passive_200_percent": 5.0 * x,
               "active_56_nominal_design_percent": 60.0 + 30.0 * x + noise_seed % 3}
    return SampleOutcome(margins=dict.fromkeys(tests, 1.0), metrics=metrics)


@pytest.fixture(scope="module")
def report(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, Any], Ensemble]:
    """A summary.json as ``webtension reproduce --quick`` writes its OSU rows, plus an
    ensemble's conclusions (a cheap fake study: the wiring, not the physics)."""
    ctx = RunContext(seed=0, quick=True)
    cal = calibration.run(ctx, {})
    rows = endless.run(ctx, {"calibration": cal})
    x = [Prior("x", "uniform", 0.0, 1.0, (0.0, 1.0), "test")]
    osu_tests = tuple(t for k, ts in CONCLUSION_TESTS.items() for t in ts
                      if k != "active-wider-band")
    osu = run_study(functools.partial(_fake, tests=osu_tests), x, osu_tests, n=16, seed=0,
                    variants=False)
    fife = run_study(functools.partial(_fake, tests=FIFE_TESTS), x, FIFE_TESTS, n=4, seed=0,
                     variants=False)
    ensemble = Ensemble(osu, fife, EnsembleSettings(quick=True))
    fields = conclusion_fields(ensemble)
    summary = build_summary([cal, rows], [], seed=0, quick=True)
    summary["conclusions"] = [{"conclusion": k, **v} for k, v in fields.items()]
    folder = tmp_path_factory.mktemp("report")
    (folder / "summary.json").write_text(json.dumps(summary), encoding="utf-8")
    return folder, summary, ensemble


@pytest.fixture(scope="module")
def quick_calibration() -> presets.CalibratedParameters:
    return presets.calibrated_parameters(0, True)


def _simulated(summary: dict[str, Any], comparison: dict[str, str]) -> float | None:
    matches = [r for r in summary["comparisons"]
               if all(r[k] == v for k, v in comparison.items())]
    assert len(matches) == 1, (comparison, matches)  # the row is named without ambiguity
    return matches[0]["simulated"]


@pytest.mark.parametrize("key", OSU_KEYS)
def test_every_preset_is_within_5_points_of_the_report(
        key: str, report: tuple[Path, dict[str, Any], Ensemble]) -> None:
    _, summary, _ = report
    computed = presets.preset_reading(key, None, quick=True)
    row = _simulated(summary, computed["comparison"])
    assert row is not None and computed["reduction_percent"] is not None
    assert abs(computed["reduction_percent"] - row) <= 5.0
    assert computed["source"] == "computed" and computed["ensemble"] is None
    from_report = presets.preset_reading(key, summary, quick=True)
    assert from_report["source"] == "report"
    assert from_report["reduction_percent"] == row  # the headline IS the report's number
    assert from_report["linear"]["model"] and "simulator" not in from_report["linear"]["model"]


@pytest.mark.parametrize("key", sorted(presets.ENSEMBLE_METRICS))
def test_the_ensemble_numbers_are_the_engines(
        key: str, report: tuple[Path, dict[str, Any], Ensemble]) -> None:
    _, summary, ensemble = report
    reading = presets.preset_reading(key, summary, quick=True)
    conclusion, metric, _ = presets.ENSEMBLE_METRICS[key]
    median, low, high = ensemble.osu.metric(metric)
    assert reading["ensemble"]["metric"] == metric
    assert reading["ensemble"]["median"] == pytest.approx(median)
    assert reading["ensemble"]["interval"] == pytest.approx([low, high])
    assert low < median < high  # a spread, not one line
    kept = ensemble.osu.samples[ensemble.osu.samples["kept"]]
    assert reading["ensemble"]["n_samples"] == int(np.isfinite(kept[metric]).sum())


def test_a_preset_without_an_ensemble_number_says_why(
        report: tuple[Path, dict[str, Any], Ensemble]) -> None:
    missing = [k for k in OSU_KEYS if k not in presets.ENSEMBLE_METRICS]
    assert missing
    reading = presets.preset_reading(missing[0], report[1], quick=True)
    assert reading["ensemble"] is None and "no sample" in reading["ensemble_note"]


def test_api_experiments_lists_each_preset_with_the_reports_numbers(
        monkeypatch: pytest.MonkeyPatch, report: tuple[Path, dict[str, Any], Ensemble],
        quick_calibration: presets.CalibratedParameters) -> None:
    folder, summary, _ = report
    monkeypatch.setattr(presets, "calibrated_parameters",
                        lambda seed=0, quick=False: quick_calibration)
    srv = DesignerServer(port=0, report=folder)
    srv.experiments.quick = True
    srv.start()
    try:
        deadline = time.monotonic() + 300
        while True:
            with urllib.request.urlopen(srv.url + "api/experiments", timeout=30) as r:
                answer = json.loads(r.read())
            if answer["state"] != "calibrating" or time.monotonic() > deadline:
                break
            time.sleep(0.2)
    finally:
        srv.stop()
    assert answer["state"] == "ready", answer
    assert answer["report_error"] == "" and answer["report"] == str(folder)
    listed = {e["key"]: e for e in answer["experiments"]}
    assert set(listed) == set(OSU_KEYS)
    for e in listed.values():
        assert set(e["comparison"]) >= {"experiment", "quantity"}
        assert e["reduction_percent"] == _simulated(summary, e["comparison"])
        assert e["title"] in answer["presets"]  # the form preset it belongs to
        assert math.isfinite(e["computed_percent"])
        assert abs(e["computed_percent"] - e["reduction_percent"]) <= 5.0


def test_a_bad_report_is_named_and_the_page_still_works(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        quick_calibration: presets.CalibratedParameters) -> None:
    bad = tmp_path / "summary.json"
    bad.write_text("{not json", encoding="utf-8")
    with pytest.raises(ParameterError, match="report"):
        read_summary(tmp_path)
    with pytest.raises(ParameterError, match="not found"):
        read_summary(tmp_path / "nowhere")
    monkeypatch.setattr(presets, "calibrated_parameters",
                        lambda seed=0, quick=False: quick_calibration)
    page = ExperimentPresets(report=tmp_path, quick=True)
    page._compute()
    status = page.status()
    assert status["state"] == "ready" and "report" in status["report_error"]
    assert all(e["source"] == "computed" for e in status["experiments"])


def test_app_refuses_a_report_that_is_not_one(tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    from webtension.cli.main import run

    code = run(["app", "--report", str(tmp_path / "nowhere"), "--no-browser"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "report" in err[0] and "nowhere" in err[0]
