"""Web-break detection on synthetic signals."""

from __future__ import annotations

import math

import numpy as np
import pytest

from webtension._jit import python_function
from webtension.control.diameter import DiameterOptions, estimate_diameter
from webtension.control.web_break import (
    DIAMETER_WRONG_WAY,
    END_STOP,
    LOW_TENSION,
    WebBreakDetector,
    WebBreakOptions,
    detect_web_break,
    web_break_kernel,
)
from webtension.errors import ParameterError

DT = 0.01


def test_dancer_running_to_its_stop_after_a_break() -> None:
    t = np.arange(0, 4, DT)
    x = 0.002 * np.sin(2 * np.pi * 1.0 * t)  # normal operation: +-2 mm
    brk = t >= 2.0
    x[brk] = np.minimum(0.0249, 0.002 + 0.5 * (t[brk] - 2.0))  # runs to the +25 mm stop
    opts = WebBreakOptions(centre=0.0, stroke=0.05, stop_margin=0.002, hold_time=0.1)
    res = detect_web_break(DT, dancer_position=x, options=opts)
    assert res.detected and res.reason == "dancer on its end stop"
    reach = t[np.argmax(np.abs(x) >= 0.023)]
    assert res.first_time == pytest.approx(reach + 0.1 + DT, abs=1.01 * DT)
    assert not detect_web_break(DT, dancer_position=x[:200], options=opts).detected


def test_bump_shorter_than_hold_time_is_ignored() -> None:
    x = np.zeros(300)
    x[100:105] = -0.03  # 50 ms on the lower stop (a splice)
    opts = WebBreakOptions(stroke=0.05, hold_time=0.1)
    assert not detect_web_break(DT, dancer_position=x, options=opts).detected
    x[100:120] = -0.03  # 200 ms: a break
    res = detect_web_break(DT, dancer_position=x, options=opts)
    assert res.detected and res.first_index == 100 + 10


def test_winder_diameter_dropping_is_a_break() -> None:
    # Winder building up at 2 m/s; at 5 s the web breaks and the roll (no web tension, line-speed
    # reference still applied) spins up: the v/omega estimate falls.
    t = np.arange(0, 8, DT)
    d_true = np.sqrt(0.1**2 + 4 * 1e-4 * 2.0 * t / np.pi)
    omega = 2 * 2.0 / d_true
    omega[t >= 5.0] *= 1.0 + 0.5 * np.minimum(1.0, (t[t >= 5.0] - 5.0))
    raw = 2 * 2.0 / omega
    opts = WebBreakOptions(winding=True, diameter_tolerance=0.003, hold_time=0.1)
    res = detect_web_break(DT, diameter=raw, options=opts)
    assert res.detected and res.reason == "diameter changing the wrong way"
    assert 5.0 < res.first_time < 5.5
    # The monotone estimator itself never moves the wrong way, which is why the detector
    # reads the raw quotient: on the filtered estimate there is nothing to see.
    est = estimate_diameter(np.full(t.size, 2.0), omega, dt=DT,
                            options=DiameterOptions(core_diameter=0.1, max_diameter=1.0,
                                                    thickness=1e-4))
    assert not detect_web_break(DT, diameter=est, options=opts).detected


def test_unwinder_diameter_rising_and_low_tension() -> None:
    d = np.r_[np.linspace(0.8, 0.79, 100), np.linspace(0.79, 0.82, 100)]
    tension = np.r_[np.full(150, 80.0), np.full(50, 0.5)]
    opts = WebBreakOptions(winding=False, diameter_tolerance=0.005, min_tension=10.0,
                           hold_time=0.05)
    res = detect_web_break(DT, diameter=d, tension=tension, options=opts)
    assert res.detected
    assert res.flags[-1] & DIAMETER_WRONG_WAY and res.flags[-1] & LOW_TENSION
    assert not res.flags[-1] & END_STOP


def test_streaming_detector_and_compiled_kernel_agree() -> None:
    rng = np.random.default_rng(3)
    x = np.clip(np.cumsum(rng.normal(0, 0.002, 500)), -0.03, 0.03)
    d = 0.5 + np.cumsum(rng.normal(0, 0.0005, 500))
    t = 50 + np.cumsum(rng.normal(0, 2.0, 500))
    opts = WebBreakOptions(stroke=0.06, min_tension=20.0, diameter_tolerance=0.004,
                           hold_time=0.03)
    batch = detect_web_break(DT, dancer_position=x, diameter=d, tension=t, options=opts).flags
    det = WebBreakDetector(DT, opts)
    stream = [det.update(dancer_position=a, diameter=b, tension=c) for a, b, c in
              zip(x, d, t, strict=True)]
    np.testing.assert_array_equal(batch, stream)
    py = python_function(web_break_kernel)(x, d, t, opts.params(DT))
    np.testing.assert_array_equal(batch, py)
    assert batch.any()  # the random walks do trip it


def test_bad_inputs() -> None:
    with pytest.raises(ParameterError):
        detect_web_break(DT)
    with pytest.raises(ParameterError):
        detect_web_break(DT, dancer_position=[0.0, 1.0], diameter=[0.5])
    with pytest.raises(ParameterError):
        WebBreakOptions(stroke=0.01, stop_margin=0.01)
    with pytest.raises(ParameterError):
        WebBreakOptions(hold_time=-1.0)
    with pytest.raises(ParameterError):
        WebBreakDetector(0.0)
    assert math.isnan(detect_web_break(DT, tension=[1.0, 2.0]).first_time)
