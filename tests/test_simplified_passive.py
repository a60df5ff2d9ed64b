"""Simplified passive dancer (19)-(23): limits of r(ω), resonance, equilibrium (21)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from webtension.errors import ParameterError
from webtension.model.params import DancerSection, PassiveDancer, Roller, Web
from webtension.model.presets import osu_section
from webtension.model.simplified_passive import (
    GRAVITY,
    attenuation_ratio,
    attenuation_ratio_of,
    equilibrium_tension_sum,
    g_mass,
    g_passive,
    inertia_compensated,
    low_frequency_ratio,
    resonance_hz,
    span_stiffness,
    web_damping,
)

dancers = st.builds(PassiveDancer, mass=st.floats(0.1, 50.0), spring=st.floats(0.0, 1e5),
                    damping=st.floats(0.0, 1e3))
sections = st.builds(
    lambda ea, l1, l2, d: DancerSection(web=Web(ea=ea), roller=Roller(radius=0.05, inertia=0.01),
                                        L1=l1, L2=l2, speed=1.0, dancer=d),
    st.floats(1e3, 1e6), st.floats(0.2, 5.0), st.floats(0.2, 5.0), dancers)


@given(sections)
def test_low_frequency_limit(section: DancerSection) -> None:
    d = section.dancer
    assert d is not None
    K = section.K1 + section.K2
    assert low_frequency_ratio(section) == pytest.approx(d.spring / (d.spring + K))
    # "Low" means the damper and the mass are negligible against the springs: b·ω ≪ k + K.
    f_low = 1e-9 * (d.spring + K) / (2 * np.pi * max(d.damping, d.mass, 1.0))
    r0 = attenuation_ratio([f_low], section)[0]
    assert r0 == pytest.approx(d.spring / (d.spring + K), rel=1e-6, abs=1e-6)


@given(sections, st.floats(0.01, 100.0))
def test_stiff_spring_is_a_fixed_roller(section: DancerSection, f: float) -> None:
    d = section.dancer
    assert d is not None
    stiff = section.replace(dancer=PassiveDancer(mass=d.mass, spring=1e13, damping=d.damping))
    assert attenuation_ratio([f], stiff)[0] == pytest.approx(1.0, abs=1e-6)


@given(sections, st.floats(0.01, 100.0))
def test_inertia_compensated_limit_is_eq_23(section: DancerSection, f: float) -> None:
    d = section.dancer
    assert d is not None
    free = section.replace(dancer=PassiveDancer(mass=d.mass, spring=0.0, damping=0.0))
    w = 2 * math.pi * f
    K = section.K1 + section.K2
    expected = abs(-d.mass * w**2 / (-d.mass * w**2 + K))
    if abs(-d.mass * w**2 + K) < 1e-6 * K:
        return  # at the undamped resonance itself
    assert attenuation_ratio([f], free)[0] == pytest.approx(expected, rel=1e-9)
    tf23 = inertia_compensated(section)
    assert abs(complex(tf23(1j * w))) == pytest.approx(expected, rel=1e-9)
    # an undamped second-order system: poles on the imaginary axis
    assert np.allclose(np.real(tf23.poles()), 0.0)
    assert attenuation_ratio([1e-6], free)[0] < 1e-9


@given(sections)
def test_resonance_and_high_frequency(section: DancerSection) -> None:
    d = section.dancer
    assert d is not None
    K = section.K1 + section.K2
    fn = resonance_hz(section)
    assert fn == pytest.approx(math.sqrt((d.spring + K) / d.mass) / (2 * math.pi))
    assert attenuation_ratio([1e4 * fn], section)[0] == pytest.approx(1.0, rel=1e-3)
    light = section.replace(dancer=PassiveDancer(mass=d.mass, spring=d.spring, damping=0.0))
    # undamped: around the resonance the dancer amplifies the disturbance (r > 1)
    f = fn * np.sqrt(np.array([1 - 1e-4, 1 + 1e-4]))
    assert attenuation_ratio(f, light).min() > 1.0
    assert attenuation_ratio([fn], light)[0] > 1e6


@given(sections, st.floats(0.01, 100.0))
def test_g_passive_plus_g_mass_is_one(section: DancerSection, f: float) -> None:
    """E = G_passive W + G_mass Mg and X = (Mg − E)/(Ms²+bs+k): G_passive + G_mass = 1."""
    s = 2j * math.pi * f
    assert complex(g_passive(section)(s) + g_mass(section)(s)) == pytest.approx(1.0)
    assert abs(complex(g_passive(section)(s))) == pytest.approx(attenuation_ratio([f], section)[0])


@given(sections)
def test_equilibrium_eq_21(section: DancerSection) -> None:
    d = section.dancer
    assert d is not None
    K = span_stiffness(section)
    assert equilibrium_tension_sum(section) == pytest.approx(K * d.mass * GRAVITY / (d.spring + K))
    assert equilibrium_tension_sum(section) <= d.mass * GRAVITY * (1 + 1e-12)


def test_stiffer_web_attenuates_better() -> None:
    s = osu_section()
    stiff = s.replace(web=Web(ea=10 * s.EA))
    f = np.array([0.1, 0.74, 2.7])
    assert np.all(attenuation_ratio(f, stiff) < attenuation_ratio(f, s))


def test_broadcasting_matches_scalar_calls() -> None:
    masses = np.array([1.0, 3.0, 10.0])[:, None]
    f = np.array([0.5, 1.0, 5.0])[None, :]
    grid = attenuation_ratio_of(f, mass=masses, spring=400.0, damping=60.0, stiffness=5e4)
    for i, m in enumerate(masses[:, 0]):
        s = osu_section().replace(dancer=PassiveDancer(mass=m, spring=400.0, damping=60.0),
                                  web=Web(ea=5e4 / (1 / 1.2 + 1 / 1.0)))
        np.testing.assert_allclose(grid[i], attenuation_ratio(f[0], s), rtol=1e-12)


def test_visco_elastic_web_damps_the_resonance() -> None:
    s = osu_section()
    web = Web(modulus=4e9, width=0.1524, thickness=5.08e-5, viscous_damping=2e6)
    vs = s.replace(web=web, dancer=PassiveDancer(mass=3.0, spring=400.0, damping=0.0))
    elastic = vs.replace(web=Web(modulus=4e9, width=0.1524, thickness=5.08e-5))
    bv = web_damping(vs)
    assert bv == pytest.approx(2e6 * 0.1524 * 5.08e-5 * (1 / 1.2 + 1 / 1.0))
    fn = resonance_hz(vs)
    assert attenuation_ratio([fn], vs)[0] < attenuation_ratio([fn], elastic)[0]
    with pytest.raises(ParameterError, match="viscous_damping"):
        web_damping(s.replace(web=Web(ea=3e4, viscous_damping=1.0)))
