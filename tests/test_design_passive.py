"""Passive dancer design: optimality on the grid, constraints, eq. (21), pressure, plot."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from webtension.design.loading import DancerLoading, tension_for_pressure
from webtension.design.passive import PassiveDesignOptions, design_passive, plot_tradeoff
from webtension.errors import ParameterError, UnstableDesignError
from webtension.model.params import DancerSection, PassiveDancer
from webtension.model.presets import osu_section
from webtension.model.simplified_passive import (
    GRAVITY,
    attenuation_ratio,
    equilibrium_tension_sum,
    resonance_hz,
)

LOADED = PassiveDesignOptions(loading=DancerLoading(bore=0.0584))


def _with(section: DancerSection, mass: float, spring: float, damping: float) -> DancerSection:
    return section.replace(dancer=PassiveDancer(mass=mass, spring=spring, damping=damping))


def test_band_design_meets_constraints_and_matches_the_model() -> None:
    section = osu_section()
    d = design_passive(section, band_hz=(0.5, 3.0), options=LOADED)
    designed = _with(section, d.mass, d.spring, d.damping)
    # The objective is H1's r(f) of the designed dancer, worst over the band.
    assert d.objective == pytest.approx(float(attenuation_ratio(d.freq_hz, designed).max()))
    assert d.resonance_hz == pytest.approx(resonance_hz(designed))
    assert d.resonance_hz >= 2.0 * 3.0
    assert d.damping_ratio >= 0.05 - 1e-9
    assert d.damping == pytest.approx(2 * d.damping_ratio * math.sqrt(
        (d.spring + section.K1 + section.K2) * d.mass))
    assert d.travel_pp <= 0.0457


def test_no_random_feasible_candidate_beats_the_design() -> None:
    section = osu_section()
    d = design_passive(section, band_hz=(0.5, 3.0), options=LOADED)
    rng = np.random.default_rng(7)
    K = section.K1 + section.K2
    freq = d.freq_hz
    for _ in range(3000):
        m = math.exp(rng.uniform(math.log(0.5), math.log(50.0)))
        k = rng.uniform(0, 2e4) if rng.random() < 0.5 else math.exp(rng.uniform(0, math.log(2e4)))
        z = rng.uniform(0.05, 1.0)
        b = 2 * z * math.sqrt((k + K) * m)
        if math.sqrt((k + K) / m) / (2 * math.pi) < 6.0:
            continue
        load = 2 * section.tension * (k + K) / K
        if load - m * GRAVITY < 0:
            continue
        r = attenuation_ratio(freq, _with(section, m, k, b)).max()
        assert r >= d.objective * (1 - 1e-6)


def test_weight_loaded_dancer_obeys_eq_21() -> None:
    section = osu_section()
    d = design_passive(section, spectrum=[(0.74, 2.0), (1.48, 0.5)])
    designed = _with(section, d.mass, d.spring, d.damping)
    assert equilibrium_tension_sum(designed) == pytest.approx(2 * section.tension)
    assert math.isnan(d.pressure_pa)
    r = attenuation_ratio([0.74, 1.48], designed)
    assert d.objective == pytest.approx(math.sqrt(((2.0 * r[0])**2 + (0.5 * r[1])**2) / 4.25))


def test_cylinder_pressure_closes_the_static_balance() -> None:
    section = osu_section()
    loading = DancerLoading(bore=0.0584)
    d = design_passive(section, band_hz=(0.5, 3.0), options=PassiveDesignOptions(loading=loading))
    K = section.K1 + section.K2
    # cylinder + weight = the load eq. (21) asks for; the web then carries 2 t_r.
    with_weight = DancerLoading(bore=0.0584, dancer_weight=d.mass * GRAVITY)
    assert 2 * tension_for_pressure(with_weight, d.pressure_pa) * K / (d.spring + K) == \
        pytest.approx(2 * section.tension)
    assert 0 <= d.pressure_pa <= 6e5


def test_stiffer_web_attenuates_better() -> None:
    soft = design_passive(osu_section().replace(L1=3.0, L2=3.0), band_hz=(0.5, 3.0),
                          options=LOADED)
    stiff = design_passive(osu_section(), band_hz=(0.5, 3.0), options=LOADED)
    assert stiff.objective < soft.objective


def test_impossible_requirements_say_why() -> None:
    with pytest.raises(UnstableDesignError, match="resonance"):
        design_passive(osu_section(), band_hz=(50.0, 200.0),
                       options=PassiveDesignOptions(loading=DancerLoading(bore=0.0584),
                                                    mass_range=(20.0, 50.0)))
    with pytest.raises(UnstableDesignError, match="travel"):
        design_passive(osu_section(), spectrum=[(1.0, 5000.0)],
                       options=PassiveDesignOptions(loading=DancerLoading(bore=0.0584),
                                                    stroke=1e-3))


@pytest.mark.parametrize(("kwargs", "field"), [
    ({}, "band_hz/spectrum"),
    ({"band_hz": (3.0, 1.0)}, "band_hz"),
    ({"spectrum": [(0.0, 1.0)]}, "spectrum"),
    ({"spectrum": [(1.0, 0.0)]}, "spectrum"),
])
def test_bad_disturbances(kwargs: dict[str, object], field: str) -> None:
    with pytest.raises(ParameterError) as info:
        design_passive(osu_section(), **kwargs)  # type: ignore[arg-type]
    assert info.value.field == field


def test_bad_options() -> None:
    with pytest.raises(ParameterError, match="resonance_margin"):
        PassiveDesignOptions(resonance_margin=0.5)
    with pytest.raises(ParameterError, match="mass_range"):
        PassiveDesignOptions(mass_range=(2.0, 1.0))


def test_tradeoff_plot_and_curve(tmp_path: Path) -> None:
    d = design_passive(osu_section(), band_hz=(0.5, 3.0), options=LOADED)
    t = d.tradeoff
    assert t["mass"].size == t["objective"].size == t["resonance_hz"].size
    finite = np.isfinite(t["objective"])
    assert np.nanmin(t["objective"]) == pytest.approx(d.objective, rel=0.05)
    assert np.all(np.diff(t["resonance_hz"][finite]) < 0)  # heavier: lower resonance
    plot_tradeoff(d, tmp_path / "tradeoff.png")
    assert (tmp_path / "tradeoff.png").stat().st_size > 1000
    assert d.as_dict()["feasible"] is True
