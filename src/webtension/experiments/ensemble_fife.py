"""One sample of the Fife line: conclusion 2 under each reading of the paper's 700 fpm.

:func:`evaluate` is the study engine's per-sample function for the Fife line (the test of
``docs/reproduction.md``, conclusion 2). At each point the sample's line runs 10 s with its
dancer held (the open-loop log), the IMC's frequency is estimated from that log, PI, IMC and
STC are designed once on the sample's linearized line to the one standard and each is run once,
switched on at 10 s (no retries; a failed loop counts 0 %). The passive dancer in the active
one's place is a kept OSU sample's dancer, on the same line with the same noise.

The 700 fpm point is a discrete unknown with two readings (:data:`READINGS`): the line's single
0.276 m roller (≈ 12.9 Hz) and the paper's 7.5 Hz (a second 0.467 m roller).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from typing import Any

from webtension.design.study import SampleOutcome
from webtension.experiments import fife, simtools, standard
from webtension.experiments.ensemble_lines import (
    PASSIVE_NAMES,
    fife_sample,
    passive_dancer,
    stable_step,
)

__all__ = ["FIFE_TESTS", "POINTS", "READINGS", "TENSION_N", "compare_point", "evaluate",
           "point_line"]

#: The reference tension of the study (15 lbf), N.
TENSION_N = 66.7
#: 700 fpm, m/s.
SPEED_700 = 3.556
#: Points: name -> (web speed m/s, forced fundamental Hz or None for the line's roller).
POINTS: dict[str, tuple[float, float | None]] = {
    "300fpm": (1.524, None),
    "700fpm-single-roller": (SPEED_700, None),
    "700fpm-paper-7.5Hz": (SPEED_700, 7.5),
}
#: Reading of the 700 fpm point -> the points its test uses.
READINGS: dict[str, tuple[str, ...]] = {
    "single roller (12.9 Hz at 700 fpm)": ("300fpm", "700fpm-single-roller"),
    "paper's 7.5 Hz at 700 fpm (a second roller)": ("300fpm", "700fpm-paper-7.5Hz"),
}
#: The tests, one per reading.
FIFE_TESTS: tuple[str, ...] = tuple(f"active-wider-band [{r}]" for r in READINGS)


def point_line(params: Mapping[str, float], point: str, seed: int = 0) -> Any:
    """The sample's Fife line at a point.

    Parameters
    ----------
    params : mapping
        One sample (SI).
    point : str
        A key of :data:`POINTS`.
    seed : int
        The run's noise seed (the speed drift's).

    Returns
    -------
    webtension.sim.Line
    """
    speed, forced = POINTS[point]
    return fife_sample(params, fife.fife_line(speed=speed, tension=TENSION_N,
                                              fundamental_hz=forced), seed=seed)


def _passive(line: Any, params: Mapping[str, float], seed: int, duration: float,
             before: tuple[float, float]) -> float:
    """The kept OSU dancer in the active one's place: its reduction, % (0 if not working)."""
    osu = simtools.load("osu")
    template = osu.element(simtools.endless_names(osu).passive).dancer
    name = line.control.actuator
    wrap = line.element(name).dancer.wrap
    load = 2.0 * wrap * float(line.control.reference)
    dancer = passive_dancer(template, params, load_N=load, wrap=wrap)
    passive = dataclasses.replace(simtools.replace_element(line, name, dancer=dancer),
                                  control=None)
    run = simtools.run_line(stable_step(passive), duration=duration, seed=seed)
    if not run.ok:
        return 0.0
    f0, a0 = before
    _, x, fs = run.signal(f"{line.control.sensor}.filtered_N",
                          start=fife.SWITCH_ON_S + fife.SETTLE_S)
    return 100.0 * (1.0 - simtools.amplitude(x, fs, f0) / a0)


