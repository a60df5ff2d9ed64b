"""The paper's study through the engine: derived parameters, the consistency stage, the keys."""

from __future__ import annotations

import functools
import math

import pytest

from webtension.design.study import Prior, SampleOutcome, run_study
from webtension.experiments import ensemble_osu
from webtension.experiments.ensemble import (
    CONCLUSION_TESTS,
    MODEL_COMPANIONS,
    Ensemble,
    EnsembleSettings,
    conclusion_fields,
)
from webtension.experiments.ensemble_fife import FIFE_TESTS
from webtension.experiments.ensemble_lines import (
    FIFE_PRIORS,
    FULL_SCALE_N,
    OSU_PRIORS,
    air_spring,
    fife_sample,
    nominal,
    osu_sample,
    with_drift,
)
from webtension.experiments.fife import fife_line

KEYS = {"verdict", "probability", "interval", "n_samples", "n_untestable",
        "deciding_assumptions", "boundary", "prior_variants"}


def test_air_spring_spans_the_field_notes_range() -> None:
    """k = n p_abs A² / V on the OSU bore: about 1-13 kN/m over 1-0.1 L."""
    assert 11e3 < air_spring(0.1e-3, load_N=73.0) < 14e3
    assert 1.1e3 < air_spring(1.0e-3, load_N=73.0) < 1.4e3


def test_samples_derive_their_dependent_parameters() -> None:
    params = nominal(OSU_PRIORS) | {"web_modulus": 3.6e9, "air_volume": 0.2e-3,
                                    "load_cell_noise": 0.001}
    line = osu_sample(params, speed=0.284)
    assert math.isclose(line.web.ea, 3.6e9 * line.web.width * line.web.thickness)
    passive = line.element("passive").dancer
    assert math.isclose(passive.stiffness, air_spring(0.2e-3, load_N=passive.load))
    assert all(math.isclose(c.noise, 0.001 * FULL_SCALE_N) for c in line.load_cells)
    fp = nominal(FIFE_PRIORS) | {"seal_friction": 0.02}
    fife = fife_sample(fp, fife_line(speed=1.524, tension=66.7))
    act = fife.element("dancer").dancer
    assert math.isclose(act.coulomb, 0.02 * act.actuator.supply_pressure * act.actuator.area)


def test_drift_is_on_the_master_drive_and_seeded() -> None:
    line = with_drift(osu_sample(nominal(OSU_PRIORS), speed=0.284), 0.001, seed=7)
    master = next(e for e in line.elements if e.drive is not None and e.drive.master)
    assert math.isclose(master.drive.drift, 0.001 * 0.284) and line.disturbance.seed == 7


def test_a_sample_inconsistent_with_the_papers_28_percent_is_not_kept() -> None:
    """Light damping and a stiff air spring: the passive dancer takes far more than 28 %."""
    params = nominal(OSU_PRIORS) | {"passive_damping": 30.0, "air_volume": 1e-3}
    out = ensemble_osu.evaluate(params, 1, quick=True)
    assert not out.kept and out.metrics["passive_56_percent"] > 36.0
    assert out.margins == {}  # nothing expensive runs on a rejected sample


def _fake(params: dict[str, float], noise_seed: int, *, tests: tuple[str, ...],
          flip: str = "") -> SampleOutcome:
    margins = {t: (params["x"] - 0.5 if t == flip else 1.0) for t in tests}
    return SampleOutcome(margins=margins)


def test_conclusion_fields_give_every_key_and_each_reading() -> None:
    x = [Prior("x", "uniform", 0.0, 1.0, (0.0, 1.0), "test")]
    osu_tests = tuple(t for k, ts in CONCLUSION_TESTS.items() for t in ts
                      if k != "active-wider-band") + tuple(c for c, _ in
                                                           MODEL_COMPANIONS.values())
    osu = run_study(functools.partial(_fake, tests=osu_tests, flip="span-constraint"), x,
                    osu_tests, n=32, seed=0, n_variant=16)
    fife = run_study(functools.partial(_fake, tests=FIFE_TESTS, flip=FIFE_TESTS[1]), x,
                     FIFE_TESTS, n=32, seed=0, n_variant=16)
    fields = conclusion_fields(Ensemble(osu, fife, EnsembleSettings()))
    assert set(fields) == set(CONCLUSION_TESTS)
    for entry in fields.values():
        assert KEYS <= set(entry)
    assert fields["passive-low-frequency"]["verdict"] == "holds"
    # Stated model: depends on x; with the X terms (the fake holds there): the paper's answer.
    assert fields["span-constraint"]["verdict"] == "model disagreement"
    assert fields["span-constraint"]["boundary"].startswith("holds iff x > 0.")
    both = fields["active-wider-band"]
    assert [r["verdict"] for r in both["readings"].values()] == ["holds",
                                                                "depends on unknowns"]
    assert both["verdict"] == "depends on unknowns" and "reading" in both["boundary"]
    assert "X terms" in fields["span-constraint"]["ensemble_evidence"]
    readings = fields["span-constraint"]["model_readings"]
    assert readings["mass_balance"]["verdict"] == "depends on unknowns"
    assert readings["x_terms"]["verdict"] == "holds"  # the fake holds everywhere else


def _fixed(params: dict[str, float], noise_seed: int, *, margins: dict[str, float]
           ) -> SampleOutcome:
    return SampleOutcome(margins=dict(margins))


@pytest.mark.parametrize(("stated", "with_terms", "verdict"), [
    (-1.0, 1.0, "model disagreement"),  # the paper's answer only with its X terms
    (-1.0, -1.0, "does not hold"),       # neither model gives it
    (1.0, 1.0, "holds"),                 # both do: nothing to disagree about
    (1.0, -1.0, "holds"),                # the stated model gives it: not a disagreement
])
def test_model_disagreement_needs_the_companion_to_hold_and_the_test_not(
        stated: float, with_terms: float, verdict: str) -> None:
    x = [Prior("x", "uniform", 0.0, 1.0, (0.0, 1.0), "test")]
    companion = MODEL_COMPANIONS["span-constraint"][0]
    margins = {"span-constraint": stated, companion: with_terms}
    osu_tests = tuple(margins)
    osu = run_study(functools.partial(_fixed, margins=margins), x, osu_tests, n=16, seed=0,
                    variants=False)
    fife = run_study(functools.partial(_fake, tests=FIFE_TESTS), x, FIFE_TESTS, n=16, seed=0,
                     variants=False)
    ens = Ensemble(osu, fife, EnsembleSettings())
    from webtension.experiments.ensemble import _model_reading, _summary

    first, _ = _summary(ens, "span-constraint")
    entry = {"verdict": first.verdict}
    text = _model_reading(ens, entry, first, MODEL_COMPANIONS["span-constraint"])
    assert entry["verdict"] == verdict
    assert ("Model disagreement" in text) is (verdict == "model disagreement")


@pytest.mark.parametrize("name", ["web_modulus", "passive_damping", "speed_drift"])
def test_every_prior_has_a_source_and_lies_in_its_physical_range(name: str) -> None:
    prior = {p.name: p for p in (*OSU_PRIORS, *FIFE_PRIORS)}[name]
    assert prior.source and prior.physical[0] <= prior.a < prior.b <= prior.physical[1]


def test_sizes_follow_samples() -> None:
    assert EnsembleSettings().sizes() == (128, 24)
    assert EnsembleSettings(quick=True).sizes() == (16, 2)
    assert EnsembleSettings(n_osu=32).sizes() == (32, 6)
    assert EnsembleSettings(n_osu=2).sizes() == (2, 2)
