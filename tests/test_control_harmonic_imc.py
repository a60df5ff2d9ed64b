"""Speed-following harmonic IMC: LTI equivalence, rejection under a speed ramp, two harmonics."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
from scipy import signal

from webtension._jit import python_function
from webtension.control.base import ENABLED, LINE_SPEED, MEASUREMENT, N_SIGNALS, REFERENCE
from webtension.control.harmonic_imc import HarmonicIMC, harmonic_imc_step
from webtension.control.imc import PaperIMC
from webtension.control.robust import Safeguards
from webtension.errors import ParameterError

TS = 0.002
TAU = 0.05
CIRC = 0.38  # m, the OSU out-of-round roller
A_LAG = math.exp(-TS / TAU)
PLANT = control.tf([1.0 - A_LAG], [1.0, -A_LAG], TS)


def make(harmonics=(1,), gains=(0.02,), kp=0.5, **kw) -> HarmonicIMC:
    return HarmonicIMC.from_plant(PLANT, kp=kp, circumference=CIRC, harmonics=harmonics,
                                  gains=gains, sample_period=TS, freq_range=(0.2, 40.0), **kw)


def speed_profile(t: np.ndarray) -> np.ndarray:
    """0.284 m/s for 3 s, ramp to 1.016 m/s over 10 s, then hold."""
    return np.interp(t, [0.0, 3.0, 13.0, 100.0], [0.284, 0.284, 1.016, 1.016])


def roller_disturbance(t: np.ndarray, v: np.ndarray, amplitudes: dict[int, float]) -> np.ndarray:
    angle = 2 * np.pi * np.concatenate([[0.0], np.cumsum(v[:-1]) * TS]) / CIRC
    return sum(a * np.sin(h * angle + 0.3 * h) for h, a in amplitudes.items())


def closed_loop(ctrl, disturbance: np.ndarray, speed: np.ndarray) -> np.ndarray:
    x = 0.0
    y = np.empty(disturbance.size)
    for i in range(disturbance.size):
        y[i] = x + disturbance[i]
        u = ctrl.step(measurement=y[i], reference=0.0, line_speed=speed[i])
        x = A_LAG * x + (1.0 - A_LAG) * u
    return y


def rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(x**2)))


def test_constant_speed_kernel_equals_its_linear_internal_model() -> None:
    ctrl = make(harmonics=(1, 3), gains=(0.02, 0.01), kp=0.7)
    speed = 0.8
    tf = ctrl.transfer_function(speed)
    errors = np.random.default_rng(0).normal(size=600)
    k = ctrl.kernel()
    state = k.initial_state.copy()
    sig = np.zeros(N_SIGNALS)
    sig[ENABLED] = 1.0
    sig[LINE_SPEED] = speed
    out = []
    for e in errors:
        sig[REFERENCE] = e
        out.append(python_function(harmonic_imc_step)(state, k.params, sig))
    num, den = (np.asarray(c).ravel() for c in control.tfdata(tf))
    expected = signal.lfilter(num, den, errors)  # same degree: powers of z^-1 line up
    np.testing.assert_allclose(out, expected, atol=1e-9)
    poles = control.poles(tf)
    unit = poles[np.isclose(np.abs(poles), 1.0)]
    np.testing.assert_allclose(np.sort(np.abs(np.angle(unit))),
                               np.repeat(2 * np.pi * np.array(ctrl.frequencies(speed)) * TS, 2),
                               rtol=1e-9)


def test_rejects_a_sinusoid_whose_frequency_follows_a_speed_ramp() -> None:
    t = np.arange(int(16.0 / TS)) * TS
    v = speed_profile(t)
    d = roller_disturbance(t, v, {1: 1.0})
    y = closed_loop(make(), d, v)
    during_ramp = (t > 5.0) & (t < 13.0)
    after = t > 14.0
    assert rms(y[during_ramp]) < 0.05 * rms(d[during_ramp])
    assert rms(y[after]) < 1e-3 * rms(d[after])
    # the paper's fixed-frequency IMC tuned at the starting speed loses it on the ramp
    fixed = PaperIMC(kp=0.5, kimc=-0.005, frequency=0.284 / CIRC, sample_period=TS)
    fixed_loop = control.feedback(1, PLANT * fixed.transfer_function())
    assert np.abs(control.poles(fixed_loop)).max() < 1.0  # a fair (stable) comparison
    y_fixed = closed_loop(fixed, d, v)
    assert rms(y_fixed[after]) > 0.5 * rms(d[after])


def test_rejects_two_harmonics_and_keeps_the_kernels_equal() -> None:
    t = np.arange(int(10.0 / TS)) * TS
    v = np.full(t.size, 1.016)
    d = roller_disturbance(t, v, {1: 1.0, 2: 0.5})
    both = closed_loop(make(harmonics=(1, 2), gains=(0.02, 0.02)), d, v)
    only_first = closed_loop(make(harmonics=(1,), gains=(0.02,)), d, v)
    late = t > 8.0
    assert rms(both[late]) < 1e-3 * rms(d[late])
    # with one model the second harmonic stays (|S| at 5.3 Hz of the P loop)
    assert rms(only_first[late]) > 0.2 * 0.5 / math.sqrt(2)
    ctrl = make(harmonics=(1, 2), gains=(0.02, 0.02))
    k = ctrl.kernel()
    outs = []
    for step in (harmonic_imc_step, python_function(harmonic_imc_step)):
        state = k.initial_state.copy()
        sig = np.zeros(N_SIGNALS)
        sig[ENABLED] = 1.0
        sig[LINE_SPEED] = 1.016
        outs.append([step(state, k.params, sig) for sig[MEASUREMENT] in d[:300]])
    np.testing.assert_allclose(outs[0], outs[1], rtol=1e-12, atol=1e-12)


def test_adaptation_freezes_while_saturated() -> None:
    """Open loop (the error never goes away): unlimited models integrate, clipped ones stop."""
    amplitudes = []
    for limits in ((-math.inf, math.inf), (-0.05, 0.05)):
        ctrl = make(safeguards=Safeguards(output_limits=limits))
        for i in range(5000):
            ctrl.step(measurement=math.sin(2 * math.pi * 2.67 * i * TS), reference=0.0,
                      line_speed=1.016)
        amplitudes.append(float(np.abs(ctrl.state[-2:]).max()))
    assert amplitudes[0] > 10.0  # the integrating internal model
    assert amplitudes[1] < 0.2  # frozen at about the limit: no wind-up


def test_bad_parameters() -> None:
    with pytest.raises(ParameterError):
        make(harmonics=(0,))
    with pytest.raises(ParameterError):
        make(gains=(0.1, 0.2))
    with pytest.raises(ParameterError):
        HarmonicIMC.from_plant(PLANT, kp=0.5, circumference=CIRC, harmonics=(1,), gains=(0.1,),
                               sample_period=TS, freq_range=(0.0, 400.0))


def test_phase_compensation_sign_is_pinned() -> None:
    """A plant with +80 deg at the harmonic (a differentiator with a 10 ms lag): the table's
    phase makes the internal model converge; the opposite phase makes it diverge."""
    lag = math.exp(-TS / 0.01)
    plant = control.tf([1, -1], [TS], TS) * control.tf([1 - lag], [1, -lag], TS)
    ctrl = HarmonicIMC.from_plant(plant, kp=0.0, circumference=CIRC, harmonics=(1,),
                                  gains=(0.01,), sample_period=TS, freq_range=(0.2, 20.0))
    phase = float(np.interp(ctrl.frequencies(1.016)[0], ctrl.table_freq, ctrl.table_phase))
    assert 70 < math.degrees(phase) < 90
    radii = []
    for sign in (1.0, -1.0):
        trial = HarmonicIMC(0.0, CIRC, (1,), (0.01,), TS, table_freq=ctrl.table_freq,
                            table_phase=sign * ctrl.table_phase, table_gain=ctrl.table_gain)
        loop = control.feedback(control.ss(plant), control.ss(trial.transfer_function(1.016)))
        radii.append(float(np.abs(np.linalg.eigvals(loop.A)).max()))
    assert radii[0] < 1.0 < radii[1]
