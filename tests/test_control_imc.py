"""The paper's IMC, eqs. (26)–(27): against its transfer function and the internal-model principle."""

from __future__ import annotations

import math
from typing import Any

import control
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy import signal

from webtension._jit import python_function
from webtension.control.base import ENABLED, MEASUREMENT, N_SIGNALS, REFERENCE
from webtension.control.imc import PaperIMC, imc_step
from webtension.errors import ParameterError

TS = 0.005
TAU = 0.05  # first-order lag plant, s
THETA_HZ = 2.7  # the OSU fundamental at 1.016 m/s
KP, KIMC = 0.5, -0.1  # stable with the lag plant; K_imc < 0 for a lag (Routh)


def lag_plant() -> tuple[float, float]:
    a = math.exp(-TS / TAU)
    return a, 1.0 - a


def run_kernel(step, imc: PaperIMC, errors: np.ndarray) -> np.ndarray:
    k = imc.kernel()
    state = k.initial_state.copy()
    sig = np.zeros(N_SIGNALS)
    sig[ENABLED] = 1.0
    out = np.empty(errors.size)
    for i, e in enumerate(errors):
        sig[REFERENCE] = e
        sig[MEASUREMENT] = 0.0
        out[i] = step(state, k.params, sig)
    return out


def closed_loop(imc: PaperIMC, disturbance: np.ndarray) -> np.ndarray:
    """Output y = P u + d of the lag plant under the IMC (reference 0); returns y."""
    a, b = lag_plant()
    x = 0.0
    y = np.empty(disturbance.size)
    for i, d in enumerate(disturbance):
        y[i] = x + d
        u = imc.step(measurement=y[i], reference=0.0)
        x = a * x + b * u
    return y


def amplitude_at(y: np.ndarray, freq_hz: float, t: np.ndarray) -> float:
    basis = np.column_stack([np.sin(2 * np.pi * freq_hz * t), np.cos(2 * np.pi * freq_hz * t),
                             np.ones_like(t)])
    coef, *_ = np.linalg.lstsq(basis, y, rcond=None)
    return float(np.hypot(coef[0], coef[1]))


@given(kp=st.floats(-5, 5), kimc=st.floats(-50, 50), freq=st.floats(0.1, 90.0),
       seed=st.integers(0, 2**31))
def test_recursion_27_equals_transfer_function_26(kp: float, kimc: float, freq: float,
                                                   seed: int) -> None:
    imc = PaperIMC(kp=kp, kimc=kimc, frequency=freq, sample_period=TS)
    errors = np.random.default_rng(seed).normal(size=200)
    omega_ts = 2 * math.pi * freq * TS
    # eq. (26) written independently of the class
    num = [kp, kimc * math.sin(omega_ts) - 2 * kp * math.cos(omega_ts), kp]
    den = [1.0, -2 * math.cos(omega_ts), 1.0]
    expected = signal.lfilter(num, den, errors)
    got = run_kernel(python_function(imc_step), imc, errors)
    np.testing.assert_allclose(got, expected, rtol=1e-9, atol=1e-9 * np.abs(expected).max())


def test_compiled_and_python_kernels_agree_and_match_dlsim() -> None:
    imc = PaperIMC(kp=KP, kimc=KIMC, frequency=THETA_HZ, sample_period=TS)
    errors = np.random.default_rng(1).normal(size=500)
    compiled = run_kernel(imc_step, imc, errors)
    pure = run_kernel(python_function(imc_step), imc, errors)
    np.testing.assert_array_equal(compiled, pure)
    num, den = imc.transfer_coefficients()
    _, y = signal.dlsim((np.array(num), np.array(den), TS), errors)
    np.testing.assert_allclose(compiled, y[:, 0], atol=1e-9)


def test_resonator_poles_on_unit_circle_at_the_disturbance_frequency() -> None:
    imc = PaperIMC(kp=KP, kimc=KIMC, frequency=THETA_HZ, sample_period=TS)
    poles = control.poles(imc.transfer_function())
    np.testing.assert_allclose(np.abs(poles), 1.0, atol=1e-12)
    np.testing.assert_allclose(np.sort(np.abs(np.angle(poles))), 2 * np.pi * THETA_HZ * TS,
                               rtol=1e-12)


def test_complete_rejection_matches_analytic_closed_loop() -> None:
    a, b = lag_plant()
    plant = control.tf([b], [1.0, -a], TS)
    imc = PaperIMC(kp=KP, kimc=KIMC, frequency=THETA_HZ, sample_period=TS)
    sensitivity = control.feedback(1, plant * imc.transfer_function())
    assert np.all(np.abs(control.poles(sensitivity)) < 1.0)
    t = np.arange(int(12.0 / TS)) * TS
    disturbance = 2.0 * np.sin(2 * np.pi * THETA_HZ * t + 0.4)
    y = closed_loop(imc, disturbance)
    # the simulated kernel loop is the analytic closed loop S = 1/(1 + P G_c)
    analytic = control.forced_response(sensitivity, T=t, U=disturbance).outputs
    np.testing.assert_allclose(y, analytic, atol=1e-9)
    # internal-model principle: |S| = 0 at ϖ, and the residual at ϖ decays to ~0
    s_at_theta = abs(sensitivity(np.exp(1j * 2 * np.pi * THETA_HZ * TS)))
    assert s_at_theta < 1e-9
    last = t > 10.0
    residual = amplitude_at(y[last], THETA_HZ, t[last]) / 2.0
    assert residual < 1e-6
    open_loop_first = amplitude_at(y[t < 0.5], THETA_HZ, t[t < 0.5]) / 2.0
    assert open_loop_first > 0.1  # the disturbance really was there at the start


