"""The OSU endless platform, Figs. 11 and 12: both dancers locked, passive only, active only.

The built-in ``osu`` line of the simulator (webtension.sim, H2) at 56 fpm (0.284 m/s) and
200 fpm (1.016 m/s); the disturbance is its out-of-round roller (circumference 0.38 m), whose
fundamental follows the speed. Three configurations, as in the paper:

(a) both dancers locked; (b) the active dancer locked, the passive dancer free (its damping
calibrated, :mod:`~webtension.experiments.calibration`); (c) the passive dancer locked, the
active dancer under the paper's PI (eq. 24; gain calibrated at 56 fpm) on load cell B.

The paper's figure of merit is the FFT amplitude of the tension at load cell A at the
fundamental: reduction = 100 (1 − A_dancer / A_locked), read at the fundamental found in the
locked run (webtension.analysis.spectrum, H6). Load cell B is reported too.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd

from webtension.analysis import spectrum
from webtension.control.pi import PaperPI
from webtension.experiments import simtools
from webtension.experiments.calibration import ACTIVE_KI_OVER_KP, osu_endless_runs
from webtension.experiments.context import RunContext
from webtension.experiments.definitions import ENDLESS_RUNS, EndlessRun, paper_number
from webtension.experiments.results import Assumption, Comparison, ExperimentResult, FigureOutput
from webtension.report.figures import figure_png, new_figure

__all__ = ["CONFIGURATIONS", "run", "run_speed"]

#: The three configurations of Figs. 11 and 12, in the paper's order.
CONFIGURATIONS: tuple[str, ...] = ("locked", "passive", "active")

_LABELS = {"locked": "(a) both dancers locked", "passive": "(b) passive dancer only",
           "active": "(c) active dancer only"}
_MODEL = "simulator"


def run_speed(ctx: RunContext, spec: EndlessRun, *, damping: float, kp: float
              ) -> dict[str, Any]:
    """The three configurations at one speed.

    Parameters
    ----------
    ctx : RunContext
        Run settings.
    spec : EndlessRun
        The paper's run (speed, fundamental).
    damping : float
        Passive dancer damping, N·s/m.
    kp : float
        Active dancer PI gain Kp, m/s per N (Ki = 10 1/s · Kp).

    Returns
    -------
    dict
        ``traces`` (DataFrame), ``spectra`` (DataFrame), ``fundamental_hz``, ``reduction``
        (config -> {"A": %, "B": %}; NaN for a run that is not a working loop),
        ``assessment`` (config -> LoopAssessment).
    """
    duration, start = osu_endless_runs(ctx)
    base = simtools.load("osu").with_settings(speed=spec.speed)
    names = simtools.endless_names(base)
    seed = ctx.stream_seed(spec.key)
    lines = {"locked": (base.with_locked(), None),
             "passive": (simtools.with_dancer(base, names.passive, damping=damping)
                         .with_locked(names.active), None),
             "active": (base.with_locked(names.passive),
                        PaperPI(kp=kp, ki=ACTIVE_KI_OVER_KP * kp, sample_period=1e-3))}
    traces: dict[str, Any] = {}
    spectra: dict[str, Any] = {}
    signals: dict[str, dict[str, np.ndarray]] = {}
    assessment: dict[str, Any] = {}
    fs = math.nan
    for config in CONFIGURATIONS:
        ctx.say(f"{spec.speed_fpm:g} fpm, {_LABELS[config]}")
        line, controller = lines[config]
        run = simtools.run_line(line, controller, duration=duration, seed=seed)
        assessment[config] = run.assessment
        time, a_values, fs = run.signal(names.column("a"), start=start)
        _, b_values, _ = run.signal(names.column("b"), start=start)
        signals[config] = {"A": a_values, "B": b_values}
        traces["time_s"] = time
        traces[f"{config}_lcA_N"] = a_values
        traces[f"{config}_lcB_N"] = b_values
        spec_a = spectrum.amplitude_spectrum(a_values - a_values.mean(), fs)
        spectra["freq_hz"] = spec_a.freq_hz
        spectra[f"{config}_lcA_amplitude_N"] = spec_a.amplitude
    found = spectrum.analyze(signals["locked"]["A"], fs, n_harmonics=1)
    f0 = float(found.fundamental_hz)
    reduction: dict[str, dict[str, float]] = {}
    for config in ("passive", "active"):
        reduction[config] = {}
        for cell in ("A", "B"):
            ref = simtools.amplitude(signals["locked"][cell], fs, f0)
            amp = simtools.amplitude(signals[config][cell], fs, f0)
            reduction[config][cell] = (100.0 * (1.0 - amp / ref)
                                       if assessment[config].working else math.nan)
    n = min(len(v) for v in traces.values())
    frame = pd.DataFrame({k: np.asarray(v)[:n] for k, v in traces.items()})
    spec_frame = pd.DataFrame(spectra)
    spec_frame = spec_frame[spec_frame["freq_hz"] <= 20.0].reset_index(drop=True)
    return {"traces": frame, "spectra": spec_frame, "fundamental_hz": f0,
            "reduction": reduction, "assessment": assessment,
            "amplitude_locked": simtools.amplitude(signals["locked"]["A"], fs, f0)}


def _figure(spec: EndlessRun, data: dict[str, Any], number: int) -> FigureOutput:
    fig, axes = new_figure(3, 2, width=8.5, height=7.2)
    traces, spectra = data["traces"], data["spectra"]
    t = traces["time_s"]
    shown = spectra["freq_hz"] >= 0.5 * data["fundamental_hz"]  # not the DC bin
    top = max(float(spectra[f"{c}_lcA_amplitude_N"][shown].max())
              for c in CONFIGURATIONS) * 1.15
    low = min(float(traces[f"{c}_lcA_N"].min()) for c in CONFIGURATIONS)
    high = max(float(traces[f"{c}_lcA_N"].max()) for c in CONFIGURATIONS)
    pad = 0.05 * (high - low) if high > low else 0.5
    for row, config in enumerate(CONFIGURATIONS):
        ax_t, ax_f = axes[row, 0], axes[row, 1]
        ax_t.plot(t, traces[f"{config}_lcA_N"], lw=0.7)
        ax_t.set_ylim(low - pad, high + pad)  # one scale for the three, as in the paper
        ax_t.set_ylabel("tension (N)")
        ax_t.set_title(_LABELS[config], fontsize=9)
        ax_f.plot(spectra["freq_hz"], spectra[f"{config}_lcA_amplitude_N"], lw=0.9)
        ax_f.axvline(data["fundamental_hz"], color="0.6", lw=0.7, ls=":")
        ax_f.set_ylim(0.0, top)
        ax_f.set_xlim(0.0, 5.0 * data["fundamental_hz"])  # the disturbance and 4 harmonics
        ax_f.set_ylabel("amplitude (N)")
        if config != "locked":
            red = data["reduction"][config]["A"]
            verdict = data["assessment"][config]
            ax_f.set_title(f"reduction at {data['fundamental_hz']:.2f} Hz: {red:.0f} %"
                           if verdict.working else
                           f"not a working loop: {verdict.summary(1)}", fontsize=9)
        for ax in (ax_t, ax_f):
            ax.grid(True, alpha=0.3)
    axes[2, 0].set_xlabel("time (s)")
    axes[2, 1].set_xlabel("frequency (Hz)")
    fig.suptitle(f"Load cell A, endless platform, {spec.speed:g} m/s ({spec.speed_fpm:g} fpm): "
                 f"like the paper's Fig. {number}", fontsize=10)
    return FigureOutput(
        f"fig{number}_endless_{spec.speed_fpm:g}fpm",
        f"Fig. {number}: tension at load cell A and the FFT of its deviation, "
        f"{spec.speed_fpm:g} fpm",
        f"Simulated tension at load cell A (left) and the amplitude spectrum of its deviation "
        f"from the mean (right, zoomed to the fundamental and its first four harmonics) for "
        f"the three configurations of the paper, {spec.speed:g} m/s. "
        f"The paper's fundamental: {spec.fundamental_hz:g} Hz; simulated: "
        f"{data['fundamental_hz']:.3f} Hz. CSV: the traces; the spectra are in "
        f"fig{number}_spectra.csv.", figure_png(fig), data["traces"])


def run(ctx: RunContext, done: dict[str, ExperimentResult]) -> ExperimentResult:
    """Figs. 11 and 12 in the simulator.

    Parameters
    ----------
    ctx : RunContext
        Run settings.
    done : dict
        Earlier results (the calibrated damping and gain from ``done["calibration"]``).

    Returns
    -------
    ExperimentResult
        Metrics ``passive_56``, ``passive_200``, ``active_56``, ``active_200`` (%).
    """
    calibration = done.get("calibration")
    metrics = calibration.metrics if calibration is not None else {}
    result = ExperimentResult(
        key="endless", title="Endless platform (OSU): Figs. 11 and 12",
        description=(
            "The built-in osu line of the first-principles simulator: an endless loop with a "
            "master nip roller, the out-of-round roller (circumference 0.38 m, so 0.74 Hz at "
            "56 fpm and 2.7 Hz at 200 fpm), the passive dancer, load cell A, the active dancer "
            "(7 Hz electro-mechanical actuator) and load cell B. The paper's reduction is read "
            "from the FFT of load cell A at the fundamental, relative to the locked run."))
    damping = metrics.get("sim_passive_damping")
    kp = metrics.get("sim_active_kp")
    if damping is None or kp is None:
        line = simtools.load("osu")
        passive = simtools.endless_names(line).passive
        damping = float(line.element(passive).dancer.damping) if damping is None else damping
        kp = 1e-3 if kp is None else kp
        result.missing.append("the simulator calibrations did not run: preset damping "
                              f"{damping:g} N·s/m and an uncalibrated Kp = {kp:g} are used")
    result.assumptions.append(Assumption(
        "load cell for the paper's numbers", "load cell A (osu line: span after the passive "
        "dancer)", "the paper: 'Fig. 11 shows the tension measured by load cell A'; load cell "
        "B (after the active dancer, the one the PI reads) is reported beside it"))
    reductions: dict[str, dict[str, dict[str, float]]] = {}
    assessments: dict[str, dict[str, Any]] = {}
    for number, spec in zip((11, 12), ENDLESS_RUNS, strict=True):
        data = run_speed(ctx, spec, damping=damping, kp=kp)
        reductions[spec.key] = data["reduction"]
        result.figures.append(_figure(spec, data, number))
        result.tables[f"fig{number}_spectra"] = data["spectra"]
        key = "56" if spec.speed_fpm == 56.0 else "200"
        for config in ("passive", "active"):
            # A run that is not a working loop counts as no attenuation (0 %).
            working = data["assessment"][config].working
            result.metrics[f"{config}_{key}"] = data["reduction"][config]["A"] if working else 0.0
            result.metrics[f"{config}_{key}_lcB"] = (data["reduction"][config]["B"]
                                                     if working else 0.0)
            result.metrics[f"{config}_{key}_working"] = float(working)
        assessments[spec.key] = data["assessment"]
        bad = {c: a.summary() for c, a in data["assessment"].items()
               if c != "locked" and not a.working}
        if bad:
            result.notes.append(f"{spec.speed_fpm:g} fpm: not a working loop: "
                                  + "; ".join(f"{c}: {e}" for c, e in bad.items()))
        result.comparisons.append(Comparison.against(
            paper_number(spec.key, "fundamental frequency"), data["fundamental_hz"],
            model=_MODEL, role="input", note="an input by construction: speed / "
            "circumference of the out-of-round roller, read back from the locked run's FFT; "
            "not evidence of agreement"))
    active_56 = result.metrics["active_56"]
    for spec in ENDLESS_RUNS:
        key = "56" if spec.speed_fpm == 56.0 else "200"
        for config in ("passive", "active"):
            paper = paper_number(spec.key, f"{config} reduction")
            role = "calibrated" if key == "56" else "prediction"
            note = "fitted to this number (calibration)" if key == "56" else ""
            verdict = assessments[spec.key][config]
            result.comparisons.append(Comparison.against(
                paper, reductions[spec.key][config]["A"], model=_MODEL + ", cell A",
                reference=active_56, note=note, assessment=verdict, role=role))
            result.comparisons.append(Comparison(
                spec.key, f"{config} reduction at load cell B", None,
                reductions[spec.key][config]["B"], "%", model=_MODEL + ", cell B",
                source=paper.source, note="the paper reports load cell A only",
                working=verdict.working, events=tuple(verdict.events)))
    rows = []
    for spec_key, per_config in reductions.items():
        for config, cells in per_config.items():
            rows.append({"experiment": spec_key, "configuration": config,
                         "reduction_lcA_percent": cells["A"],
                         "reduction_lcB_percent": cells["B"]})
    result.tables["endless_reductions"] = pd.DataFrame(rows)
    return result
