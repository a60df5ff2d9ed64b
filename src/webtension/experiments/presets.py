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
    "PRESETS",
    "CalibratedParameters",
    "ExperimentNumber",
    "ExperimentPreset",
    "calibrated_parameters",
    "experiment_number",
    "preset_parameters",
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
