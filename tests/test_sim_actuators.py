"""Actuator kernels against their closed forms, and their effect inside a line."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from webtension._jit import python_function
from webtension.sim import actuators as ac
from webtension.sim import builtin_line_path, load_line, parse_line

EM = python_function(ac.electro_mechanical_kernel)
EH = python_function(ac.electro_hydraulic_kernel)


def em_row(omega: float = 44.0, vmax: float = 0.5, kc: float = 2e5, bc: float = 200.0,
           half_gap: float = 1e-3, fmax: float = 300.0) -> np.ndarray:
    row = np.zeros((1, ac.N_ACT_PARAMS))
    row[0, [ac.AEM_OMEGA, ac.AEM_VMAX, ac.AEM_KC, ac.AEM_BC, ac.AEM_BACKLASH, ac.AEM_FMAX]] = (
        omega, vmax, kc, bc, half_gap, fmax)
    return row


@given(st.floats(-5e-3, 5e-3), st.floats(-0.05, 0.05), st.floats(-1e-2, 1e-2))
def test_electro_mechanical_backlash_limits_and_servo(gap: float, vel: float,
                                                      err: float) -> None:
    row = em_row()
    x = np.array([err, 0.0])  # x_ref, carriage at 0
    u = np.array([0.01])
    dx = np.zeros(2)
    pos = -gap  # carriage - dancer = gap
    force = EM(x, u, 0, 0, row, 0, 0, pos, vel, dx)
    assert dx[0] == 0.01  # the reference integrates the velocity command
    v_c = float(np.clip(44.0 * err, -0.5, 0.5))
    assert dx[1] == pytest.approx(v_c)
    if abs(gap) <= 1e-3:
        assert force == 0.0  # inside the backlash: no contact
    else:
        raw = 2e5 * (gap - np.sign(gap) * 1e-3) + 200.0 * (v_c - vel)
        expected = np.clip(raw, 0, 300) if gap > 0 else np.clip(raw, -300, 0)
        assert force == pytest.approx(expected)


def eh_row(kp: float = 160.0, ki: float = 500.0) -> np.ndarray:
    row = np.zeros((1, ac.N_ACT_PARAMS))
    row[0, [ac.AEH_AREA, ac.AEH_CH, ac.AEH_QMAX, ac.AEH_LEAK, ac.AEH_PS, ac.AEH_KP, ac.AEH_KI,
            ac.AEH_OMEGA_S]] = (5e-4, 7e12, 5e-4, 2e-12, 7e6, kp, ki, 0.0)
    return row


@given(st.floats(-0.02, 0.02), st.floats(-6e6, 6e6), st.floats(-0.5, 0.5))
def test_electro_hydraulic_valve_pressure_and_force(err: float, pressure: float,
                                                    vel: float) -> None:
    row = eh_row()
    x = np.array([err, pressure, 0.0, 0.0])  # x_ref, p_L, integral, sensor
    dx = np.zeros(4)
    force = EH(x, np.array([0.0]), 0, 0, row, 0, 0, 0.0, vel, dx)
    assert force == pytest.approx(5e-4 * pressure)
    opening = float(np.clip(160.0 * err, -1.0, 1.0))
    assert dx[1] == pytest.approx(7e12 * (5e-4 * opening - 5e-4 * vel - 2e-12 * pressure))
    saturated = abs(160.0 * err) > 1.0
    assert dx[2] == (0.0 if saturated else pytest.approx(500.0 * err))


def test_electro_hydraulic_pressure_stays_below_supply() -> None:
    row = eh_row()
    dx = np.zeros(4)
    EH(np.array([0.1, 7e6, 0.0, 0.0]), np.array([0.0]), 0, 0, row, 0, 0, 0.0, 0.0, dx)
    assert dx[1] == 0.0  # full opening but already at the supply pressure


def test_backlash_and_coulomb_reach_the_line() -> None:
    text = builtin_line_path("osu").read_text().replace('backlash = "0 mm"',
                                                        'backlash = "2 mm"\ncoulomb = "3 N"')
    line = parse_line(text)
    dancer = line.element("active").dancer
    assert dancer is not None and dancer.coulomb == pytest.approx(3.0)
    assert dancer.actuator.backlash == pytest.approx(2e-3)  # type: ignore[union-attr]
    plant = line.compile()
    # the operating point takes up the backlash: still at rest
    dx, aux = plant.rhs(0.0, plant.x0, plant.u0)
    for name in ("active.velocity_m_s", "active.carriage_m", "span6.elastic_tension_N"):
        assert abs(dx[plant.index(name)]) < 1e-9
    assert aux[plant.aux_index("active.actuator_force_N")] == pytest.approx(2 * 36.5)
    base = load_line("osu").compile()
    gap = plant.x0[plant.index("active.carriage_m")] - base.x0[base.index("active.carriage_m")]
    assert gap == pytest.approx(1e-3)
