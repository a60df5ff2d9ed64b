"""Direct self-tuning regulator: convergence, model following, recovery, safety, kernels."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal

from webtension._jit import python_function
from webtension.control.base import (
    ENABLED,
    FLAG_UNSTABLE,
    MEASUREMENT,
    N_SIGNALS,
    REFERENCE,
)
from webtension.control.stc import DirectSTR, stc_step
from webtension.errors import ParameterError

TS = 0.01
A = np.array([1.0, -1.6, 0.68])  # process poles 0.8 ± 0.2j
B = np.array([0.1, 0.05])  # zero at −0.5 (stable, cancelled)
AM = np.array([1.0, -1.2, 0.4])  # desired poles 0.6 ± 0.2j


def true_parameters(a: np.ndarray, b: np.ndarray, d: int, p: np.ndarray) -> np.ndarray:
    """θ = [R = R1 B, S] from A R1 + q^-d S = P (R1 monic, deg d-1; S of deg n-1)."""
    n = a.size - 1
    size = d + n  # unknowns r1_1..r1_{d-1}, s_0..s_{n-1} plus the fixed r1_0 = 1
    rows = max(size, p.size)
    target = np.zeros(rows)
    target[:p.size] = p
    target[:a.size] -= a  # r1_0 = 1 contributes A itself
    matrix = np.zeros((rows, d - 1 + n))
    for i in range(1, d):  # r1_i multiplies q^-i A
        matrix[i:i + a.size, i - 1] = a
    for j in range(n):  # s_j multiplies q^-(d+j)
        matrix[d + j, d - 1 + j] = 1.0
    sol, *_ = np.linalg.lstsq(matrix, target, rcond=None)
    np.testing.assert_allclose(matrix @ sol, target, atol=1e-12)
    r1 = np.concatenate([[1.0], sol[:d - 1]])
    return np.concatenate([np.convolve(r1, b), sol[d - 1:]])


def reference_signal(n: int, period: int = 80) -> np.ndarray:
    k = np.arange(n)
    return np.where((k // (period // 2)) % 2 == 0, 1.0, -1.0) + 0.3 * np.sin(0.07 * k)


def run_arx(stc: DirectSTR, uc: np.ndarray, *, d: int, gain_change_at: int | None = None,
            offset: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Closed loop of the ARX process A y = q^-d B u (+ offset) under the STR."""
    n = uc.size
    y = np.zeros(n)
    u = np.zeros(n)
    thetas = np.zeros((n, stc.n_theta))
    for k in range(n):
        gain = 2.0 if gain_change_at is not None and k >= gain_change_at else 1.0
        acc = offset
        for i in range(1, A.size):
            if k - i >= 0:
                acc -= A[i] * y[k - i]
        for j in range(B.size):
            if k - d - j >= 0:
                acc += gain * B[j] * u[k - d - j]
        y[k] = acc
        u[k] = stc.step(measurement=y[k], reference=uc[k])
        thetas[k] = stc.theta
    return y, thetas


@pytest.mark.parametrize("d", [1, 2])
def test_parameters_converge_to_the_diophantine_solution(d: int) -> None:
    stc = DirectSTR(am=AM, bm=[AM.sum()], sample_period=TS, na=2, nb=1, delay=d, b0=0.2,
                    forgetting=1.0)
    uc = reference_signal(1500)
    _, thetas = run_arx(stc, uc, d=d)
    expected = true_parameters(A, B, d, AM)
    np.testing.assert_allclose(thetas[-1], expected, atol=1e-4)
    assert np.abs(thetas[10] - expected).max() > 0.05  # it really started elsewhere


def test_closed_loop_follows_the_reference_model() -> None:
    d = 1
    stc = DirectSTR(am=AM, bm=[AM.sum()], sample_period=TS, na=2, nb=1, delay=d, b0=0.2)
    uc = reference_signal(1500)
    y, _ = run_arx(stc, uc, d=d)
    num = np.concatenate([np.zeros(d), [AM.sum()]])
    ym = signal.lfilter(num, AM, uc)
    late = slice(1000, None)
    assert np.abs(y[late] - ym[late]).max() < 1e-4
    assert np.abs(y[:50] - ym[:50]).max() > 0.05  # before tuning it did not follow


