"""``webtension analyze loop``: JSON contract, agreement with the library, bad input."""

from __future__ import annotations

import json
import math

import pytest

from webtension.analysis.closed_loop import ActuatorLag, analyze_loop, pi_transfer_function
from webtension.cli.main import main
from webtension.model.paper_active import active_transfer_functions
from webtension.model.presets import fife_section


def _run(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    code = 0
    try:
        main(["analyze", "loop", *args])
    except SystemExit as exc:
        code = int(exc.code or 0)
    out = capsys.readouterr()
    return code, out.out, out.err


def test_json_keys_and_values_match_library(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = _run(capsys, "--line", "fife", "--model", "paper", "--controller", "pi",
                        "--kp", "1e-4", "--ki", "2e-3", "--freq", "5.5", "--freq", "7.5", "--json")
    assert code == 0
    data = json.loads(out)
    for key in ("freq_hz", "sensitivity", "gain_margin_db", "phase_margin_deg", "stable"):
        assert key in data
    assert data["freq_hz"] == [5.5, 7.5]
    assert isinstance(data["stable"], bool)
    assert "fife" in data["plant"] and data["tuned"] is False
    sec = fife_section()
    plant = active_transfer_functions(sec)["U_to_T2"]
    ref = analyze_loop(pi_transfer_function(1e-4, 2e-3, 0.001), plant, freq_hz=[5.5, 7.5],
                       actuator=ActuatorLag(sec.actuator.bandwidth_hz),
                       time_scale_s=sec.time_scale_s)
    assert data["sensitivity"] == pytest.approx(ref.sensitivity.tolist())
    assert data["stable"] == ref.stable
    assert data["time_scale_s"] == pytest.approx(sec.time_scale_s)
    assert data["stability_note"] == ref.stability_note
    if math.isfinite(ref.gain_margin_db):
        assert data["gain_margin_db"] == pytest.approx(ref.gain_margin_db)


def test_imc_auto_tuned_notches_its_frequency(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = _run(capsys, "--line", "osu", "--model", "paper", "--controller", "imc",
                        "--imc-freq", "0.74", "--freq", "0.74", "--freq", "0.5", "--json")
    assert code == 0
    data = json.loads(out)
    assert data["tuned"] is True and data["stable"] is True
    assert data["sensitivity"][0] == 0.0
    assert data["peak_sensitivity"] <= 1.6 * 1.001


def test_text_output_and_plot(capsys: pytest.CaptureFixture[str], tmp_path) -> None:  # type: ignore[no-untyped-def]
    png = tmp_path / "loop.png"
    code, out, _ = _run(capsys, "--line", "osu", "--model", "paper", "--controller", "imc",
                        "--kimc", "1e-3", "--kp", "0", "--plot", str(png))
    assert code == 0
    assert "gain margin" in out and "plant: paper" in out
    assert png.stat().st_size > 1000


def test_physical_model_pi_auto_tune_is_refused(capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = _run(capsys, "--line", "osu", "--model", "physical", "--controller", "pi")
    assert code == 2
    assert "zero at s = 0" in err and len(err.strip().splitlines()) == 1


def test_default_model_is_the_linearised_line_and_files_work(
        capsys: pytest.CaptureFixture[str]) -> None:
    from webtension.analysis.closed_loop import line_plant
    from webtension.sim.line import builtin_line_path

    path = str(builtin_line_path("osu"))
    code, out, _ = _run(capsys, "--line", path, "--controller", "pi", "--kp", "2e-3",
                        "--ki", "2e-2", "--freq", "0.74", "--json")
    assert code == 0
    data = json.loads(out)
    assert data["plant"].startswith("linearised osu line")
    lp = line_plant("osu")
    ref = analyze_loop(pi_transfer_function(2e-3, 2e-2, lp.sample_period), lp.system,
                       freq_hz=[0.74])
    assert data["sensitivity"] == pytest.approx(ref.sensitivity.tolist())
    assert data["stable"] is ref.stable is True
    # Auto-tuned on the line model: the stated margin holds.
    code, out, _ = _run(capsys, "--line", "osu", "--controller", "pi", "--json")
    data = json.loads(out)
    assert code == 0 and data["tuned"] and data["peak_sensitivity"] <= 1.6 * 1.001
    assert data["phase_margin_deg"] >= 36.0 and data["gain_margin_db"] >= 8.4


def test_harmonic_imc_removes_its_harmonics(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = _run(capsys, "--line", "osu", "--controller", "harmonic-imc", "--imc-freq",
                        "2.7", "--freq", "2.7", "--freq", "5.4", "--freq", "8.1", "--json")
    assert code == 0
    data = json.loads(out)
    assert data["stable"] and data["gains"]["harmonics"] == 3
    assert max(data["sensitivity"]) < 1e-6
    assert data["peak_sensitivity"] <= 1.6 * 1.001


@pytest.mark.parametrize("args", [
    ["--line", "osu", "--speed", "1.0"],
    ["--line", "missing.toml"],
    ["--line", "nowhere", "--model", "paper"],
    ["--line", "nowhere"],
    ["--controller", "pid"],
    ["--controller", "stc"],
    ["--model", "exact"],
    ["--freq", "900"],
    ["--controller", "pi", "--kp", "1.0"],
    ["--controller", "imc", "--ki", "1.0"],
    ["--sample-period", "-1"],
])
def test_bad_input_exits_2_with_one_line(capsys: pytest.CaptureFixture[str],
                                         args: list[str]) -> None:
    code, _, err = _run(capsys, *args)
    assert code == 2
    assert len(err.strip().splitlines()) == 1
