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
>>> from webtension.model.presets import osu_section
>>> round(fit_passive_damping(osu_section(), 0.74, 28.0), -1)
12740.0
"""

from __future__ import annotations

import math
from collections.abc import Callable

from scipy.optimize import brentq

from webtension.control.pi import PaperPI
from webtension.experiments.context import RunContext
from webtension.experiments.definitions import ENDLESS_RUNS, paper_number
from webtension.experiments.results import Assumption, Calibration, ExperimentResult
from webtension.model import presets
from webtension.model.params import DancerSection, PassiveDancer
from webtension.model.simplified_passive import attenuation_ratio

__all__ = [
    "ACTIVE_KI_OVER_KP",
    "calibrated_osu_section",
    "fit_monotone",
    "fit_passive_damping",
    "fit_simulator_active_kp",
    "fit_simulator_passive_damping",
    "osu_endless_runs",
    "run",
]

#: Assumed ratio Ki/Kp of the OSU active dancer's PI, 1/s (an integral time of 0.1 s).
ACTIVE_KI_OVER_KP = 10.0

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
    ratio = attenuation_ratio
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
    section: DancerSection = presets.osu_section(speed=speed)
    dancer = section.dancer
    assert dancer is not None
    return section.replace(dancer=PassiveDancer(mass=dancer.mass, spring=dancer.spring,
                                                damping=damping))


def fit_monotone(evaluate: Callable[[float], float], target: float, bracket: tuple[float, float],
                 *, xtol: float = 2e-3) -> tuple[float, float, int]:
    """Solve ``evaluate(x) = target`` on a log scale inside ``bracket`` (Brent's method).

    Parameters
    ----------
    evaluate : callable
        A function of one positive parameter, monotone inside the bracket.
    target : float
        Wanted value.
    bracket : (float, float)
        Positive bounds of the parameter.
    xtol : float
        Tolerance on log10 of the parameter.

    Returns
    -------
    (float, float, int)
        The parameter, the value it gives, and the number of evaluations. When the target is
        outside the values at the bracket ends, the closer end is returned.
    """
    calls = [0]
    cache: dict[float, float] = {}

    def gap(log_x: float) -> float:
        if log_x not in cache:
            calls[0] += 1
            cache[log_x] = evaluate(10.0**log_x) - target
        return cache[log_x]

    lo, hi = math.log10(bracket[0]), math.log10(bracket[1])
    g_lo, g_hi = gap(lo), gap(hi)
    if not (math.isfinite(g_lo) and math.isfinite(g_hi)) or g_lo * g_hi > 0:
        best = lo if abs(g_lo) <= abs(g_hi) else hi
        return 10.0**best, cache[best] + target, calls[0]
    root = float(brentq(gap, lo, hi, xtol=xtol))
    return 10.0**root, gap(root) + target, calls[0]


def osu_endless_runs(ctx: RunContext) -> tuple[float, float]:
    """Simulated duration and start of the analysis window of every OSU run, s.

    Parameters
    ----------
    ctx : RunContext
        Run settings (``quick`` shortens both).

    Returns
    -------
    (float, float)
    """
    return ctx.scale(20.0, 10.0), ctx.scale(5.0, 3.0)


def fit_simulator_passive_damping(ctx: RunContext) -> tuple[float, float, int]:
    """The osu line's passive-dancer damping that gives the paper's 28 % at 56 fpm (cell A).

    Deterministic for a seed, so the Fife-line experiments (in another process) get the same
    value as the calibration.

    Parameters
    ----------
    ctx : RunContext
        Run settings.

    Returns
    -------
    (float, float, int)
        Damping (N·s/m), the reduction it gives (%) and the number of simulations.
    """
    from webtension.experiments import simtools

    run56 = ENDLESS_RUNS[0]
    duration, start = osu_endless_runs(ctx)
    base = simtools.load("osu").with_settings(speed=run56.speed)
    names = simtools.endless_names(base)
    seed = ctx.stream_seed("calibration-osu")
    locked = simtools.run_line(base.with_locked(), duration=duration, seed=seed)
    _, x0, fs = locked.signal(names.column("a"), start=start)
    a0 = simtools.amplitude(x0, fs, run56.fundamental_hz)
    passive_line = base.with_locked(names.active)

    def passive_reduction(b: float) -> float:
        run = simtools.run_line(simtools.with_dancer(passive_line, names.passive, damping=b),
                                duration=duration, seed=seed)
        _, x, _ = run.signal(names.column("a"), start=start)
        return 100.0 * (1.0 - simtools.amplitude(x, fs, run56.fundamental_hz) / a0)

    target = paper_number(run56.key, "passive reduction")
    assert target.value is not None
    return fit_monotone(passive_reduction, target.value, (1000.0, 6000.0))


def fit_simulator_active_kp(ctx: RunContext) -> tuple[float, float, int]:
    """The OSU active dancer's PI gain Kp (Ki = 10 1/s · Kp) giving the paper's 75 % at 56 fpm.

    Parameters
    ----------
    ctx : RunContext
        Run settings.

    Returns
    -------
    (float, float, int)
        Kp (m/s per N), the reduction it gives at load cell A (%), the number of simulations.
    """
    from webtension.experiments import simtools

    run56 = ENDLESS_RUNS[0]
    duration, start = osu_endless_runs(ctx)
    base = simtools.load("osu").with_settings(speed=run56.speed)
    names = simtools.endless_names(base)
    seed = ctx.stream_seed("calibration-osu")
    locked = simtools.run_line(base.with_locked(), duration=duration, seed=seed)
    _, x0, fs = locked.signal(names.column("a"), start=start)
    a0 = simtools.amplitude(x0, fs, run56.fundamental_hz)
    active_line = base.with_locked(names.passive)

    def active_reduction(kp: float) -> float:
        controller = PaperPI(kp=kp, ki=ACTIVE_KI_OVER_KP * kp, sample_period=1e-3)
        run = simtools.run_line(active_line, controller, duration=duration, seed=seed)
        if not run.ok:
            return -math.inf
        _, x, _ = run.signal(names.column("a"), start=start)
        return 100.0 * (1.0 - simtools.amplitude(x, fs, run56.fundamental_hz) / a0)

    target = paper_number(run56.key, "active reduction")
    assert target.value is not None
    return fit_monotone(active_reduction, target.value, (5e-4, 3e-3))


def _simulator_calibrations(ctx: RunContext, result: ExperimentResult) -> None:
    from webtension.experiments import simtools

    run56 = ENDLESS_RUNS[0]
    duration, start = osu_endless_runs(ctx)
    base = simtools.load("osu").with_settings(speed=run56.speed)
    names = simtools.endless_names(base)
    ctx.say("fitting the simulated passive dancer's damping")
    target_p = paper_number(run56.key, "passive reduction")
    assert target_p.value is not None
    b, got_b, n_b = fit_simulator_passive_damping(ctx)
    result.calibrations.append(Calibration.fit(
        f"simulator: osu '{names.passive}' dancer damping b", b, "N·s/m",
        target=target_p.value, achieved=got_b, target_unit="%",
        fitted_to=f"{target_p.value:g} % reduction at load cell A, 56 fpm ({target_p.source})",
        method=f"Brent's method on log10 b in [1000, 6000] N·s/m, {n_b} simulations of "
               f"{duration:g} s (webtension.sim)"))
    result.metrics["sim_passive_damping"] = b
    ctx.say("fitting the simulated active dancer's PI gain")
    target_a = paper_number(run56.key, "active reduction")
    assert target_a.value is not None
    kp, got_kp, n_kp = fit_simulator_active_kp(ctx)
    result.calibrations.append(Calibration.fit(
        "simulator: osu active dancer PI gain Kp (Ki = 10 1/s · Kp)", kp, "m/s per N",
        target=target_a.value, achieved=got_kp, target_unit="%",
        fitted_to=f"{target_a.value:g} % reduction at load cell A, 56 fpm ({target_a.source})",
        method=f"Brent's method on log10 Kp in [5e-4, 3e-3] m/s/N, {n_kp} simulations of "
               f"{duration:g} s (webtension.sim)"))
    result.metrics["sim_active_kp"] = kp
    result.assumptions.append(Assumption(
        "OSU active dancer PI integral gain", "Ki = 10 1/s · Kp (integral time 0.1 s)",
        "the paper gives no gains; a 0.1 s integral time is slow next to the 0.74 Hz and "
        "2.7 Hz disturbances, so Kp sets the attenuation and is the one fitted gain"))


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
        Metrics ``passive_damping`` (simplified model, N·s/m), ``preset_damping``,
        ``sim_passive_damping`` and ``sim_active_kp`` (simulator).
    """
    ctx.say("fitting the passive dancer damping")
    ratio = attenuation_ratio
    run56 = ENDLESS_RUNS[0]
    target = paper_number(run56.key, "passive reduction")
    assert target.value is not None
    preset: DancerSection = presets.osu_section(speed=run56.speed)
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
        calibrations=[Calibration.fit(
            "eq. (22): passive dancer damping b", b, "N·s/m", target=target.value,
            achieved=achieved, target_unit="%",
            fitted_to=f"{target.value:g} % reduction at {run56.fundamental_hz:g} Hz "
                      f"({target.source}), in the simplified model eq. (22)",
            method="Brent's method on r(ω) of eq. (22) (webtension.model.simplified_passive)")],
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
    _simulator_calibrations(ctx, result)
    return result