def test_recovers_after_the_process_gain_doubles() -> None:
    d = 1
    stc = DirectSTR(am=AM, bm=[AM.sum()], sample_period=TS, na=2, nb=1, delay=d, b0=0.2,
                    forgetting=0.98)
    uc = reference_signal(3000)
    y, thetas = run_arx(stc, uc, d=d, gain_change_at=1500)
    ym = signal.lfilter([0.0, AM.sum()], AM, uc)
    err = np.abs(y - ym)
    assert err[1000:1500].max() < 1e-4  # tuned on the first material
    assert err[1500:1600].max() > 1e-3  # the new material upsets it
    assert err[2500:].max() < 1e-4  # retuned
    expected = true_parameters(A, 2 * B, d, AM)
    np.testing.assert_allclose(thetas[-1], expected, atol=1e-4)


def test_offset_estimate_removes_operating_point_bias() -> None:
    stc = DirectSTR(am=AM, bm=[AM.sum()], sample_period=TS, na=2, nb=1, delay=1, b0=0.2,
                    estimate_offset=True)
    uc = 5.0 + reference_signal(2000)
    y, _ = run_arx(stc, uc, d=1, offset=0.7)
    ym = signal.lfilter([0.0, AM.sum()], AM, uc)
    assert np.abs(y[1500:] - ym[1500:]).max() < 1e-3


def test_safe_start_limits_action_during_warmup() -> None:
    stc = DirectSTR(am=AM, bm=[AM.sum()], sample_period=TS, na=2, nb=1, delay=1, b0=0.01,
                    warmup=50, startup_limit=0.5)
    commands = [stc.step(0.0, 1.0) for _ in range(60)]
    assert max(abs(c) for c in commands[:50]) <= 0.5
    assert abs(commands[55]) > 0.5  # full action afterwards (b0 guess is tiny: big u)


def test_compiled_and_python_kernels_agree() -> None:
    stc = DirectSTR(am=AM, bm=[AM.sum()], sample_period=TS, na=2, nb=1, delay=2, b0=0.3,
                    estimate_offset=True)
    k = stc.kernel()
    outputs = []
    for step in (stc_step, python_function(stc_step)):
        state = k.initial_state.copy()
        sig = np.zeros(N_SIGNALS)
        sig[ENABLED] = 1.0
        rng = np.random.default_rng(3)
        out = []
        y_prev = 0.0
        for i in range(400):
            sig[MEASUREMENT] = y_prev
            sig[REFERENCE] = math.sin(0.1 * i)
            u = step(state, k.params, sig)
            y_prev = 0.8 * y_prev + 0.1 * u + 0.01 * rng.normal()
            out.append(u)
        outputs.append(np.array(out))
    np.testing.assert_allclose(outputs[0], outputs[1], rtol=1e-12, atol=1e-12)


def test_estimator_blow_up_resets_and_flags() -> None:
    stc = DirectSTR(am=AM, bm=[AM.sum()], sample_period=TS, na=2, nb=1, delay=1, b0=0.2)
    for _ in range(20):
        stc.step(0.0, 1.0)
    stc.step(1e300, 1.0)  # overflows φᵀPφ
    stc.step(1e300, 1.0)
    assert stc.flags & FLAG_UNSTABLE
    assert np.all(np.isfinite(stc.theta))
    assert np.all(np.isfinite(stc.covariance))


def test_covariance_trace_is_bounded_without_excitation() -> None:
    stc = DirectSTR(am=AM, bm=[AM.sum()], sample_period=TS, na=2, nb=1, delay=1, b0=0.2,
                    forgetting=0.9, covariance_limit=500.0)
    for _ in range(2000):
        stc.step(0.0, 0.0)  # no excitation: P would grow as λ^-k
    assert np.trace(stc.covariance) <= 500.0 * (1 + 1e-12)


