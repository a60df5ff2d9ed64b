"""Item 7 for every controller: dropout and stale samples, no wind-up, divergence, switch-on."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import control
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from webtension.control.base import (
    FLAG_DROPOUT,
    FLAG_SATURATED,
    FLAG_UNSTABLE,
    KernelController,
)
from webtension.control.cascade import Cascade
from webtension.control.harmonic_imc import HarmonicIMC
from webtension.control.pi import PaperPI
from webtension.control.registry import CONTROLLER_NAMES, controller_class, make_controller
from webtension.control.robust import N_COMMON_STATE, Safeguards
from webtension.errors import ParameterError

TS = 0.005
A_LAG = math.exp(-TS / 0.05)
LAG = control.tf([1 - A_LAG], [1, -A_LAG], TS)
AM = [1.0, -0.8]


def build(name: str, safeguards: Safeguards = Safeguards()) -> KernelController:
    """One configured controller per registry name (stable on the lag plant)."""
    if name == "pi":
        limits = safeguards.output_limits
        return PaperPI(kp=0.5, ki=5.0, sample_period=TS, output_limits=limits)
    options: dict[str, dict[str, Any]] = {
        "pi-industrial": {"kp": 0.5, "ki": 5.0, "sample_period": TS},
        "imc": {"kp": 0.5, "kimc": -0.1, "frequency": 2.7, "sample_period": TS},
        "stc": {"am": AM, "bm": [sum(AM)], "sample_period": TS, "na": 1, "nb": 0, "delay": 1,
                "b0": 0.1},
        "repetitive": {"kp": 0.5, "ki": 2.0, "gain": 0.5, "sample_period": TS,
                       "period_samples": 74, "lead": 1},
    }
    if name == "harmonic-imc":
        return HarmonicIMC.from_plant(LAG, kp=0.5, circumference=0.38, harmonics=(1, 2),
                                      gains=(0.02, 0.02), sample_period=TS,
                                      freq_range=(0.2, 20.0), safeguards=safeguards)
    ctrl: KernelController = make_controller(name, safeguards=safeguards, **options[name])
    return ctrl


def closed_loop(ctrl: KernelController, n: int, *, reference: Callable[[int], float],
                disturbance: Callable[[int], float] = lambda k: 0.0,
                plant_gain: float = 1.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Lag plant y = P u + d; returns (y, u, flags)."""
    x = 0.0
    y, u, flags = np.empty(n), np.empty(n), np.empty(n)
    for k in range(n):
        y[k] = x + disturbance(k)
        u[k] = ctrl.step(measurement=y[k], reference=reference(k), line_speed=1.016)
        flags[k] = ctrl.flags
        x = A_LAG * x + (1 - A_LAG) * plant_gain * u[k]
    return y, u, flags


def test_registry_names_and_classes() -> None:
    assert CONTROLLER_NAMES == ("pi", "pi-industrial", "imc", "stc", "harmonic-imc",
                                "repetitive")
    for name in CONTROLLER_NAMES:
        assert isinstance(build(name), controller_class(name))
    with pytest.raises(ParameterError):
        controller_class("pid")


@pytest.mark.parametrize("name", CONTROLLER_NAMES)
def test_nan_holds_the_last_command_and_flags_dropout(name: str) -> None:
    ctrl = build(name)
    rng = np.random.default_rng(0)
    for _ in range(100):
        last = ctrl.step(measurement=rng.normal(), reference=0.5, line_speed=1.016)
    memory = ctrl.state[1:]
    for _ in range(5):
        assert ctrl.step(measurement=math.nan, reference=0.5, line_speed=1.016) == last
        assert ctrl.flags & FLAG_DROPOUT
    if name != "harmonic-imc":  # its roller angle keeps turning during a dropout
        np.testing.assert_array_equal(ctrl.state[1:], memory)
    ctrl.step(measurement=0.1, reference=0.5, line_speed=1.016)
    assert not ctrl.flags & FLAG_DROPOUT


