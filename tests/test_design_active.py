"""Active dancer design: L2 < 2 L1, kinematics in closed form, tuned controller, tolerance."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from webtension.design.active import ActiveDesignOptions, design_active
from webtension.errors import ParameterError
from webtension.model.paper_active import active_transfer_functions
from webtension.model.presets import osu_section

FAST = ActiveDesignOptions(bandwidths_hz=(2.0, 7.0, 20.0))


@pytest.fixture(scope="module")
def osu_design():  # type: ignore[no-untyped-def]
    return design_active(osu_section(), tolerance=0.5, spectrum=[(0.74, 2.0)], options=FAST)


def test_single_line_gets_a_tuned_imc_that_meets_the_tolerance(osu_design) -> None:  # type: ignore[no-untyped-def]
    from webtension.analysis.closed_loop import ActuatorLag, analyze_loop
    from webtension.control.registry import make_controller

    d = osu_design
    assert d.constraint_ok and d.rhp_zeros_hz == []
    assert d.controller == "imc" and d.meets_tolerance
    assert d.required_ratio == pytest.approx(0.25)
    assert d.gains["frequency"] == pytest.approx(0.74)
    # Independent check of the tuned loop at the line and +-5 %.
    plant = active_transfer_functions(osu_section())["U_to_T2"]
    ctrl = make_controller("imc", **d.gains)
    a = analyze_loop(ctrl, plant, freq_hz=[0.703, 0.74, 0.777],
                     actuator=ActuatorLag(bandwidth_hz=d.loop_bandwidth_hz))
    assert a.stable and a.peak_sensitivity <= 1.6 + 1e-6
    assert max(a.sensitivity) <= 0.25
    assert d.achieved_ratio[0] == pytest.approx(max(a.sensitivity), rel=1e-3)
    assert d.bandwidth_hz == pytest.approx(max(d.loop_bandwidth_hz, 3 * 0.74))


def test_kinematics_closed_form(osu_design) -> None:  # type: ignore[no-untyped-def]
    d = osu_design
    plant = active_transfer_functions(osu_section())["U_to_T2"]
    w = 2 * math.pi * 0.74
    u = 2.0 / abs(control.evalfr(plant, 1j * w))
    assert d.velocity == pytest.approx(1.5 * u)
    assert d.stroke == pytest.approx(1.5 * 2 * u / w)
    assert d.acceleration == pytest.approx(1.5 * w * u)
    assert d.force == pytest.approx(1.5 * (3.0 * w * u + 2 * (36.5 + 0.5)))


def test_l2_over_twice_l1_is_flagged_with_its_rhp_zero() -> None:
    section = osu_section().replace(L2=3.0)
    d = design_active(section, tolerance=0.5, spectrum=[(0.74, 2.0)],
                      options=ActiveDesignOptions(bandwidths_hz=(7.0,)))
    assert not d.constraint_ok
    assert len(d.rhp_zeros_hz) >= 1
    # The constant term of D_ad, beta (2/tau2 - 1/tau1), is negative: the RHP zero is real.
    assert 2 / section.tau2 - 1 / section.tau1 < 0
    assert any("right-half-plane" in n for n in d.notes)


def test_disturbance_within_tolerance_needs_no_dancer() -> None:
    d = design_active(osu_section(), tolerance=5.0, spectrum=[(0.74, 2.0)],
                      options=ActiveDesignOptions(bandwidths_hz=(7.0,)))
    assert d.required_ratio == 1.0 and any("no active dancer" in n for n in d.notes)


def test_unreachable_tolerance_is_reported_not_raised() -> None:
    d = design_active(osu_section(), tolerance=0.01, spectrum=[(0.74, 1.0), (1.48, 1.0)],
                      options=ActiveDesignOptions(bandwidths_hz=(7.0,), frequency_tolerance=0.2))
    assert not d.meets_tolerance and math.isnan(d.bandwidth_hz)
    assert d.controller in ("pi", "imc") and np.all(np.isfinite(d.achieved_ratio))
    assert d.as_dict()["bandwidth_hz"] is None


@pytest.mark.parametrize(("kwargs", "field"), [
    ({"tolerance": 0.0, "spectrum": [(1.0, 1.0)]}, "tolerance"),
    ({"tolerance": 1.0, "spectrum": []}, "spectrum"),
    ({"tolerance": 1.0, "spectrum": [(600.0, 1.0)]}, "spectrum"),
])
def test_bad_input(kwargs: dict[str, object], field: str) -> None:
    with pytest.raises(ParameterError) as info:
        design_active(osu_section(), **kwargs)  # type: ignore[arg-type]
    assert info.value.field == field


def test_bad_options() -> None:
    with pytest.raises(ParameterError, match="bandwidths_hz"):
        ActiveDesignOptions(bandwidths_hz=(7.0, 2.0))
    with pytest.raises(ParameterError, match="max_sensitivity"):
        ActiveDesignOptions(max_sensitivity=0.9)
