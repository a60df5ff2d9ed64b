"""Closed-loop analysis against closed forms and python-control on the same loops."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from webtension.analysis.closed_loop import (
    ActuatorLag,
    analyze_loop,
    closed_loop_poles,
    controller_tf,
    discretize_plant,
    imc_transfer_function,
    loop_frequency_response,
    pi_transfer_function,
    reduction_percent,
)
from webtension.control.pi import PaperPI
from webtension.errors import ParameterError


def paper_u_to_t2(ea: float = 30968.0, v: float = 0.284, l1: float = 1.2, l2: float = 1.0,
                  j: float = 2.5e-3, r: float = 0.0508) -> control.TransferFunction:
    """Eqs. (12)-(13) written out here independently of webtension.model (gamma = 0)."""
    beta = j / r**2
    a = ea / v
    t1, t2 = l1 / v, l2 / v
    eta = beta / a
    c_ad = [eta**2 * t1 * t2, eta**2 * (t1 + t2), eta * (eta + 2 * t1 + 2 * t2), 3 * eta, 3.0]
    d_ad = [beta * eta * t1, beta * eta * (1 + t1 / t2), beta * (3 + eta / t2),
            beta * (2 / t2 - 1 / t1)]
    return control.tf(d_ad, c_ad)


def _first_order_s(k: float, ts: float, z: np.ndarray) -> np.ndarray:
    a = math.exp(-ts)
    return (z - a) / (z - a + k * (1 - a))


@given(k=st.floats(0.05, 5.0), ts=st.floats(0.005, 0.5))
def test_first_order_plant_with_p_control_matches_analytic_sensitivity(k: float, ts: float) -> None:
    plant = control.tf([1.0], [1.0, 1.0])
    freqs = np.array([0.0, 0.05, 0.2, 0.4]) / ts
    res = analyze_loop(control.tf([k], [1.0], dt=ts), plant, freq_hz=freqs, n_grid=50)
    z = np.exp(2j * np.pi * freqs * ts)
    np.testing.assert_allclose(res.sensitivity, np.abs(_first_order_s(k, ts, z)), rtol=1e-9)
    # Closed-loop pole z = a - k (1 - a): stable iff inside the unit circle.
    a = math.exp(-ts)
    pole = a - k * (1 - a)
    assert res.stable == (abs(pole) < 1)
    assert res.spectral_radius == pytest.approx(abs(pole), rel=1e-9)


def test_reduction_percent_and_complementary_sum() -> None:
    res = analyze_loop(PaperPI(kp=0.5, ki=2.0, sample_period=0.01), control.tf([1.0], [1.0, 1.0]),
                       freq_hz=[0.1, 1.0, 10.0])
    np.testing.assert_allclose(res.reduction_percent, 100 * (1 - res.sensitivity))
    # S + T = 1 as complex numbers: check through the loop gain.
    lg = res.loop_gain
    np.testing.assert_allclose(1 / (1 + lg) + lg / (1 + lg), 1.0)
    np.testing.assert_allclose(res.complementary, np.abs(lg / (1 + lg)))
    assert reduction_percent([0.5]).tolist() == [50.0]


def test_pi_transfer_function_equals_kernel_impulse_response() -> None:
    pi = PaperPI(kp=1.5, ki=4.0, sample_period=0.02)
    impulse = [pi.step(measurement=-(1.0 if k == 0 else 0.0), reference=0.0) for k in range(6)]
    tf = controller_tf(pi)
    u0 = np.zeros(6)
    u0[0] = 1.0
    _, y = control.forced_response(tf, T=np.arange(6) * 0.02, U=u0)
    np.testing.assert_allclose(np.ravel(y), impulse, atol=1e-12)


def test_imc_difference_equation_matches_transfer_function() -> None:
    """Eq. (27) written as a recursion gives the impulse response of eq. (26)."""
    kp, kimc, f, ts = 0.3, 2.0, 3.5, 0.005
    wt = 2 * np.pi * f * ts
    n = 40
    e = np.zeros(n)
    e[0] = 1.0
    u = np.zeros(n)
    for k in range(n):
        e1 = e[k - 1] if k >= 1 else 0.0
        e2 = e[k - 2] if k >= 2 else 0.0
        u1 = u[k - 1] if k >= 1 else 0.0
        u2 = u[k - 2] if k >= 2 else 0.0
        u[k] = (kp * e[k] + e1 * (kimc * np.sin(wt) - 2 * kp * np.cos(wt)) + kp * e2
                + 2 * u1 * np.cos(wt) - u2)
    _, y = control.forced_response(imc_transfer_function(kp, kimc, f, ts), T=np.arange(n) * ts,
                                   U=e)
    np.testing.assert_allclose(np.ravel(y), u, atol=1e-10)


@given(f=st.floats(0.3, 15.0), kp=st.floats(0.0, 1.0))
def test_imc_sensitivity_is_zero_at_internal_model_frequency(f: float, kp: float) -> None:
    """Internal-model principle: S(exp(j w T_s)) = 0 at the IMC frequency, and near it |S| -> 0
    linearly; checked on the analytic S = 1/(1 + C P) of a first-order plant."""
    plant = control.tf([2.0], [0.1, 1.0])
    ts = 0.002
    c = imc_transfer_function(kp, 0.5, f, ts)
    freqs = np.array([f, f * (1 + 1e-6), f * 1.2])
    res = analyze_loop(c, plant, freq_hz=freqs, n_grid=50)
    assert res.sensitivity[0] == 0.0
    z = np.exp(2j * np.pi * freqs[1:] * ts)
    a = math.exp(-ts / 0.1)
    p_d = 2.0 * (1 - a) / (z - a)
    c_z = kp + 0.5 * math.sin(2 * math.pi * f * ts) * z / (z**2 - 2 * math.cos(2 * math.pi * f * ts) * z + 1)
    np.testing.assert_allclose(res.sensitivity[1:], np.abs(1 / (1 + c_z * p_d)), rtol=1e-6,
                               atol=1e-10)
    assert res.sensitivity[1] < 1e-3


def test_imc_on_paper_plant_notches_the_disturbance() -> None:
    """On the paper's U->T2 (gamma = 0) the span resonance near 27 Hz is almost undamped, so only
    a small K_imc keeps the loop stable; the notch at 0.74 Hz is still exact."""
    plant = paper_u_to_t2()
    c = imc_transfer_function(0.0, 1e-5, 0.74, 0.001)
    res = analyze_loop(c, plant, freq_hz=[0.74, 0.5], actuator=ActuatorLag(7.0))
    assert res.stable
    assert res.sensitivity[0] == 0.0
    assert 0.0 < res.sensitivity[1] < 1.0


def test_margins_agree_with_python_control() -> None:
    plant = control.tf([1.0], [1.0, 2.0, 1.0])
    ts = 0.05
    pi = PaperPI(kp=1.0, ki=1.0, sample_period=ts)
    res = analyze_loop(pi, plant)
    loop = control.series(pi_transfer_function(1.0, 1.0, ts),
                          control.sample_system(plant, ts, method="zoh"))
    gm, pm, _, wpc, wgc, _ = control.stability_margins(loop)
    assert res.gain_margin_db == pytest.approx(20 * math.log10(gm), rel=1e-4)
    assert res.phase_margin_deg == pytest.approx(pm, rel=1e-4)
    assert res.gain_crossover_hz == pytest.approx(wgc / (2 * math.pi), rel=1e-4)
    # Peak sensitivity is at least 1/(distance) bound implied by the margins.
    assert res.peak_sensitivity >= 1 / (1 - 10 ** (-res.gain_margin_db / 20)) - 1e-6


def test_closed_loop_poles_match_feedback() -> None:
    plant_d = discretize_plant(paper_u_to_t2(), 0.002, actuator=ActuatorLag(7.0, order=2))
    c = imc_transfer_function(0.01, 0.3, 2.7, 0.002)
    mine = np.sort_complex(closed_loop_poles(c, plant_d))
    ref = np.sort_complex(control.feedback(control.series(control.ss(c), plant_d), 1).poles())
    np.testing.assert_allclose(np.sort(np.abs(mine)), np.sort(np.abs(ref)), atol=1e-6)


def test_discretize_matches_python_control_zoh_and_delay() -> None:
    plant = control.tf([3.0], [1.0, 4.0, 5.0])
    lag = ActuatorLag(2.0, order=2, damping=0.5)
    mine = discretize_plant(plant, 0.01, actuator=lag, delay_samples=2)
    ref = control.sample_system(control.series(lag.transfer_function(), plant), 0.01, "zoh")
    f = np.array([0.1, 1.0, 10.0])
    z = np.exp(2j * np.pi * f * 0.01)
    np.testing.assert_allclose(loop_frequency_response(mine, f),
                               loop_frequency_response(ref, f) * z**-2, rtol=1e-8)


def test_unstable_loop_detected() -> None:
    plant = control.tf([1.0], [1.0, 1.0])
    res = analyze_loop(control.tf([100.0], [1.0], dt=0.1), plant, freq_hz=[0.1])
    assert not res.stable
    assert res.spectral_radius > 1


def test_to_pandas_and_plot(tmp_path) -> None:  # type: ignore[no-untyped-def]
    res = analyze_loop(PaperPI(kp=0.5, ki=2.0, sample_period=0.01),
                       control.tf([1.0], [1.0, 1.0]), freq_hz=[0.5, 1, 2])
    df = res.to_pandas()  # the protocol: frequency index, the signals' names as columns
    assert list(df.index) == [0.5, 1, 2] and df.index.name == "frequency"
    assert list(df.columns) == list(res.outputs.signal_names)
    assert df.attrs["stable"] is True and df.attrs["units"]["reduction"] == "%"
    ax = res.plot()
    ax.figure.savefig(tmp_path / "s.png")
    assert (tmp_path / "s.png").stat().st_size > 1000


@pytest.mark.parametrize("bad", [[-1.0], [60.0], [float("nan")]])
def test_bad_frequencies_raise(bad: list[float]) -> None:
    with pytest.raises(ParameterError):
        analyze_loop(PaperPI(kp=1, ki=1, sample_period=0.01), control.tf([1], [1, 1]),
                     freq_hz=bad)


def test_bad_controller_and_actuator_raise() -> None:
    with pytest.raises(ParameterError):
        controller_tf(object())
    with pytest.raises(ParameterError):
        controller_tf(control.tf([1], [1, 1]))  # continuous
    with pytest.raises(ParameterError):
        ActuatorLag(0.0)
    with pytest.raises(ParameterError):
        ActuatorLag(5.0, order=3)
    with pytest.raises(ParameterError):
        imc_transfer_function(0.0, 1.0, 100.0, 0.01)  # above Nyquist


def test_controller_with_transfer_function_method() -> None:
    class Custom:
        def transfer_function(self) -> control.TransferFunction:
            return control.tf([2.0], [1.0], dt=0.1)

    res = analyze_loop(Custom(), control.tf([1.0], [1.0, 1.0]), freq_hz=[0.0])
    assert res.sensitivity[0] == pytest.approx(1 / 3)


def test_hidden_modes_do_not_count_but_are_reported() -> None:
    """A plant with an extra integrator the sensor does not see (like the dancer position
    integrating U on a line): the loop is stable, the hidden pole at z = 1 is a drift."""
    from webtension.analysis.closed_loop import hidden_plant_modes

    a = [[-1.0, 0.0], [1.0, 0.0]]  # x2 integrates x1; y = x1 only
    plant = control.ss(a, [[1.0], [0.0]], [[1.0, 0.0]], [[0.0]])
    res = analyze_loop(control.tf([2.0], [1.0], dt=0.1), plant, freq_hz=[0.5])
    z = np.exp(2j * np.pi * 0.5 * 0.1)
    assert res.stable
    assert res.sensitivity[0] == pytest.approx(abs(_first_order_s(2.0, 0.1, z)), rel=1e-9)
    assert res.hidden_modes.size == 1 and abs(res.hidden_modes[0] - 1.0) < 1e-9
    assert res.hidden_drift()
    assert hidden_plant_modes(discretize_plant(control.tf([1.0], [1.0, 1.0]), 0.1)).size == 0
    # An unstable but controllable and observable plant pole is never hidden.
    unstable = analyze_loop(control.tf([1e-6], [1.0], dt=0.05), control.tf([1.0], [1.0, -5.0]),
                            freq_hz=[0.0])
    assert not unstable.stable


def test_slow_drift_of_a_barely_unstable_open_loop_mode_is_reported_not_counted() -> None:
    from webtension.analysis.closed_loop import slow_drift_modes

    # A weakly coupled mode growing at 1e-4 1/s (a numerically marginal line mode) next to a
    # normal first-order span.
    a = [[-1.0, 0.0], [0.0, 1e-4]]
    plant = control.ss(a, [[1.0], [1e-6]], [[1.0, 1e-6]], [[0.0]])
    res = analyze_loop(control.tf([2.0], [1.0], dt=0.1), plant, freq_hz=[0.5])
    assert res.stable and res.hidden_drift()
    # A real instability (fast growth) is never called a drift.
    pd = discretize_plant(control.tf([1.0], [1.0, -5.0]), 0.01)
    keep, drift = slow_drift_modes(np.linalg.eigvals(np.asarray(pd.A)), pd)
    assert drift.size == 0 and keep.size == 1
