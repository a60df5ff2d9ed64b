"""Fig. 15: percentage reduction per controller at 3.5, 5.5, 7.5, 13.5 and 15.5 Hz, both tensions.

Each frequency is reached as on the real line: by the web speed, ``v = f · C`` with C the
circumference of the Fife line's out-of-round roller (0.276 m: 0.97 to 4.3 m/s). PI and
STC keep the gain tuned at 300 fpm / 15 lbf (:mod:`~webtension.experiments.fife`); the IMC's
internal model is set to the run's fundamental, as the paper's IMC knows θ approximately, and
its gain K_imc is tuned again at each frequency (at 15 lbf, reused at 20 lbf), because the
loop's phase at the internal model's frequency decides its sign and size.
The paper's bar heights are not legible in its text, so the comparison column shows the
text's overall statement (30-60 %) and the simulated bars stand on their own.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd

from webtension.experiments import simtools
from webtension.experiments.context import RunContext
from webtension.experiments.definitions import (
    FIFE_CONTROLLERS,
    FIG15_FREQUENCIES_HZ,
    FIG15_TENSIONS_N,
)
from webtension.experiments.fife import GAIN_GRIDS, fife_line, run_controller
from webtension.experiments.results import Comparison, ExperimentResult, FigureOutput
from webtension.report.figures import figure_png, new_figure

__all__ = ["run", "sweep"]


def sweep(ctx: RunContext, gains: dict[str, float], *, frequencies: tuple[float, ...],
          tensions: tuple[float, ...]) -> pd.DataFrame:
    """Reduction of each controller at each frequency and tension.

    Parameters
    ----------
    ctx : RunContext
        Run settings.
    gains : dict
        Controller name -> tuned free gain.
    frequencies : tuple of float
        Disturbance fundamentals, Hz.
    tensions : tuple of float
        Reference tensions, N.

    Returns
    -------
    pandas.DataFrame
        Columns ``tension_N``, ``tension_lbf``, ``freq_hz``, ``speed_m_s``, ``controller``,
        ``reduction_percent`` (NaN when the run is not a working loop), ``working``,
        ``events``.
    """
    rows = []
    circumference = simtools.disturbance_circumference(simtools.load("fife"))
    imc_gains: dict[float, float] = {}
    for tension in tensions:
        for freq in frequencies:
            speed = freq * circumference
            line = fife_line(speed=speed, tension=tension)
            tuning_run = None
            if freq not in imc_gains:
                imc_gains[freq], tuning_run = _tune_imc(ctx, line, freq)
            for name in FIFE_CONTROLLERS:
                ctx.say(f"{tension / 4.4482216152605:.0f} lbf, {freq:g} Hz, {name.upper()}")
                gain = imc_gains[freq] if name == "imc" else gains[name]
                if name == "imc" and tuning_run is not None:
                    run, reduction = tuning_run  # the tuning run is this point's run
                else:
                    run, reduction = run_controller(
                        ctx, line, name, gain, frequency_hz=freq,
                        stream=f"fig15-{tension:.1f}-{freq:g}-{name}")
                rows.append({"tension_N": tension, "tension_lbf": tension / 4.4482216152605,
                             "freq_hz": freq, "speed_m_s": speed, "controller": name,
                             "gain": gain,
                             "reduction_percent": reduction if run.ok else math.nan,
                             "working": run.ok, "events": run.events})
    return pd.DataFrame(rows)


def _tune_imc(ctx: RunContext, line: Any, freq: float) -> tuple[float, tuple[Any, float]]:
    """K_imc for one frequency: the best event-free reduction on the IMC grid, and its run."""
    best: tuple[bool, float, float] | None = None
    runs: dict[float, tuple[Any, float]] = {}
    grid = GAIN_GRIDS["imc"][1::2] if ctx.quick else GAIN_GRIDS["imc"]
    for gain in grid:
        ctx.say(f"tuning IMC at {freq:g} Hz")
        run, reduction = run_controller(ctx, line, "imc", gain, frequency_hz=freq,
                                        stream=f"fig15-tune-{freq:g}")
        runs[gain] = (run, reduction)
        trial = (run.ok and math.isfinite(reduction),
                 reduction if math.isfinite(reduction) else -1e9, gain)
        if best is None or trial[:2] > best[:2]:
            best = trial
    assert best is not None
    return best[2], runs[best[2]]


def _figure(frame: pd.DataFrame) -> FigureOutput:
    tensions = sorted(frame["tension_N"].unique())
    fig, axes = new_figure(len(tensions), 1, width=8.0, height=3.0 * len(tensions),
                           sharex=True, squeeze=False)
    freqs = sorted(frame["freq_hz"].unique())
    width = 0.26
    x = np.arange(len(freqs))
    for ax, tension in zip(axes[:, 0], tensions, strict=True):
        sub = frame[frame["tension_N"] == tension]
        for i, name in enumerate(FIFE_CONTROLLERS):
            values = [float(sub[(sub["freq_hz"] == f) & (sub["controller"] == name)]
                            ["reduction_percent"].iloc[0]) for f in freqs]
            shown = [v if math.isfinite(v) else 0.0 for v in values]
            ax.bar(x + (i - 1) * width, np.clip(shown, -100.0, 100.0), width,
                   label=name.upper(), color=f"C{i}")
            for xi, v in zip(x + (i - 1) * width, values, strict=True):
                if not math.isfinite(v):  # not a working loop: no bar, a red cross at 0
                    ax.plot(xi, 0.0, "x", color="C3", ms=8, mew=2)
        ax.axhspan(30.0, 60.0, color="0.85", zorder=0, label="paper's text: 30-60 %")
        ax.plot([], [], "x", color="C3", label="not a working loop")
        ax.axhline(0.0, color="0.3", lw=0.8)
        ax.set_ylim(-100.0, 105.0)
        ax.set_ylabel("reduction (%)")
        ax.set_title(f"Reference tension {tension:.1f} N ({tension / 4.4482216152605:.0f} lbf)",
                     fontsize=9)
        ax.grid(True, axis="y", alpha=0.3)
    axes[-1, 0].set_xticks(x, [f"{f:g} Hz" for f in freqs])
    axes[0, 0].legend(fontsize=8, ncol=4)
    return FigureOutput(
        "fig15_reduction", "Fig. 15: percentage reduction per controller and frequency",
 f"Simulated reduction at the fundamental across the switch-on, per controller, at "
        f"{len(freqs)} of the paper's frequencies ({', '.join(f'{f:g}' for f in freqs)} Hz, "
        f"set by the web speed) and {len(tensions)} reference "
        f"tension{'s' if len(tensions) > 1 else ''}. Bars are clipped to ±100 %; a red cross "
        "is a run that is not a working loop (no reduction; the CSV names its events). The "
        "grey band is the paper's overall statement, its bar heights not being legible.",
        figure_png(fig), frame)


def run(ctx: RunContext, done: dict[str, ExperimentResult]) -> ExperimentResult:
    """The Fig. 15 sweep.

    Parameters
    ----------
    ctx : RunContext
        Run settings.
    done : dict
        Earlier results; the tuned gains come from ``done["fife"]``.

    Returns
    -------
    ExperimentResult
        Metrics ``min_reduction``, ``mean_reduction``, ``<controller>_mean`` and
        ``min_best_reduction`` (the smallest, over frequencies and tensions, of the best
        event-free controller's reduction; -100 when some point has no event-free run).
    """
    result = ExperimentResult(
        key="fig15", title="Fife line: Fig. 15 sweep",
        description=(
            "Percentage reduction per controller at 3.5, 5.5, 7.5, 13.5 and 15.5 Hz for 15 and "
            "20 lbf, each frequency set by the web speed (f = v / C)."))
    fife = done.get("fife")
    gains: dict[str, float] = {}
    for name in FIFE_CONTROLLERS:
        value = fife.metrics.get(f"{name}_gain") if fife is not None else None
        if value is None:
            value = GAIN_GRIDS[name][len(GAIN_GRIDS[name]) // 2]
            result.missing.append(f"Fig. 15: no tuned {name.upper()} gain from the Fife runs; "
                                  f"the middle of its grid ({value:g}) is used")
        gains[name] = float(value)
    frequencies = (3.5, 7.5, 15.5) if ctx.quick else FIG15_FREQUENCIES_HZ
    tensions = FIG15_TENSIONS_N[:1] if ctx.quick else FIG15_TENSIONS_N
    frame = sweep(ctx, gains, frequencies=frequencies, tensions=tensions)
    result.figures.append(_figure(frame))
    # A run that is not a working loop counts as no attenuation: 0 %.
    counted = frame["reduction_percent"].where(frame["working"], 0.0).fillna(0.0)
    failed = frame[~frame["working"]]
    if not failed.empty:
        result.notes.append("Fig. 15: not a working loop (counted as 0 %): " + "; ".join(
            f"{r.controller.upper()} {r.freq_hz:g} Hz {r.tension_lbf:.0f} lbf ({r.events})"
            for r in failed.itertuples()))
    result.metrics["min_reduction"] = float(counted.min())
    result.metrics["mean_reduction"] = float(counted.mean())
    result.metrics["working_fraction"] = float(frame["working"].mean())
    best = frame.assign(counted=counted).groupby(["tension_N", "freq_hz"])["counted"].max()
    result.metrics["min_best_reduction"] = float(best.min())
    for name in FIFE_CONTROLLERS:
        sub = counted[frame["controller"] == name]
        result.metrics[f"{name}_mean"] = float(sub.mean())
    for row in frame.itertuples():
        simulated: Any = row.reduction_percent
        result.comparisons.append(Comparison(
            f"fig15-{row.tension_lbf:.0f}lbf-{row.freq_hz:g}Hz",
            f"{str(row.controller).upper()} reduction", None,
            float(simulated) if math.isfinite(simulated) else None, "%",
            False if not row.working else None,
            "none: the paper's bar heights are not legible", "simulator", "Section 5.2, Fig. 15",
            "the paper's text gives 30-60 % overall"
            + (f"; not a working loop: {row.events}" if not row.working else ""),
            working=bool(row.working), events=(str(row.events),) if row.events else ()))
    return result
