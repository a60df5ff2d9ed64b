"""``webtension reproduce``: the summary contract, the files, determinism, the conclusions logic."""

from __future__ import annotations

import html as html_lib
import json
import math
import re
from pathlib import Path

import pytest

from webtension.cli.main import main
from webtension.errors import ParameterError
from webtension.experiments import conclusions, reproduce
from webtension.experiments.calibration import fit_monotone
from webtension.experiments.context import RunContext
from webtension.experiments.definitions import (
    CONCLUSIONS,
    PAPER_NUMBERS,
    agrees,
    paper_number,
)
from webtension.experiments.results import ExperimentResult

CONTRACT_COMPARISON = {"experiment", "quantity", "paper", "simulated", "unit"}
CONTRACT_CONCLUSION = {"conclusion", "holds", "evidence"}


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict, str]:
    out = tmp_path_factory.mktemp("report")
    from typer.testing import CliRunner

    from webtension.cli.main import app

    result = CliRunner().invoke(app, ["reproduce", "--quick", "--seed", "3", "--json", "--out",
                                      str(out)])
    assert result.exit_code == 0, result.output
    return out, json.loads(result.stdout), result.output


# ----------------------------------------------------------------------------- paper numbers

def test_every_number_the_paper_reports_is_in_the_definitions() -> None:
    values = {(n.experiment, n.quantity): n for n in PAPER_NUMBERS}
    assert values[("endless-56fpm", "passive reduction")].value == 28.0
    assert values[("endless-56fpm", "active reduction")].value == 75.0
    assert values[("endless-56fpm", "fundamental frequency")].value == 0.74
    assert values[("endless-200fpm", "fundamental frequency")].value == 2.7
    for run in ("fife-300fpm-15lbf", "fife-700fpm-15lbf"):
        for controller in ("PI", "IMC", "STC"):
            number = values[(run, f"{controller} reduction")]
            assert (number.low, number.high) == (30.0, 60.0)
            assert number.paper == "30-60"
    assert all(n.source.startswith("Section 5") for n in PAPER_NUMBERS)
    assert len(CONCLUSIONS) == 5


def test_agreement_criteria() -> None:
    passive = paper_number("endless-56fpm", "passive reduction")
    assert agrees(passive, 37.9) and not agrees(passive, 38.1) and agrees(passive, 18.0)
    assert agrees(passive, None) is None and agrees(passive, math.nan) is None
    not_much = paper_number("endless-200fpm", "passive reduction")
    assert agrees(not_much, 9.0) and not agrees(not_much, 11.0)
    much_less = paper_number("endless-200fpm", "active reduction")
    assert agrees(much_less, 40.0, reference=75.0) and not agrees(much_less, 60.0, reference=75.0)
    assert agrees(much_less, 40.0) is None  # needs the 56 fpm result
    fife = paper_number("fife-300fpm-15lbf", "PI reduction")
    assert agrees(fife, 20.0) and agrees(fife, 70.0) and not agrees(fife, 75.0)
    with pytest.raises(ParameterError):
        paper_number("endless-56fpm", "no such quantity")


# ----------------------------------------------------------------------------- conclusions

def _results(**metrics: dict[str, float]) -> list[ExperimentResult]:
    return [ExperimentResult(key, key, metrics=values) for key, values in metrics.items()]


def test_conclusions_hold_only_on_supporting_numbers() -> None:
    good = _results(
        endless={"passive_56": 28.0, "passive_200": 2.0, "active_56": 75.0, "active_200": 30.0},
        frequency_maps={"r_min_above_resonance": 0.98, "span_simulator_shows": 1.0},
        fig15={"conclusion_holds": 1.0},
        hardware={"actuator_bandwidth_holds": 1.0, "actuator_capacity_holds": 1.0,
                  "load_cell_holds": 1.0})
    verdicts = conclusions.evaluate_conclusions(good)
    assert [v.key for v in verdicts] == [c.key for c in CONCLUSIONS]
    assert all(v.holds for v in verdicts), [v.evidence for v in verdicts]
    bad = _results(
        endless={"passive_56": 28.0, "passive_200": 25.0, "active_56": 75.0, "active_200": 30.0},
        frequency_maps={"r_min_above_resonance": 0.98, "span_simulator_shows": 0.0},
        fig15={"conclusion_holds": 0.0},
        hardware={"actuator_bandwidth_holds": 1.0, "actuator_capacity_holds": 0.0,
                  "load_cell_holds": 0.0})
    assert not any(v.holds for v in conclusions.evaluate_conclusions(bad))


