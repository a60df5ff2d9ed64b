"""Repetitive controller: rejection of a periodic disturbance, Q-filter robustness, theory."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
from scipy import signal

from webtension._jit import python_function
from webtension.control.base import ENABLED, FLAG_UNSTABLE, MEASUREMENT, N_SIGNALS
from webtension.control.repetitive import RepetitiveController, repetitive_step
from webtension.control.robust import N_COMMON_STATE, Safeguards
from webtension.errors import ParameterError

TS = 0.002
N = 100  # 5 Hz fundamental
A_LAG = math.exp(-TS / 0.01)
LAG = control.tf([1 - A_LAG], [1, -A_LAG], TS)  # one-sample delay
LAG_DELAYED = control.tf([1 - A_LAG], [1, -A_LAG, 0, 0], TS)  # two samples more


def periodic_disturbance(n: int) -> tuple[np.ndarray, dict[int, float]]:
    k = np.arange(n)
    harmonics = {1: 1.0, 2: 0.4, 3: 0.3, 5: 0.2}
    d = sum(a * np.sin(2 * np.pi * h * k / N + h) for h, a in harmonics.items())
    return d, harmonics


def closed_loop(ctrl: RepetitiveController, plant: control.TransferFunction,
                disturbance: np.ndarray) -> np.ndarray:
    """y = P u + d for a discrete SISO plant (reference 0), simulated sample by sample."""
    ss = control.ss(plant)
    a, b, c = np.asarray(ss.A), np.asarray(ss.B)[:, 0], np.asarray(ss.C)[0]
    assert np.allclose(np.asarray(ss.D), 0.0)
    x = np.zeros(a.shape[0])
    y = np.empty(disturbance.size)
    for i, d in enumerate(disturbance):
        y[i] = c @ x + d
        u = ctrl.step(measurement=y[i], reference=0.0)
        x = a @ x + b * u
    return y


def amplitude(y: np.ndarray, freq_cycles_per_sample: float) -> float:
    k = np.arange(y.size)
    basis = np.column_stack([np.sin(2 * np.pi * freq_cycles_per_sample * k),
                             np.cos(2 * np.pi * freq_cycles_per_sample * k)])
    coef, *_ = np.linalg.lstsq(basis, y, rcond=None)
    return float(np.hypot(*coef))


def test_rejects_all_harmonics_of_a_periodic_disturbance() -> None:
    rc = RepetitiveController(0.5, 0.0, 1.0, TS, period_samples=N, lead=1, q_side=0.0)
    assert rc.contraction(LAG) < 1.0
    d, _ = periodic_disturbance(60 * N)
    y = closed_loop(rc, LAG, d)
    first, last = y[:N], y[-3 * N:]
    assert np.sqrt(np.mean(last**2)) < 1e-4 * np.sqrt(np.mean(first**2))


def test_residual_with_q_filter_matches_the_analytic_sensitivity() -> None:
    rc = RepetitiveController(0.5, 0.0, 1.0, TS, period_samples=N, lead=1, q_side=0.25)
    d, harmonics = periodic_disturbance(60 * N)
    y = closed_loop(rc, LAG, d)
    tail = y[-10 * N:]
    for h, a in harmonics.items():
        freq = h / (N * TS)
        p = complex(np.squeeze(LAG(np.exp(1j * 2 * np.pi * freq * TS))))
        s = abs(1 / (1 + p * rc.frequency_response(freq)))
        assert amplitude(tail, h / N) == pytest.approx(a * s, rel=1e-3, abs=1e-9)
        assert s < 0.1  # still a strong rejection at the harmonics


def test_q_filter_keeps_learning_stable_when_q_equal_one_diverges() -> None:
    guards = Safeguards(divergence_window=2.0)
    plain = RepetitiveController(0.5, 0.0, 0.8, TS, period_samples=N, lead=2, q_side=0.0,
                                 safeguards=guards)
    robust = RepetitiveController(0.5, 0.0, 0.8, TS, period_samples=N, lead=2, q_side=0.25,
                                  safeguards=guards)
    assert plain.contraction(LAG_DELAYED) > 1.0 > robust.contraction(LAG_DELAYED)
    d, _ = periodic_disturbance(int(30.0 / TS))
    y_plain = closed_loop(plain, LAG_DELAYED, d)
    y_robust = closed_loop(robust, LAG_DELAYED, d)
    late = slice(-int(4.0 / TS), None)
    assert np.abs(y_plain[late]).max() > 10 * np.abs(d).max()  # high-frequency blow-up
    assert plain.flags & FLAG_UNSTABLE  # and the detector said so
    assert np.abs(y_robust[late]).max() < 0.2 * np.abs(d).max()
    assert not robust.flags & FLAG_UNSTABLE


def test_linear_response_and_kernels() -> None:
    rc = RepetitiveController(0.4, 3.0, 0.6, TS, period_samples=20, lead=2, q_side=0.1)
    errors = np.random.default_rng(2).normal(size=300)
    k = rc.kernel()
    outs = []
    for step in (repetitive_step, python_function(repetitive_step)):
        state = k.initial_state.copy()
        sig = np.zeros(N_SIGNALS)
        sig[ENABLED] = 1.0
        outs.append([step(state, k.params, sig) for sig[MEASUREMENT] in -errors])
    np.testing.assert_allclose(outs[0], outs[1], rtol=1e-12, atol=1e-12)
    # impulse-response check against the closed form C(z) = C_base + k_r Q z^(m-N)/(1 - Q z^-N)
    n, m, q1 = 20, 2, 0.1
    q = np.array([q1, 1 - 2 * q1, q1])  # z^1, z^0, z^-1
    den = np.zeros(n + 2)
    den[0] = 1.0
    den[n - 1:n + 2] -= q  # 1 - Q z^-N  (times z^0 .. z^-(N+1))
    num_learn = np.zeros(n + 2)
    num_learn[n - m - 1:n - m + 2] += 0.6 * q  # k_r Q z^(m-N)
    base_num, base_den = [0.4 + 3.0 * TS, -0.4], [1.0, -1.0]
    num = np.polyadd(np.convolve(base_num, den)[::-1], np.convolve(num_learn, base_den)[::-1])
    total_den = np.convolve(base_den, den)
    expected = signal.lfilter(num[::-1], total_den, errors)
    np.testing.assert_allclose(outs[0], expected, atol=1e-9)


def test_saturation_suspends_learning() -> None:
    rc = RepetitiveController(0.5, 0.0, 0.5, TS, period_samples=N, lead=1,
                              safeguards=Safeguards(output_limits=(-0.1, 0.1)))
    for i in range(50 * N):  # open loop: an error that never goes away
        rc.step(measurement=math.sin(2 * math.pi * i / N), reference=0.0)
    ring_u = rc.state[N_COMMON_STATE + 3:N_COMMON_STATE + 3 + N + 2]
    assert np.abs(ring_u).max() < 0.5  # U_r ring stays bounded (no wind-up)


def test_from_roller_and_bad_parameters() -> None:
    rc = RepetitiveController.from_roller(kp=0.5, ki=0.0, gain=0.5, sample_period=TS,
                                          circumference="0.38 m", line_speed="200 fpm")
    assert rc.period_samples == round(0.38 / (200 * 0.3048 / 60 * TS))
    with pytest.raises(ParameterError):
        RepetitiveController(0.5, 0.0, 0.5, TS, period_samples=2)
    with pytest.raises(ParameterError):
        RepetitiveController(0.5, 0.0, 0.5, TS, period_samples=10, lead=9)
    with pytest.raises(ParameterError):
        RepetitiveController(0.5, 0.0, 0.5, TS, period_samples=10, q_side=0.3)


@pytest.mark.parametrize("ki", [0.0, 3.0])
def test_transfer_function_matches_frequency_response(ki: float) -> None:
    rc = RepetitiveController(0.4, ki, 0.6, TS, period_samples=20, lead=2, q_side=0.1)
    freq = np.array([0.3, 7.0, 33.0, 120.0])
    tf = rc.transfer_function()
    values = np.array([complex(np.squeeze(tf(np.exp(1j * 2 * np.pi * f * TS)))) for f in freq])
    np.testing.assert_allclose(values, rc.frequency_response(freq), rtol=1e-10)


def test_kernel_with_learning_filter_equals_its_transfer_function() -> None:
    ts = 0.001
    rc = RepetitiveController(0.3, 2.0, 0.4, ts, period_samples=15, lead=2, q_side=0.2,
                              learning_filter=((ts, 0.5 * ts), (1.0, -0.95)))
    errors = np.random.default_rng(5).normal(size=400)
    outputs = [rc.step(measurement=-e, reference=0.0) for e in errors]
    num, den = rc.transfer_coefficients()
    b = np.concatenate([np.zeros(den.size - num.size), num])  # descending z -> powers of z^-1
    expected = signal.lfilter(b, den, errors)
    np.testing.assert_allclose(outputs, expected, atol=1e-9)
    freq = np.array([0.7, 13.0, 210.0])
    tf = rc.transfer_function()
    values = np.array([complex(np.squeeze(tf(np.exp(1j * 2 * np.pi * f * ts)))) for f in freq])
    np.testing.assert_allclose(values, rc.frequency_response(freq), rtol=1e-9)
    with pytest.raises(ParameterError):
        RepetitiveController(0.3, 0.0, 0.4, ts, period_samples=15,
                             learning_filter=((1.0,), (1.0, -1.5)))  # unstable L


def test_kernel_with_long_q_equals_its_transfer_function() -> None:
    from webtension.control.repetitive import lowpass_q

    ts = 0.001
    taps = lowpass_q(60.0, ts, half_width=4)
    np.testing.assert_allclose(taps, taps[::-1])
    rc = RepetitiveController(0.3, 0.0, 0.7, ts, period_samples=25, lead=3, q_taps=taps,
                              learning_filter=((ts,), (1.0, -0.9)))
    errors = np.random.default_rng(8).normal(size=400)
    outputs = [rc.step(measurement=-e, reference=0.0) for e in errors]
    num, den = rc.transfer_coefficients()
    b = np.concatenate([np.zeros(den.size - num.size), num])
    np.testing.assert_allclose(outputs, signal.lfilter(b, den, errors), atol=1e-9)
    with pytest.raises(ParameterError):
        RepetitiveController(0.3, 0.0, 0.7, ts, period_samples=25, q_taps=[0.2, 0.5, 0.3])
    with pytest.raises(ParameterError):  # lead + half-width must stay inside one period
        RepetitiveController(0.3, 0.0, 0.7, ts, period_samples=25, lead=21, q_taps=taps)


def test_paper_plant_needs_a_sharp_q_and_then_learns_in_seconds() -> None:
    """Eq. (9) U -> T2 (OSU, 1.016 m/s) is a differentiator with nearly undamped span
    resonances: a 3-tap Q cannot stop learning there, a 101-tap low-pass at 15 Hz can."""
    from webtension.control.repetitive import lowpass_q
    from webtension.model.paper_active import active_state_space, active_transfer_functions
    from webtension.model.presets import osu_section
    from webtension.sim.lti import LoopOptions, simulate_loop

    ts = 0.001
    section = osu_section(speed=1.016)
    g = active_transfer_functions(section)["U_to_T2"]
    common = {"kp": 0.005, "ki": 0.0, "gain": 1.0, "sample_period": ts, "circumference": 0.38,
              "line_speed": 1.016, "lead": 1, "learning_filter": ((ts,), (1.0, -0.999))}
    short = RepetitiveController.from_roller(**common)  # type: ignore[arg-type]
    sharp = RepetitiveController.from_roller(q_taps=lowpass_q(15.0, ts, half_width=50),
                                             **common)  # type: ignore[arg-type]
    assert short.contraction(g) > 1.0 > sharp.contraction(g)
    f1 = 1.016 / 0.38
    options = LoopOptions(control_input=2, measurement_output=1, line_speed=1.016,
                          disturbance=lambda t: np.column_stack(
                              [np.sin(2 * np.pi * f1 * t) + 0.5 * np.sin(4 * np.pi * f1 * t),
                               0 * t, 0 * t]))
    tension = simulate_loop(active_state_space(section), sharp, duration=8.0,
                            options=options).measurement
    first, last = np.abs(tension[:1000]).max(), np.abs(tension[-1000:]).max()
    assert last < 0.05 * first  # > 95 % of both harmonics removed after 7 s
