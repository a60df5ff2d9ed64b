"""The Fife unwind/rewind line, Figs. 13 and 14: PI, IMC and STC, the dancer switched on at 10 s.

The built-in ``fife`` line of the simulator: unwind with a tension-PI brake, 17 rollers, the
out-of-round roller, the electro-hydraulic active dancer and the load cell immediately
downstream of it, a pull nip and the rewind. The controllers are the paper's: PI (eq. 24), IMC
(eqs. 26-27) and the direct self-tuning regulator (eqs. 28-32).

Gains. The paper gives none. Every operating point (speed and tension) is designed on its own,
by the one standard of :mod:`webtension.experiments.standard`: the line is linearized there,
the PI and IMC are tuned to Ms ≤ 1.6, the STC's desired pole is put at the PI's crossover, and
the IMC's internal model is at the frequency the project's FFT finds in the first 10 s of the
log (the line before the switch-on), not the simulator's exact value. A design whose nonlinear
run is not a working loop has its gains halved (at most twice); a run that still is not a
working loop yields no reduction and counts as 0 %.

The paper's figure of merit: the FFT amplitude at the fundamental after the switch-on (2 s of
transient left out) against before it (webtension.analysis.spectrum.switch_on_reduction).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from webtension.analysis.spectrum import switch_on_reduction
from webtension.analysis.working_loop import LoopAssessment
from webtension.experiments import simtools, standard
from webtension.experiments.context import RunContext
from webtension.experiments.definitions import (
    FIFE_CONTROLLERS,
    FIFE_RUNS,
    FifeRun,
    paper_number,
)
from webtension.experiments.results import Assumption, Comparison, ExperimentResult, FigureOutput
from webtension.report.figures import figure_png, new_figure

__all__ = [
    "SAMPLE_PERIOD",
    "SECOND_SOURCE",
    "SWITCH_ON_S",
    "Point",
    "fife_line",
    "measure_switch_on",
    "passive_baseline",
    "run",
    "run_point",
]

#: Sample period of every Fife outer loop, s.
SAMPLE_PERIOD = standard.SAMPLE_PERIOD
#: Switch-on time of the active dancer, s ("around 10 s").
SWITCH_ON_S = 10.0
#: Transient after switch-on left out of the FFT, s.
SETTLE_S = 2.0
#: The part of the log before the switch-on the IMC's frequency is estimated from, s.
ESTIMATE_WINDOW_S = (2.0, SWITCH_ON_S)
#: Damping of the lightly damped passive dancer shown beside the baseline, N·s/m (an
#: orifice-sized value; the baseline itself has the simulator's calibrated damping).
LIGHT_DAMPING = 300.0

_MODEL = "simulator"


def fife_line(*, speed: float, tension: float, fundamental_hz: float | None = None) -> Any:
    """The built-in Fife line at a speed and reference tension.

    The tension is set everywhere it appears: the line's operating tension, the unwind
    brake's and the rewind clutch's setpoints, and the dancer loop's reference.

    Parameters
    ----------
    speed : float
        Web speed, m/s.
    tension : float
        Reference tension, N.
    fundamental_hz : float, optional
        Make the out-of-round roller one whose circumference gives this fundamental at
        ``speed`` (its relative runout kept): the *second disturbance source* of the 700 fpm
        runs (:data:`SECOND_SOURCE`). Default: the line's own roller (0.276 m).

    Returns
    -------
    webtension.sim.Line
    """
    line = simtools.load("fife").with_settings(speed=float(speed), tension=float(tension))
    elements = []
    for e in line.elements:
        if e.drive is not None and e.drive.tension is not None:
            e = dataclasses.replace(e, drive=dataclasses.replace(e.drive, tension=float(tension)))
        elements.append(e)
    line = dataclasses.replace(line, elements=tuple(elements))
    if line.control is not None:
        line = dataclasses.replace(line, control=dataclasses.replace(line.control,
                                                                     reference=float(tension)))
    if fundamental_hz is not None:
        ecc = next(e for e in line.elements if e.runout is not None)
        radius = float(speed) / (2.0 * math.pi * float(fundamental_hz))
        runout = dataclasses.replace(ecc.runout, harmonics=tuple(
            (n, a * radius / ecc.radius, phase) for n, a, phase in ecc.runout.harmonics))
        line = simtools.replace_element(line, ecc.name, radius=radius, runout=runout)
    return line


#: The documented assumption behind the 700 fpm runs: the paper's 7.5 Hz at 700 fpm cannot come
#: from the roller that gives 5.5 Hz at 300 fpm (it gives 12.7 Hz there), so at 700 fpm the
#: dominant disturbance is taken to be a second out-of-round roller whose circumference gives
#: the paper's frequency (3.5 m/s / 7.5 Hz = 0.467 m, the same relative runout). The
#: single-roller result is kept beside it as a note.
SECOND_SOURCE = ("a second out-of-round roller at 700 fpm, circumference 0.467 m (3.5 m/s / "
                 "7.5 Hz), the same relative runout as the 0.276 m infeed roll")


@dataclass
class Point:
    """Everything one Fife operating point produced.

    Parameters
    ----------
    estimate_hz : float
        The fundamental found in the log before the switch-on, Hz (the IMC's model).
    true_hz : float
        Speed / circumference of the out-of-round roller, Hz (for the error only).
    reduction : dict
        Controller -> reduction %, NaN when not a working loop.
    runs : dict
        Controller -> simtools.Run (None: no design).
    designs : dict
        Controller -> standard.Design (with the scale used).
    """

    estimate_hz: float
    true_hz: float
    reduction: dict[str, float] = field(default_factory=dict)
    runs: dict[str, Any] = field(default_factory=dict)
    designs: dict[str, standard.Design] = field(default_factory=dict)

    def working(self, name: str) -> bool:
        """Whether controller ``name``'s run was a working loop."""
        run = self.runs.get(name)
        return bool(run is not None and run.ok)

    def events(self, name: str) -> list[str]:
        """Why controller ``name``'s run was not a working loop."""
        run = self.runs.get(name)
        if run is None:
            return [self.designs[name].reason or "no design"]
        return run.event_list


def _duration(ctx: RunContext) -> float:
    return ctx.scale(20.0, 16.0)


def measure_switch_on(run: simtools.Run, column: str, *, frequency_hz: float | None = None
                      ) -> float:
    """The paper's reduction across the switch-on, %.

    Parameters
    ----------
    run : simtools.Run
        A run with the dancer switched on at :data:`SWITCH_ON_S`.
    column : str
        The load-cell column.
    frequency_hz : float, optional
        Fundamental (default: found in the part before the switch-on).

    Returns
    -------
    float
        NaN when the run ended before enough samples after the switch-on.
    """
    time, values, fs = run.signal(column)
    if time[-1] < SWITCH_ON_S + SETTLE_S + 1.0:
        return math.nan
    try:
        return float(switch_on_reduction(values, fs, SWITCH_ON_S, settle_s=SETTLE_S,
                                         t0=float(time[0]), fundamental_hz=frequency_hz))
    except ValueError:
        return math.nan


def run_point(ctx: RunContext, line: Any, *, stream: str) -> Point:
    """Design PI, IMC and STC for ``line`` (the standard) and run each, switched on at 10 s.

    Parameters
    ----------
    ctx : RunContext
        Run settings.
    line : webtension.sim.Line
        The Fife line at the point's speed and tension.
    stream : str
        Random stream name (the same noise for every controller of the point).

    Returns
    -------
    Point
    """
    seed = ctx.stream_seed(stream)
    sensor = f"{line.control.sensor}.filtered_N"
    before = simtools.run_line(line, duration=SWITCH_ON_S, seed=seed)
    t, x, fs = before.signal(sensor)
    estimate = standard.estimate_frequency(
        x, fs, seconds=ESTIMATE_WINDOW_S[1] - ESTIMATE_WINDOW_S[0],
        start_s=ESTIMATE_WINDOW_S[0], time0=float(t[0]), fmin=1.0)
    point = Point(estimate, line.settings.speed / simtools.disturbance_circumference(line))
    design = standard.LinearDesign.of_line(line)
    pi = design.tune_pi()
    for name, d in (("pi", pi), ("imc", design.tune_imc(estimate)),
                    ("stc", design.tune_stc(pi))):
        run, used = standard.run_designed(line, d, duration=_duration(ctx), seed=seed,
                                          switch_on=SWITCH_ON_S)
        point.runs[name], point.designs[name] = run, used
        red = measure_switch_on(run, sensor) if run is not None else math.nan
        point.reduction[name] = red if point.working(name) else math.nan
    return point


def passive_baseline(ctx: RunContext, line: Any, *, stream: str, damping: float
                     ) -> tuple[float, bool, str]:
    """A passive dancer put in place of the active one: conclusion 2's baseline.

    The OSU platform's dancer (M = 3 kg, k = 400 N/m, its ±22.85 mm stroke) loaded by air
    pressure to 2·T, with damping ``damping``; reduction at the same load cell after 12 s
    against the line with its dancer held (the first 10 s, same noise).

    Parameters
    ----------
    ctx : RunContext
        Run settings.
    line : webtension.sim.Line
        The Fife line at the point.
    stream : str
        Random stream name (the point's).
    damping : float
        Damping b, N·s/m.

    Returns
    -------
    (float, bool, str)
        The reduction (%; NaN when not a working loop), whether it was working, its events.
    """
    seed = ctx.stream_seed(stream)
    sensor = f"{line.control.sensor}.filtered_N"
    osu = simtools.load("osu")
    template = osu.element(simtools.endless_names(osu).passive).dancer
    name = line.control.actuator
    active = line.element(name).dancer
    held = simtools.run_line(line, duration=SWITCH_ON_S, seed=seed)
    _, x0, fs = held.signal(sensor, start=ESTIMATE_WINDOW_S[0])
    f0 = standard.estimate_frequency(x0, fs, seconds=len(x0) / fs, fmin=1.0)
    a0 = simtools.amplitude(x0, fs, f0)
    dancer = dataclasses.replace(template, damping=float(damping), actuator=None,
                                 load=2.0 * active.wrap * float(line.control.reference),
                                 wrap=active.wrap)
    passive = dataclasses.replace(simtools.with_dancer(line, name, **{
        f.name: getattr(dancer, f.name) for f in dataclasses.fields(dancer)}), control=None)
    run = simtools.run_line(passive, duration=_duration(ctx), seed=seed)
    if not run.ok:
        return math.nan, False, run.events
    _, x, _ = run.signal(sensor, start=SWITCH_ON_S + SETTLE_S)
    return 100.0 * (1.0 - simtools.amplitude(x, fs, f0) / a0), True, ""


def _figure(spec: FifeRun, traces: pd.DataFrame, point: Point, number: int) -> FigureOutput:
    fig, axes = new_figure(3, 1, width=8.0, height=6.6, sharex=True)
    for ax, name in zip(axes, FIFE_CONTROLLERS, strict=True):
        ax.plot(traces["time_s"], traces[f"{name}_tension_N"], lw=0.6)
        ax.axvline(SWITCH_ON_S, color="C3", lw=0.8, ls="--")
        ax.set_ylabel("tension (N)")
        red = point.reduction[name]
        if not point.working(name):
            title = f"{name.upper()}: not a working loop: {'; '.join(point.events(name)[:1])}"
        else:
            title = (f"{name.upper()}: reduction {red:.0f} % at {point.estimate_hz:.2f} Hz "
                     f"({point.designs[name].describe()})")
        ax.set_title(title, fontsize=8, color="black" if point.working(name) else "C3")
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(f"Fife line, {spec.speed:g} m/s ({spec.speed_fpm:g} fpm), "
                 f"{spec.tension:.1f} N ({spec.tension_lbf:g} lbf): like the paper's "
                 f"Fig. {number}", fontsize=10)
    return FigureOutput(
        f"fig{number}_fife_{spec.speed_fpm:g}fpm",
        f"Fig. {number}: tension with the dancer switched on at 10 s, per controller",
        f"Simulated tension at the load cell immediately downstream of the active dancer; the "
        f"dancer is switched on at {SWITCH_ON_S:g} s (dashed). Each controller designed for "
        f"this point (Ms ≤ 1.6 on the linearized line). Paper's fundamental "
        f"{spec.fundamental_hz:g} Hz; found in the log before the switch-on "
        f"{point.estimate_hz:.2f} Hz (speed / circumference of the out-of-round roller: "
        f"{point.true_hz:.2f} Hz).", figure_png(fig), traces)


def run(ctx: RunContext, done: dict[str, ExperimentResult]) -> ExperimentResult:
    """Figs. 13 and 14 in the simulator, and the same speeds at 20 lbf.

    Parameters
    ----------
    ctx : RunContext
        Run settings.
    done : dict
        Earlier results (unused).

    Returns
    -------
    ExperimentResult
        Metrics ``<run key>.<controller>`` (reductions; 0 for a run that is not a working loop)
        and ``<run key>.estimate_hz``.
    """
    result = ExperimentResult(
        key="fife", title="Fife line: Figs. 13 and 14",
        description=(
            "The built-in fife line of the first-principles simulator with the paper's three "
            "controllers on its electro-hydraulic active dancer, switched on at 10 s. Every "
            "operating point is designed on its own (Ms ≤ 1.6 on the line linearized there; "
            "the IMC's internal model at the frequency found in the log before the switch-on)."))
    result.assumptions.append(Assumption(
        "Fife controllers", "retuned at every point: PI (largest Ki with Ms ≤ 1.6 over Ki/Kp "
        f"in {standard.PI_RATIOS} 1/s), IMC (largest |K_imc| with Ms ≤ 1.6, Kp a fraction of "
        "the Ms-bounded P gain), STC (A_m pole at the PI's crossover, first-order process, "
        "λ = 0.995, b0 from the linear model)",
        "the paper gives no gains; one robustness bound for every configuration"))
    result.assumptions.append(Assumption(
        "second disturbance source at 700 fpm", SECOND_SOURCE,
        "the paper reports 5.5 Hz at 300 fpm and 7.5 Hz at about 700 fpm; one roller gives "
        "12.7 Hz at 700 fpm (or 7.5 Hz at 408 fpm), so Fig. 14 is compared at the paper's "
        "frequency with a second source; the single-roller run is kept as a note"))
    for spec in FIFE_RUNS:
        number = int(spec.figure.removeprefix("Fig. "))
        single = fife_line(speed=spec.speed, tension=spec.tension)
        second = abs(spec.speed / simtools.disturbance_circumference(single)
                     - spec.fundamental_hz) > 0.5
        line = (fife_line(speed=spec.speed, tension=spec.tension,
                          fundamental_hz=spec.fundamental_hz) if second else single)
        ctx.say(f"{spec.speed_fpm:g} fpm, {spec.tension_lbf:g} lbf: design and runs")
        point = run_point(ctx, line, stream=spec.key)
        if second and number == 14:
            ctx.say(f"{spec.speed_fpm:g} fpm, single roller (note)")
            alone = run_point(ctx, single, stream=spec.key)
            for name in FIFE_CONTROLLERS:
                ok = alone.working(name)
                result.comparisons.append(Comparison(
                    spec.key, f"{name.upper()} reduction, single roller "
                    f"({alone.true_hz:.1f} Hz)", None,
                    alone.reduction[name] if ok else None, "%", False if not ok else None,
                    "none: a note (the paper's frequency is not reached with one roller)",
                    _MODEL, f"Section 5.2, {spec.figure}", alone.designs[name].describe()
                    + ("" if ok else "; not a working loop: "
                       + "; ".join(alone.events(name)[:2])),
                    working=ok, events=tuple(alone.events(name)) if not ok else ()))
        result.metrics[f"{spec.key}.estimate_hz"] = point.estimate_hz
        traces: dict[str, Any] = {}
        for name in FIFE_CONTROLLERS:
            run_ = point.runs[name]
            if run_ is not None:
                time, values, _ = run_.signal(f"{line.control.sensor}.filtered_N")
                traces["time_s"] = time
                traces[f"{name}_tension_N"] = values
            reduction = point.reduction[name]
            result.metrics[f"{spec.key}.{name}"] = reduction if point.working(name) else 0.0
            if not point.working(name):
                result.notes.append(f"{spec.key} {name.upper()}: not a working loop: "
                                    + "; ".join(point.events(name)[:3]))
            verdict = (run_.assessment if run_ is not None else
                       LoopAssessment(False, point.events(name)))
            result.comparisons.append(Comparison.against(
                paper_number(spec.key, f"{name.upper()} reduction"), reduction, model=_MODEL,
                note=point.designs[name].describe(), assessment=verdict))
        result.comparisons.append(Comparison(
            spec.key, "IMC internal-model frequency (estimated from the log)", None,
            point.estimate_hz, "Hz", None, "none: what the IMC is given", _MODEL,
            "Section 4.2", f"speed / circumference {point.true_hz:.3f} Hz; estimate off by "
            f"{100 * (point.estimate_hz / point.true_hz - 1):+.2f} %"))
        if number in (13, 14) and "time_s" in traces:
            n = min(len(v) for v in traces.values())
            frame = pd.DataFrame({k: np.asarray(v)[:n] for k, v in traces.items()})
            for name in FIFE_CONTROLLERS:
                if f"{name}_tension_N" not in frame:
                    frame[f"{name}_tension_N"] = math.nan
            result.figures.append(_figure(spec, frame, point, number))
            result.comparisons.append(Comparison.against(
                paper_number(spec.key, "fundamental frequency"), point.estimate_hz,
                model=_MODEL, role="input",
                note="an input by construction, read back by the FFT: the out-of-round "
                     "roller's circumference (0.276 m) was chosen for 5.5 Hz at 300 fpm"
                     if number == 13 else f"an input by construction: {SECOND_SOURCE}; the "
                     "0.276 m roller alone gives 12.7 Hz at 700 fpm (see the single-roller "
                     "rows)"))
    return result
