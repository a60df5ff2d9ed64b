"""Gain scheduling: the schedules keep the loop's crossover where the closed form says."""

from __future__ import annotations

import control
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from webtension.control.diameter import RollProperties, roll_inertia
from webtension.control.gain_schedule import GainSchedule
from webtension.errors import ParameterError

ROLL = RollProperties(core_diameter=0.15, core_inertia=0.05, width=1.2, density=1100.0)


@given(d=st.floats(0.15, 1.2))
def test_inertia_per_radius_keeps_web_speed_loop_crossover(d: float) -> None:
    """Torque -> web speed is r / (J s); with Kp scaled by (J/r) the P-loop crossover
    Kp r / J stays at its value at the reference diameter (checked with python-control)."""
    sched = GainSchedule(kind="inertia_per_radius", roll=ROLL, reference_diameter=0.3)
    kp0 = 50.0
    j_ref = float(roll_inertia(0.3, ROLL))
    wc_ref = kp0 * 0.15 / j_ref
    kp = sched.gains({"kp": kp0}, d)["kp"]
    j = float(roll_inertia(d, ROLL))
    loop = control.tf([kp * d / 2], [j, 0.0])
    _, _, _, _, wgc, _ = control.stability_margins(loop)
    assert wgc == pytest.approx(wc_ref, rel=1e-6)


@given(d=st.floats(0.15, 1.2))
def test_inertia_schedule_is_inertia_ratio(d: float) -> None:
    sched = GainSchedule(kind="inertia", roll=ROLL, reference_diameter=0.15)
    expected = float(roll_inertia(d, ROLL)) / ROLL.core_inertia
    assert float(sched.scale(d)) == pytest.approx(expected)


def test_linear_and_table() -> None:
    lin = GainSchedule(kind="linear", roll=ROLL, max_diameter=1.15, scale_core=1.0,
                       scale_full=3.0)
    np.testing.assert_allclose(lin.scale([0.1, 0.15, 0.65, 1.15, 2.0]),
                               [1.0, 1.0, 2.0, 3.0, 3.0])
    tab = GainSchedule(kind="table", table=[(0.2, 1.0), (0.6, 2.0)])
    np.testing.assert_allclose(tab.scale([0.1, 0.4, 1.0]), [1.0, 1.5, 2.0])
    assert tab.gains({"kp": 2.0, "ki": 4.0}, 0.4) == {"kp": 3.0, "ki": 6.0}


@pytest.mark.parametrize("kwargs", [
    {"kind": "cubic"},
    {"kind": "inertia"},
    {"kind": "inertia", "roll": ROLL, "reference_diameter": 0.05},
    {"kind": "linear", "roll": ROLL},
    {"kind": "linear", "roll": ROLL, "max_diameter": 1.0, "scale_full": -1.0},
    {"kind": "table", "table": [(0.2, 1.0)]},
    {"kind": "table", "table": [(0.2, 1.0), (0.1, 2.0)]},
])
def test_bad_schedules(kwargs: dict[str, object]) -> None:
    with pytest.raises(ParameterError):
        GainSchedule(**kwargs)  # type: ignore[arg-type]
