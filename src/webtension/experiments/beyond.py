"""Beyond the paper: controllers better than the paper's three, on the Fife line.

(The actuator and load-cell studies, conclusions 4 and 5, are in
:mod:`webtension.experiments.hardware`.)

1. **Controllers beyond PI/IMC/STC** (webtension.control, H4) on the Fife line at the paper's
   two speeds: the speed-following multi-harmonic IMC (fundamental and two harmonics, its
   response table from the simulator's own linearization, webtension.sim.linearization, H3) and the
   plug-in repetitive controller (period from the out-of-round roller). One free gain each,
   tuned in the simulator at 300 fpm like the paper's controllers.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd

from webtension.control.harmonic_imc import HarmonicIMC
from webtension.control.repetitive import RepetitiveController
from webtension.experiments import simtools
from webtension.experiments.context import RunContext
from webtension.experiments.definitions import FIFE_RUNS, FIG15_FREQUENCIES_HZ
from webtension.experiments.fife import (
    SAMPLE_PERIOD,
    SWITCH_ON_S,
    fife_line,
    measure_switch_on,
)
from webtension.experiments.results import Comparison, ExperimentResult, FigureOutput
from webtension.report.figures import figure_png, new_figure
from webtension.sim.linearization import linearize_line

__all__ = ["beyond_controllers", "run_controllers"]


def _build(name: str, gain: float, *, speed: float, plant: Any, circumference: float) -> Any:
    if name == "harmonic-imc":
        return HarmonicIMC.from_plant(plant, kp=1e-3, circumference=circumference,
                              harmonics=(1, 2, 3), gains=[gain] * 3,
                              sample_period=SAMPLE_PERIOD, freq_range=(0.5, 60.0),
                              points=1200)
    return RepetitiveController.from_roller(kp=1e-3, ki=0.0, gain=gain, sample_period=SAMPLE_PERIOD,
                           circumference=circumference, line_speed=speed, lead=REPETITIVE_LEAD)


#: Grids of the beyond-paper controllers' free gains (harmonic IMC: adaptation gain per
#: sample; repetitive: learning gain k_r, m/s per N).
BEYOND_GRIDS: dict[str, tuple[float, ...]] = {
    "harmonic-imc": (0.003, 0.01, 0.03),
    "repetitive": (3e-5, 1e-4, 3e-4, 1e-3),
}

#: Phase lead of the repetitive controller, samples (25 ms: about the lag of the dancer's
#: electro-hydraulic position loop and load cell at the Fife frequencies; an assumption).
REPETITIVE_LEAD = 25


def beyond_controllers(ctx: RunContext) -> pd.DataFrame:
    """Harmonic IMC and repetitive control on the Fife line, 15 lbf: at the speeds of Figs. 13
    and 14, and at the Fig. 15 frequencies (speed = frequency × circumference).

    The free gain is tuned at 300 fpm (the first point) and kept; the harmonic IMC's response
    table comes from the simulator's linearization at each speed (webtension.sim.linearization).

    Parameters
    ----------
    ctx : RunContext
        Run settings.

    Returns
    -------
    pandas.DataFrame
        Columns ``experiment``, ``freq_hz``, ``controller``, ``gain``, ``reduction_percent``,
        ``events``.
    """
    circumference = simtools.disturbance_circumference(simtools.load("fife"))
    tension = FIFE_RUNS[0].tension
    points = [(spec.key, spec.speed) for spec in FIFE_RUNS if spec.tension == tension]
    frequencies = (3.5, 7.5, 15.5) if ctx.quick else FIG15_FREQUENCIES_HZ
    points += [(f"fig15-15lbf-{f:g}Hz", f * circumference) for f in frequencies]
    rows = []
    tuned: dict[str, float] = {}
    for key, speed in points:
        line = fife_line(speed=speed, tension=tension)
        sensor_span = next(c.span for c in line.load_cells if c.name == line.control.sensor)
        frequency = speed / circumference
        lin = linearize_line(line, outputs=[f"{sensor_span}.tension_N"])
        plant = lin[0, lin.input_labels.index(f"{line.control.actuator}_velocity_cmd_m_s")]
        for name, grid in BEYOND_GRIDS.items():
            candidates = grid if name not in tuned else (tuned[name],)
            best: tuple[bool, float, float, str] | None = None
            for gain in candidates:
                ctx.say(f"{key}, {name} gain {gain:g}")
                controller = _build(name, gain, speed=speed, plant=plant,
                                    circumference=circumference)
                run = simtools.run_line(line, controller, duration=ctx.scale(20.0, 16.0),
                                        seed=ctx.stream_seed(f"beyond-{name}"),
                                        switch_on=SWITCH_ON_S)
                red = measure_switch_on(run, f"{line.control.sensor}.filtered_N",
                                        frequency_hz=frequency)
                trial = (run.ok and math.isfinite(red), red if math.isfinite(red) else -1e9,
                         gain, run.events)
                if best is None or trial[:2] > best[:2]:
                    best = trial
            assert best is not None
            tuned.setdefault(name, best[2])
            rows.append({"experiment": key, "freq_hz": frequency, "controller": name,
                         "gain": best[2],
                         # a run that is not a working loop yields no reduction
                         "reduction_percent": best[1] if best[0] else math.nan,
                         "working": bool(best[0]), "events": best[3]})
    return pd.DataFrame(rows)


def _controllers_figure(frame: pd.DataFrame, paper: pd.DataFrame | None) -> FigureOutput:
    fig, ax = new_figure(width=8.0, height=3.4)
    sweep = frame[frame["experiment"].str.startswith("fig15")]
    series: dict[str, dict[float, float]] = {}
    if paper is not None:
        first = paper[paper["tension_N"] == paper["tension_N"].min()]
        for row in first.itertuples():
            series.setdefault(str(row.controller).upper(), {})[float(row.freq_hz)] = float(
                row.reduction_percent)
    for row in sweep.itertuples():
        series.setdefault(str(row.controller), {})[round(float(row.freq_hz), 6)] = float(
            row.reduction_percent)
    freqs = sorted({round(float(f), 6) for f in sweep["freq_hz"]})
    width = 0.8 / max(len(series), 1)
    x = np.arange(len(freqs))
    rows = []
    for i, (name, values) in enumerate(series.items()):
        heights = []
        for f in freqs:
            match = [v for k, v in values.items() if abs(k - f) < 1e-6]
            heights.append(match[0] if match else math.nan)
            rows.append({"controller": name, "freq_hz": f,
                         "reduction_percent": heights[-1]})
        shown = [h if math.isfinite(h) else 0.0 for h in heights]
        ax.bar(x + (i - (len(series) - 1) / 2) * width, np.clip(shown, -100, 100), width,
               label=name)
    ax.axhline(0.0, color="0.3", lw=0.8)
    ax.set_xticks(x, [f"{f:g} Hz" for f in freqs])
    ax.set_ylim(-100.0, 105.0)
    ax.set_ylabel("reduction (%)")
    ax.set_title("Fife line, 15 lbf: the paper's controllers and two beyond it", fontsize=9)
    ax.legend(fontsize=7, ncol=5)
    ax.grid(True, axis="y", alpha=0.3)
    return FigureOutput(
        "beyond_controllers_fig15", "Beyond the paper: Fig. 15 with two more controllers",
        "Reduction at the Fig. 15 frequencies (15 lbf): the paper's PI, IMC and STC and the two "
        "passive dancers (from the Fig. 15 runs, each designed per point) beside the "
        "speed-following harmonic IMC (fundamental and two harmonics) and the repetitive "
        "controller, each with one gain tuned at 300 fpm and kept (not retuned per point: no "
        "verdict rests on them). Clipped to ±100 %; no bar where a run is not a working loop "
        "(see the CSV).", figure_png(fig), pd.DataFrame(rows))


def run_controllers(ctx: RunContext, done: dict[str, ExperimentResult]) -> ExperimentResult:
    """Controllers beyond the paper's three, on the Fife line.

    Parameters
    ----------
    ctx : RunContext
        Run settings.
    done : dict
        Earlier results (the Fife controllers' reductions from ``done["fife"]``, the Fig. 15
        data from ``done["fig15"]``).

    Returns
    -------
    ExperimentResult
        Key ``beyond_controllers``.
    """
    result = ExperimentResult(
        key="beyond_controllers", title="Beyond the paper: better controllers",
        description=(
            "The speed-following harmonic IMC and the plug-in repetitive controller "
            "(webtension.control) on the Fife line, beside the paper's PI, IMC and STC."))
    frame = beyond_controllers(ctx)
    fife = done.get("fife")
    fig15 = done.get("fig15")
    paper_frame = fig15.figures[0].data if fig15 is not None and fig15.figures else None
    result.figures.append(_controllers_figure(frame, paper_frame))
    for row in frame[~frame["experiment"].str.startswith("fig15")].itertuples():
        for base in ("pi", "imc"):
            ref = fife.metrics.get(f"{row.experiment}.{base}") if fife is not None else None
            if ref is None:
                continue
            value = float(row.reduction_percent)
            result.comparisons.append(Comparison(
                row.experiment, f"{row.controller} reduction minus {base.upper()}", None,
                value - ref if math.isfinite(value) else None, "points", None,
                "none: beyond the paper", "simulator", "beyond the paper",
                f"{row.controller} {value:.1f} % vs {base.upper()} {ref:.1f} %"
                + (f"; {row.events}" if row.events else "")))
    result.tables["beyond_controllers"] = frame
    return result
