"""The sampled-data LTI engine (webtension.sim.lti) against scipy and closed forms."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
import scipy.integrate
import scipy.signal
from hypothesis import given
from hypothesis import strategies as st

from webtension._jit import HAVE_NUMBA, njit
from webtension.control.base import FLAG_SATURATED, MEASUREMENT, ControllerKernel
from webtension.control.pi import PaperPI
from webtension.errors import ParameterError, SimulationDivergedError
from webtension.sim.lti import LoopOptions, as_linear_plant, simulate_loop, zoh_discretize

# A two-span-like plant: states (T1, T2), inputs (T0, U), outputs (T1, T2).
A2 = np.array([[-1.5, 0.2], [1.0, -2.5]])
B2 = np.array([[1.5, 300.0], [0.0, 120.0]])
C2 = np.eye(2)
D2 = np.zeros((2, 2))
PLANT2 = (A2, B2, C2, D2)


def _sine(amplitude: float, freq: float, column: int, n_inputs: int):
    def disturbance(t: np.ndarray) -> np.ndarray:
        out = np.zeros((t.size, n_inputs))
        out[:, column] = amplitude * np.sin(2 * np.pi * freq * t)
        return out
    return disturbance


def test_zoh_discretize_matches_cont2discrete() -> None:
    ad, bd = zoh_discretize(A2, B2, 0.013)
    ref = scipy.signal.cont2discrete((A2, B2, C2, D2), 0.013, method="zoh")
    np.testing.assert_allclose(ad, ref[0], rtol=0, atol=1e-13)
    np.testing.assert_allclose(bd, ref[1], rtol=0, atol=1e-11)


@pytest.mark.parametrize("substeps", [1, 4])
def test_exact_zoh_open_loop_matches_dlsim(substeps: int) -> None:
    ts = 0.01
    h = ts / substeps
    d = np.array([[0.0, 0.0], [0.3, 0.0]])  # feedthrough from T0 to T2
    plant = (A2, B2, C2, d)
    idle = PaperPI(kp=0.0, ki=0.0, sample_period=ts)
    dist = _sine(5.0, 0.74, 0, 2)
    opts = LoopOptions(control_input=1, measurement_output=1, substeps=substeps, disturbance=dist)
    result = simulate_loop(plant, idle, duration=3.0, options=opts)
    n_steps = result.time.size * substeps
    u = dist(np.arange(n_steps) * h)
    sysd = scipy.signal.cont2discrete((A2, B2, C2, d), h, method="zoh")
    _, y, _ = scipy.signal.dlsim(sysd, u)
    np.testing.assert_allclose(result.outputs, y[::substeps], rtol=0, atol=1e-9)
    assert np.max(np.abs(result.outputs)) > 1.0  # the comparison is not trivially zero


def _closed_loop_dlsim(kp: float, ki: float, ts: float, reference: np.ndarray,
                       dist: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """PI (eq. 24) around the ZOH plant, closed analytically and simulated by dlsim."""
    ad, bd = zoh_discretize(A2, B2, ts)
    bc = bd[:, 1:2]       # control input U
    bdist = bd[:, 0:1]    # disturbance T0
    cm = C2[1:2, :]       # measure T2
    g = kp + ki * ts
    n = 2
    acl = np.zeros((n + 1, n + 1))
    acl[:n, :n] = ad - g * bc @ cm
    acl[:n, n:] = bc
    acl[n:, :n] = -ki * ts * cm
    acl[n, n] = 1.0
    bcl = np.zeros((n + 1, 2))  # inputs (r, d)
    bcl[:n, 0:1] = g * bc
    bcl[:n, 1:2] = bdist
    bcl[n, 0] = ki * ts
    ccl = np.zeros((2, n + 1))  # outputs (T2, U)
    ccl[0, :n] = cm
    ccl[1, :n] = -g * cm
    ccl[1, n] = 1.0
    dcl = np.array([[0.0, 0.0], [g, 0.0]])
    _, y, _ = scipy.signal.dlsim((acl, bcl, ccl, dcl, ts), np.column_stack([reference, dist]))
    return y[:, 0], y[:, 1]


def test_closed_loop_pi_matches_dlsim_of_closed_linear_loop() -> None:
    ts = 0.001
    kp, ki = 0.01, 0.05
    n = 8000
    t = np.arange(n) * ts
    reference = 2.0 * (t >= 0.5)
    dist = 5.0 * np.sin(2 * np.pi * 3.0 * t)
    opts = LoopOptions(control_input="U", measurement_output="T2", reference=reference,
                       disturbance=np.column_stack([dist, np.zeros(n)]))
    plant = control.ss(A2, B2, C2, D2, inputs=["T0", "U"], outputs=["T1", "T2"],
                       states=["T1", "T2"])
    result = simulate_loop(plant, PaperPI(kp=kp, ki=ki, sample_period=ts), duration=n * ts,
                           options=opts)
    y_ref, u_ref = _closed_loop_dlsim(kp, ki, ts, reference, dist)
    np.testing.assert_allclose(result.measurement, y_ref, rtol=0, atol=1e-9)
    np.testing.assert_allclose(result.command, u_ref, rtol=0, atol=1e-9)
    # the loop tracks: the mean error over the last second is small
    assert abs(np.mean(result.measurement[-1000:]) - 2.0) < 0.1


def _piecewise_solve_ivp(kp: float, ki: float, ts: float, n: int, x0: np.ndarray) -> np.ndarray:
    """The same loop with the plant integrated by solve_ivp between samples."""
    pi = PaperPI(kp=kp, ki=ki, sample_period=ts)
    x = x0.copy()
    ys = np.zeros(n)
    for k in range(n):
        ys[k] = C2[1] @ x
        u_cmd = pi.step(ys[k], 1.0)
        t0 = k * ts
        d0 = 5.0 * math.sin(2 * math.pi * 2.0 * t0)
        u = np.array([d0, u_cmd])
        sol = scipy.integrate.solve_ivp(lambda _t, z, u=u: A2 @ z + B2 @ u, (t0, t0 + ts), x,
                                        method="DOP853", rtol=1e-12, atol=1e-12)
        x = sol.y[:, -1]
    return ys


def test_rk4_matches_solve_ivp() -> None:
    ts, n = 0.01, 300
    kp, ki = 0.01, 0.05
    x0 = np.array([0.5, -0.2])
    opts = LoopOptions(control_input=1, measurement_output=1, method="rk4", substeps=5,
                       reference=1.0, x0=x0, disturbance=lambda t: np.column_stack(
                           [5.0 * np.sin(2 * np.pi * 2.0 * np.floor(t / ts + 1e-9) * ts),
                            np.zeros(t.size)]))
    result = simulate_loop(PLANT2, PaperPI(kp=kp, ki=ki, sample_period=ts), duration=n * ts,
                           options=opts)
    expected = _piecewise_solve_ivp(kp, ki, ts, n, x0)
    np.testing.assert_allclose(result.measurement, expected, rtol=0, atol=1e-9)
    assert np.ptp(expected) > 0.5


@given(tau=st.floats(0.05, 20.0), ea=st.floats(1e3, 1e6), speed=st.floats(0.1, 10.0),
       dv=st.floats(-0.01, 0.01))
def test_first_order_span_step_closed_form(tau: float, ea: float, speed: float,
                                           dv: float) -> None:
    """Span after a speed step: T(t) = EA Δv / v (1 - exp(-t/τ)) (validation ladder, rung 1)."""
    a = ea / speed
    plant = ([[-1.0 / tau]], [[a / tau]], [[1.0]], [[0.0]])
    ts = tau / 50.0
    hold = PaperPI(kp=0.0, ki=0.0, sample_period=ts)  # outputs its feedforward: the step dv
    t_end = 5 * tau
    final = ea * dv / speed
    for method, tol in (("zoh", 1e-11), ("rk4", 1e-8)):
        result = simulate_loop(plant, hold, duration=t_end,
                               options=LoopOptions(feedforward=dv, method=method))
        expected = final * (1 - np.exp(-result.time / tau))
        np.testing.assert_allclose(result.measurement, expected, rtol=0,
                                   atol=tol * max(abs(final), 1e-12))


def test_deterministic_for_a_seed() -> None:
    opts = LoopOptions(control_input=1, measurement_output=1, reference=1.0,
                       measurement_noise=0.1, seed=7)
    pi = PaperPI(kp=0.01, ki=0.05, sample_period=0.01)
    first = simulate_loop(PLANT2, pi, duration=2.0, options=opts)
    second = simulate_loop(PLANT2, pi, duration=2.0, options=opts)
    np.testing.assert_array_equal(first.measurement, second.measurement)
    np.testing.assert_array_equal(first.command, second.command)
    other = simulate_loop(PLANT2, pi, duration=2.0,
                          options=LoopOptions(control_input=1, measurement_output=1,
                                              reference=1.0, measurement_noise=0.1, seed=8))
    assert not np.array_equal(first.measurement, other.measurement)


@pytest.mark.skipif(not HAVE_NUMBA, reason="numba not installed")
@pytest.mark.parametrize("method", ["zoh", "rk4"])
def test_compiled_and_python_paths_agree(method: str) -> None:
    opts = dict(control_input=1, measurement_output=1, reference=1.0, method=method, substeps=3,
                disturbance=_sine(5.0, 1.3, 0, 2), actuator_limits=(-0.004, 0.004),
                measurement_noise=0.05, record_states=True)
    pi = PaperPI(kp=0.01, ki=0.05, sample_period=0.01, output_limits=(-0.01, 0.01))
    fast = simulate_loop(PLANT2, pi, duration=1.0, options=LoopOptions(**opts))
    slow = simulate_loop(PLANT2, pi, duration=1.0, options=LoopOptions(**opts, compiled=False))
    np.testing.assert_allclose(fast.outputs, slow.outputs, rtol=1e-13, atol=1e-13)
    np.testing.assert_array_equal(fast.flags, slow.flags)
    assert fast.states is not None and slow.states is not None
    np.testing.assert_allclose(fast.states, slow.states, rtol=1e-13, atol=1e-13)


def test_actuator_and_controller_saturation() -> None:
    pi = PaperPI(kp=0.01, ki=0.5, sample_period=0.01, output_limits=(-0.002, 0.002))
    result = simulate_loop(PLANT2, pi, duration=1.0,
                           options=LoopOptions(control_input=1, measurement_output=1,
                                               reference=50.0, actuator_limits=(-0.001, 0.001)))
    assert np.max(np.abs(result.command)) == pytest.approx(0.001)
    assert np.any(result.flags & FLAG_SATURATED)


def test_divergence_is_reported_with_time_and_state() -> None:
    unstable = ([[1.0, 0.0], [0.0, -1.0]], [[0.0], [1.0]], [[0.0, 1.0]], [[0.0]])
    idle = PaperPI(kp=0.0, ki=0.0, sample_period=0.01)
    plant = control.ss(*unstable, states=["T_runaway", "T_ok"])
    opts = LoopOptions(x0=[1.0, 0.0], divergence_limit=1e3)
    with pytest.raises(SimulationDivergedError) as info:
        simulate_loop(plant, idle, duration=20.0, options=opts)
    assert info.value.time == pytest.approx(math.log(1e3), abs=0.011)
    assert "T_runaway" in info.value.element
    flagged = simulate_loop(plant, idle, duration=20.0,
                            options=LoopOptions(x0=[1.0, 0.0], divergence_limit=1e3,
                                                on_divergence="flag", record_states=True))
    assert flagged.diverged_time == pytest.approx(info.value.time)
    assert flagged.states is not None and np.all(np.isfinite(flagged.states))
    assert flagged.time[-1] < flagged.diverged_time <= flagged.time[-1] + 0.01 + 1e-12


@njit
def _nan_after_half_second_step(state: np.ndarray, params: np.ndarray,
                                signals: np.ndarray) -> float:
    if signals[4] >= 0.5:
        return math.nan
    return 0.1 + 0.0 * signals[MEASUREMENT]


@pytest.mark.parametrize("compiled", [True, False])
def test_nan_command_is_caught(compiled: bool) -> None:
    kernel = ControllerKernel(step=_nan_after_half_second_step, params=np.zeros(1),
                              initial_state=np.zeros(1), sample_period=0.01)
    with pytest.raises(SimulationDivergedError) as info:
        simulate_loop(PLANT2, kernel, duration=2.0,
                      options=LoopOptions(control_input=1, compiled=compiled))
    assert info.value.time == pytest.approx(0.5 + 0.01)


def test_bad_input_is_a_parameter_error() -> None:
    pi = PaperPI(kp=1.0, ki=1.0, sample_period=0.01)
    with pytest.raises(ParameterError, match="control_input"):
        simulate_loop(PLANT2, pi, duration=1.0, options=LoopOptions(control_input="V9"))
    with pytest.raises(ParameterError, match="disturbance"):
        simulate_loop(PLANT2, pi, duration=1.0, options=LoopOptions(disturbance=np.zeros(3)))
    with pytest.raises(ParameterError, match="plant"):
        simulate_loop(control.ss(*PLANT2, dt=0.01), pi, duration=1.0)
    with pytest.raises(ParameterError, match="duration"):
        simulate_loop(PLANT2, pi, duration=-1.0)
    with pytest.raises(ParameterError, match="method"):
        LoopOptions(method="euler")  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="plant"):
        as_linear_plant(([[1.0, 0.0]], [[1.0]], [[1.0]], [[0.0]]))


def test_to_pandas_has_named_columns() -> None:
    plant = control.ss(*PLANT2, inputs=["T0", "U"], outputs=["T1", "T2"])
    result = simulate_loop(plant, PaperPI(kp=-0.001, ki=0.0, sample_period=0.01), duration=0.1,
                           options=LoopOptions(control_input="U", measurement_output="T2"))
    frame = result.to_pandas()
    assert list(frame.columns[:2]) == ["T1", "T2"]
    assert frame.index.name == "time_s" and len(frame) == 10


# --- batch of parameter sets (webtension.sim.batch) ---------------------------------------

def _batch_case(n_sets: int) -> tuple[list, list]:
    rng = np.random.default_rng(3)
    plants, pis = [], []
    for _ in range(n_sets):
        g = rng.uniform(0.5, 2.0)
        plants.append((A2 * rng.uniform(0.8, 1.2), B2 * np.array([[1.0, g], [1.0, g]]), C2, D2))
        pis.append(PaperPI(kp=0.01, ki=0.05 * rng.uniform(0.5, 2.0), sample_period=0.01,
                           output_limits=(-0.01, 0.01)))
    return plants, pis


@pytest.mark.parametrize("compiled", [True, False])
def test_batch_equals_one_loop_per_set(compiled: bool) -> None:
    from webtension.sim.batch import BatchOptions, simulate_batch

    plants, pis = _batch_case(6)
    dist = _sine(5.0, 0.74, 0, 2)
    batch = simulate_batch(plants, pis, duration=6.0, options=BatchOptions(
        control_input=1, measurement_output=1, reference=1.0, disturbance=dist, substeps=2,
        settle_time=2.0, record_every=10, actuator_limits=(-0.008, 0.008), compiled=compiled))
    assert batch.n_sets == 6 and batch.n_steps == 1200
    for p in range(6):
        one = simulate_loop(plants[p], pis[p], duration=6.0, options=LoopOptions(
            control_input=1, measurement_output=1, reference=1.0, disturbance=dist, substeps=2,
            actuator_limits=(-0.008, 0.008), record_states=True))
        error = 1.0 - one.measurement[200:]
        assert batch.rms_error[p] == pytest.approx(np.sqrt(np.mean(error**2)), rel=1e-12)
        assert batch.peak_error[p] == pytest.approx(np.max(np.abs(error)), rel=1e-12)
        np.testing.assert_allclose(batch.measurement[p], one.measurement[::10], rtol=0,
                                   atol=1e-12)
    assert np.all(np.isnan(batch.diverged_time))
    np.testing.assert_allclose(batch.time, np.arange(60) * 0.1)


def test_batch_reports_divergence_per_set() -> None:
    from webtension.sim.batch import BatchOptions, simulate_batch

    stable = ([[-1.0]], [[1.0]], [[1.0]], [[0.0]])
    unstable = ([[2.0]], [[1.0]], [[1.0]], [[0.0]])
    pi = PaperPI(kp=0.0, ki=0.0, sample_period=0.01)
    out = simulate_batch([stable, unstable, stable], pi, duration=30.0,
                         options=BatchOptions(feedforward=1.0, divergence_limit=1e4))
    assert np.isnan(out.diverged_time[0]) and np.isnan(out.diverged_time[2])
    # x(t) = (e^{2t} - 1)/2 crosses 1e4 at t = ln(2e4 + 1)/2
    assert out.diverged_time[1] == pytest.approx(math.log(2e4 + 1) / 2, abs=0.011)
    assert out.final_state[0, 0] == pytest.approx(1.0, abs=1e-9)


def test_batch_rejects_mixed_laws_and_shapes() -> None:
    from webtension.sim.batch import BatchOptions, simulate_batch

    kernel = ControllerKernel(step=_nan_after_half_second_step, params=np.zeros(5),
                              initial_state=np.zeros(3), sample_period=0.01)
    pi = PaperPI(kp=0.0, ki=0.0, sample_period=0.01)
    plant = ([[-1.0]], [[1.0]], [[1.0]], [[0.0]])
    with pytest.raises(ParameterError, match="controllers"):
        simulate_batch([plant, plant], [pi, kernel], duration=1.0)
    with pytest.raises(ParameterError, match="plants"):
        simulate_batch([plant, PLANT2], pi, duration=1.0)
    with pytest.raises(ParameterError, match="record_every"):
        BatchOptions(record_every=-1)


@given(seed=st.integers(0, 2**31 - 1), n=st.integers(1, 5), substeps=st.integers(1, 3))
def test_exact_zoh_random_stable_plants_match_dlsim(seed: int, n: int, substeps: int) -> None:
    rng = np.random.default_rng(seed)
    q, _ = np.linalg.qr(rng.normal(size=(n, n)))
    a = q @ np.diag(-rng.uniform(0.1, 50.0, n)) @ q.T + 0.3 * rng.normal(size=(n, n))
    a -= max(0.0, float(np.max(np.linalg.eigvals(a).real)) + 0.1) * np.eye(n)
    b = rng.normal(size=(n, 2))
    c = rng.normal(size=(1, n))
    d = np.array([[rng.normal(), 0.0]])
    ts = 0.02
    h = ts / substeps
    idle = PaperPI(kp=0.0, ki=0.0, sample_period=ts)
    dist = _sine(1.0, 0.9, 0, 2)
    result = simulate_loop((a, b, c, d), idle, duration=2.0, options=LoopOptions(
        control_input=1, substeps=substeps, disturbance=dist))
    u = dist(np.arange(result.time.size * substeps) * h)
    _, y, _ = scipy.signal.dlsim(scipy.signal.cont2discrete((a, b, c, d), h, method="zoh"), u)
    scale = max(1.0, float(np.max(np.abs(y))))
    np.testing.assert_allclose(result.outputs[:, 0], y[::substeps, 0], rtol=0, atol=1e-9 * scale)


@pytest.mark.parametrize("compiled", [True, False])
def test_actuator_rate_limit(compiled: bool) -> None:
    ts, rate = 0.01, 0.05  # command unit per second
    pi = PaperPI(kp=0.01, ki=0.5, sample_period=ts)
    opts = LoopOptions(control_input=1, measurement_output=1, reference=50.0,
                       actuator_rate_limit=rate, compiled=compiled)
    limited = simulate_loop(PLANT2, pi, duration=1.0, options=opts)
    steps = np.diff(np.concatenate([[0.0], limited.command]))
    assert np.max(np.abs(steps)) <= rate * ts * (1 + 1e-12)
    assert np.max(np.abs(steps)) == pytest.approx(rate * ts)  # the limit is active
    free = simulate_loop(PLANT2, pi, duration=1.0, options=LoopOptions(
        control_input=1, measurement_output=1, reference=50.0, compiled=compiled))
    assert np.max(np.abs(np.diff(free.command))) > 10 * rate * ts or free.command[0] > rate * ts
    with pytest.raises(ParameterError, match="actuator_rate_limit"):
        LoopOptions(actuator_rate_limit=0.0)