def test_missing_numbers_mean_not_holding() -> None:
    verdicts = conclusions.evaluate_conclusions([])
    assert len(verdicts) == 5 and not any(v.holds for v in verdicts)
    assert all("could not be computed" in v.evidence for v in verdicts)
    # Non-finite metrics are dropped, never compared.
    nan = _results(endless={"passive_56": math.nan})
    assert "endless.passive_56" not in conclusions.gather_metrics(nan)


# ----------------------------------------------------------------------------- orchestration

def test_a_failing_experiment_is_loud(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    """An experiment that raises is named in summary["failed"], the others still run, and the
    CLI exits with code 1."""
    def run_failing(ctx: RunContext, done: dict) -> ExperimentResult:
        raise RuntimeError("boom")

    def run_fine(ctx: RunContext, done: dict) -> ExperimentResult:
        return ExperimentResult("fine", "A")

    monkeypatch.setattr(reproduce, "EXPERIMENTS", ((run_fine, "A"), (run_failing, "B")))
    monkeypatch.setattr(reproduce, "SECOND_PROCESS", frozenset())
    results = reproduce.run_experiments(RunContext())
    assert results[0].failed == "" and "RuntimeError: boom" in results[1].failed
    summary = reproduce.build_summary(results, conclusions.evaluate_conclusions(results),
                                      seed=0, quick=True)
    assert len(summary["failed"]) == 1 and "B: the experiment failed" in summary["failed"][0]
    assert summary["comparisons"] == []
    from webtension.cli.main import run as cli_run

    assert cli_run(["reproduce", "--out", str(tmp_path), "--quick"]) == 1
    assert "boom" in (tmp_path / "report.html").read_text()


def test_the_span_judge_counts_nothing_works_as_nan_not_as_no_loss() -> None:
    import pandas as pd

    from webtension.experiments.frequency_maps import judge_span

    def frame(values: list[float]) -> pd.DataFrame:
        return pd.DataFrame({"L2_over_L1": [0.5, 1.5, 2.5, 3.5], "model": ["m"] * 4,
                             "reduction_percent": values})

    assert judge_span(frame([60.0, 60.0, 55.0, 58.0]), "m")[0] is False
    assert judge_span(frame([60.0, 60.0, 10.0, 5.0]), "m")[0] is True
    shows, _, above, nans = judge_span(frame([60.0, 60.0, math.nan, math.nan]), "m")
    assert shows is True and above == 0.0 and nans == 2
    # Nothing works below 2 either: no verdict from this model (None), not "no loss".
    assert judge_span(frame([math.nan, math.nan, math.nan, 5.0]), "m")[0] is None


def test_hardware_judges_apply_the_written_tests() -> None:
    import pandas as pd

    from webtension.experiments.hardware import judge_actuator, judge_load_cell

    rows = []
    for bw, p2p in ((1.0, 8.0), (10.0, 5.0), (100.0, 2.0)):
        for limit, factor in ((78.0, 1.5), (300.0, 1.0)):
            for dist in ("tone 3.5 Hz", "ramp"):
                rows.append({"bandwidth_hz": bw, "force_limit_N": limit, "disturbance": dist,
                             "controller": "pi", "tension_p2p_percent": p2p * factor,
                             "working": True, "locked_p2p_percent": 9.0})
    frame = pd.DataFrame(rows)
    assert judge_actuator(frame)[:2] == (True, True)
    flat = frame.assign(tension_p2p_percent=5.0)
    assert judge_actuator(flat)[:2] == (False, False)
    # A failed loop counts as the locked line's p2p, never as a success.
    broken = frame.assign(working=frame["bandwidth_hz"] < 50.0)
    assert judge_actuator(broken)[0] is False
    cells = pd.DataFrame({"speed_fpm": [56.0] * 3, "reduction_percent": [70.0, 68.0, 71.0],
                          "tension_p2p_percent": [1.0, 1.05, 1.1], "working": [True] * 3})
    assert judge_load_cell(cells)[0] is False
    assert judge_load_cell(cells.assign(working=[True, True, False]))[0] is True


def test_fit_monotone_solves_and_reports_an_unreachable_target() -> None:
    value, got, calls = fit_monotone(lambda x: 10.0 * math.log10(x), 5.0, (1.0, 100.0))
    assert value == pytest.approx(10**0.5, rel=1e-2) and got == pytest.approx(5.0, abs=0.05)
    assert calls < 15
    value, got, _ = fit_monotone(lambda x: 10.0 * math.log10(x), 50.0, (1.0, 100.0))
    assert value == pytest.approx(100.0) and got == pytest.approx(20.0)


def test_a_calibration_says_whether_it_reached_its_target() -> None:
    from webtension.experiments.results import Calibration

    ok = Calibration.fit("b", 1.0, "N·s/m", target=28.0, achieved=27.6, target_unit="%",
                         fitted_to="28 %", method="brentq")
    missed = Calibration.fit("b", 1.0, "N·s/m", target=28.0, achieved=20.0, target_unit="%",
                             fitted_to="28 %", method="brentq")
    assert ok.reached and not missed.reached
    assert missed.as_dict()["reached"] is False and missed.as_dict()["achieved"] == 20.0
    from rich.console import Console

    from webtension.cli.reproduce import summary_table

    console = Console(width=200, record=True)
    for table in summary_table({"comparisons": [], "conclusions": [],
                                "calibrations": [dict(missed.as_dict(), experiment="x")]}):
        console.print(table)
    assert "not reached" in console.export_text()


def test_rng_streams_are_reproducible_and_independent() -> None:
    a, b = RunContext(seed=1), RunContext(seed=1)
    assert a.stream_seed("x") == b.stream_seed("x")
    assert a.stream_seed("x") != a.stream_seed("y")
    assert RunContext(seed=2).stream_seed("x") != a.stream_seed("x")


# ----------------------------------------------------------------------------- CLI contract

def test_bad_options_exit_2_with_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]
                                          ) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["reproduce", "--seed", "-1", "--out", str(tmp_path)])
    assert exc.value.code == 2
    assert "--seed" in capsys.readouterr().err
    a_file = tmp_path / "file"
    a_file.write_text("x")
    with pytest.raises(SystemExit) as exc:
        main(["reproduce", "--out", str(a_file)])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--out" in err[0]


