"""Auto-tuning: the tuned loop meets the stated margin, checked independently."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from webtension.analysis.closed_loop import ActuatorLag, analyze_loop, pi_transfer_function
from webtension.design.tuning import MarginSpec, rhp_zeros_hz, tune_imc, tune_pi
from webtension.errors import ParameterError, UnstableDesignError
from webtension.model.paper_active import active_transfer_functions
from webtension.model.presets import fife_section, osu_section


def _independent_margins(tf: control.TransferFunction, plant: control.TransferFunction,
                         ts: float, actuator: ActuatorLag | None = None
                         ) -> tuple[float, float, float, bool]:
    """GM (dB), PM (deg), Ms and stability from python-control's own discretisation."""
    cont = plant if actuator is None else control.series(actuator.transfer_function(), plant)
    pd = control.sample_system(control.ss(cont), ts, method="zoh")
    loop = control.series(control.ss(tf), pd)
    gm, pm, _sm, _, _, _ = control.stability_margins(loop)
    cl = control.feedback(loop, 1)
    stable = bool(np.all(np.abs(cl.poles()) < 1))
    w = np.geomspace(1e-3, math.pi / ts * 0.999, 20000)
    resp = control.frequency_response(loop, w)
    s = 1 / (1 + np.ravel(resp.complex))
    gm_db = 20 * math.log10(gm) if np.isfinite(gm) else math.inf
    return gm_db, pm, float(np.max(np.abs(s))), stable


@pytest.mark.parametrize("ms", [1.4, 1.6, 2.0])
def test_pi_meets_max_sensitivity(ms: float) -> None:
    plant = control.tf([2.0], [0.3, 1.0])  # first order
    ts = 0.02
    lag = ActuatorLag(3.0)
    res = tune_pi(plant, sample_period=ts, margins=MarginSpec(max_sensitivity=ms), actuator=lag)
    gm_db, pm, ms_ind, stable = _independent_margins(res.transfer_function(), plant, ts, lag)
    assert stable
    assert ms_ind <= ms * 1.001
    # The bound is active: the optimiser pushed Ki until Ms reached it.
    assert ms_ind >= ms * 0.97
    # Ms implies GM >= Ms/(Ms-1) and PM >= 2 asin(1/(2 Ms)).
    assert gm_db >= 20 * math.log10(ms / (ms - 1)) - 1e-6
    assert pm >= math.degrees(2 * math.asin(1 / (2 * ms))) - 1e-6


def test_larger_allowed_sensitivity_gives_larger_integral_gain() -> None:
    plant = control.tf([1.0], [1.0, 2.0, 1.0])
    gains = [tune_pi(plant, sample_period=0.05, margins=MarginSpec(max_sensitivity=ms)).ki
             for ms in (1.3, 1.6, 2.0)]
    assert gains[0] < gains[1] < gains[2]


def test_pi_meets_phase_and_gain_margin() -> None:
    plant = control.tf([1.0], [1.0, 3.0, 3.0, 1.0])  # (s + 1)^-3
    spec = MarginSpec(max_sensitivity=None, phase_margin_deg=45.0, gain_margin_db=6.0)
    res = tune_pi(plant, sample_period=0.05, margins=spec)
    gm_db, pm, _, stable = _independent_margins(res.transfer_function(), plant, 0.05)
    assert stable and pm >= 45.0 - 1e-6 and gm_db >= 6.0 - 1e-6
    assert min(pm - 45.0, gm_db - 6.0) < 2.0  # one of the bounds is active


def test_negative_dc_gain_plant_gets_negative_gains() -> None:
    plant = control.tf([-2.0], [0.5, 1.0])
    res = tune_pi(plant, sample_period=0.01)
    assert res.ki < 0 and res.analysis.stable
    assert res.analysis.peak_sensitivity <= 1.6 + 1e-6


def test_imc_meets_margin_and_notches() -> None:
    plant = control.tf([2.0], [0.1, 1.0])
    ts = 0.002
    res = tune_imc(plant, sample_period=ts, frequency_hz=5.5)
    assert res.analysis.sensitivity[0] == 0.0  # internal model at 5.5 Hz
    gm_db, pm, ms_ind, stable = _independent_margins(res.transfer_function(), plant, ts)
    assert stable and ms_ind <= 1.6 * 1.001
    fixed = tune_imc(plant, sample_period=ts, frequency_hz=5.5, kp=0.0)
    assert fixed.kp == 0.0 and abs(fixed.kimc) <= abs(res.kimc) * 1.001


