"""The Fife unwind/rewind line, Figs. 13 and 14: PI, IMC and STC, the dancer switched on at 10 s.

The built-in ``fife`` line of the simulator (webtension.sim, H2): unwind with a tension-PI
brake, 17 rollers, the out-of-round roller, the electro-hydraulic active dancer and the load
cell immediately downstream of it, a pull nip and the rewind. The controllers are the paper's
(webtension.control, H4): PI (eq. 24), IMC (eqs. 26-27) with its internal model at the run's
fundamental, and the direct self-tuning regulator (eqs. 28-32).

Gains. The paper gives none. Each controller has one free gain, tuned *in the simulator* at
the Fig. 13 operating point (300 fpm, 15 lbf): the gain of a fixed grid that gives the largest
reduction among the runs that stay free of slack web, end-stop contact and divergence. This is
a tuning for performance, not a fit to the paper's 30-60 %; those numbers are then compared.

The paper's figure of merit: the FFT amplitude at the fundamental after the switch-on (2 s of
transient left out) against before it (webtension.analysis.spectrum.switch_on_reduction, H6).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from webtension.analysis.spectrum import switch_on_reduction
from webtension.control.registry import make_controller as make
from webtension.experiments import simtools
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
    "SWITCH_ON_S",
    "Tuned",
    "build_controller",
    "fife_line",
    "measure_switch_on",
    "run",
    "tune_all",
]

#: Sample period of every Fife outer loop, s.
SAMPLE_PERIOD = 1e-3
#: Switch-on time of the active dancer, s ("around 10 s").
SWITCH_ON_S = 10.0
#: Transient after switch-on left out of the FFT, s.
SETTLE_S = 2.0
#: Assumed ratio Ki/Kp of the PI, 1/s (an integral time of 1 s: with a faster integral the
#: dancer drifts to its end stop within the run, see the tuning note in the report).
PI_KI_OVER_KP = 1.0
#: Assumed proportional gain of the IMC, m/s per N.
IMC_KP = 1e-3

_MODEL = "simulator"


def fife_line(*, speed: float, tension: float) -> Any:
    """The built-in Fife line at a speed and reference tension.

    The tension is set everywhere it appears: the line's operating tension, the unwind
    brake's and the rewind clutch's setpoints, and the dancer loop's reference.

    Parameters
    ----------
    speed : float
        Web speed, m/s.
    tension : float
        Reference tension, N.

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
    return line


@dataclass(frozen=True)
class Tuned:
    """One controller's tuned gain.

    Parameters
    ----------
    name : str
        ``"pi"``, ``"imc"`` or ``"stc"``.
    gain : float
        The tuned free gain (PI: Kp; IMC: K_imc; STC: closed-loop bandwidth of A_m, Hz).
    reduction : float
        Reduction at the tuning point, %.
    ok : bool
        Whether the tuning run was free of events.
    description : str
        The controller and its gains in words.
    """

    name: str
    gain: float
    reduction: float
    ok: bool
    description: str


def build_controller(name: str, gain: float, *, frequency_hz: float) -> Any:
    """The controller ``name`` with its free gain ``gain``.

    Parameters
    ----------
    name : str
        ``"pi"`` (gain: Kp, Ki = 1 1/s · Kp), ``"imc"`` (gain: K_imc, Kp = 1e-3 m/s/N, internal
        model at ``frequency_hz``), ``"stc"`` (gain: bandwidth of A_m, Hz; first-order process
        model, b0 = 300 N per m/s).
    gain : float
        The free gain.
    frequency_hz : float
        Disturbance fundamental, Hz (IMC).

    Returns
    -------
    object
        A webtension.control controller.
    """
    if name == "pi":
        return make("pi", kp=gain, ki=PI_KI_OVER_KP * gain, sample_period=SAMPLE_PERIOD)
    if name == "imc":
        return make("imc", kp=IMC_KP, kimc=gain, frequency=frequency_hz,
                    sample_period=SAMPLE_PERIOD)
    pole = math.exp(-2.0 * math.pi * gain * SAMPLE_PERIOD)
    return make("stc", am=[1.0, -pole], bm=[1.0 - pole], sample_period=SAMPLE_PERIOD, na=1,
                nb=0, delay=1, b0=300.0, forgetting=0.995, estimate_offset=True)


#: The grid of each controller's free gain.
GAIN_GRIDS: dict[str, tuple[float, ...]] = {
    "pi": (5e-4, 1e-3, 1.5e-3, 2e-3, 3e-3, 4e-3, 6e-3),
    "imc": (-1e-4, -3e-5, -1e-5, -3e-6, 3e-6, 7e-6, 3e-5),
    "stc": (2.0, 4.0, 7.0, 10.0, 14.0, 20.0, 28.0),
}