def test_summary_contract_and_files(quick_run: tuple[Path, dict, str]) -> None:
    out, summary, _ = quick_run
    on_disk = json.loads((out / "summary.json").read_text())
    assert on_disk == summary
    assert summary["seed"] == 3 and summary["quick"] is True
    # A healthy install: nothing failed, nothing missing.
    assert summary["failed"] == [] and summary["missing"] == []
    assert summary["comparisons"], "no comparisons"
    for row in summary["comparisons"]:
        assert CONTRACT_COMPARISON <= set(row)
        assert isinstance(row["working"], bool) and isinstance(row["events"], list)
        if not row["working"]:  # a failed loop never yields a number nor agrees
            assert row["agrees"] is not True and row["events"]
            if row["unit"] == "%":
                assert row["simulated"] is None
        assert isinstance(row["experiment"], str) and isinstance(row["unit"], str)
        assert row["simulated"] is None or isinstance(row["simulated"], float)
    assert len(summary["conclusions"]) == 5
    for row in summary["conclusions"]:
        assert CONTRACT_CONCLUSION <= set(row)
        assert isinstance(row["holds"], bool) and row["evidence"]
    # Every number the paper reports has a row.
    rows = {(r["experiment"], r["quantity"]) for r in summary["comparisons"]}
    assert {(n.experiment, n.quantity) for n in PAPER_NUMBERS} <= rows
    # Every figure: PNG and CSV; the HTML embeds every figure and names what is missing.
    html = (out / "report.html").read_text()
    for name in summary["figures"]:
        assert (out / f"{name}.png").stat().st_size > 1000
        assert (out / f"{name}.csv").stat().st_size > 0
    assert html.count("data:image/png;base64,") == len(summary["figures"])
    assert not re.search(r"(src|href)\s*=\s*['\"](?!data:|#)", html)
    for item in summary["missing"] + summary["notes"]:
        assert html_lib.escape(item.split(":")[0]) in html
    for calibration in summary["calibrations"]:
        assert calibration["target"] and html_lib.escape(calibration["parameter"]) in html
        assert isinstance(calibration["reached"], bool)
        assert calibration["reached"] == (
            abs(calibration["achieved"] - calibration["target"]) <= calibration["tolerance"])
    # Quantities that are inputs by construction are labelled so, never counted as agreement.
    inputs = [r for r in summary["comparisons"] if r["role"] == "input"]
    assert inputs and all(r["agrees"] is None for r in inputs)
    assert {r["quantity"] for r in inputs} == {"fundamental frequency"}


