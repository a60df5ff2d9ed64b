"""The paper's question for the user's line: a passive or an active dancer, which controller.

:func:`compare` runs the study engine on any simulator line with a ``[control]`` loop on an
active dancer: priors around the line file's own values for what a line file states but a
plant never knows exactly (the web's modulus, the actuator, the load cell), the pre-registered
priors of the passive dancer that would take the active one's place, and the disturbance of
the line's out-of-round roller — or the fundamental of a measured log. On each sample PI, IMC
and STC are designed once to the one standard and run once; the test is "the best active
controller beats the passive dancer by at least 10 points". The recommendation follows the
verdict rule of ``docs/reproduction.md``.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from webtension.design.study import Prior, StudyResult, run_study
from webtension.errors import ParameterError
from webtension.experiments import simtools
from webtension.experiments.ensemble_fife import compare_point
from webtension.experiments.ensemble_lines import (
    FULL_SCALE_N,
    OSU_PRIORS,
    stable_step,
    with_drift,
)

__all__ = ["COMPARE_TEST", "Comparison", "compare", "line_priors", "recommendation"]

#: The test of ``webtension compare``.
COMPARE_TEST = "active-beats-passive"
_CONTROLLERS = ("pi", "imc", "stc")


@dataclass
class Comparison:
    """What :func:`compare` found.

    Parameters
    ----------
    study : StudyResult
        Every sample.
    recommendation : dict
        ``dancer``, ``controller``, ``probability``, ``interval``, ``verdict``, ``deciding``,
        ``text`` (one paragraph).
    disturbance_hz : float
        The disturbance fundamental the samples see, Hz.
    """

    study: StudyResult
    recommendation: dict[str, Any]
    disturbance_hz: float


def _check_line(line: Any) -> None:
    control = getattr(line, "control", None)
    dancer = line.element(control.actuator).dancer if control is not None else None
    if dancer is None or dancer.actuator is None:
        raise ParameterError("LINE", line.settings.name,
                             "a line with a [control] loop on an active dancer", line.path)
    if not any(e.runout is not None for e in line.elements):
        raise ParameterError("LINE", line.settings.name,
                             "a line with an out-of-round roller ([element.runout]) as its "
                             "disturbance source", line.path)


def line_priors(line: Any) -> list[Prior]:
    """Priors around the line file's values, and the passive dancer's pre-registered ones.

    Parameters
    ----------
    line : webtension.sim.Line
        The user's line.

    Returns
    -------
    list of Prior
        ``web_ea`` (± 25 %), the actuator's (electro-mechanical: ``actuator_bandwidth``
        ± 40 %; electro-hydraulic: ``bulk_modulus`` 0.3–1.2 GPa), ``load_cell_bandwidth``
        (half to twice the file's), ``load_cell_noise`` (0.02–0.2 % of full scale) and the
        passive dancer's ``passive_mass``, ``passive_damping``, ``air_volume``.
    """
    _check_line(line)
    ea = float(line.web.ea)
    actuator = line.element(line.control.actuator).dancer.actuator
    cell = next(c for c in line.load_cells if c.name == line.control.sensor)
    out = [Prior("web_ea", "uniform", 0.8 * ea, 1.25 * ea, (0.01 * ea, 100 * ea),
                 "± 25 % around the line file's EA (film datasheet spread of E and gauge)",
                 "force", "N")]
    if hasattr(actuator, "bulk_modulus"):
        out.append(Prior("bulk_modulus", "uniform", 0.3e9, 1.2e9, (0.05e9, 2.2e9),
                         "effective bulk modulus of oil, air and hoses (field notes)",
                         "modulus", "Pa"))
    else:
        bw = float(actuator.bandwidth)
        out.append(Prior("actuator_bandwidth", "uniform", 0.7 * bw, 1.4 * bw,
                         (0.01 * bw, 100 * bw), "± 40 % around the line file's bandwidth",
                         "frequency", "Hz"))
    bw = float(cell.bandwidth)
    out.append(Prior("load_cell_bandwidth", "loguniform", 0.5 * bw, 2.0 * bw,
                     (0.01 * bw, 100 * bw), "half to twice the line file's filter",
                     "frequency", "Hz"))
    by_name = {p.name: p for p in OSU_PRIORS}
    out += [by_name["load_cell_noise"], by_name["speed_drift"], by_name["passive_mass"],
            by_name["passive_damping"], by_name["air_volume"]]
    return out


def _sample(line: Any, params: Mapping[str, float], seed: int) -> Any:
    line = dataclasses.replace(line, web=dataclasses.replace(line.web,
                                                             ea=float(params["web_ea"])))
    noise = float(params["load_cell_noise"]) * FULL_SCALE_N
    cells = tuple(dataclasses.replace(c, bandwidth=float(params["load_cell_bandwidth"]),
                                      noise=noise) if c.name == line.control.sensor else c
                  for c in line.load_cells)
    line = dataclasses.replace(line, load_cells=cells)
    name = line.control.actuator
    if "bulk_modulus" in params:
        line = simtools.with_actuator(line, name, bulk_modulus=float(params["bulk_modulus"]))
    else:
        line = simtools.with_actuator(line, name,
                                      bandwidth=float(params["actuator_bandwidth"]))
    return stable_step(with_drift(line, params["speed_drift"], seed))


def _evaluate(params: Mapping[str, float], noise_seed: int, *, line: Any, quick: bool
              ) -> Any:
    from webtension.design.study import SampleOutcome

    out = SampleOutcome()
    working, red = compare_point(_sample(line, params, noise_seed), params, noise_seed, quick,
                                 out, "line")
    best = max(red[c] for c in _CONTROLLERS)
    out.metrics["line_best_active_percent"] = best
    out.untestable[COMPARE_TEST] = not working
    out.margins[COMPARE_TEST] = best - red["passive"] - 10.0
    return out


def with_fundamental(line: Any, frequency_hz: float) -> Any:
    """``line`` with its out-of-round roller resized to give ``frequency_hz`` at its speed.

    Parameters
    ----------
    line : webtension.sim.Line
        The line.
    frequency_hz : float
        The fundamental, Hz (from a measured log).

    Returns
    -------
    webtension.sim.Line
    """
    ecc = next(e for e in line.elements if e.runout is not None)
    radius = float(line.settings.speed) / (2.0 * math.pi * float(frequency_hz))
    runout = dataclasses.replace(ecc.runout, harmonics=tuple(
        (n, a * radius / ecc.radius, ph) for n, a, ph in ecc.runout.harmonics))
    return simtools.replace_element(line, ecc.name, radius=radius, runout=runout)


def recommendation(study: StudyResult) -> dict[str, Any]:
    """The one-paragraph recommendation: which dancer, which controller, how sure, why.

    Parameters
    ----------
    study : StudyResult
        The comparison's samples.

    Returns
    -------
    dict
        ``dancer`` ("active", "passive" or "depends on unknowns"), ``controller`` (the active
        controller with the highest median reduction), ``probability``, ``interval``,
        ``verdict``, ``deciding``, ``boundary``, ``text``.
    """
    s = study.tests[COMPARE_TEST]
    dancer = {"holds": "active", "does not hold": "passive"}.get(s.verdict, s.verdict)
    medians = {c: study.metric(f"line_{c}_percent") for c in _CONTROLLERS}
    passive = study.metric("line_passive_percent")
    best = max(_CONTROLLERS, key=lambda c: (medians[c][0] if math.isfinite(medians[c][0])
                                            else -math.inf))
    low, high = s.interval
    why = (f"What decides it: {', '.join(s.deciding_assumptions)}"
           + (f" ({s.boundary})" if s.boundary else "") if s.deciding_assumptions else
           "No single unknown beats the dummy input in deciding it")
    m = medians[best]
    said = f"a{'n' if dancer == 'active' else ''} {dancer} dancer" if dancer in (
        "active", "passive") else dancer
    text = (f"Recommendation: {said}. "
            f"Over {s.n_samples} plausible versions of this line, the best active controller "
            f"beats a passive dancer in its place by at least 10 points with probability "
            f"{s.probability:.2f} (90 % interval {low:.2f}–{high:.2f}; verdict: {s.verdict}"
            + (", indicative: a --quick run" if s.indicative else "") + "). "
            f"Controller: {best.upper()} (median reduction {m[0]:.1f} %, 90 % of samples "
            f"{m[1]:.1f} to {m[2]:.1f} %), against {passive[0]:.1f} % for the passive dancer. "
            f"{why}.")
    return {"dancer": dancer, "controller": best, "probability": s.as_dict()["probability"],
            "interval": s.as_dict()["interval"], "verdict": s.verdict,
            "deciding": list(s.deciding_assumptions), "boundary": s.boundary, "text": text}


def compare(line: Any, *, n: int, seed: int = 0, quick: bool = False,
            priors: Mapping[str, Prior] | None = None, fundamental_hz: float | None = None,
            workers: int = 2, scheduler: Any = None,
            progress: Callable[[int, int], None] | None = None) -> Comparison:
    """Passive or active dancer, and which controller, on ``line`` across its unknowns.

    Parameters
    ----------
    line : webtension.sim.Line
        The user's line.
    n : int
        Samples.
    seed : int
        Master seed.
    quick : bool
        Shorter runs; the verdict is indicative.
    priors : mapping, optional
        Name -> Prior replacing one of :func:`line_priors`.
    fundamental_hz : float, optional
        The disturbance from a measured log's FFT (else the line's roller).
    workers : int
        Local processes.
    scheduler : str, optional
        Dask scheduler address.
    progress : callable, optional
        ``progress(done, total)``.

    Returns
    -------
    Comparison
    """
    base = line_priors(line)
    overrides = dict(priors or {})
    unknown = sorted(set(overrides) - {p.name for p in base})
    if unknown:
        raise ParameterError("--prior", unknown[0], "one of " + ", ".join(p.name for p in base))
    if fundamental_hz is not None:
        line = with_fundamental(line, fundamental_hz)
    freq = float(line.settings.speed) / simtools.disturbance_circumference(line)
    chosen: Sequence[Prior] = [overrides.get(p.name, p) for p in base]
    study = run_study(functools.partial(_evaluate, line=line, quick=quick), chosen,
                      [COMPARE_TEST], n=n, seed=seed, quick=quick, variants=not quick,
                      n_variant=max(4, n // 4), n_floor=2 if quick else 8, workers=workers,
                      scheduler=scheduler, progress=progress)
    return Comparison(study, recommendation(study), freq)
