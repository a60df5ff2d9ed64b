"""Dancer-position PID trim and load-cell PI: closed forms on a small storage model."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from webtension._jit import python_function
from webtension.control.base import (
    DANCER_POSITION,
    ENABLED,
    FEEDFORWARD,
    FLAG_DROPOUT,
    FLAG_SATURATED,
    LINE_SPEED,
    MEASUREMENT,
    N_SIGNALS,
    REFERENCE,
)
from webtension.control.dancer_control import DancerPositionTrim, LoadCellTensionPI, trim_step
from webtension.errors import ParameterError


def storage_loop(ctrl: DancerPositionTrim, *, v_line: float, dv: float, n: int,
                 lag: float = 0.0, step=None) -> np.ndarray:  # type: ignore[no-untyped-def]
    """Two-strand dancer between a line-speed roller (upstream, v_line + dv) and the driven
    roller downstream (commanded by ``ctrl``): dx/dt = (v_in - v_out) / 2, exact per sample."""
    ts = ctrl.sample_period
    kern = ctrl.kernel()
    fn = step if step is not None else python_function(kern.step)
    state = kern.initial_state.copy()
    sig = np.zeros(N_SIGNALS)
    x, v_out = 0.0, v_line
    xs = np.empty(n)
    a = math.exp(-ts / lag) if lag > 0 else 0.0
    for k in range(n):
        sig[DANCER_POSITION] = x
        sig[FEEDFORWARD] = v_line
        sig[LINE_SPEED] = v_line
        sig[ENABLED] = 1.0
        sig[MEASUREMENT] = math.nan
        cmd = fn(state, kern.params, sig)
        # First-order speed loop (exact ZOH), then integrate the stored web over the sample.
        v_new = a * v_out + (1 - a) * cmd
        v_avg = cmd + (v_out - cmd) * (lag / ts) * (1 - a) if lag > 0 else cmd
        x += ts * ((v_line + dv) - v_avg) / 2
        v_out = v_new
        xs[k] = x
    return xs


@given(kp=st.floats(0.5, 20.0), dv=st.floats(-0.05, 0.05))
def test_p_trim_steady_offset_is_dv_over_kp(kp: float, dv: float) -> None:
    # Downstream roller: faster lowers the dancer, so direction = -1.
    ctrl = DancerPositionTrim(kp=kp, ki=0.0, kd=0.0, sample_period=0.01, direction=-1)
    xs = storage_loop(ctrl, v_line=1.0, dv=dv, n=int(20 / (kp * 0.01)) + 200)
    assert xs[-1] == pytest.approx(dv / kp, rel=1e-3, abs=1e-9)


def test_pid_trim_keeps_dancer_centred_after_speed_step() -> None:
    ctrl = DancerPositionTrim(kp=4.0, ki=4.0, kd=0.2, sample_period=0.005, direction=-1,
                              derivative_filter=0.02)
    xs = storage_loop(ctrl, v_line=2.0, dv=0.02, n=4000, lag=0.05)
    assert abs(xs[-1]) < 1e-5  # integral action: back to the centre
    assert np.max(np.abs(xs)) < 0.02 / 4.0  # never farther than the P-only offset
    # The wrong direction runs away (positive feedback): the sign matters.
    wrong = DancerPositionTrim(kp=4.0, ki=4.0, kd=0.0, sample_period=0.005, direction=1)
    assert abs(storage_loop(wrong, v_line=2.0, dv=0.02, n=800)[-1]) > 0.05


def test_numba_and_python_paths_agree() -> None:
    ctrl = DancerPositionTrim(kp=3.0, ki=2.0, kd=0.1, sample_period=0.01, direction=-1,
                              derivative_filter=0.05, trim_limit=0.01)
    a = storage_loop(ctrl, v_line=1.0, dv=0.03, n=500, lag=0.03)
    b = storage_loop(ctrl, v_line=1.0, dv=0.03, n=500, lag=0.03, step=trim_step)
    np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-15)


def test_speed_proportional_trim_and_limit() -> None:
    ctrl = DancerPositionTrim(kp=10.0, ki=0.0, kd=0.0, sample_period=0.01,
                              speed_proportional=True, trim_limit=0.05)
    # 1 cm error -> 10 % trim requested, limited to 5 % of 3 m/s.
    out = ctrl.step(math.nan, 0.0, feedforward=3.0, dancer_position=-0.01, line_speed=3.0)
    assert out == pytest.approx(3.15)
    assert ctrl.flags & FLAG_SATURATED


def test_limits_do_not_wind_up() -> None:
    ctrl = DancerPositionTrim(kp=1.0, ki=50.0, kd=0.0, sample_period=0.01, trim_limit=0.01)
    for _ in range(1000):  # a long error that saturates
        ctrl.step(math.nan, 0.0, feedforward=1.0, dancer_position=-0.05)
    # Error reverses: the trim leaves the limit at once instead of unwinding 10 s of integral.
    out = ctrl.step(math.nan, 0.0, feedforward=1.0, dancer_position=0.05)
    assert out < 1.01


def test_bumpless_switch_on_and_dropout() -> None:
    ctrl = DancerPositionTrim(kp=2.0, ki=1.0, kd=0.5, sample_period=0.01)
    for _ in range(10):
        out = ctrl.step(math.nan, 0.0, feedforward=1.5, dancer_position=0.003, enabled=0.0)
        assert out == 1.5
    first = ctrl.step(math.nan, 0.0, feedforward=1.5, dancer_position=0.003, enabled=1.0)
    assert abs(first - 1.5) <= 1.0 * 0.01 * 0.003 + 1e-12  # only Ki T_s e: no P or D kick
    held = ctrl.step(math.nan, 0.0, feedforward=1.5, dancer_position=math.nan)
    assert held == first and ctrl.flags & FLAG_DROPOUT


def test_load_cell_pi_matches_position_form_and_transfer_function() -> None:
    import control

    pi = LoadCellTensionPI(kp=0.002, ki=0.01, sample_period=0.01)
    errors = np.sin(np.arange(50) * 0.3)
    outs = [pi.step(100.0 - e, 100.0) for e in errors]
    ref = 0.002 * errors + 0.01 * 0.01 * np.cumsum(errors)
    np.testing.assert_allclose(outs, ref, atol=1e-12)
    _, y = control.forced_response(pi.transfer_function(), T=np.arange(50) * 0.01, U=errors)
    np.testing.assert_allclose(np.ravel(y), ref, atol=1e-12)


def test_load_cell_pi_reads_measurement_signal() -> None:
    pi = LoadCellTensionPI(kp=0.0, ki=1.0, sample_period=0.1, direction=-1)
    kern = pi.kernel()
    sig = np.zeros(N_SIGNALS)
    sig[MEASUREMENT], sig[REFERENCE], sig[ENABLED] = 90.0, 100.0, 1.0
    sig[DANCER_POSITION] = 123.0  # ignored
    assert trim_step(kern.initial_state.copy(), kern.params, sig) == pytest.approx(-1.0)


@pytest.mark.parametrize("kwargs", [{"direction": 0}, {"trim_limit": 0.0},
                                    {"derivative_filter": -1.0}, {"kp": math.nan}])
def test_bad_parameters(kwargs: dict[str, float]) -> None:
    base = {"kp": 1.0, "ki": 0.0, "kd": 0.0, "sample_period": 0.01}
    base.update(kwargs)
    with pytest.raises(ParameterError):
        DancerPositionTrim(**base)  # type: ignore[arg-type]
