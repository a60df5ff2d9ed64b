"""Industrial PI: unclipped it is eq. (24); clipped it never winds up; kernels agree."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from scipy import signal

from webtension._jit import python_function
from webtension.control.base import ENABLED, FEEDFORWARD, MEASUREMENT, N_SIGNALS, REFERENCE
from webtension.control.industrial_pi import IndustrialPI, industrial_pi_step
from webtension.control.pi import PaperPI
from webtension.control.robust import Safeguards


@given(kp=st.floats(-10, 10), ki=st.floats(-100, 100), seed=st.integers(0, 2**31))
def test_unclipped_equals_eq_24_and_the_paper_pi(kp: float, ki: float, seed: int) -> None:
    ts = 0.002
    errors = np.random.default_rng(seed).normal(size=300)
    ind = IndustrialPI(kp=kp, ki=ki, sample_period=ts)
    paper = PaperPI(kp=kp, ki=ki, sample_period=ts)
    got = np.array([ind.step(0.0, e) for e in errors])
    eq24 = kp * errors + ki * ts * np.cumsum(errors)
    scale = 1.0 + np.abs(eq24).max()
    np.testing.assert_allclose(got, eq24, atol=1e-10 * scale)
    np.testing.assert_allclose(got, [paper.step(0.0, e) for e in errors], atol=1e-10 * scale)
    num, den = ind.transfer_coefficients()
    np.testing.assert_allclose(got, signal.lfilter(num, den, errors), atol=1e-10 * scale)


@given(low=st.floats(-2, -0.01), high=st.floats(0.01, 2), seed=st.integers(0, 2**31))
def test_output_always_within_limits_and_rate(low: float, high: float, seed: int) -> None:
    ts = 0.01
    ctrl = IndustrialPI(kp=3.0, ki=30.0, sample_period=ts,
                        safeguards=Safeguards(output_limits=(low, high), rate_limit=20.0))
    rng = np.random.default_rng(seed)
    previous = 0.0
    for e in 3.0 * rng.normal(size=200):
        u = ctrl.step(0.0, e, feedforward=0.1 * rng.normal())
        assert low <= u <= high
        assert abs(u - previous) <= 20.0 * ts + 1e-12
        previous = u


def test_compiled_and_python_kernels_agree() -> None:
    ctrl = IndustrialPI(kp=1.5, ki=8.0, sample_period=0.001,
                        safeguards=Safeguards(output_limits=(-0.3, 0.3), rate_limit=50.0))
    k = ctrl.kernel()
    rng = np.random.default_rng(9)
    data = rng.normal(size=(1000, 2))
    outs = []
    for step in (industrial_pi_step, python_function(industrial_pi_step)):
        state = k.initial_state.copy()
        sig = np.zeros(N_SIGNALS)
        out = []
        for i, (m, ff) in enumerate(data):
            sig[MEASUREMENT] = m
            sig[REFERENCE] = 0.2
            sig[FEEDFORWARD] = 0.05 * ff
            sig[ENABLED] = 1.0 if i > 100 else 0.0
            out.append(step(state, k.params, sig))
        outs.append(out)
    np.testing.assert_array_equal(outs[0], outs[1])
