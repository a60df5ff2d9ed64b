"""Parameters fitted to the paper's numbers, each labelled calibrated with its target.

The paper gives the passive dancer's cylinder (bore 5.84 cm, stroke 4.57 cm) but not its moving
mass, air-spring rate or damping. With the preset first guesses (M = 3 kg, k = 400 N/m,
b = 60 N·s/m) the paper's own simplified model (eq. 22) predicts r(0.74 Hz) ≈ 0.008, a 99 %
reduction — far from the 28 % the paper measured. One parameter is therefore fitted, and only
one: the damping b (the friction of the Bellofram cylinder and the dancer's guides, which the
paper names as a practical limit), so that the simplified model gives exactly the measured
28 % at 0.74 Hz. M and k stay at the preset values. The 2.7 Hz result ("not much
attenuation") is *not* fitted: it is a prediction the report checks.

Examples
--------
>>> from webtension.experiments.context import RunContext
>>> result = run(RunContext(), {})
>>> cal = result.calibrations[0]
>>> cal.parameter, round(cal.value, -1)
('passive dancer damping b', 12740.0)
"""

from __future__ import annotations

from typing import Any

from scipy.optimize import brentq

from webtension.experiments.context import RunContext, require
from webtension.experiments.definitions import ENDLESS_RUNS, paper_number
from webtension.experiments.results import Assumption, Calibration, ExperimentResult
from webtension.model.params import DancerSection, PassiveDancer

__all__ = ["calibrated_osu_section", "fit_passive_damping", "run"]

_OWNER = "H1 (issue 2): webtension.model"


def _presets() -> Any:
    return require("webtension.model.presets", owner=_OWNER)


def fit_passive_damping(section: DancerSection, freq_hz: float, target_reduction: float
                        ) -> float:
    """Damping b (N·s/m) for which the simplified model's 1 − r(f) equals the target.

    Parameters
    ----------
    section : DancerSection
        Section with a passive dancer (its M and k are kept).
    freq_hz : float
        Disturbance frequency, Hz.
    target_reduction : float
        Wanted reduction 100 (1 − r), %.

    Returns
    -------
    float
        The damping, N·s/m (found by Brent's method on H1's ``attenuation_ratio``).
    """
    ratio = require("webtension.model.simplified_passive", "attenuation_ratio", owner=_OWNER)
    dancer = section.dancer
    assert dancer is not None

    def gap(log_b: float) -> float:
        trial = section.replace(dancer=PassiveDancer(mass=dancer.mass, spring=dancer.spring,
                                                     damping=10.0**log_b))
        return float(100.0 * (1.0 - ratio([freq_hz], trial)[0]) - target_reduction)

    return float(10.0 ** brentq(gap, -3.0, 8.0, xtol=1e-10))


def calibrated_osu_section(damping: float, *, speed: float = 0.284) -> DancerSection:
    """The OSU preset section with the passive dancer's damping replaced.

    Parameters
    ----------
    damping : float
        Calibrated damping b, N·s/m.
    speed : float
        Web speed, m/s.

    Returns
    -------
    DancerSection
    """
    section: DancerSection = _presets().osu_section(speed=speed)
    dancer = section.dancer
    assert dancer is not None
    return section.replace(dancer=PassiveDancer(mass=dancer.mass, spring=dancer.spring,
                                                damping=damping))


def run(ctx: RunContext, done: dict[str, ExperimentResult]) -> ExperimentResult:
    """Fit the passive dancer's damping to the paper's 28 % at 0.74 Hz.

    Parameters
    ----------
    ctx : RunContext
        Run settings.
    done : dict
        Results of the experiments already run (unused).

    Returns
    -------
    ExperimentResult
        Metrics ``passive_damping`` (N·s/m), ``preset_damping``.
    """
    ctx.say("fitting the passive dancer damping")
    ratio = require("webtension.model.simplified_passive", "attenuation_ratio", owner=_OWNER)
    run56 = ENDLESS_RUNS[0]
    target = paper_number(run56.key, "passive reduction")
    assert target.value is not None
    preset: DancerSection = _presets().osu_section(speed=run56.speed)
    b = fit_passive_damping(preset, run56.fundamental_hz, target.value)
    fitted = calibrated_osu_section(b, speed=run56.speed)
    achieved = 100.0 * (1.0 - float(ratio([run56.fundamental_hz], fitted)[0]))
    preset_reduction = 100.0 * (1.0 - float(ratio([run56.fundamental_hz], preset)[0]))
    assert preset.dancer is not None
    result = ExperimentResult(
        key="calibration", title="Calibration of the parameters the paper does not give",
        description=(
            "The paper does not give the passive dancer's mass, spring rate or damping. With "
            f"the preset guesses (b = {preset.dancer.damping:g} N·s/m) the paper's simplified "
            f"model predicts a {preset_reduction:.1f} % reduction at 0.74 Hz, not the measured "
            "28 %. The damping alone is fitted to the 28 % (a dancer whose cylinder and guides "
            "are dominated by friction); mass and spring rate are kept. The 200 fpm result is "
            "not fitted and is checked as a prediction."),
        calibrations=[Calibration(
            "passive dancer damping b", b, "N·s/m",
            f"{target.value:g} % reduction at {run56.fundamental_hz:g} Hz "
            f"({target.source})",
            f"{achieved:.2f} % in the simplified model, eq. (22)",
            "Brent's method on r(ω) of eq. (22) (webtension.model.simplified_passive)")],
        assumptions=[
            Assumption("passive dancer moving mass M", f"{preset.dancer.mass:g} kg",
                       "preset guess (model/presets.py): roller, shaft and cylinder rod"),
            Assumption("passive dancer spring k", f"{preset.dancer.spring:g} N/m",
                       "preset guess: the air spring of a Bellofram cylinder at constant "
                       "pressure is soft"),
        ],
        metrics={"passive_damping": b, "preset_damping": preset.dancer.damping,
                 "preset_simplified_reduction_56": preset_reduction},
    )
    return result
