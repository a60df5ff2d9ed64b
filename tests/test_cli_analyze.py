"""``webtension analyze passive|active``: JSON contract, units, γ path, plots, bad input."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from webtension.analysis.frequency import default_frequency_grid
from webtension.cli.main import main
from webtension.model.paper_active import (
    active_io_polynomials,
    active_state_space,
    polynomial_response,
)
from webtension.model.paper_passive import passive_io_polynomials, passive_state_space
from webtension.model.params import PassiveDancer
from webtension.model.presets import osu_section
from webtension.model.simplified_passive import attenuation_ratio, resonance_hz

PASSIVE_KEYS = {"freq_hz", "simplified_attenuation", "low_frequency_ratio", "resonance_hz",
                "full_T2_over_T0", "full_T2_over_T3"}
ACTIVE_KEYS = {"freq_hz", "zeros", "non_minimum_phase", "U_to_T2", "T0_to_T2", "T3_to_T2"}


def run(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    code = 0
    try:
        main(list(args))
    except SystemExit as exc:
        code = int(exc.code or 0)
    out, err = capsys.readouterr()
    return code, out, err


def run_json(capsys: pytest.CaptureFixture[str], *args: str) -> dict:
    code, out, err = run(capsys, *args, "--json")
    assert code == 0, err
    return json.loads(out)


def ss_mag(sys, f: np.ndarray, inp: str) -> np.ndarray:
    A, B, C = (np.asarray(m) for m in (sys.A, sys.B, sys.C))
    i, o = sys.input_labels.index(inp), sys.output_labels.index("T2")
    return np.abs([C[o] @ np.linalg.solve(2j * np.pi * x * np.eye(len(A)) - A, B[:, i]) for x in f])


def test_passive_defaults_work_and_print_a_table(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(capsys, "analyze", "passive")
    assert code == 0, err
    assert "f (Hz)" in out and "resonance" in out and "Hz" in out
    assert len([line for line in out.splitlines() if "│" in line]) >= len(default_frequency_grid())


def test_passive_json_contract(capsys: pytest.CaptureFixture[str]) -> None:
    data = run_json(capsys, "analyze", "passive", "--freq", "0.74", "--freq", "2.7",
                    "--freq", "10")
    assert set(data) == PASSIVE_KEYS
    f = np.array(data["freq_hz"])
    np.testing.assert_allclose(f, [0.74, 2.7, 10.0])
    s = osu_section()
    np.testing.assert_allclose(data["simplified_attenuation"], attenuation_ratio(f, s))
    assert data["resonance_hz"] == pytest.approx(resonance_hz(s))
    p = passive_io_polynomials(s)
    np.testing.assert_allclose(data["full_T2_over_T0"],
                               np.abs(polynomial_response(p.A_pd, p.C_pd, f)), rtol=1e-9)
    np.testing.assert_allclose(data["full_T2_over_T3"],
                               np.abs(polynomial_response(p.B_pd, p.C_pd, f)), rtol=1e-9)


def test_passive_options_change_the_model(capsys: pytest.CaptureFixture[str]) -> None:
    data = run_json(capsys, "analyze", "passive", "--mass", "10", "--spring", "0",
                    "--damping", "5", "--EA", "1e5", "--L1", "2", "--L2", "3", "--freq", "1")
    s = osu_section().replace(dancer=PassiveDancer(mass=10.0, spring=0.0, damping=5.0),
                              L1=2.0, L2=3.0)
    from webtension.model.params import Web

    s = s.replace(web=Web(ea=1e5))
    assert data["low_frequency_ratio"] == 0.0
    assert data["simplified_attenuation"][0] == pytest.approx(attenuation_ratio([1.0], s)[0])


def test_units_are_converted(capsys: pytest.CaptureFixture[str]) -> None:
    si = run_json(capsys, "analyze", "active", "--speed", "0.28448", "--L1", "1.2192",
                  "--freq", "1")
    units = run_json(capsys, "analyze", "active", "--speed", "56 fpm", "--L1", "4 ft",
                     "--freq", "1 Hz")
    np.testing.assert_allclose(si["U_to_T2"], units["U_to_T2"], rtol=1e-9)
    np.testing.assert_allclose(si["zeros"], units["zeros"], rtol=1e-9)


def test_active_json_contract_and_constraint(capsys: pytest.CaptureFixture[str]) -> None:
    data = run_json(capsys, "analyze", "active")
    assert set(data) == ACTIVE_KEYS
    f = np.array(data["freq_hz"])
    np.testing.assert_allclose(f, default_frequency_grid())
    s = osu_section()
    p = active_io_polynomials(s)
    np.testing.assert_allclose(data["U_to_T2"], np.abs(polynomial_response(p.D_ad, p.C_ad, f)))
    zeros = np.array(data["zeros"])
    np.testing.assert_allclose(sorted(zeros[:, 0]), sorted(np.roots(p.D_ad).real), rtol=1e-9)
    assert data["non_minimum_phase"] is False
    bad = run_json(capsys, "analyze", "active", "--L1", "0.4", "--L2", "1.0", "--freq", "1")
    assert bad["non_minimum_phase"] is True
    assert max(z[0] for z in bad["zeros"]) > 0
    phys = run_json(capsys, "analyze", "active", "--L1", "0.4", "--L2", "1.0", "--freq", "1",
                    "--model", "physical")
    assert phys["non_minimum_phase"] is False


def test_active_table_explains_the_constraint(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "analyze", "active", "--L1", "0.4", "--freq", "1")
    assert code == 0
    assert "NON-MINIMUM PHASE" in out and "wrong way" in out and "N per m/s" in out


def test_bearing_friction_uses_the_state_space(capsys: pytest.CaptureFixture[str]) -> None:
    f = [0.01, 0.74, 5.0]
    args = [x for v in f for x in ("--freq", str(v))]
    act = run_json(capsys, "analyze", "active", "--bearing-friction", "0.02", *args)
    pas = run_json(capsys, "analyze", "passive", "--bearing-friction", "0.02", *args)
    s = osu_section(bearing_friction=0.02)
    fa = np.array(f)
    np.testing.assert_allclose(act["U_to_T2"], ss_mag(active_state_space(s), fa, "U"), rtol=1e-9)
    np.testing.assert_allclose(act["T0_to_T2"], ss_mag(active_state_space(s), fa, "T0"),
                               rtol=1e-9)
    np.testing.assert_allclose(pas["full_T2_over_T3"], ss_mag(passive_state_space(s), fa, "T3"),
                               rtol=1e-9)
    plain = run_json(capsys, "analyze", "active", *args)
    assert abs(act["U_to_T2"][0] - plain["U_to_T2"][0]) > 1e-3 * plain["U_to_T2"][0]
    assert len(act["zeros"]) == 4


def test_physical_model_option(capsys: pytest.CaptureFixture[str]) -> None:
    f = ["--freq", "1", "--freq", "10"]
    paper = run_json(capsys, "analyze", "passive", *f)
    phys = run_json(capsys, "analyze", "passive", "--model", "physical", *f)
    assert paper["simplified_attenuation"] == phys["simplified_attenuation"]
    assert paper["full_T2_over_T0"][0] != pytest.approx(phys["full_T2_over_T0"][0], rel=1e-3)
    s = osu_section()
    np.testing.assert_allclose(
        phys["full_T2_over_T0"], ss_mag(passive_state_space(s, x_terms=False),
                                        np.array([1.0, 10.0]), "T0"), rtol=1e-8)


@pytest.mark.parametrize("command", ["passive", "active"])
def test_plot_is_written_atomically(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                    command: str) -> None:
    target = tmp_path / "mag.png"
    code, out, err = run(capsys, "analyze", command, "--freq", "0.5", "--freq", "20",
                         "--plot", str(target))
    assert code == 0, err
    assert target.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert [p.name for p in tmp_path.iterdir()] == ["mag.png"]
    assert "plot written" in out


@pytest.mark.parametrize(("option", "value", "command"), [
    ("--L1", "-1", "active"), ("--L2", "0", "passive"), ("--EA", "abc", "active"),
    ("--speed", "3 kg", "passive"), ("--inertia", "-2", "active"), ("--radius", "0", "passive"),
    ("--bearing-friction", "-0.1", "active"), ("--freq", "-5", "passive"),
    ("--mass", "0", "passive"), ("--spring", "-1", "passive"), ("--damping", "x", "passive"),
    ("--model", "exact", "active"), ("--plot", "/no/such/dir/p.png", "passive"),
    ("--tension", "-3", "passive"),
])
def test_bad_input_exits_2_with_one_line(capsys: pytest.CaptureFixture[str], option: str,
                                         value: str, command: str) -> None:
    code, out, err = run(capsys, "analyze", command, option, value)
    assert code == 2
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1, err
    assert option in lines[0]
    assert "Traceback" not in err and out == ""