def test_paper_figures_are_all_there(quick_run: tuple[Path, dict, str]) -> None:
    _, summary, _ = quick_run
    names = set(summary["figures"])
    assert {"passive_r_omega", "l2l1_map", "fig11_endless_56fpm", "fig12_endless_200fpm",
            "fig13_fife_300fpm", "fig14_fife_700fpm", "fig15_reduction"} <= names
    by_key = {(r["experiment"], r["quantity"], r["model"]): r for r in summary["comparisons"]}
    fitted = by_key[("endless-56fpm", "passive reduction", "simulator, cell A")]
    assert fitted["simulated"] == pytest.approx(28.0, abs=3.0)  # calibrated to it
    assert any(c["parameter"].startswith("simulator:") for c in summary["calibrations"])


def test_printed_table_has_the_paper_beside_the_simulation(quick_run: tuple[Path, dict, str]
                                                           ) -> None:
    _, _, output = quick_run
    assert "The paper's numbers beside the simulated ones" in output
    assert "passive reduction" in output and "The paper's conclusions" in output


def test_same_seed_same_csv(quick_run: tuple[Path, dict, str], tmp_path: Path) -> None:
    """A second run with the same seed writes identical CSV data — here serial, while the CLI
    run ran the Fife chain in a second process: the split changes nothing."""
    first, summary, _ = quick_run
    outcome = reproduce.reproduce(tmp_path, seed=3, quick=True, parallel=False)
    csvs = sorted(p.name for p in first.glob("*.csv"))
    assert csvs == sorted(p.name for p in tmp_path.glob("*.csv"))
    for name in csvs:
        assert (first / name).read_bytes() == (tmp_path / name).read_bytes(), name
    assert outcome.summary["comparisons"] == summary["comparisons"]


@pytest.mark.slow
def test_full_default_run_is_healthy(tmp_path: Path) -> None:
    """The default (full) run: every experiment runs, nothing failed or missing, the contract
    tables are written. (No timing is asserted: the budget is measured, see
    docs/reproduction.md.)"""
    outcome = reproduce.reproduce(tmp_path, seed=0)
    assert (tmp_path / "report.html").exists() and (tmp_path / "summary.json").exists()
    assert outcome.summary["quick"] is False
    assert outcome.summary["failed"] == [] and outcome.summary["missing"] == []
    assert len(outcome.summary["conclusions"]) == 5
    assert (tmp_path / "actuator_bandwidth.csv").exists()


# ----------------------------------------------------------------------------- line helpers

def test_names_and_settings_are_read_from_the_built_in_lines() -> None:
    from webtension.experiments import simtools
    from webtension.experiments.fife import fife_line

    osu = simtools.load("osu")
    names = simtools.endless_names(osu)
    assert names.active == osu.control.actuator and names.cell_b == osu.control.sensor
    assert osu.element(names.passive).dancer.actuator is None
    assert names.cell_a != names.cell_b
    lengths = {s.name: s.length for s in osu.spans}
    assert lengths[names.l2_span] < 2 * lengths[names.l1_span]  # the platform obeys the paper
    assert simtools.disturbance_circumference(osu) == pytest.approx(0.284 / 0.74, rel=0.02)
    changed = simtools.with_span_length(osu, names.l2_span, 3.0)
    assert {s.name: s.length for s in changed.spans}[names.l2_span] == 3.0
    fife = fife_line(speed=2.0, tension=89.0)
    assert fife.settings.speed == 2.0 and fife.settings.tension == 89.0
    assert fife.control.reference == 89.0
    setpoints = [e.drive.tension for e in fife.elements
                 if e.drive is not None and e.drive.tension is not None]
    assert setpoints and all(t == 89.0 for t in setpoints)


# ----------------------------------------------------------------------------- pinned verdicts

