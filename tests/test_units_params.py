"""Units at the edges and validation of the line parameters."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from webtension import DancerSection, ParameterError, PassiveDancer, Roller, Web
from webtension.units import to_si


@pytest.mark.parametrize(
    ("text", "dimension", "expected"),
    [
        ("56 fpm", "speed", 56 * 0.3048 / 60),
        ("200 fpm", "speed", 1.016),
        ("8.2 lbf", "force", 8.2 * 4.4482216152605),
        ("2 mil", "length", 2 * 25.4e-6),
        ("2 mils", "length", 2 * 25.4e-6),
        ("40 psi", "pressure", 40 * 6894.757293168),
        ("0.5 in", "length", 0.0127),
        ("1 pli", "force_per_width", 4.4482216152605 / 0.0254),
        ("90 deg", "angle", math.pi / 2),
        ("7 Hz", "frequency", 7.0),
        ("2.5", "length", 2.5),
    ],
)
def test_units_convert_to_si(text: str, dimension: str, expected: float) -> None:
    assert to_si(text, dimension, "x") == pytest.approx(expected, rel=1e-9)


def test_wrong_dimension_names_field() -> None:
    with pytest.raises(ParameterError, match=r"L1 = '3 kg'.*length"):
        to_si("3 kg", "length", "L1")


def test_garbage_names_field() -> None:
    with pytest.raises(ParameterError, match="speed"):
        to_si("fast", "speed", "speed")


@pytest.mark.parametrize("bad", [0.0, -1.0, "-2 m", float("nan")])
def test_non_positive_length_rejected(bad: object) -> None:
    web = Web(ea=1e5)
    roller = Roller(radius=0.05, inertia=0.01)
    with pytest.raises(ParameterError, match="L1"):
        DancerSection(web=web, roller=roller, L1=bad, L2=1.0, speed=1.0)  # type: ignore[arg-type]


@pytest.mark.parametrize(("field", "kwargs"), [
    ("modulus", dict(modulus=-1.0, width=0.1, thickness=1e-4)),
    ("ea", dict(ea=0.0)),
    ("width", dict(modulus=1e9, width=0.0, thickness=1e-4)),
])
def test_web_validation(field: str, kwargs: dict[str, float]) -> None:
    with pytest.raises(ParameterError, match=field):
        Web(**kwargs)


def test_web_needs_ea_or_material() -> None:
    with pytest.raises(ParameterError, match="web"):
        Web(modulus=1e9)


def test_dancer_mass_positive_spring_may_be_zero() -> None:
    PassiveDancer(mass=1.0, spring=0.0, damping=0.0)
    with pytest.raises(ParameterError, match="mass"):
        PassiveDancer(mass=0.0, spring=1.0, damping=1.0)
    with pytest.raises(ParameterError, match="spring"):
        PassiveDancer(mass=1.0, spring=-1.0, damping=1.0)


@given(ea=st.floats(1e3, 1e8), L1=st.floats(0.1, 10), L2=st.floats(0.1, 10),
       v=st.floats(0.05, 20), J=st.floats(1e-4, 1.0), R=st.floats(0.01, 0.5))
def test_derived_symbols(ea: float, L1: float, L2: float, v: float, J: float, R: float) -> None:
    s = DancerSection(web=Web(ea=ea), roller=Roller(radius=R, inertia=J), L1=L1, L2=L2, speed=v)
    assert s.a == pytest.approx(ea / v)
    assert s.tau1 == pytest.approx(L1 / v)
    assert s.eta == pytest.approx(J / R**2 * v / ea)
    assert s.K1 * L1 == pytest.approx(ea)
    assert s.delta == pytest.approx(v / L2 - v / L1)


def test_units_in_section() -> None:
    s = DancerSection(web=Web(modulus="4 GPa", width="6 in", thickness="2 mil"),
                      roller=Roller(radius="2.4 in", inertia=0.01), L1="36 in", L2="1 m",
                      speed="56 fpm", tension="8.2 lbf")
    assert s.L1 == pytest.approx(0.9144)
    assert s.speed == pytest.approx(0.284480)
    assert s.tension == pytest.approx(36.4754, rel=1e-5)


def test_actuator_limits_default_unlimited() -> None:
    from webtension import Actuator

    act = Actuator(bandwidth_hz=7.0, stroke="1.8 in")
    assert math.isinf(act.max_velocity) and math.isinf(act.max_force)
    assert act.stroke == pytest.approx(0.04572)
    with pytest.raises(ParameterError, match="max_force"):
        Actuator(bandwidth_hz=7.0, stroke=0.05, max_force=-1.0)
