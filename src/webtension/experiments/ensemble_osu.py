"""One sample of the OSU endless platform: the consistency stage and conclusions 1, 3, 4, 5.

:func:`evaluate` is the study engine's per-sample function for the OSU line (the tests of
``docs/reproduction.md``, "The tests of the five conclusions"). Every controller is designed
once on the sample's own linearized line to Ms ≤ 1.6 and run once: no retries; a loop that is
not a working loop counts as 0 % reduction (or the locked tolerance). Every configuration of
a sample runs with the same noise seed.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from webtension.analysis import spectrum
from webtension.control.pi import PaperPI
from webtension.design.study import SampleOutcome
from webtension.experiments import simtools, standard
from webtension.experiments.ensemble_lines import osu_sample

__all__ = [
    "CAPACITY_FACTORS",
    "CELL_BANDWIDTHS_HZ",
    "OSU_TESTS",
    "PASSIVE_TARGET",
    "RATIOS",
    "SPEED_200",
    "SPEED_56",
    "TEST_BANDWIDTHS_HZ",
    "evaluate",
    "nominal_pi",
]

#: Web speeds of Figs. 11 and 12, m/s (56 and 200 fpm).
SPEED_56, SPEED_200 = 0.284, 1.016
#: The paper's passive reduction at 56 fpm and the tolerance a sample must meet, %.
PASSIVE_TARGET = (28.0, 8.0)
#: Conclusion 3: the L2/L1 ratios compared at a fixed loop length.
RATIOS = (1.0, 3.0)
#: Conclusion 4: actuator bandwidths (Hz) and force capacities (× the demanded peak).
TEST_BANDWIDTHS_HZ = (3.0, 30.0)
CAPACITY_FACTORS = (0.5, 1.0, 2.0)
#: Conclusion 5: the controller's load-cell bandwidths compared, Hz.
CELL_BANDWIDTHS_HZ = (2.0, 50.0)
#: The tests this module decides.
OSU_TESTS = ("passive-low-frequency", "span-constraint", "span-constraint-x-terms",
             "actuator-bandwidth", "load-cell")


def _durations(quick: bool, speed: float) -> tuple[float, float]:
    if speed < 0.5:
        return (10.0, 3.0) if quick else (20.0, 5.0)
    return (8.0, 3.0) if quick else (12.0, 4.0)


@dataclasses.dataclass
class _Reference:
    """A locked run: whether the line works before any controller acts, and what it swings."""

    working: bool
    fundamental_hz: float
    amplitude: float
    p2p_percent: float
    column: str
    start: float


def _locked(line: Any, seed: int, quick: bool) -> _Reference:
    names = simtools.endless_names(line)
    duration, start = _durations(quick, line.settings.speed)
    run = simtools.run_line(line.with_locked(), None, duration=duration, seed=seed)
    column = names.column("a")
    _, x, fs = run.signal(column, start=start)
    f0 = float(spectrum.analyze(x, fs, n_harmonics=1).fundamental_hz)
    p2p = 100.0 * float(np.ptp(x)) / float(line.settings.tension)
    return _Reference(run.ok, f0, simtools.amplitude(x, fs, f0), p2p, column, start)


def _reduction(ref: _Reference, run: simtools.Run | None) -> float:
    """Reduction at the fundamental, %; 0 for a loop that is not working (the standard)."""
    if run is None or not run.ok:
        return 0.0
    _, x, fs = run.signal(ref.column, start=ref.start)
    return 100.0 * (1.0 - simtools.amplitude(x, fs, ref.fundamental_hz) / ref.amplitude)


def _p2p(ref: _Reference, run: simtools.Run | None, tension: float) -> float:
    """Peak-to-peak tension at load cell A, % of the reference; the locked one if failed."""
    if run is None or not run.ok:
        return ref.p2p_percent
    _, x, _ = run.signal(ref.column, start=ref.start)
    return 100.0 * float(np.ptp(x)) / tension


def _active(line: Any) -> Any:
    return line.with_locked(simtools.endless_names(line).passive)


def _designed_run(line: Any, seed: int, quick: bool) -> tuple[simtools.Run | None,
                                                              standard.Design]:
    design = standard.LinearDesign.of_line(line).tune_pi()
    if not design.feasible:
        return None, design
    duration, _ = _durations(quick, line.settings.speed)
    return simtools.run_line(line, standard.build(design), duration=duration, seed=seed), design


def nominal_pi(params: Mapping[str, float]) -> tuple[float, float]:
    """The PI designed once on the nominal line (56 fpm, 50 Hz cell), (kp, ki).

    Parameters
    ----------
    params : mapping
        The nominal sample.

    Returns
    -------
    (float, float)
    """
    line = _active(osu_sample(params, speed=SPEED_56))
    names = simtools.endless_names(line)
    line = simtools.with_load_cell(line, names.cell_b, bandwidth=CELL_BANDWIDTHS_HZ[1])
    design = standard.LinearDesign.of_line(line).tune_pi()
    return (design.kp, design.ki) if design.feasible else (math.nan, math.nan)


def _passive_test(params: Mapping[str, float], seed: int, quick: bool, p56: float,
                  out: SampleOutcome) -> None:
    line = osu_sample(params, speed=SPEED_200, seed=seed)
    ref = _locked(line, seed, quick)
    duration, _ = _durations(quick, SPEED_200)
    names = simtools.endless_names(line)
    run = simtools.run_line(line.with_locked(names.active), None, duration=duration, seed=seed)
    p200 = _reduction(ref, run)
    out.metrics.update(passive_200_percent=p200, locked_200_p2p_percent=ref.p2p_percent)
    out.untestable["passive-low-frequency"] = not ref.working
    out.margins["passive-low-frequency"] = min(10.0 - p200, p56 - p200 - 10.0)


def _load_cell_test(params: Mapping[str, float], seed: int, quick: bool, ref: _Reference,
                    nominal: tuple[float, float] | None, out: SampleOutcome) -> None:
    base = _active(osu_sample(params, speed=SPEED_56, seed=seed))
    names = simtools.endless_names(base)
    red = {}
    for bw in CELL_BANDWIDTHS_HZ:
        line = simtools.with_load_cell(base, names.cell_b, bandwidth=bw)
        run, design = _designed_run(line, seed, quick)
        red[bw] = _reduction(ref, run)
        out.metrics[f"active_56_cell{bw:g}hz_percent"] = red[bw]
        out.metrics[f"active_56_cell{bw:g}hz_kp"] = design.kp if design.feasible else math.nan
    if nominal is not None and all(math.isfinite(g) for g in nominal):
        line = simtools.with_load_cell(base, names.cell_b, bandwidth=CELL_BANDWIDTHS_HZ[1])
        duration, _ = _durations(quick, SPEED_56)
        run = simtools.run_line(line, PaperPI(kp=nominal[0], ki=nominal[1],
                                              sample_period=standard.SAMPLE_PERIOD),
                                duration=duration, seed=seed)
        out.metrics["active_56_nominal_design_percent"] = _reduction(ref, run)
    out.untestable["load-cell"] = not ref.working
    out.margins["load-cell"] = abs(red[CELL_BANDWIDTHS_HZ[1]] - red[CELL_BANDWIDTHS_HZ[0]]) - 5.0


def _span_test(params: Mapping[str, float], seed: int, quick: bool, out: SampleOutcome,
               tests: tuple[str, ...]) -> None:
    """Conclusion 3 on one sample, and its companion with the paper's X terms on in the
    simulator (docs/reproduction.md: "model disagreement"), whichever ``tests`` asks for.

    Both share each ratio's locked reference: with every dancer held the X terms are zero
    (tests/test_xterms.py), so the locked run is the same in both models.
    """
    models = [(test, tag, x_terms) for test, tag, x_terms in
              (("span-constraint", "", False), ("span-constraint-x-terms", "_xterms", True))
              if test in tests]
    total = float(params["active_loop_length"])
    red: dict[str, dict[float, float]] = {test: {} for test, _, _ in models}
    working = True
    for ratio in RATIOS:
        line = osu_sample(params, speed=SPEED_56, seed=seed)
        names = simtools.endless_names(line)
        l1 = total / (1.0 + ratio)
        line = simtools.with_span_length(simtools.with_span_length(
            line, names.l1_span, l1), names.l2_span, total - l1)
        ref = _locked(line, seed, quick)
        working = working and ref.working
        for test, tag, x_terms in models:
            run, _ = _designed_run(_active(line.with_settings(x_terms=x_terms)), seed, quick)
            red[test][ratio] = _reduction(ref, run)
            out.metrics[f"active_56_ratio{ratio:g}{tag}_percent"] = red[test][ratio]
    for test, _, _ in models:
        out.untestable[test] = not working
        # The constraint can only show where the loop attenuates at L2/L1 = 1: a loop that
        # amplifies at both ratios (red(1) = -17 %, red(3) = -17 %) would otherwise "hold".
        r = red[test]
        out.margins[test] = min(r[RATIOS[0]], 0.5 * r[RATIOS[0]] - r[RATIOS[1]])


def _force_demand(run: simtools.Run, actuator: str) -> tuple[float, float]:
    """(static, peak dynamic) actuator force of a run, N: the median and max |F − median|."""
    column = f"{actuator}.actuator_force_N"
    if column not in run.result.columns:
        return math.nan, math.nan
    force = np.asarray(run.result[column], dtype=float)
    static = float(np.median(force))
    return static, float(np.max(np.abs(force - static)))


def _actuator_test(params: Mapping[str, float], seed: int, quick: bool, out: SampleOutcome
                   ) -> None:
    line = osu_sample(params, speed=SPEED_200, seed=seed)
    ref = _locked(line, seed, quick)
    names = simtools.endless_names(line)
    tension = float(line.settings.tension)
    duration, _ = _durations(quick, SPEED_200)
    p2p: dict[tuple[float, float], float] = {}
    for bw in TEST_BANDWIDTHS_HZ:
        free = simtools.with_actuator(_active(line), names.active, bandwidth=bw,
                                      max_force=math.inf)
        run, design = _designed_run(free, seed, quick)
        static, peak = (_force_demand(run, names.active) if run is not None and run.ok
                        else (math.nan, math.nan))
        out.metrics[f"actuator_{bw:g}hz_peak_force_N"] = peak
        for factor in CAPACITY_FACTORS:
            if not math.isfinite(peak):
                p2p[(bw, factor)] = ref.p2p_percent  # no working design: the locked swing
                continue
            # The capacity holds the web's static load plus factor × the dynamic peak the
            # unconstrained design demanded (0.5 × the total could not even hold the web).
            limited = simtools.with_actuator(free, names.active,
                                             max_force=static + factor * peak)
            capped = simtools.run_line(limited, standard.build(design), duration=duration,
                                       seed=seed)
            p2p[(bw, factor)] = _p2p(ref, capped, tension)
        for factor in CAPACITY_FACTORS:
            out.metrics[f"actuator_{bw:g}hz_{factor:g}F_p2p_percent"] = p2p[(bw, factor)]
    slow, fast = TEST_BANDWIDTHS_HZ
    low, high = CAPACITY_FACTORS[0], CAPACITY_FACTORS[-1]
    bandwidth = 0.8 - p2p[(fast, high)] / max(p2p[(slow, high)], 1e-9)
    capacity = p2p[(fast, low)] / max(p2p[(fast, high)], 1e-9) - 1.2
    out.metrics.update(actuator_bandwidth_margin=bandwidth, actuator_capacity_margin=capacity)
    out.untestable["actuator-bandwidth"] = not ref.working
    out.margins["actuator-bandwidth"] = min(bandwidth, capacity)


def evaluate(params: Mapping[str, float], noise_seed: int, *, quick: bool = False,
             nominal: tuple[float, float] | None = None,
             tests: tuple[str, ...] = OSU_TESTS) -> SampleOutcome:
    """The consistency stage and the OSU tests on one sample.

    Parameters
    ----------
    params : mapping
        One sample of :data:`webtension.experiments.ensemble_lines.OSU_PRIORS` (SI).
    noise_seed : int
        Noise seed of every run of the sample.
    quick : bool
        Shorter runs.
    nominal : (float, float), optional
        The PI designed on the nominal line (:func:`nominal_pi`), run on the sample beside
        the retuned one.
    tests : tuple of str
        The tests to evaluate (a subset of :data:`OSU_TESTS`).

    Returns
    -------
    SampleOutcome
        ``kept`` is the consistency stage (passive reduction at 56 fpm within 28 ± 8 %).
    """
    out = SampleOutcome()
    line = osu_sample(params, speed=SPEED_56, seed=noise_seed)
    ref = _locked(line, noise_seed, quick)
    if not ref.working:  # fails the working band before any controller acts
        out.untestable = dict.fromkeys(tests, True)
        return out
    duration, _ = _durations(quick, SPEED_56)
    names = simtools.endless_names(line)
    passive = simtools.run_line(line.with_locked(names.active), None, duration=duration,
                                seed=noise_seed)
    p56 = _reduction(ref, passive)
    out.metrics.update(passive_56_percent=p56, locked_56_p2p_percent=ref.p2p_percent,
                       locked_56_amplitude_N=ref.amplitude)
    out.kept = bool(passive.ok and abs(p56 - PASSIVE_TARGET[0]) <= PASSIVE_TARGET[1])
    if not out.kept:
        return out
    if "passive-low-frequency" in tests:
        _passive_test(params, noise_seed, quick, p56, out)
    if "load-cell" in tests:
        _load_cell_test(params, noise_seed, quick, ref, nominal, out)
    if "span-constraint" in tests or "span-constraint-x-terms" in tests:
        _span_test(params, noise_seed, quick, out, tests)
    if "actuator-bandwidth" in tests:
        _actuator_test(params, noise_seed, quick, out)
    return out