_DESCRIBE: dict[str, Callable[[float], str]] = {
    "pi": lambda g: f"PI (24): Kp = {g:.3g} m/s/N, Ki = {PI_KI_OVER_KP * g:.3g} m/s/(N s)",
    "imc": lambda g: f"IMC (26): Kp = {IMC_KP:g} m/s/N, K_imc = {g:.3g} m/s/N, ϖ = fundamental",
    "stc": lambda g: (f"STC: A_m with a {g:g} Hz pole, first-order process, b0 = 300, "
                      "λ = 0.995, offset estimated"),
}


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


def _durations(ctx: RunContext) -> float:
    return ctx.scale(20.0, 16.0)


def run_controller(ctx: RunContext, line: Any, name: str, gain: float, *,
                   frequency_hz: float, stream: str) -> tuple[simtools.Run, float]:
    """Run one controller on ``line`` (switched on at 10 s) and measure its reduction.

    Parameters
    ----------
    ctx : RunContext
        Run settings.
    line : webtension.sim.Line
        The line.
    name : str
        Controller name.
    gain : float
        Its free gain.
    frequency_hz : float
        Fundamental, Hz.
    stream : str
        Random stream name (noise seed).

    Returns
    -------
    (simtools.Run, float)
        The run and the reduction (%, NaN when it ended early).
    """
    controller = build_controller(name, gain, frequency_hz=frequency_hz)
    run = simtools.run_line(line, controller, duration=_durations(ctx),
                            seed=ctx.stream_seed(stream), switch_on=SWITCH_ON_S)
    sensor = line.control.sensor
    return run, measure_switch_on(run, f"{sensor}.filtered_N", frequency_hz=frequency_hz)


def tune_all(ctx: RunContext, spec: FifeRun) -> dict[str, Tuned]:
    """Tune each controller's free gain on the grid :data:`GAIN_GRIDS` at ``spec``.

    Parameters
    ----------
    ctx : RunContext
        Run settings.
    spec : FifeRun
        The tuning point (Fig. 13: 300 fpm, 15 lbf).

    Returns
    -------
    dict
        name -> :class:`Tuned`.
    """
    line = fife_line(speed=spec.speed, tension=spec.tension)
    frequency = spec.speed / simtools.disturbance_circumference(line)
    tuned: dict[str, Tuned] = {}
    for name in FIFE_CONTROLLERS:
        ctx.say(f"tuning {name.upper()} in the simulator")
        trials = []
        grid = GAIN_GRIDS[name][1::2] if ctx.quick else GAIN_GRIDS[name]
        for gain in grid:
            run, reduction = run_controller(ctx, line, name, gain, frequency_hz=frequency,
                                            stream=f"tune-{name}")
            trials.append((run.ok and math.isfinite(reduction), reduction, gain))
        good = [t for t in trials if t[0]]
        pool = good or [t for t in trials if math.isfinite(t[1])] or trials
        ok, reduction, gain = max(pool, key=lambda t: t[1] if math.isfinite(t[1]) else -1e9)
        tuned[name] = Tuned(name, gain, reduction, ok, _DESCRIBE[name](gain))
    return tuned