def test_quick_run_verdicts_and_prediction_ranges_are_pinned(quick_run: tuple[Path, dict, str]
                                                             ) -> None:
    """The quick run's verdicts, and the ranges its predictions fall in (not fitted values):
    a change in the physics or the standard that flips a verdict fails here, loudly."""
    out, summary, _ = quick_run
    holds = {v["key"]: v["holds"] for v in summary["conclusions"]}
    # active-wider-band flipped with stick-slip friction (issue 19): the Fig. 15 IMC designs
    # at 13.5 and 15.5 Hz lose the line (slack) on the Fife dancer's real 2 N seal, at dt =
    # 1 ms and 0.25 ms alike; they held only on the old tanh smoothing's damper
    assert holds == {"passive-low-frequency": True, "active-wider-band": False,
                     "span-constraint": False, "actuator-bandwidth": False,
                     "load-cell": True}, holds
    rows = {(r["experiment"], r["quantity"], r["model"]): r for r in summary["comparisons"]}
    passive_200 = rows[("endless-200fpm", "passive reduction", "simulator, cell A")]
    assert passive_200["role"] == "prediction" and 0.0 <= passive_200["simulated"] < 10.0
    active_200 = rows[("endless-200fpm", "active reduction", "simulator, cell A")]
    assert active_200["simulated"] < 30.0  # "much less than at 0.74 Hz"
    pi_300 = rows[("fife-300fpm-15lbf", "PI reduction", "simulator")]
    assert pi_300["working"] and 20.0 <= pi_300["simulated"] <= 60.0
    imc_300 = rows[("fife-300fpm-15lbf", "IMC reduction", "simulator")]
    assert imc_300["working"] and imc_300["simulated"] > 90.0
    # The IMC is given an estimate of the frequency, never the exact value.
    est = rows[("fife-300fpm-15lbf", "IMC internal-model frequency (estimated from the log)",
                "simulator")]
    assert abs(est["simulated"] - 5.507) < 0.05
    # Fig. 14 is compared at the paper's 7.5 Hz (second source); the single roller is a note.
    f14 = rows[("fife-700fpm-15lbf", "fundamental frequency", "simulator")]
    assert f14["role"] == "input" and abs(f14["simulated"] - 7.5) < 0.1
    assert any("single roller" in r["quantity"] for r in summary["comparisons"])
    # The hardware table has the contract columns; failed loops carry no reduction.
    import pandas as pd

    table = pd.read_csv(out / "actuator_bandwidth.csv")
    assert {"bandwidth_hz", "force_limit_N", "disturbance", "controller", "reduction_percent",
            "tension_p2p_percent", "working"} <= set(table.columns)
    assert table.loc[~table["working"], "reduction_percent"].isna().all()
    assert table["bandwidth_hz"].nunique() >= 3 and table["force_limit_N"].nunique() == 2
    # Captions say what is drawn (the quick run's Fig. 15: three frequencies, one tension).
    raw = (out / "report.html").read_text()
    html = html_lib.unescape(raw)
    assert "3 of the paper's frequencies (3.5, 7.5, 15.5 Hz" in html
    assert "and 1 reference tension," in html
    assert "<meta name='viewport'" in raw


@pytest.mark.parametrize(("args", "word"), [
    (["--samples", "0"], "--samples"),
    (["--prior", "nonsense=uniform(1,2)"], "nonsense"),
    (["--prior", "passive_damping=uniform(1,1e9)"], "physical range"),
    (["--prior", "passive_damping=normal(100)"], "two"),
])
def test_bad_ensemble_options_exit_2_with_one_line(args: list[str], word: str, tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["reproduce", *args, "--out", str(tmp_path / "o")])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and word in err[0], err
    assert not (tmp_path / "o").exists()


def test_conclusions_carry_the_ensemble_keys(quick_run: tuple[Path, dict, str]) -> None:
    """Every conclusion has the study engine's keys beside holds/evidence/key (issue 18)."""
    _, summary, output = quick_run
    verdicts = {"holds", "does not hold", "depends on unknowns", "model disagreement",
                "untestable"}
    for row in summary["conclusions"]:
        assert {"holds", "evidence", "key", "verdict", "probability", "interval", "n_samples",
                "n_untestable", "deciding_assumptions", "boundary", "prior_variants"} <= set(row)
        assert row["verdict"] in verdicts and row["indicative"] is True
        low, high = row["interval"]
        if row["probability"] is not None:
            assert low <= row["probability"] <= high
        assert row["ensemble_evidence"].startswith("indicative")
        for metric in row["metrics"].values():  # what the page's presets show (issue 18)
            if metric["median"] is not None:
                lo, hi = metric["interval"]
                assert lo <= metric["median"] <= hi and metric["n_samples"] >= 1
    passive = next(r for r in summary["conclusions"] if r["key"] == "passive-low-frequency")
    assert {"passive_56_percent", "passive_200_percent"} <= set(passive["metrics"])
    wide = next(r for r in summary["conclusions"] if r["key"] == "active-wider-band")
    assert len(wide["readings"]) == 2 and all("700 fpm" in r for r in wide["readings"])
    assert "ensemble_margins" in summary["figures"]