def compare_point(line: Any, passive: Mapping[str, float], seed: int, quick: bool,
                  out: SampleOutcome, prefix: str) -> tuple[bool, dict[str, float]]:
    """PI, IMC, STC (designed once, run once) and a passive dancer in place, on one line.

    Parameters
    ----------
    line : webtension.sim.Line
        The sampled line (its ``[control]`` loop on an active dancer).
    passive : mapping
        The passive dancer's unknowns (``passive_mass``, ``passive_damping``, ``air_volume``).
    seed : int
        Noise seed of every run.
    quick : bool
        Shorter runs.
    out : SampleOutcome
        Metrics ``<prefix>_<controller>_percent`` and ``<prefix>_frequency_error_percent``
        are added to it.
    prefix : str
        Name of the point in the metrics.

    Returns
    -------
    (bool, dict)
        Whether the line worked with its dancer held (before any controller acts), and the
        reduction per controller and ``passive`` (%, 0 for a loop that is not working).
    """
    sensor = f"{line.control.sensor}.filtered_N"
    duration = 16.0 if quick else 20.0
    held = simtools.run_line(line, duration=fife.SWITCH_ON_S, seed=seed)
    t, x, fs = held.signal(sensor)
    lo, hi = fife.ESTIMATE_WINDOW_S
    estimate = standard.estimate_frequency(x, fs, seconds=hi - lo, start_s=lo,
                                           time0=float(t[0]), fmin=1.0)
    true = line.settings.speed / simtools.disturbance_circumference(line)
    out.metrics[f"{prefix}_frequency_error_percent"] = 100.0 * (estimate - true) / true
    _, x0, _ = held.signal(sensor, start=lo)
    a0 = simtools.amplitude(x0, fs, estimate)
    design = standard.LinearDesign.of_line(line)
    pi = design.tune_pi()
    red: dict[str, float] = {}
    for name, d in (("pi", pi), ("imc", design.tune_imc(estimate)), ("stc", design.tune_stc(pi))):
        run = (simtools.run_line(line, standard.build(d), duration=duration, seed=seed,
                                 switch_on=fife.SWITCH_ON_S) if d.feasible else None)
        r = fife.measure_switch_on(run, sensor) if run is not None and run.ok else 0.0
        red[name] = r if math.isfinite(r) else 0.0
    red["passive"] = _passive(line, passive, seed, duration, (estimate, a0))
    for name, value in red.items():
        out.metrics[f"{prefix}_{name}_percent"] = value
    return held.ok, red


def evaluate(params: Mapping[str, float], noise_seed: int, *,
             passive: Sequence[Mapping[str, float]], quick: bool = False) -> SampleOutcome:
    """Conclusion 2 on one Fife sample, for each reading of the 700 fpm point.

    Parameters
    ----------
    params : mapping
        One sample of :data:`webtension.experiments.ensemble_lines.FIFE_PRIORS` (SI).
    noise_seed : int
        Noise seed of every run of the sample.
    passive : sequence of mapping
        The kept OSU samples' passive dancers; this sample takes number
        ``noise_seed mod len(passive)`` (chosen by the sample, not by the order it runs in).
    quick : bool
        Shorter runs.

    Returns
    -------
    SampleOutcome
    """
    out = SampleOutcome()
    if not passive:
        out.untestable = dict.fromkeys(FIFE_TESTS, True)
        return out
    dancer = passive[noise_seed % len(passive)]
    out.metrics.update({f"passive_dancer_{k}": float(dancer[k]) for k in PASSIVE_NAMES})
    results = {p: compare_point(point_line(params, p, noise_seed), dancer, noise_seed, quick,
                                out, p) for p in POINTS}
    for test, points in zip(FIFE_TESTS, READINGS.values(), strict=True):
        working = all(results[p][0] for p in points)
        margins = [max(results[p][1][c] for c in ("pi", "imc", "stc")) - results[p][1]["passive"]
                   for p in points]
        advanced = [max(results[p][1]["imc"], results[p][1]["stc"]) - results[p][1]["pi"]
                    for p in points]
        out.untestable[test] = not working
        out.margins[test] = min(min(margins) - 10.0, sum(advanced) / len(advanced) - 5.0)
    return out
