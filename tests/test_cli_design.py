"""``webtension design``: loading, passive and active subcommands."""

from __future__ import annotations

import json
import math

import pytest

from webtension.cli.main import main


def _run(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as info:
        main(args)
        raise SystemExit(0)
    out = capsys.readouterr()
    return int(info.value.code or 0), out.out, out.err


def test_loading_pressure_for_tension_json(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = _run(["design", "loading", "--bore", "0.0584", "--cylinders", "1",
                         "--wrap-angle", "180", "--tension", "36.5", "--json"], capsys)
    assert code == 0
    data = json.loads(out)
    assert data["tension_N"] == pytest.approx(36.5)
    assert data["pressure_Pa"] == pytest.approx(2 * 36.5 / (math.pi * 0.0584**2 / 4))


def test_loading_tension_for_pressure_pivoted_with_units(
        capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = _run(["design", "loading", "--bore", "40 mm", "--cylinders", "2",
                         "--cylinder-arm", "0.1", "--roll-arm", "0.3", "--wrap-angle", "120",
                         "--dancer-weight", "20", "--arm-angle", "30", "--pressure", "2 bar",
                         "--json"], capsys)
    assert code == 0
    data = json.loads(out)
    expected = (2 * 2e5 * math.pi * 0.04**2 / 4 / 3 + 20 * math.cos(math.radians(30))) / (
        2 * math.sin(math.radians(60)))
    assert data["tension_N"] == pytest.approx(expected)
    assert data["pressure_Pa"] == pytest.approx(2e5)
    assert data["kind"] == "pivoted"


def test_loading_round_trip_through_the_cli(capsys: pytest.CaptureFixture[str]) -> None:
    base = ["design", "loading", "--bore", "0.05", "--dancer-weight", "12", "--weight-opposes"]
    _, out, _ = _run([*base, "--tension", "80", "--json"], capsys)
    pressure = json.loads(out)["pressure_Pa"]
    code, out, _ = _run([*base, "--pressure", str(pressure), "--json"], capsys)
    assert code == 0 and json.loads(out)["tension_N"] == pytest.approx(80.0)


def test_loading_text_output(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = _run(["design", "loading", "--bore", "0.0584", "--tension", "8.2 lbf"], capsys)
    assert code == 0 and "pressure" in out and "linear dancer" in out


@pytest.mark.parametrize("args", [
    ["--bore", "0.05"],
    ["--bore", "0.05", "--tension", "10", "--pressure", "1e5"],
    ["--bore", "0.05", "--cylinder-arm", "0.1", "--tension", "10"],
    ["--bore", "-1", "--tension", "10"],
    ["--bore", "0.05", "--tension", "5 m"],
    ["--bore", "0.05", "--dancer-weight", "50", "--tension", "10"],
])
def test_loading_bad_input_exits_2_with_one_line(args: list[str],
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = _run(["design", "loading", *args], capsys)
    assert code == 2
    assert err.strip().count("\n") == 0 and "Traceback" not in err


def test_design_passive_band_with_cylinder(tmp_path: pytest.TempPathFactory,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    from pathlib import Path

    plot = Path(str(tmp_path)) / "tradeoff.png"
    code, out, _ = _run(["design", "passive", "--band", "0.5", "3", "--bore", "0.0584",
                         "--plot", str(plot), "--json"], capsys)
    assert code == 0
    data = json.loads(out)
    assert data["feasible"] and data["pressure_Pa"] > 0
    assert data["resonance_hz"] >= 6.0 and 0 < data["objective"] < 1
    assert plot.stat().st_size > 1000


def test_design_passive_from_an_fft_json(tmp_path: pytest.TempPathFactory,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    from pathlib import Path

    spectrum = Path(str(tmp_path)) / "fft.json"
    spectrum.write_text(json.dumps({"fundamental_hz": 0.74, "harmonics": [
        {"order": 1, "freq_hz": 0.74, "amplitude": 2.0},
        {"order": 2, "freq_hz": 1.48, "amplitude": 0.5}]}))
    code, out, _ = _run(["design", "passive", "--spectrum", str(spectrum), "--json"], capsys)
    assert code == 0
    from_file = json.loads(out)
    code, out, _ = _run(["design", "passive", "--line", "0.74:2", "--line", "1.48:0.5",
                         "--json"], capsys)
    assert json.loads(out)["mass_kg"] == pytest.approx(from_file["mass_kg"])
    assert from_file["pressure_Pa"] is None


@pytest.mark.parametrize("args", [
    [],
    ["--band", "3", "1"],
    ["--line", "abc"],
    ["--band", "50", "200", "--bore", "0.05", "--mass-min", "20"],
    ["--band", "1", "2", "--preset", "nope"],
])
def test_design_passive_bad_input_exits_2(args: list[str],
                                          capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = _run(["design", "passive", *args], capsys)
    assert code == 2 and err.strip().count("\n") == 0


def test_design_active_json(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = _run(["design", "active", "--tolerance", "0.5", "--line", "0.74:2.0",
                         "--json"], capsys)
    assert code == 0
    data = json.loads(out)
    assert data["constraint_ok"] is True and data["controller"] == "imc"
    assert data["meets_tolerance"] is True
    assert data["bandwidth_hz"] >= 3 * 0.74 and data["stroke_m"] > 0 and data["force_N"] > 0
    assert max(data["achieved_ratio"]) <= data["required_ratio"] + 1e-9


def test_design_active_needs_a_spectrum(capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = _run(["design", "active", "--tolerance", "0.5"], capsys)
    assert code == 2 and "--spectrum/--line" in err


def test_design_identify_from_a_csv_log(tmp_path: pytest.TempPathFactory,
                                        capsys: pytest.CaptureFixture[str]) -> None:
    from pathlib import Path

    import numpy as np
    from scipy import signal

    fs, n = 400.0, 4000
    t = np.arange(n) / fs
    w = np.sin(2 * np.pi * 1.3 * t) + np.sin(2 * np.pi * 7.1 * t + 1) + np.sin(2 * np.pi * 13 * t)
    K = 2000.0 * 2
    _, x, _ = signal.lsim(signal.lti([-1.0], [2.0, 15.0, 800.0 + K]), w, t)
    e = K * x + w
    path = Path(str(tmp_path)) / "shaker.csv"
    rows = "\n".join(f"{a:.6f};{b:.9g};{c:.9g};{d:.9g}" for a, b, c, d in zip(t, w, x, e,
                                                                             strict=True))
    path.write_text("time [s];force [N];x [m];tension [N]\n" + rows + "\n")
    code, out, _ = _run(["design", "identify", str(path), "--time-column", "time",
                         "--excitation", "force", "--position", "x", "--tension", "tension",
                         "--L1", "1", "--L2", "1", "--json"], capsys)
    assert code == 0
    values = json.loads(out)["values"]
    assert values["EA"] == pytest.approx(2000.0, rel=0.01)
    assert values["mass"] == pytest.approx(2.0, rel=0.01)
    assert values["spring"] == pytest.approx(800.0, rel=0.02)
