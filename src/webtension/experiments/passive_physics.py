"""The passive dancer, physically: which bounded mechanism could give the paper's 28 % and ≈ 0?

The calibration fits one viscous damping b to the 28 % at 0.74 Hz (about 3.6 kN·s/m in the
simulator, 12.7 kN·s/m in eq. 22). That is not a plausible viscous damper on a low-friction
air cylinder: an orifice gives at most about 0.3-3 kN·s/m at 0.74 Hz. What the data fix is the
ratio b / K_eff and the corner frequency f_c = K_eff / (2π b), with K_eff the stiffness the
dancer works against: on the endless platform the loop's 4·EA / L_loop (a dancer stroke x
lengthens the loop by 2x, and each of the two spans it wraps pulls with 2·EA·x / L_loop) plus
its own spring.

This experiment simulates the candidate mechanisms within physical bounds on the osu line
(active dancer locked) at 56 and 200 fpm:

- orifice damping b: 300 and 3 000 N·s/m (the bounds above);
- Coulomb (seal and guide) friction of the dancer carriage: 0, 2 and 5 N (a rolling-diaphragm
  cylinder has well under 1 N; guides add a few N);
- the cylinder's air spring k = γ·p·A²/V (γ = 1.4, p the absolute pressure that carries 2·T,
  A the 5.84 cm bore): trapped volume only (half the stroke plus 1 cm of dead length), and with
  a 1 L reservoir; beside the preset's soft 400 N/m;
- the web's visco-elasticity c = η_v·A: 0 and 30 N·s (a 1 ms retardation time on EA; more
  is a mode the 1 ms step cannot carry).

and reports which combinations give 28 ± 5 % at 0.74 Hz and < 10 % at 2.7 Hz — or that none
does, in which case b is an effective fit.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from typing import Any

import pandas as pd

from webtension.experiments import simtools
from webtension.experiments.calibration import osu_endless_runs
from webtension.experiments.context import RunContext
from webtension.experiments.definitions import ENDLESS_RUNS
from webtension.experiments.results import Assumption, ExperimentResult

__all__ = ["air_spring", "loop_stiffness", "run", "study"]

#: Bore of the Bellofram cylinder (paper), m.
BORE_M = 0.0584
#: Stroke of the Bellofram cylinder (paper), m.
STROKE_M = 0.0457
#: Dead length of the cylinder beyond half the stroke (assumption), m.
DEAD_LENGTH_M = 0.01
#: Atmospheric pressure, Pa.
P_ATM = 101_325.0


def air_spring(load_n: float, *, reservoir_m3: float = 0.0) -> float:
    """Air-spring rate of the cylinder, N/m: ``γ p A² / V`` (adiabatic, γ = 1.4).

    Parameters
    ----------
    load_n : float
        Load the pressure carries (2·T), N.
    reservoir_m3 : float
        Volume connected to the cylinder, m³.

    Returns
    -------
    float

    Examples
    --------
    >>> round(air_spring(73.0) / 1000, 1)
    14.7
    """
    area = math.pi * BORE_M**2 / 4.0
    pressure = P_ATM + load_n / area
    volume = area * (STROKE_M / 2.0 + DEAD_LENGTH_M) + reservoir_m3
    return 1.4 * pressure * area**2 / volume


def loop_stiffness(line: Any) -> float:
    """4·EA / L_loop of an endless line, N/m (the stiffness its dancer works against).

    Parameters
    ----------
    line : webtension.sim.Line
        The endless line.

    Returns
    -------
    float
    """
    return 4.0 * float(line.web.ea) / float(sum(span.length for span in line.spans))


def study(ctx: RunContext) -> pd.DataFrame:
    """Every combination of the candidate mechanisms, at 56 and 200 fpm.

    Parameters
    ----------
    ctx : RunContext
        Run settings (``quick``: fewer combinations).

    Returns
    -------
    pandas.DataFrame
        Columns ``damping_N_s_m``, ``coulomb_N``, ``spring_N_m``, ``spring``,
        ``web_damping_N_s``, ``reduction_56_percent``, ``reduction_200_percent``,
        ``working``, ``reproduces``.
    """
    duration, start = osu_endless_runs(ctx)
    base = simtools.load("osu")
    names = simtools.endless_names(base)
    load = float(base.element(names.passive).dancer.load)
    springs = {"preset 400 N/m": 400.0,
               "air, trapped volume": air_spring(load),
               "air, 1 L reservoir": air_spring(load, reservoir_m3=1e-3)}
    dampings = (300.0, 3000.0)
    coulombs = (0.0, 5.0) if ctx.quick else (0.0, 2.0, 5.0)
    webs = (0.0,) if ctx.quick else (0.0, 30.0)
    if ctx.quick:
        springs = {k: v for k, v in springs.items() if k != "air, 1 L reservoir"}
    locked: dict[tuple[float, float], tuple[Any, float]] = {}
    seed = ctx.stream_seed("passive-physics")
    rows = []
    for web_c in webs:
        for spec in ENDLESS_RUNS:
            line = base.with_settings(speed=spec.speed)
            line = dataclasses.replace(line, web=dataclasses.replace(line.web, damping=web_c))
            run = simtools.run_line(line.with_locked(), duration=duration, seed=seed)
            _, x0, fs = run.signal(names.column("a"), start=start)
            f0 = spec.speed / simtools.disturbance_circumference(line)
            locked[(web_c, spec.speed)] = (line, simtools.amplitude(x0, fs, f0))
        for b, fc, (label, k) in itertools.product(dampings, coulombs, springs.items()):
            ctx.say(f"passive dancer: b {b:g}, Coulomb {fc:g} N, {label}, web c {web_c:g}")
            reductions, ok = [], True
            for spec in ENDLESS_RUNS:
                line, a0 = locked[(web_c, spec.speed)]
                trial = simtools.with_dancer(line, names.passive, damping=b, coulomb=fc,
                                             stiffness=k).with_locked(names.active)
                run = simtools.run_line(trial, duration=duration, seed=seed)
                ok = ok and run.ok
                _, x, fs = run.signal(names.column("a"), start=start)
                f0 = spec.speed / simtools.disturbance_circumference(line)
                reductions.append(100.0 * (1.0 - simtools.amplitude(x, fs, f0) / a0)
                                  if run.ok else math.nan)
            reproduces = bool(ok and abs(reductions[0] - 28.0) <= 5.0 and reductions[1] < 10.0)
            rows.append({"damping_N_s_m": b, "coulomb_N": fc, "spring_N_m": k,
                         "spring": label, "web_damping_N_s": web_c,
                         "reduction_56_percent": reductions[0],
                         "reduction_200_percent": reductions[1], "working": ok,
                         "reproduces": reproduces})
    return pd.DataFrame(rows)


def run(ctx: RunContext, done: dict[str, ExperimentResult]) -> ExperimentResult:
    """The bounded mechanisms, and what the data determine (b/K_eff, the corner frequency).

    Parameters
    ----------
    ctx : RunContext
        Run settings.
    done : dict
        Earlier results (the calibrated simulator damping from ``done["calibration"]``).

    Returns
    -------
    ExperimentResult
        Key ``passive_physics``; metrics ``k_eff_N_m``, ``b_over_k_eff_s``,
        ``corner_hz``, ``reproducing_combinations``.
    """
    result = ExperimentResult(
        key="passive_physics", title="The passive dancer, physically",
        description=__doc__.split("\n\n", 1)[1] if __doc__ else "")
    base = simtools.load("osu")
    names = simtools.endless_names(base)
    dancer = base.element(names.passive).dancer
    calibration = done.get("calibration")
    b_fit = calibration.metrics.get("sim_passive_damping") if calibration else None
    k_eff = loop_stiffness(base) + float(dancer.stiffness)
    result.metrics["k_eff_N_m"] = k_eff
    if b_fit is not None:
        result.metrics["b_over_k_eff_s"] = b_fit / k_eff
        result.metrics["corner_hz"] = k_eff / (2.0 * math.pi * b_fit)
    frame = study(ctx)
    hits = frame[frame["reproduces"]]
    result.metrics["reproducing_combinations"] = float(len(hits))
    result.tables["passive_physics"] = frame
    summary = (f"K_eff = 4·EA/L_loop + k = {k_eff:.4g} N/m"
               + (f"; with the fitted b = {b_fit:.4g} N·s/m: b/K_eff = {b_fit / k_eff:.3g} s, "
                  f"corner frequency K_eff/(2π b) = {k_eff / (2 * math.pi * b_fit):.3g} Hz"
                  if b_fit is not None else "")
               + f". Of {len(frame)} bounded combinations, {len(hits)} reproduce 28 ± 5 % at "
               "0.74 Hz with < 10 % at 2.7 Hz"
               + (": " + "; ".join(f"b {r.damping_N_s_m:g}, Coulomb {r.coulomb_N:g} N, "
                                   f"{r.spring}, web c {r.web_damping_N_s:g}"
                                   for r in hits.itertuples())
                  if len(hits) else ": none does — b is an effective fit, and what the data "
                  "determine is b/K_eff and the corner frequency"))
    result.evidence["passive"] = summary
    result.description += "\n\n" + summary
    result.assumptions.append(Assumption(
        "air spring", f"γ = 1.4, dead length {DEAD_LENGTH_M * 100:g} cm, reservoir 0 or 1 L",
        "the paper gives the bore and stroke only"))
    return result