def _figure(spec: FifeRun, traces: pd.DataFrame, reductions: dict[str, float], number: int,
            frequency: float, verdicts: dict[str, Any]) -> FigureOutput:
    fig, axes = new_figure(3, 1, width=8.0, height=6.6, sharex=True)
    for ax, name in zip(axes, FIFE_CONTROLLERS, strict=True):
        ax.plot(traces["time_s"], traces[f"{name}_tension_N"], lw=0.6)
        ax.axvline(SWITCH_ON_S, color="C3", lw=0.8, ls="--")
        ax.set_ylabel("tension (N)")
        red = reductions[name]
        verdict = verdicts[name]
        if not verdict.working:
            title = f"{name.upper()}: not a working loop: {verdict.summary(1)}"
        elif math.isfinite(red):
            title = f"{name.upper()}: reduction {red:.0f} % at {frequency:.2f} Hz"
        else:
            title = f"{name.upper()}: run ended early"
        ax.set_title(title, fontsize=9, color="C3" if not verdict.working else "black")
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(f"Fife line, {spec.speed:g} m/s ({spec.speed_fpm:g} fpm), "
                 f"{spec.tension:.1f} N ({spec.tension_lbf:g} lbf): like the paper's "
                 f"Fig. {number}", fontsize=10)
    return FigureOutput(
        f"fig{number}_fife_{spec.speed_fpm:g}fpm",
        f"Fig. {number}: tension with the dancer switched on at 10 s, per controller",
        f"Simulated tension at the load cell immediately downstream of the active dancer; the "
        f"dancer is switched on at {SWITCH_ON_S:g} s (dashed). Paper's fundamental "
        f"{spec.fundamental_hz:g} Hz; simulated {frequency:.2f} Hz (speed / circumference of "
        "the out-of-round roller).", figure_png(fig), traces)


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
        Metrics ``<controller>_gain``, ``<run key>.<controller>`` reductions and
        ``best_advanced_minus_pi``.
    """
    result = ExperimentResult(
        key="fife", title="Fife line: Figs. 13 and 14",
        description=(
            "The built-in fife line of the first-principles simulator with the paper's three "
            "controllers on its electro-hydraulic active dancer, switched on at 10 s. Gains are "
            "tuned in the simulator at 300 fpm and 15 lbf (one free gain per controller, the "
            "largest reduction among event-free runs) and reused unchanged, also at 20 lbf."))
    tuned = tune_all(ctx, FIFE_RUNS[0])
    for name, t in tuned.items():
        result.metrics[f"{name}_gain"] = t.gain
        result.assumptions.append(Assumption(
            f"{name.upper()} gains", t.description,
            f"tuned in the simulator at 300 fpm / 15 lbf: reduction {t.reduction:.1f} %"
            + ("" if t.ok else " (no event-free gain on the grid: best of the others)")))
    result.assumptions.append(Assumption(
        "IMC and PI fixed gains", f"IMC Kp = {IMC_KP:g} m/s/N; PI Ki = {PI_KI_OVER_KP:g} 1/s · Kp",
        "the paper gives no gains; one gain per controller is tuned, the other fixed"))
    advantage = -math.inf
    for spec in FIFE_RUNS:
        number = int(spec.figure.removeprefix("Fig. "))
        line = fife_line(speed=spec.speed, tension=spec.tension)
        frequency = spec.speed / simtools.disturbance_circumference(line)
        traces: dict[str, Any] = {}
        reductions: dict[str, float] = {}
        verdicts: dict[str, Any] = {}
        for name in FIFE_CONTROLLERS:
            ctx.say(f"{spec.speed_fpm:g} fpm, {name.upper()}")
            run_, reduction = run_controller(ctx, line, name, tuned[name].gain,
                                             frequency_hz=frequency, stream=spec.key)
            time, values, _ = run_.signal(f"{line.control.sensor}.filtered_N")
            traces["time_s"] = time
            traces[f"{name}_tension_N"] = values
            reductions[name] = reduction
            verdicts[name] = run_.assessment
            # A run that is not a working loop counts as no attenuation (0 %).
            result.metrics[f"{spec.key}.{name}"] = reduction if run_.ok else 0.0
            if not run_.ok:
                result.notes.append(f"{spec.key} {name.upper()}: not a working loop: "
                                    f"{run_.events}")
            result.comparisons.append(Comparison.against(
                paper_number(spec.key, f"{name.upper()} reduction"), reduction, model=_MODEL,
                note="" if math.isfinite(reduction) else "the run ended early (divergence)",
                assessment=run_.assessment))
        for error in (0.95, 1.05) if number in (13, 14) else ():
            ctx.say(f"{spec.speed_fpm:g} fpm, IMC with its model {100 * (error - 1):+.0f} %")
            run_, reduction = run_controller(ctx, line, "imc", tuned["imc"].gain,
                                             frequency_hz=error * frequency, stream=spec.key)
            result.metrics[f"{spec.key}.imc_{error:g}"] = reduction
            result.comparisons.append(Comparison(
                spec.key, f"IMC reduction, internal model {100 * (error - 1):+.0f} % off", None,
                reduction if math.isfinite(reduction) and run_.ok else None, "%", None,
                "none: a robustness check", _MODEL, f"Section 5.2, Fig. {number}",
                "the paper's IMC knows θ only approximately; with an exact θ the simulated IMC "
                "removes the tone" + (f"; not a working loop: {run_.events}"
                                      if not run_.ok else ""),
                working=run_.ok, events=tuple(run_.event_list)))
        if number in (13, 14):
            n = min(len(v) for v in traces.values())
            frame = pd.DataFrame({k: np.asarray(v)[:n] for k, v in traces.items()})
            result.figures.append(_figure(spec, frame, reductions, number, frequency, verdicts))
            result.comparisons.append(Comparison.against(
                paper_number(spec.key, "fundamental frequency"), frequency, model=_MODEL,
                role="input" if number == 13 else "prediction",
                note="an input by construction: the out-of-round roller's circumference "
                     "(0.276 m) was chosen for 5.5 Hz at 300 fpm" if number == 13 else
                     "speed / the same roller's circumference: one roller cannot also give "
                     "the paper's 7.5 Hz at 700 fpm"))
        finite = {k: v for k, v in reductions.items()
                  if math.isfinite(v) and verdicts[k].working}
        if "pi" in finite:
            for name in ("imc", "stc"):
                if name in finite:
                    advantage = max(advantage, finite[name] - finite["pi"])
    result.metrics["best_advanced_minus_pi"] = advantage
    return result
