"""The settling rule (docs/closed-loop.md): closed forms, brute-force step responses, callers."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from webtension.analysis.closed_loop import (
    SETTLE_BAND,
    SETTLE_SPANS,
    analyze_loop,
    closed_loop_matrix,
    disturbance_channel,
    loop_settling,
    pi_transfer_function,
    settling,
    slow_share,
)
from webtension.errors import ParameterError
from webtension.sim.linearization import line_plant, line_time_scale
from webtension.sim.loading import load_line


def _mats(sys: control.StateSpace) -> tuple[np.ndarray, ...]:
    return tuple(np.asarray(m, dtype=float) for m in (sys.A, sys.B, sys.C, sys.D))


def _first_order_loop(a: float, k: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """P control ``K`` of ``P(z) = (1 − a)/(z − a)``: pole ``a − K(1 − a)``."""
    plant = control.ss([[a]], [[1.0 - a]], [[1.0]], [[0.0]], dt=1e-3)
    ctrl = control.ss([], [], [], [[k]], dt=1e-3)
    pm, cm = _mats(plant), _mats(ctrl)
    acl = closed_loop_matrix(pm, cm)
    b, c = disturbance_channel(pm, cm)
    return acl, b, c, a - k * (1.0 - a)


@settings(max_examples=60, deadline=None)
@given(a=st.floats(0.9, 0.999999), k=st.floats(0.01, 20.0))
def test_share_of_a_first_order_loop_is_k_over_1_plus_k(a: float, k: float) -> None:
    # S = (z − a)/(z − p) = 1 + (p − a)/(z − p): residue −K(1 − a); the mode's part of a unit
    # step is r/(1 − p) = −K/(1 + K) at k = 0 and decays monotonically (0 < p < 1).
    acl, b, c, pole = _first_order_loop(a, k)
    if not 0.0 < pole < 1.0:
        return
    assert slow_share(acl, b, c, [pole]) == pytest.approx(k / (1.0 + k), rel=1e-9)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(1, 5))
def test_share_of_every_pole_is_the_step_response_distance_to_its_end(seed: int, n: int) -> None:
    # With all poles counted, Σ r_i p_i^k/(1 − p_i) = y_∞ − y_k: the share is the largest
    # distance of the step response of S from its final value (brute force with scipy).
    rng = np.random.default_rng(seed)
    poles = rng.uniform(0.5, 0.995, n)
    t = rng.normal(size=(n, n)) + 3 * np.eye(n)
    a = t @ np.diag(poles) @ np.linalg.inv(t)
    b = rng.normal(size=n)
    c = rng.normal(size=n)
    share = slow_share(a, b, c, poles)
    from scipy.signal import dlsim

    steps = 20 * int(1.0 / -math.log(poles.max())) + 50
    _, y, _ = dlsim((a, b.reshape(-1, 1), c.reshape(1, -1), np.zeros((1, 1)), 1e-3),
                 np.ones(steps))
    final = float(c @ np.linalg.solve(np.eye(n) - a, b))
    brute = float(np.max(np.abs(final - y[:, 0])))
    assert share <= brute * (1 + 1e-9) + 1e-12
    assert share >= 0.97 * brute - 1e-12  # the geometric grid of k misses little


def test_a_weak_slow_mode_is_tolerated_and_a_strong_one_is_not() -> None:
    # P control of (1 − a)/(z − a) with a 1000 s plant mode; horizon 100 s. K = 0.01 leaves a
    # 990 s mode carrying K/(1 + K) = 0.99 % of a step (tolerated, reported with the hidden
    # ones); K = 0.5 a 667 s mode carrying 33 % (does not settle).
    a, tau_line = math.exp(-1e-3 / 1000.0), 1.0
    plant = control.ss([[a]], [[1.0 - a]], [[1.0]], [[0.0]], dt=1e-3)
    for k, expect in ((0.01, True), (0.5, False)):
        verdict, hidden = loop_settling(control.tf([k], [1.0], dt=1e-3), plant,
                                        time_scale_s=tau_line)
        assert verdict.horizon_s == pytest.approx(SETTLE_SPANS * tau_line)
        assert verdict.share == pytest.approx(k / (1 + k), rel=1e-6)
        assert verdict.stable is expect, verdict
        if expect:
            assert verdict.share < SETTLE_BAND and verdict.slow[0] in hidden
        else:
            assert "does not settle" in verdict.reason and "33.3 %" in verdict.reason


def test_a_nearly_cancelled_slow_mode_is_not_counted() -> None:
    # A 300 s plant mode cancelled by a zero a hair away: the loop hardly moves it and it carries
    # almost nothing (hidden, or tolerated by its share), so it is not a settling failure.
    ts, slow = 1e-3, math.exp(-1e-3 / 300.0)
    plant = control.ss(control.tf([1.0, -(slow - 1e-7)],
                                  np.polymul([1.0, -slow], [1.0, -0.9]), dt=ts))
    verdict, hidden = loop_settling(control.tf([0.05], [1.0], dt=ts), plant, time_scale_s=0.5)
    assert verdict.stable and verdict.share < SETTLE_BAND
    assert np.min(np.abs(hidden - slow)) < 1e-5


def test_the_unit_circle_alone_without_a_time_scale() -> None:
    acl, b, c, pole = _first_order_loop(0.999999, 0.5)
    assert settling(acl, [pole], b, c, 1e-3, None).stable
    verdict = settling(acl, [pole], b, c, 1e-3, 1.0)
    assert not verdict.stable and verdict.share == pytest.approx(0.5 / 1.5)
    outside = settling(acl, [1.0 + 1e-6], b, c, 1e-3, None)
    assert not outside.stable and "unit circle" in outside.reason


def test_line_time_scale_is_the_longest_span_over_the_speed() -> None:
    for name in ("osu", "fife"):
        line = load_line(name)
        expect = max(s.length for s in line.spans) / line.settings.speed
        assert line_time_scale(line) == pytest.approx(expect)
        assert line_plant(line).time_scale_s == pytest.approx(expect)


def test_the_paper_pi_on_the_paper_model_does_not_settle() -> None:
    # The page's OSU preset gains on eq. (9): a closed-loop mode of over an hour that carries
    # nearly all of a step disturbance. With the unit circle alone it passed as "stable".
    from webtension.analysis.closed_loop import ActuatorLag
    from webtension.model.paper_active import active_transfer_functions
    from webtension.model.presets import osu_section

    sec = osu_section()
    assert sec.actuator is not None
    plant = active_transfer_functions(sec)["U_to_T2"]
    kwargs = dict(freq_hz=[0.74], actuator=ActuatorLag(sec.actuator.bandwidth_hz))
    ctrl = pi_transfer_function(5e-4, 2e-3, 1e-3)
    old = analyze_loop(ctrl, plant, **kwargs)
    new = analyze_loop(ctrl, plant, time_scale_s=sec.time_scale_s, **kwargs)
    assert old.stable and old.time_scale_s is None and old.stability_note == ""
    assert not new.stable and "does not settle" in new.stability_note
    assert new.spectral_radius == pytest.approx(old.spectral_radius)


@pytest.mark.parametrize("bad", [0.0, -1.0, math.inf, math.nan, True, "1"])
def test_a_bad_time_scale_is_refused(bad: object) -> None:
    with pytest.raises(ParameterError, match="time_scale_s"):
        analyze_loop(control.tf([1.0], [1.0], dt=0.01), control.tf([1.0], [1.0, 1.0]),
                     time_scale_s=bad)  # type: ignore[arg-type]
