"""One number per paper experiment: the model and calibrated parameters, in one place.

The page's presets named after the paper's experiments, ``webtension analyze`` and the report
must give the same number for the same experiment. This module is where that number comes
from: :data:`PRESETS` names each experiment (line, speed, tension, dancer, controller),
:func:`calibrated_parameters` returns the parameters fitted to the paper (the same fits, with
the same seed, as the report's calibration), :func:`preset_parameters` gives what a front end
sets for an experiment, and :func:`experiment_number` computes the experiment's number in the
nonlinear simulator (what the report shows) beside the linear model's (labelled).

Examples
--------
>>> sorted(PRESETS)[:2]
['fife-300fpm-15lbf-imc', 'fife-300fpm-15lbf-pi']
>>> PRESETS["osu-56fpm-passive"].paper
28.0
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from webtension.analysis.closed_loop import analyze_loop, line_plant, pi_transfer_function
from webtension.errors import ParameterError
from webtension.experiments.context import RunContext
from webtension.experiments.definitions import ENDLESS_RUNS, FIFE_RUNS, paper_number

__all__ = [
    "ENSEMBLE_METRICS",
    "PRESETS",
    "CalibratedParameters",
    "ExperimentNumber",
    "ExperimentPreset",
    "calibrated_parameters",
    "experiment_number",
    "preset_parameters",
    "preset_reading",
    "report_row",
]


@dataclass(frozen=True)
class ExperimentPreset:
    """One of the paper's experiments, as a preset.

    Parameters
    ----------
    key : str
        Identifier (``"osu-56fpm-passive"``, ``"fife-300fpm-15lbf-imc"``).
    title : str
        The preset's name for a person ("OSU platform, passive dancer, 56 fpm").
    line : str
        Built-in line (``"osu"`` or ``"fife"``).
    speed_m_s : float
        Web speed, m/s.
    tension_N : float
        Reference tension, N.
    dancer : str
        ``"passive"`` or ``"active"``.
    controller : str or None
        ``"pi"``, ``"imc"``, ``"stc"`` (active) or None (passive).
    experiment : str
        The paper experiment's key in :mod:`~webtension.experiments.definitions`.
    paper : float or str
        The paper's number (or words/range) for it.
    """

    key: str
    title: str
    line: str
    speed_m_s: float
    tension_N: float
    dancer: str
    controller: str | None
    experiment: str
    paper: float | str


def _presets() -> dict[str, ExperimentPreset]:
    out: dict[str, ExperimentPreset] = {}
    for run in ENDLESS_RUNS:
        for dancer, controller in (("passive", None), ("active", "pi")):
            key = f"osu-{run.speed_fpm:g}fpm-{dancer}" + ("-pi" if controller else "")
            title = (f"OSU platform, {dancer} dancer" + (" (PI)" if controller else "")
                     + f", {run.speed_fpm:g} fpm")
            out[key] = ExperimentPreset(key, title, "osu", run.speed, 36.5, dancer, controller,
                                        run.key,
                                        paper_number(run.key, f"{dancer} reduction").paper)
    for fife in FIFE_RUNS:
        for controller in ("pi", "imc", "stc"):
            key = f"{fife.key}-{controller}"
            out[key] = ExperimentPreset(
                key, f"Fife line, {controller.upper()}, {fife.speed_fpm:g} fpm, "
                f"{fife.tension_lbf:g} lbf", "fife", fife.speed, fife.tension, "active",
                controller, fife.key,
                paper_number(fife.key, f"{controller.upper()} reduction").paper)
    return out


#: Every paper experiment as a preset, by key.
PRESETS: dict[str, ExperimentPreset] = _presets()


@dataclass(frozen=True)
class CalibratedParameters:
    """The parameters fitted to the paper's numbers (the report's calibration, same seed).

    Parameters
    ----------
    eq22_damping : float
        Passive damping b in the simplified model, eq. (22), N·s/m (fitted to 28 % at 0.74 Hz).
    sim_damping : float
        Passive damping b of the osu line in the simulator, N·s/m (fitted to 28 % at cell A).
    active_kp : float
        OSU active dancer PI gain Kp, m/s per N (fitted to 75 % at cell A).
    active_ki : float
        Its Ki = 10 1/s · Kp (assumed ratio), m/s per (N·s).
    seed : int
        The seed of the fits.
    """

    eq22_damping: float
    sim_damping: float
    active_kp: float
    active_ki: float
    seed: int


@functools.lru_cache(maxsize=8)
def calibrated_parameters(seed: int = 0, quick: bool = False) -> CalibratedParameters:
    """The calibrated parameters (cached per seed).

    Parameters
    ----------
    seed : int
        Master seed (the report's ``--seed``).
    quick : bool
        The quick run's shorter fits.

    Returns
    -------
    CalibratedParameters
    """
    from webtension.experiments import calibration
    from webtension.model.presets import osu_section

    ctx = RunContext(seed=seed, quick=quick)
    run56 = ENDLESS_RUNS[0]
    target = paper_number(run56.key, "passive reduction").value
    assert target is not None
    b22 = calibration.fit_passive_damping(osu_section(speed=run56.speed), run56.fundamental_hz,
                                          target)
    b_sim, _, _ = calibration.fit_simulator_passive_damping(ctx)
    kp, _, _ = calibration.fit_simulator_active_kp(ctx)
    return CalibratedParameters(b22, b_sim, kp, calibration.ACTIVE_KI_OVER_KP * kp, seed)


def preset_parameters(key: str, *, seed: int = 0) -> dict[str, Any]:
    """What a front end sets for an experiment: line, speed, tension, dancer and its gains.

    Parameters
    ----------
    key : str
        A key of :data:`PRESETS`.
    seed : int
        Seed of the calibration.

    Returns
    -------
    dict
        ``line``, ``speed_m_s``, ``tension_N``, ``dancer``, ``controller``, and for the OSU
        passive dancer ``mass_kg``, ``spring_N_m``, ``damping_eq22_N_s_m`` (the paper's linear
        model) and ``damping_sim_N_s_m`` (the simulator); for the OSU PI ``kp``, ``ki``; for
        the Fife controllers ``design`` (they are designed per point: see
        :func:`experiment_number`).

    Raises
    ------
    ParameterError
        For an unknown key.
    """
    preset = _preset(key)
    out: dict[str, Any] = {"line": preset.line, "speed_m_s": preset.speed_m_s,
                           "tension_N": preset.tension_N, "dancer": preset.dancer,
                           "controller": preset.controller, "paper": preset.paper}
    if preset.line == "osu":
        cal = calibrated_parameters(seed)
        if preset.dancer == "passive":
            from webtension.model.presets import osu_section

            dancer = osu_section().dancer
            assert dancer is not None
            out.update(mass_kg=dancer.mass, spring_N_m=dancer.spring,
                       damping_eq22_N_s_m=cal.eq22_damping, damping_sim_N_s_m=cal.sim_damping)
        else:
            out.update(kp=cal.active_kp, ki=cal.active_ki)
    else:
        out["design"] = ("retuned at the point to Ms <= 1.6 on the linearized fife line "
                         "(webtension.experiments.standard)")
    return out


@dataclass(frozen=True)
class ExperimentNumber:
    """An experiment's number, from the simulator and from the linear model.

    Parameters
    ----------
    key : str
        The preset.
    simulated_percent : float
        Reduction in the nonlinear simulator (the report's number; NaN when not a working
        loop).
    linear_percent : float
        Reduction in the linear model named by ``linear_model``.
    linear_model : str
        Which linear model (eq. 22 for the passive dancer, the linearized line for a PI/IMC).
    working : bool
        Whether the simulated run was a working loop.
    events : list of str
        Why not.
    paper : float or str
        The paper's number.
    parameters : dict
        :func:`preset_parameters`.
    """

    key: str
    simulated_percent: float
    linear_percent: float
    linear_model: str
    working: bool
    events: list[str] = field(default_factory=list)
    paper: float | str = ""
    parameters: dict[str, Any] = field(default_factory=dict)


def _preset(key: str) -> ExperimentPreset:
    if key not in PRESETS:
        raise ParameterError("preset", key, f"one of {', '.join(sorted(PRESETS))}")
    return PRESETS[key]


def experiment_number(key: str, *, seed: int = 0, quick: bool = False) -> ExperimentNumber:
    """The experiment's number, computed as the report computes it.

    Parameters
    ----------
    key : str
        A key of :data:`PRESETS`.
    seed : int
        The report's seed.
    quick : bool
        The quick run's durations.

    Returns
    -------
    ExperimentNumber

    Raises
    ------
    ParameterError
        For an unknown key.
    """
    preset = _preset(key)
    ctx = RunContext(seed=seed, quick=quick)
    params = preset_parameters(key, seed=seed)
    if preset.line == "osu":
        from webtension.experiments import endless
        from webtension.model.presets import osu_section
        from webtension.model.simplified_passive import attenuation_ratio

        spec = next(r for r in ENDLESS_RUNS if r.key == preset.experiment)
        cal = calibrated_parameters(seed, quick)
        data = endless.run_speed(ctx, spec, damping=cal.sim_damping, kp=cal.active_kp)
        verdict = data["assessment"][preset.dancer]
        simulated = data["reduction"][preset.dancer]["A"]
        if preset.dancer == "passive":
            section = osu_section(speed=spec.speed)
            dancer = section.dancer
            assert dancer is not None
            section = section.replace(dancer=type(dancer)(mass=dancer.mass,
                                                          spring=dancer.spring,
                                                          damping=cal.eq22_damping))
            linear = 100.0 * (1.0 - float(attenuation_ratio([spec.fundamental_hz],
                                                             section)[0]))
            model = "paper's simplified model, eq. (22), calibrated b"
        else:
            from webtension.experiments import simtools

            line = simtools.load("osu").with_settings(speed=spec.speed)
            plant = line_plant(line)
            loop = analyze_loop(pi_transfer_function(cal.active_kp, cal.active_ki, 1e-3),
                                plant.system, freq_hz=[data["fundamental_hz"]],
                                time_scale_s=plant.time_scale_s)
            linear = float(loop.reduction_percent[0])
            model = "linearized osu line, |S| at load cell B (webtension analyze loop)"
        return ExperimentNumber(key, simulated, linear, model, verdict.working,
                                list(verdict.events), preset.paper, params)
    from webtension.experiments import fife, standard

    line = fife.fife_line(speed=preset.speed_m_s, tension=preset.tension_N)
    point = fife.run_point(ctx, line, stream=preset.experiment)
    name = preset.controller or "pi"
    design = standard.LinearDesign.of_line(line)
    linear = (design.reduction_percent(point.designs[name], point.estimate_hz)
              if name != "stc" and point.designs[name].feasible else math.nan)
    return ExperimentNumber(key, point.reduction[name], linear,
                            "linearized fife line, |S| at the estimated fundamental"
                            if name != "stc" else "none (the STC is adaptive)",
                            point.working(name), point.events(name), preset.paper,
                            {**params, "design": point.designs[name].describe(),
                             "estimated_hz": float(np.round(point.estimate_hz, 6))})


#: Preset key -> (conclusion of ``summary.json``, metric of its ``metrics``, what the
#: ensemble's number is): the study engine's numbers a preset shows beside its headline.
#: The calibrated OSU PI is a calibration and never enters the ensemble: its preset shows
#: the PI designed once on the nominal line and run on every sample, labelled so. No
#: ensemble metric is the PI at 200 fpm (conclusion 4 runs 3 and 30 Hz actuators there).
ENSEMBLE_METRICS: dict[str, tuple[str, str, str]] = {
    "osu-56fpm-passive": (
        "passive-low-frequency", "passive_56_percent",
        "the passive dancer of every kept OSU sample (kept only within 28 ± 8 % here: the "
        "consistency stage)"),
    "osu-200fpm-passive": ("passive-low-frequency", "passive_200_percent",
                           "the passive dancer of every kept OSU sample"),
    "osu-56fpm-active-pi": (
        "load-cell", "active_56_nominal_design_percent",
        "a PI designed once to Ms ≤ 1.6 on the nominal line and run on every kept sample "
        "(not the calibrated gain: a calibration never enters the ensemble)"),
}


def report_row(key: str) -> dict[str, str]:
    """The ``summary.json`` comparison row an experiment's preset reproduces.

    Parameters
    ----------
    key : str
        A key of :data:`PRESETS`.

    Returns
    -------
    dict
        ``experiment``, ``quantity`` and ``model`` of the row (``model`` tells the
        simulator's row from the linear model's of the same quantity).

    Raises
    ------
    ParameterError
        For an unknown key.

    Examples
    --------
    >>> report_row("osu-56fpm-active-pi")["quantity"]
    'active reduction'
    """
    preset = _preset(key)
    if preset.line == "osu":
        return {"experiment": preset.experiment, "quantity": f"{preset.dancer} reduction",
                "model": "simulator, cell A"}
    return {"experiment": preset.experiment,
            "quantity": f"{(preset.controller or 'pi').upper()} reduction",
            "model": "simulator"}


def _row(summary: dict[str, Any], wanted: dict[str, str]) -> dict[str, Any] | None:
    for row in summary.get("comparisons", []):
        if isinstance(row, dict) and all(row.get(k) == v for k, v in wanted.items()):
            return row
    return None


def _ensemble(key: str, summary: dict[str, Any] | None) -> tuple[dict[str, Any] | None, str]:
    if key not in ENSEMBLE_METRICS:
        return None, "the study engine runs no sample of this experiment"
    conclusion, metric, label = ENSEMBLE_METRICS[key]
    if summary is None:
        return None, ("no report read: run `webtension reproduce --out DIR` and start "
                      "`webtension app --report DIR`")
    entry = next((c for c in summary.get("conclusions", []) if isinstance(c, dict)
                  and c.get("conclusion") == conclusion), None)
    value = ((entry or {}).get("metrics") or {}).get(metric)
    if not isinstance(value, dict) or value.get("median") is None:
        return None, f"the report has no ensemble number {metric} (conclusion {conclusion})"
    return {"median": value["median"], "interval": value["interval"],
            "n_samples": value.get("n_samples"), "conclusion": conclusion, "metric": metric,
            "label": label, "indicative": bool((entry or {}).get("indicative"))}, ""


def preset_reading(key: str, summary: dict[str, Any] | None = None, *, seed: int = 0,
                   quick: bool = False) -> dict[str, Any]:
    """What the page shows for an experiment's preset: the report's numbers, labelled.

    The headline ``reduction_percent`` is the simulated-on-the-line number of the report: the
    ``simulated`` of the ``summary.json`` row named by ``comparison`` when a summary is
    given, else :func:`experiment_number` (the report's code path, same seed). The linear
    model's number is ``linear`` (labelled), the ensemble's median and 90 % range over the
    kept samples ``ensemble`` (from the summary's ``conclusions[].metrics``; None without a
    summary or where the engine runs no such sample, ``ensemble_note`` says which).

    Parameters
    ----------
    key : str
        A key of :data:`PRESETS`.
    summary : dict, optional
        A ``summary.json`` of ``webtension reproduce``.
    seed : int
        The report's seed (for the computed numbers).
    quick : bool
        The quick run's durations (for the computed numbers).

    Returns
    -------
    dict
        ``key``, ``title``, ``paper``, ``reduction_percent`` (None: not a working loop),
        ``working``, ``comparison`` (``experiment``, ``quantity``, ``model``), ``source``
        (``"report"`` or ``"computed"``), ``computed_percent`` (:func:`experiment_number`'s
        simulated number), ``linear`` (``percent``, ``model``), ``ensemble``,
        ``ensemble_note``.

    Raises
    ------
    ParameterError
        For an unknown key.

    See Also
    --------
    experiment_number : the computed numbers.
    """
    preset = _preset(key)
    number = experiment_number(key, seed=seed, quick=quick)
    comparison = report_row(key)
    computed = (number.simulated_percent if number.working
                and math.isfinite(number.simulated_percent) else None)
    headline, working, source = computed, number.working, "computed"
    row = _row(summary, comparison) if summary is not None else None
    if row is not None:
        simulated = row.get("simulated")
        headline = float(simulated) if isinstance(simulated, (int, float)) else None
        working, source = bool(row.get("working", headline is not None)), "report"
    ensemble, note = _ensemble(key, summary)
    linear = number.linear_percent
    return {"key": key, "title": preset.title, "paper": preset.paper,
            "reduction_percent": headline, "working": working, "comparison": comparison,
            "source": source, "computed_percent": computed,
            "linear": {"percent": linear if math.isfinite(linear) else None,
                       "model": number.linear_model},
            "ensemble": ensemble, "ensemble_note": note}
