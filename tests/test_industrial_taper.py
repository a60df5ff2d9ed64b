"""Taper tension against its closed forms."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from webtension.control.taper import TaperSpec, taper_tension
from webtension.errors import ParameterError


@given(k=st.floats(0.0, 1.0), d=st.floats(0.1, 1.0))
def test_linear_taper(k: float, d: float) -> None:
    spec = TaperSpec(kind="linear", reference=200.0, core_diameter=0.1, max_diameter=1.0,
                     taper=k)
    assert float(taper_tension(d, spec)) == pytest.approx(200 * (1 - k * (d - 0.1) / 0.9))
    assert float(taper_tension(1.0, spec)) == pytest.approx(200 * (1 - k))
    assert float(taper_tension(2.0, spec)) == pytest.approx(200 * (1 - k))  # held beyond full


@given(d=st.floats(0.1, 2.0))
def test_full_hyperbolic_taper_is_constant_torque(d: float) -> None:
    spec = TaperSpec(kind="hyperbolic", reference=150.0, core_diameter=0.1, taper=1.0)
    torque = float(taper_tension(d, spec)) * d / 2
    assert torque == pytest.approx(150.0 * 0.1 / 2)


@given(k=st.floats(0.0, 1.0), d=st.floats(0.1, 2.0))
def test_hyperbolic_blend(k: float, d: float) -> None:
    spec = TaperSpec(kind="hyperbolic", reference=100.0, core_diameter=0.1, taper=k)
    t = float(taper_tension(d, spec))
    assert t == pytest.approx(100 * (1 - k * (d - 0.1) / d))
    assert 100 * 0.1 / d - 1e-9 <= t <= 100 + 1e-9  # between constant torque and tension


def test_no_taper_is_constant_and_units_accepted() -> None:
    spec = TaperSpec(kind="hyperbolic", reference="20 lbf", core_diameter="3 in", taper=0.0)
    np.testing.assert_allclose(taper_tension([0.1, 0.5, 1.0], spec), 88.96443, rtol=1e-6)


def test_profile_interpolates_and_holds() -> None:
    spec = TaperSpec(kind="profile", profile=[(0.1, 100.0), (0.5, 60.0), (1.0, 50.0)])
    np.testing.assert_allclose(taper_tension([0.05, 0.3, 0.75, 2.0], spec),
                               [100.0, 80.0, 55.0, 50.0])


@pytest.mark.parametrize("kwargs", [
    {"kind": "exponential"},
    {"kind": "linear", "reference": 10.0, "core_diameter": 0.1, "taper": 0.2},
    {"kind": "linear", "reference": 10.0, "core_diameter": 0.1, "taper": 0.2,
     "max_diameter": 0.05},
    {"kind": "hyperbolic", "reference": 10.0, "core_diameter": 0.1, "taper": 1.5},
    {"kind": "hyperbolic", "reference": -1.0, "core_diameter": 0.1, "taper": 0.5},
    {"kind": "profile", "profile": [(0.1, 10.0)]},
    {"kind": "profile", "profile": [(0.3, 10.0), (0.2, 5.0)]},
])
def test_bad_specs(kwargs: dict[str, object]) -> None:
    with pytest.raises(ParameterError):
        TaperSpec(**kwargs)  # type: ignore[arg-type]


def test_bad_diameter() -> None:
    spec = TaperSpec(kind="hyperbolic", reference=1.0, core_diameter=0.1, taper=0.5)
    with pytest.raises(ParameterError):
        taper_tension([0.2, -1.0], spec)