def test_paper_plant_tuned_loops_meet_margin() -> None:
    sec = fife_section()
    plant = active_transfer_functions(sec)["U_to_T2"]
    lag = ActuatorLag(sec.actuator.bandwidth_hz)
    for res in (tune_pi(plant, sample_period=0.001, actuator=lag),
                tune_imc(plant, sample_period=0.001, frequency_hz=5.5, actuator=lag)):
        check = analyze_loop(res.transfer_function(), plant, actuator=lag)
        assert check.stable and check.peak_sensitivity <= 1.6 * 1.001
        assert res.margins.met_by(check)


def test_rhp_zero_limits_bandwidth() -> None:
    # Zero at +1 Hz: no loop attenuates disturbances up to 5 Hz.
    z = 2 * math.pi
    plant = control.tf([-1.0, z], [1.0, 20.0])
    assert rhp_zeros_hz(plant) == pytest.approx([1.0])
    with pytest.raises(UnstableDesignError, match="right-half-plane zero at 1 Hz"):
        tune_pi(plant, sample_period=0.005, min_bandwidth_hz=5.0)


def test_paper_model_with_long_downstream_span_has_rhp_zero() -> None:
    sec = osu_section().replace(L1=0.4, L2=1.0)  # L2 > 2 L1
    plant = active_transfer_functions(sec)["U_to_T2"]
    assert rhp_zeros_hz(plant)
    with pytest.raises(UnstableDesignError, match="right-half-plane zero"):
        tune_pi(plant, sample_period=0.001, actuator=ActuatorLag(7.0), min_bandwidth_hz=0.5)


def test_zero_at_origin_makes_pi_impossible() -> None:
    plant = active_transfer_functions(osu_section(), x_terms=False)["U_to_T2"]
    with pytest.raises(UnstableDesignError, match="zero at s = 0"):
        tune_pi(plant, sample_period=0.001, actuator=ActuatorLag(7.0))


def test_unstable_plant_message() -> None:
    with pytest.raises(UnstableDesignError):
        tune_pi(control.tf([1.0], [1.0, -50.0]), sample_period=0.05,
                margins=MarginSpec(max_sensitivity=1.05))


def test_bad_specs() -> None:
    with pytest.raises(ParameterError):
        MarginSpec(max_sensitivity=0.9)
    with pytest.raises(ParameterError):
        MarginSpec(max_sensitivity=None)
    with pytest.raises(ParameterError):
        MarginSpec(phase_margin_deg=120.0)
    with pytest.raises(ParameterError):
        tune_imc(control.tf([1], [1, 1]), sample_period=0.01, frequency_hz=80.0)


def test_gains_round_trip_to_controllers() -> None:
    from webtension.control.imc import PaperIMC
    from webtension.control.pi import PaperPI

    plant = control.tf([2.0], [0.3, 1.0])
    pi = tune_pi(plant, sample_period=0.01)
    ctrl = PaperPI(**pi.gains())
    ref = pi_transfer_function(pi.kp, pi.ki, 0.01)
    assert analyze_loop(ctrl, plant, freq_hz=[1.0]).sensitivity[0] == pytest.approx(
        analyze_loop(ref, plant, freq_hz=[1.0]).sensitivity[0])
    imc = tune_imc(plant, sample_period=0.01, frequency_hz=3.0)
    assert analyze_loop(PaperIMC(**imc.gains()), plant, freq_hz=[3.0]).sensitivity[0] == 0.0


def test_gain_scale_for_a_resonant_family() -> None:
    from webtension.design.tuning import tune_gain_scale

    plant = control.tf([2.0], [0.1, 1.0])
    ts = 0.002
    lag = ActuatorLag(20.0)

    def build(g: float) -> control.TransferFunction:
        # Two internal models (5 and 10 Hz) scaled by g; the plant lags, Im P < 0, so the
        # resonators need a negative sign for their poles to move inside the unit circle.
        tf = control.tf([0.0], [1.0], dt=ts)
        for f in (5.0, 10.0):
            w = 2 * math.pi * f * ts
            tf = tf + control.tf([-g * math.sin(w), 0.0], [1.0, -2 * math.cos(w), 1.0], dt=ts)
        return tf

    g, loop = tune_gain_scale(build, plant, sample_period=ts, actuator=lag)
    _, _, ms_ind, stable = _independent_margins(build(g), plant, ts, lag)
    assert stable and ms_ind <= 1.6 * 1.001 and ms_ind > 1.5
    with pytest.raises(UnstableDesignError):
        tune_gain_scale(build, plant, sample_period=ts, actuator=lag, bounds=(1e3, 1e4))