@pytest.mark.parametrize("bad", [{"am": [0.5, 0.1]}, {"am": [1.0, -2.5, 1.5]},
                                 {"forgetting": 1.5}, {"b0": 0.0}, {"delay": 0},
                                 {"am": [1.0, -1.2, 0.4, 0.0, 0.0]}, {"theta0": [1.0]}])
def test_bad_parameters_raise(bad: dict[str, object]) -> None:
    options: dict[str, object] = {"am": AM, "bm": [AM.sum()], "sample_period": TS, "na": 2,
                                  "nb": 1} | bad
    with pytest.raises(ParameterError):
        DirectSTR(**options)  # type: ignore[arg-type]


def test_converged_feedback_places_the_closed_loop_poles_of_am() -> None:
    """With θ converged, P = q^-d B/A under −S/R has the poles of A_m (and B's cancelled zero)."""
    import control

    stc = DirectSTR(am=AM, bm=[AM.sum()], sample_period=TS, na=2, nb=1, delay=1, b0=0.2,
                    forgetting=1.0)
    run_arx(stc, reference_signal(1500), d=1)
    plant = control.tf(np.concatenate([B, [0.0]]), np.concatenate([A, [0.0]]), TS)  # z^-1 B/A
    loop = control.feedback(plant, stc.transfer_function())
    poles = np.sort_complex(control.poles(loop))
    expected = np.sort_complex(np.concatenate([np.roots(AM), np.roots(B), [0.0]]))
    np.testing.assert_allclose(poles, expected, atol=2e-3)


def run_arx_disturbed(stc: DirectSTR, uc: np.ndarray, disturbance: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray]:
    """ARX process with an output disturbance: y = q^-1 B/A u + d."""
    n = uc.size
    x = np.zeros(n)  # undisturbed process output
    y = np.zeros(n)
    u = np.zeros(n)
    for k in range(n):
        acc = 0.0
        for i in range(1, A.size):
            if k - i >= 0:
                acc -= A[i] * x[k - i]
        for j in range(B.size):
            if k - 1 - j >= 0:
                acc += B[j] * u[k - 1 - j]
        x[k] = acc
        y[k] = x[k] + disturbance[k]
        u[k] = stc.step(measurement=y[k], reference=uc[k])
    return y, u


def test_fixed_factor_rejects_a_sinusoid_and_an_offset_while_self_tuning() -> None:
    from webtension.control.stc import disturbance_factor

    freq = 5.0
    x = disturbance_factor(frequencies_hz=[freq], sample_period=TS, integral=True)
    np.testing.assert_allclose(np.abs(np.roots(x)), 1.0)
    k = np.arange(3000)
    disturbance = 0.3 + 0.5 * np.sin(2 * np.pi * freq * k * TS + 0.2)
    uc = reference_signal(k.size)
    ym = signal.lfilter([0.0, AM.sum()], AM, uc)
    with_model = DirectSTR(am=AM, bm=[AM.sum()], sample_period=TS, na=2, nb=1, b0=0.2,
                           forgetting=1.0, fixed_factor=x)
    assert with_model.n_s == 2 + 3
    y, _ = run_arx_disturbed(with_model, uc, disturbance)
    late = slice(2500, None)
    assert np.abs(y[late] - ym[late]).max() < 1e-3  # model following, disturbance gone
    expected = true_parameters(np.convolve(A, x), B, 1, AM)  # A X R1 + q^-1 S = A_m
    np.testing.assert_allclose(with_model.theta, expected, atol=1e-3)
    r_poly = with_model.controller_polynomials()[0]
    np.testing.assert_allclose(r_poly, np.convolve(expected[:2], x), atol=1e-3)
    without = DirectSTR(am=AM, bm=[AM.sum()], sample_period=TS, na=2, nb=1, b0=0.2,
                        forgetting=1.0)
    y_plain, _ = run_arx_disturbed(without, uc, disturbance)
    assert np.abs(y_plain[late] - ym[late]).max() > 0.05  # no internal model: it stays
