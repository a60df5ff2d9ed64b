"""The Fig. 6 cascade: kernel-level and object-level composition against manual composition."""

from __future__ import annotations

import numpy as np
import pytest

from webtension._jit import python_function
from webtension.control.base import (
    DANCER_POSITION,
    ENABLED,
    FEEDFORWARD,
    FLAG_DROPOUT,
    FLAG_SATURATED,
    MEASUREMENT,
    N_SIGNALS,
    REFERENCE,
)
from webtension.control.cascade import Cascade, compose_cascade
from webtension.control.imc import PaperIMC
from webtension.control.industrial_pi import IndustrialPI
from webtension.control.pi import PaperPI
from webtension.control.robust import Safeguards
from webtension.errors import ParameterError

TS = 0.001


def inputs(n: int, seed: int = 0) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    k = np.arange(n)
    return {"tension": 36.5 + np.sin(2 * np.pi * 2.7 * k * TS) + 0.1 * rng.normal(size=n),
            "position": 0.001 * np.sin(2 * np.pi * 0.5 * k * TS),
            "feedforward": 0.01 * np.cos(2 * np.pi * 0.3 * k * TS),
            "enabled": (k >= n // 4).astype(float)}


def make_pair() -> tuple[PaperIMC, IndustrialPI]:
    outer = PaperIMC(kp=0.02, kimc=-0.001, frequency=2.7, sample_period=TS)
    inner = IndustrialPI(kp=40.0, ki=200.0, sample_period=TS,
                         safeguards=Safeguards(output_limits=(-0.2, 0.2)))
    return outer, inner


@pytest.mark.parametrize("integrate", [True, False])
def test_object_cascade_equals_manual_composition(integrate: bool) -> None:
    outer, inner = make_pair()
    loop = Cascade(*make_pair(), integrate=integrate, velocity_feedforward=0.8)
    data = inputs(3000)
    x_ref = 0.0
    for i in range(3000):
        enabled = data["enabled"][i]
        u = outer.step(data["tension"][i], 36.5, data["feedforward"][i], enabled=enabled)
        if enabled < 0.5:
            x_ref = data["position"][i]
        elif integrate:
            x_ref += TS * u
        else:
            x_ref = u
        expected = inner.step(data["position"][i], x_ref, 0.8 * u, enabled=enabled)
        got = loop.step(data["tension"][i], 36.5, data["feedforward"][i],
                        dancer_position=data["position"][i], enabled=enabled)
        assert got == pytest.approx(expected, rel=1e-12, abs=1e-15)
        assert loop.flags == outer.flags | inner.flags
        assert loop.position_reference == pytest.approx(x_ref, rel=1e-12, abs=1e-15)


def test_compiled_and_python_cascade_kernels_agree() -> None:
    kernel = compose_cascade(PaperPI(kp=0.02, ki=0.5, sample_period=TS).kernel(),
                             make_pair()[1].kernel())
    data = inputs(2000, seed=4)
    outs = []
    for step in (kernel.step, python_function(kernel.step)):
        state = kernel.initial_state.copy()
        sig = np.zeros(N_SIGNALS)
        out = []
        for i in range(2000):
            sig[MEASUREMENT] = data["tension"][i]
            sig[REFERENCE] = 36.5
            sig[FEEDFORWARD] = data["feedforward"][i]
            sig[DANCER_POSITION] = data["position"][i]
            sig[ENABLED] = data["enabled"][i]
            out.append(step(state, kernel.params, sig))
        outs.append(out)
    np.testing.assert_allclose(outs[0], outs[1], rtol=1e-13, atol=1e-15)


def test_flags_of_both_loops_reach_the_status_word() -> None:
    loop = Cascade(*make_pair())
    loop.step(36.0, 36.5, dancer_position=0.0)
    loop.step(float("nan"), 36.5, dancer_position=-1.0)  # dropout outer, inner clips at 0.2
    assert loop.flags & FLAG_DROPOUT
    assert loop.flags & FLAG_SATURATED


def test_switch_on_does_not_step_the_position_reference() -> None:
    loop = Cascade(*make_pair())
    for _ in range(10):
        loop.step(36.0, 36.5, dancer_position=0.003, enabled=0.0)
    assert loop.position_reference == 0.003
    before = loop.step(36.0, 36.5, dancer_position=0.003, enabled=0.0)
    after = loop.step(36.0, 36.5, dancer_position=0.003, enabled=1.0)
    assert abs(after - before) < 0.01  # tension PI output is tiny, inner error ~ T_s U


def test_mismatched_sample_periods_rejected() -> None:
    with pytest.raises(ParameterError):
        Cascade(PaperPI(kp=1.0, ki=1.0, sample_period=0.001),
                PaperPI(kp=1.0, ki=1.0, sample_period=0.002))


def test_composite_step_is_built_once_per_kernel_pair() -> None:
    """The simulator compiles its loop per step function: rebuilding must not make a new one."""
    loop = Cascade(*make_pair())
    assert loop.kernel().step is loop.kernel().step
    other = Cascade(*make_pair(), integrate=False, velocity_feedforward=0.5)
    assert other.kernel().step is loop.kernel().step  # the options live in params
