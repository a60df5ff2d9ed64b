"""Dancer loading: closed forms, both directions, sign conventions, bad input."""

from __future__ import annotations

import math

import pytest
from hypothesis import example, given
from hypothesis import strategies as st

from webtension.design.loading import DancerLoading, pressure_for_tension, tension_for_pressure
from webtension.errors import ParameterError


def test_linear_dancer_closed_form() -> None:
    loading = DancerLoading(bore=0.0584)
    area = math.pi * 0.0584**2 / 4
    assert loading.piston_area == pytest.approx(area)
    # 180 degree wrap: the web pulls with 2 T; one cylinder pushes with p A.
    assert tension_for_pressure(loading, 1e5) == pytest.approx(1e5 * area / 2)
    assert pressure_for_tension(loading, 36.5) == pytest.approx(2 * 36.5 / area)


def test_units_are_converted() -> None:
    loading = DancerLoading(bore="58.4 mm")
    assert tension_for_pressure(loading, "1 bar") == pytest.approx(
        tension_for_pressure(loading, 1e5))
    assert pressure_for_tension(loading, "8.2 lbf") == pytest.approx(
        pressure_for_tension(loading, 36.4748), rel=1e-4)


def test_pivoted_arm_and_wrap_angle_closed_form() -> None:
    loading = DancerLoading(bore=0.05, cylinders=2, cylinder_arm=0.12, roll_arm=0.4,
                            wrap_angle_deg=90.0)
    force = 2 * 3e5 * math.pi * 0.05**2 / 4 * 0.12 / 0.4
    assert tension_for_pressure(loading, 3e5) == pytest.approx(force / (2 * math.sin(math.pi / 4)))
    assert loading.lever_ratio == pytest.approx(0.3)


def test_weight_adds_or_opposes() -> None:
    adds = DancerLoading(bore=0.05, dancer_weight=30.0)
    opposes = DancerLoading(bore=0.05, dancer_weight=30.0, weight_sense="opposes")
    bare = DancerLoading(bore=0.05)
    p = 1e5
    assert tension_for_pressure(adds, p) == pytest.approx(tension_for_pressure(bare, p) + 15.0)
    assert tension_for_pressure(opposes, p) == pytest.approx(tension_for_pressure(bare, p) - 15.0)
    # A hanging dancer's weight alone holds 15 N; less than that needs a counterweight.
    assert pressure_for_tension(adds, 15.0) == pytest.approx(0.0, abs=1e-9)
    with pytest.raises(ParameterError, match="counter"):
        pressure_for_tension(adds, 10.0)
    with pytest.raises(ParameterError, match="exceeds the opposing weight"):
        tension_for_pressure(opposes, 1000.0)


def test_arm_angle_scales_the_weight_moment() -> None:
    flat = DancerLoading(bore=0.05, cylinder_arm=0.1, roll_arm=0.2, dancer_weight=40.0)
    tilted = DancerLoading(bore=0.05, cylinder_arm=0.1, roll_arm=0.2, dancer_weight=40.0,
                           arm_angle_deg=60.0)
    assert flat.weight_at_roll == pytest.approx(40.0)
    assert tilted.weight_at_roll == pytest.approx(20.0)


# CI found it: a 5 mm bore at a 0.1 lever ratio needs 1.0009e9 Pa for 1015 N.
@example(bore=0.005, cylinders=1, wrap=151.0, weight=0.0, angle=0.0, ratio=0.1, tension=1015.0,
         opposes=False)
@given(bore=st.floats(0.005, 0.3), cylinders=st.integers(1, 4), wrap=st.floats(10.0, 350.0),
       weight=st.floats(0.0, 100.0), angle=st.floats(-80.0, 80.0), ratio=st.floats(0.1, 5.0),
       tension=st.floats(1.0, 5000.0), opposes=st.booleans())
def test_round_trip_both_directions(bore: float, cylinders: int, wrap: float, weight: float,
                                    angle: float, ratio: float, tension: float,
                                    opposes: bool) -> None:
    loading = DancerLoading(bore=bore, cylinders=cylinders, cylinder_arm=ratio, roll_arm=1.0,
                            wrap_angle_deg=wrap, dancer_weight=weight, arm_angle_deg=angle,
                            weight_sense="opposes" if opposes else "adds")
    try:
        p = pressure_for_tension(loading, tension)
    except ParameterError as exc:
        weight_overloads = not opposes and weight * math.cos(math.radians(angle)) > \
            tension * loading.wrap_factor - 1e-9
        needed = (tension * loading.wrap_factor - (-1 if opposes else 1) * weight
                  * math.cos(math.radians(angle))) / loading.newtons_per_pascal
        assert weight_overloads or (needed > 1e9 and "1e+09 Pa" in str(exc)), exc
        return
    if p == 0.0:
        return
    assert tension_for_pressure(loading, p) == pytest.approx(tension, rel=1e-9)
    # Moment balance about the pivot, written out independently.
    cyl_moment = cylinders * p * math.pi * bore**2 / 4 * ratio
    sign = -1.0 if opposes else 1.0
    web_moment = 2 * tension * math.sin(math.radians(wrap) / 2) * 1.0
    assert cyl_moment + sign * weight * math.cos(math.radians(angle)) == pytest.approx(web_moment)


@pytest.mark.parametrize(("kwargs", "field"), [
    ({"bore": -0.01}, "bore"),
    ({"bore": 0.05, "cylinders": 0}, "cylinders"),
    ({"bore": 0.05, "cylinder_arm": 0.1}, "cylinder_arm/roll_arm"),
    ({"bore": 0.05, "wrap_angle_deg": 0.0}, "wrap_angle_deg"),
    ({"bore": 0.05, "wrap_angle_deg": 400.0}, "wrap_angle_deg"),
    ({"bore": 0.05, "arm_angle_deg": 10.0}, "arm_angle_deg"),
    ({"bore": 0.05, "dancer_weight": -1.0}, "dancer_weight"),
    ({"bore": 0.05, "weight_sense": "up"}, "weight_sense"),
    ({"bore": "5 kg"}, "bore"),
])
def test_bad_geometry_names_the_field(kwargs: dict[str, object], field: str) -> None:
    with pytest.raises(ParameterError) as info:
        DancerLoading(**kwargs)  # type: ignore[arg-type]
    assert info.value.field == field


def test_negative_pressure_and_tension_are_refused() -> None:
    loading = DancerLoading(bore=0.05)
    with pytest.raises(ParameterError, match="pressure"):
        tension_for_pressure(loading, -1.0)
    with pytest.raises(ParameterError, match="tension"):
        pressure_for_tension(loading, 0.0)