def mis_estimation_table() -> list[tuple[float, float, float]]:
    """(mis-estimate, simulated residual ratio, analytic |S(e^{jθT})|) for 0, 1, 5, 10 %."""
    a, b = lag_plant()
    plant = control.tf([b], [1.0, -a], TS)
    t = np.arange(int(14.0 / TS)) * TS
    disturbance = np.sin(2 * np.pi * THETA_HZ * t)
    rows = []
    for delta in (0.0, 0.01, 0.05, 0.10):
        imc = PaperIMC(kp=KP, kimc=KIMC, frequency=THETA_HZ * (1 + delta), sample_period=TS)
        y = closed_loop(imc, disturbance)
        last = t > 10.0
        simulated = amplitude_at(y[last], THETA_HZ, t[last])
        sens = control.feedback(1, plant * imc.transfer_function())
        analytic = abs(sens(np.exp(1j * 2 * np.pi * THETA_HZ * TS)))
        rows.append((delta, simulated, analytic))
    return rows


def test_rejection_degrades_monotonically_with_frequency_mis_estimate() -> None:
    rows = mis_estimation_table()
    print("\nmis-estimate  residual/amplitude  analytic |S|")
    for delta, sim, theory in rows:
        print(f"{100 * delta:5.0f} %      {sim:.3e}          {theory:.3e}")
    simulated = [r[1] for r in rows]
    analytic = [r[2] for r in rows]
    np.testing.assert_allclose(simulated[1:], analytic[1:], rtol=2e-3)
    assert simulated[0] < 1e-6
    assert all(x < y for x, y in zip(simulated, simulated[1:], strict=False))
    assert simulated[-1] > 0.1  # 10 % off: most of the rejection is lost


@pytest.mark.parametrize("bad", [{"frequency": 0.0}, {"frequency": 100.0},
                                 {"kp": math.nan}, {"sample_period": -1.0}])
def test_bad_parameters_raise_parameter_error(bad: dict[str, Any]) -> None:
    options: dict[str, Any] = {"kp": 1.0, "kimc": 1.0, "frequency": 2.7, "sample_period": TS} | bad
    with pytest.raises(ParameterError):
        PaperIMC(**options)


def test_frequency_accepts_unit_string() -> None:
    assert PaperIMC(kp=1.0, kimc=1.0, frequency="2700 mHz", sample_period=TS).frequency == \
        pytest.approx(2.7)


def test_paper_plant_eq9_rejection_and_mis_estimate() -> None:
    """On the paper's own U -> T2 model (eq. 9, OSU preset at 1.016 m/s), sampled with a ZOH."""
    from webtension.model.paper_active import active_transfer_functions
    from webtension.model.presets import osu_section

    ts = 0.001
    plant = control.sample_system(active_transfer_functions(osu_section(speed=1.016))["U_to_T2"],
                                  ts, method="zoh")
    ss = control.ss(plant)
    a, b, c = (np.asarray(m) for m in (ss.A, ss.B, ss.C))
    t = np.arange(int(6.0 / ts)) * ts
    disturbance = np.sin(2 * np.pi * THETA_HZ * t)
    last = t > 5.0
    residuals = []
    for delta in (0.0, 0.01, 0.05, 0.10):
        imc = PaperIMC(kp=0.005, kimc=0.002, frequency=THETA_HZ * (1 + delta), sample_period=ts)
        sens = control.feedback(1, plant * imc.transfer_function())
        assert np.abs(control.poles(sens)).max() < 0.995  # stable for every mis-estimate
        x = np.zeros(a.shape[0])
        y = np.empty(t.size)
        for i in range(t.size):
            y[i] = (c @ x)[0] + disturbance[i]
            x = a @ x + b[:, 0] * imc.step(y[i], 0.0)
        analytic = control.forced_response(sens, T=t, U=disturbance).outputs
        np.testing.assert_allclose(y, analytic, atol=1e-8)  # order-6 TF numerics ~1e-9
        residuals.append(amplitude_at(y[last], THETA_HZ, t[last]))
        s_theta = abs(sens(np.exp(1j * 2 * np.pi * THETA_HZ * ts)))
        assert residuals[-1] == pytest.approx(s_theta, rel=1e-3, abs=1e-7)
    assert residuals[0] < 1e-6
    assert all(x < y for x, y in zip(residuals, residuals[1:], strict=False))