@pytest.mark.parametrize("name", [n for n in CONTROLLER_NAMES if n not in ("pi", "harmonic-imc")])
def test_a_dropout_is_invisible_after_it_ends(name: str) -> None:
    """Memory untouched: the outputs after a dropout equal a run without the NaN samples."""
    values = np.random.default_rng(1).normal(size=300)
    with_gap = build(name)
    without = build(name)
    out_gap = [with_gap.step(v, 0.5) for v in values[:150]]
    held = [with_gap.step(math.nan, 0.5) for _ in range(7)]
    out_gap += [with_gap.step(v, 0.5) for v in values[150:]]
    out_plain = [without.step(v, 0.5) for v in values]
    assert held == [out_gap[149]] * 7
    np.testing.assert_allclose(out_gap, out_plain, rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("name", [n for n in CONTROLLER_NAMES if n != "pi"])
def test_stale_samples_count_as_dropout(name: str) -> None:
    ctrl = build(name, Safeguards(stale_samples=3))
    sequence = [0.3, 0.2, 0.2, 0.2, 0.2, 0.2, 0.1]
    flags = []
    for value in sequence:
        ctrl.step(measurement=value, reference=0.5, line_speed=1.016)
        flags.append(bool(ctrl.flags & FLAG_DROPOUT))
    # the 3rd repeat of 0.2 (index 4) and later ones are stale; a new value clears it
    assert flags == [False, False, False, False, True, True, False]


@pytest.mark.parametrize("name", ["pi", "pi-industrial", "repetitive"])
def test_long_saturation_then_recovery_without_wind_up(name: str) -> None:
    """Reference unreachable for 20 s (|u| <= 1, plant gain 1), then reachable: the loop
    settles without overshoot, while a naive clipped integrator stays stuck at the limit."""
    n, switch = int(30.0 / TS), int(20.0 / TS)

    def reference(k: int) -> float:
        return 2.0 if k < switch else 0.5

    ctrl = build(name, Safeguards(output_limits=(-1.0, 1.0)))
    y, u, flags = closed_loop(ctrl, n, reference=reference)
    assert flags[switch - 1] == FLAG_SATURATED
    # naive: position-form PI, output clipped, integrator keeps integrating
    x, integral, naive = 0.0, 0.0, np.empty(n)
    for k in range(n):
        naive[k] = x
        e = reference(k) - x
        integral += 5.0 * TS * e
        x = A_LAG * x + (1 - A_LAG) * min(1.0, max(-1.0, 0.5 * e + integral))
    settled = slice(switch + int(1.5 / TS), None)
    assert np.abs(naive[settled] - 0.5).max() > 0.3  # still stuck near the limit's output
    assert np.abs(y[settled] - 0.5).max() < 0.05  # recovered within 1.5 s
    assert y[switch:].min() > 0.5 - 0.05  # and no overshoot past the new reference
    assert abs(y[-1] - 0.5) < 1e-3


@pytest.mark.parametrize("name", CONTROLLER_NAMES)
def test_internal_memory_stays_bounded_under_saturation(name: str) -> None:
    ctrl = build(name, Safeguards(output_limits=(-0.2, 0.2)))
    for k in range(int(60.0 / TS)):  # open loop, a persistent error with a sinusoid on it
        ctrl.step(measurement=-1.0 + 0.5 * math.sin(2 * math.pi * 2.7 * k * TS), reference=0.0,
                  line_speed=1.016)
    assert ctrl.flags & FLAG_SATURATED
    state = ctrl.state
    memory = state[N_COMMON_STATE:] if name != "pi" else state[1:]
    counters = {"stc": [0, 1], "repetitive": [2]}.get(name, [])  # sample counters, not memory
    memory = np.delete(memory, counters)
    assert np.all(np.isfinite(memory))
    assert np.abs(memory).max() < 1e3


@pytest.mark.parametrize("name", ["pi-industrial", "imc", "repetitive"])
def test_unstable_closed_loop_is_detected_and_stable_one_is_not(name: str) -> None:
    def disturbance(k: int) -> float:
        return 0.3 * math.sin(2 * math.pi * 2.7 * k * TS)

    def reference(k: int) -> float:
        return 1.0 if (k * TS) % 4 < 2 else 0.0

    n = int(20.0 / TS)
    stable = build(name)
    _, _, flags = closed_loop(stable, n, reference=reference, disturbance=disturbance)
    assert not np.any(flags.astype(int) & FLAG_UNSTABLE)  # no false alarm
    unstable = build(name)
    _, _, flags = closed_loop(unstable, n, reference=reference, disturbance=disturbance,
                              plant_gain=-1.0)  # wrong-sign process (e.g. mis-wired load cell)
    detected = np.flatnonzero(flags.astype(int) & FLAG_UNSTABLE)
    assert detected.size > 0
    assert unstable.flags & FLAG_UNSTABLE  # latched


def test_error_limit_flags_at_once() -> None:
    ctrl = build("pi-industrial", Safeguards(error_limit=5.0))
    ctrl.step(0.0, 1.0)
    assert not ctrl.flags & FLAG_UNSTABLE
    ctrl.step(-10.0, 1.0)
    assert ctrl.flags & FLAG_UNSTABLE


@pytest.mark.parametrize("name", CONTROLLER_NAMES)
def test_before_switch_on_the_output_is_the_feedforward(name: str) -> None:
    ctrl = build(name)
    for k in range(50):
        ff = 0.3 + 0.01 * k
        assert ctrl.step(0.2, 1.0, ff, enabled=0.0, line_speed=1.016) == ff


@given(error=st.floats(-5, 5), ff=st.floats(-1, 1))
def test_switch_on_continues_from_the_feedforward(error: float, ff: float) -> None:
    """First enabled sample with a constant error E: the jump is the analytic increment."""
    expected_jump = {
        "pi": 0.0,  # eq. (24) with its integral tracked to −Kp E
        "pi-industrial": 5.0 * TS * error,
        "repetitive": 2.0 * TS * error,  # base Ki T_s E, learning memory empty
        "harmonic-imc": 0.0,  # proportional in velocity form, internal models empty
        "imc": error * (0.5 * (2 - 2 * math.cos(2 * math.pi * 2.7 * TS))
                        - 0.1 * math.sin(2 * math.pi * 2.7 * TS)),
    }
    for name, jump in expected_jump.items():
        ctrl = build(name)
        for _ in range(20):
            ctrl.step(1.0 - error, 1.0, ff, enabled=0.0, line_speed=1.016)
        first = ctrl.step(1.0 - error, 1.0, ff, enabled=1.0, line_speed=1.016)
        assert first - ff == pytest.approx(jump, rel=1e-9, abs=1e-12), name


def test_stc_switch_on_limited_by_safe_start() -> None:
    ctrl = make_controller("stc", am=AM, bm=[sum(AM)], sample_period=TS, na=1, nb=0,
                           b0=0.1, warmup=100, startup_limit=0.05)
    for _ in range(20):
        assert ctrl.step(0.0, 1.0, 0.2, enabled=0.0) == 0.2
    first = ctrl.step(0.0, 1.0, 0.2, enabled=1.0)
    assert abs(first - 0.2) <= 0.05 + 1e-15


def test_cascade_dropout_and_unknown_signal() -> None:
    loop = Cascade(build("pi-industrial"), build("pi-industrial"))
    loop.step(0.2, 0.5, dancer_position=0.0)
    loop.step(math.nan, 0.5, dancer_position=0.0)
    assert loop.flags & FLAG_DROPOUT
    with pytest.raises(TypeError):
        loop.step(0.2, 0.5, speed=1.0)


@pytest.mark.parametrize("bad", [{"output_limits": (1.0, -1.0)}, {"rate_limit": 0.0},
                                 {"stale_samples": -1}, {"divergence_ratio": 1.0},
                                 {"divergence_window": math.inf}, {"error_limit": -1.0}])
def test_bad_safeguards(bad: dict[str, Any]) -> None:
    with pytest.raises(ParameterError):
        Safeguards(**bad)


def test_rate_limit_bounds_the_change_per_sample() -> None:
    ctrl = build("pi-industrial", Safeguards(rate_limit=2.0))  # 2 units/s -> 0.01 per sample
    outputs = [ctrl.step(0.0, 10.0) for _ in range(50)]
    steps = np.diff([0.0, *outputs])
    assert np.all(np.abs(steps) <= 2.0 * TS + 1e-15)
    assert ctrl.flags & FLAG_SATURATED


@pytest.mark.parametrize("name", CONTROLLER_NAMES)
def test_reset_replays_the_same_outputs_and_clears_the_latch(name: str) -> None:
    ctrl = build(name, Safeguards(error_limit=50.0))
    values = np.random.default_rng(3).normal(size=200)
    first = [ctrl.step(v, 0.5, line_speed=1.016) for v in values]
    if name != "pi":
        ctrl.step(-100.0, 0.5, line_speed=1.016)
        assert ctrl.flags & FLAG_UNSTABLE
    ctrl.reset()
    assert ctrl.flags == 0
    again = [ctrl.step(v, 0.5, line_speed=1.016) for v in values]
    assert again == first


@pytest.mark.parametrize("name", CONTROLLER_NAMES)
def test_every_controller_meets_the_contract(name: str) -> None:
    from webtension.control.base import Controller, ControllerKernel

    ctrl = build(name)
    assert isinstance(ctrl, Controller)
    kernel = ctrl.kernel()
    assert isinstance(kernel, ControllerKernel)
    assert kernel.sample_period == ctrl.sample_period == TS
    assert kernel.initial_state[0] == 0.0  # the status word starts clear
