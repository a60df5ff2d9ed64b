"""Diameter calculation, roll inertia and torque feedforward against closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from webtension._jit import python_function
from webtension.control.diameter import (
    DiameterOptions,
    RollProperties,
    diameter_by_thickness,
    diameter_from_length,
    diameter_from_speed,
    estimate_diameter,
    estimate_diameter_kernel,
    friction_torque,
    inertia_compensation_torque,
    roll_inertia,
    winder_torque,
)
from webtension.errors import ParameterError


@given(d=st.floats(0.05, 2.0), v=st.floats(0.01, 20.0))
def test_v_over_omega_is_exact(d: float, v: float) -> None:
    omega = 2 * v / d
    assert float(diameter_from_speed(v, omega)) == pytest.approx(d, rel=1e-12)
    assert float(diameter_from_speed(-v, -omega)) == pytest.approx(d, rel=1e-12)
    assert math.isnan(float(diameter_from_speed(v, 0.0)))


@given(n=st.integers(0, 5000), h=st.floats(1e-6, 1e-3), d0=st.floats(0.05, 0.5))
def test_thickness_integration_adds_two_thicknesses_per_revolution(n: int, h: float,
                                                                   d0: float) -> None:
    revs = np.arange(n + 1)
    d = diameter_by_thickness(revs, core_diameter=d0, thickness=h)
    np.testing.assert_allclose(np.diff(d), 2 * h, rtol=1e-9)
    un = diameter_by_thickness(revs, core_diameter=d0 + 2 * h * n, thickness=h, winding=False)
    assert un[-1] == pytest.approx(d0, rel=1e-9)


def test_length_per_revolution() -> None:
    d = 0.3
    assert float(diameter_from_length(math.pi * d * 3, 3)) == pytest.approx(d)
    assert math.isnan(float(diameter_from_length(1.0, 0.0)))


def _simulated_winder(duration: float, dt: float, v: float, h: float, d0: float
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact roll build-up: dd/dt = 2 h ω / 2π with ω = 2 v / d, so d² grows linearly."""
    t = np.arange(0, duration, dt)
    d = np.sqrt(d0**2 + 4 * h * v * t / math.pi)
    omega = 2 * v / d
    return t, d, omega


def test_estimate_tracks_growing_roll_and_is_monotone_and_rate_limited() -> None:
    opts = DiameterOptions(core_diameter=0.1, max_diameter=1.0, thickness=1e-4)
    t, d, omega = _simulated_winder(60.0, 0.01, v=2.0, h=1e-4, d0=0.1)
    rng = np.random.default_rng(1)
    v_meas = 2.0 * (1 + 0.02 * rng.standard_normal(t.size))  # noisy tach
    est = estimate_diameter(v_meas, omega, dt=0.01, options=opts, initial=0.1)
    assert np.all(np.diff(est) >= 0)  # a winder's roll never shrinks
    steps = np.diff(est)
    limit = 2 * 1e-4 * 1.5 * omega[1:] * 0.01 / (2 * math.pi)
    assert np.all(steps <= limit * (1 + 1e-9) + 1e-15)
    assert est[-1] == pytest.approx(d[-1], rel=0.02)


def test_estimate_holds_at_standstill_and_clips() -> None:
    opts = DiameterOptions(core_diameter=0.1, max_diameter=0.5, thickness=1e-3,
                           layers_per_rev_margin=1e3)
    v = np.array([1.0, 0.0, 0.0, 1.0])
    w = np.array([20.0, 0.0, 0.1, 1.0])  # d = 0.1, hold, hold, 2.0 -> clipped at 0.5
    est = estimate_diameter(v, w, dt=10.0, options=opts, initial=0.1)
    assert est[:3].tolist() == [0.1, 0.1, 0.1]
    assert est[3] == 0.5


def test_unwinder_never_grows() -> None:
    opts = DiameterOptions(core_diameter=0.1, max_diameter=0.8, thickness=1e-4, winding=False)
    w = np.full(200, 10.0)
    v = np.full(200, 3.0)  # raw d = 0.6 < 0.8: shrinks toward it
    v[100:] = 3.9  # raw d = 0.78 > current: would grow; must hold
    est = estimate_diameter(v, w, dt=0.05, options=opts)
    assert np.all(np.diff(est) <= 0)


def test_kernel_compiled_and_python_agree() -> None:
    opts = DiameterOptions(core_diameter=0.1, max_diameter=1.0, thickness=2e-4, filter_time=0.2)
    _, _, omega = _simulated_winder(10.0, 0.01, v=1.0, h=2e-4, d0=0.1)
    v = np.full(omega.size, 1.0)
    a = estimate_diameter_kernel(v, omega, 0.01, 0.1, opts.params())
    b = python_function(estimate_diameter_kernel)(v, omega, 0.01, 0.1, opts.params())
    np.testing.assert_allclose(a, b, rtol=1e-14)


@given(d=st.floats(0.1, 1.5), w=st.floats(0.1, 3.0), rho=st.floats(500, 2000))
def test_roll_inertia_equals_annulus(d: float, w: float, rho: float) -> None:
    roll = RollProperties(core_diameter=0.1, core_inertia=0.5, width=w, density=rho)
    r, rc = d / 2, 0.05
    mass = rho * w * math.pi * (r**2 - rc**2)
    expected = 0.5 + 0.5 * mass * (r**2 + rc**2)  # thick-walled cylinder
    assert float(roll_inertia(d, roll)) == pytest.approx(expected, rel=1e-10)


def test_torques() -> None:
    roll = RollProperties(core_diameter=0.1, core_inertia=0.2, width=1.0, density=1000.0,
                          gear_ratio=5.0)
    d, a = 0.6, 0.5
    j = float(roll_inertia(d, roll))
    assert float(inertia_compensation_torque(d, a, roll)) == pytest.approx(j * a / 0.3 / 5.0)
    assert float(friction_torque(100.0, coulomb=2.0, viscous=0.01)) == pytest.approx(3.0)
    assert float(friction_torque(0.0, coulomb=2.0)) == 0.0
    total = winder_torque(200.0, d, a, 10.0, roll, coulomb=1.0, viscous=0.0)
    assert float(total) == pytest.approx(200 * 0.3 / 5 + j * a / 0.3 / 5 + math.tanh(100.0))
    brake = winder_torque(200.0, d, 0.0, 0.0, roll, unwind=True)
    assert float(brake) == pytest.approx(-12.0)


def test_bad_inputs() -> None:
    with pytest.raises(ParameterError):
        DiameterOptions(core_diameter=0.5, max_diameter=0.4, thickness=1e-4)
    with pytest.raises(ParameterError):
        DiameterOptions(core_diameter=0.1, max_diameter=0.4, thickness=0.0)
    opts = DiameterOptions(core_diameter=0.1, max_diameter=0.4, thickness=1e-4)
    with pytest.raises(ParameterError):
        estimate_diameter([1.0, 2.0], [1.0], dt=0.1, options=opts)
    with pytest.raises(ParameterError):
        estimate_diameter([1.0], [1.0], dt=0.1, options=opts, initial=1.0)
    with pytest.raises(ParameterError):
        diameter_by_thickness([-1], core_diameter=0.1, thickness=1e-4)
    roll = RollProperties(core_diameter=0.1, core_inertia=0.0, width=1.0, density=1000.0)
    with pytest.raises(ParameterError):
        roll_inertia(0.05, roll)
