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
from webtension.experiments.calibration import fit_simulator_passive_damping
from webtension.experiments.context import RunContext
from webtension.experiments.definitions import (
    FIFE_CONTROLLERS,
    FIG15_FREQUENCIES_HZ,
    FIG15_TENSIONS_N,
)
from webtension.experiments.fife import LIGHT_DAMPING, fife_line, passive_baseline, run_point
from webtension.experiments.results import Comparison, ExperimentResult, FigureOutput
from webtension.report.figures import figure_png, new_figure

__all__ = ["judge", "run", "sweep"]


def sweep(ctx: RunContext, *, frequencies: tuple[float, ...], tensions: tuple[float, ...],
          damping: float) -> pd.DataFrame:
    """Reduction of each controller, designed per point, and of the passive baseline.

    Parameters
    ----------
    ctx : RunContext
        Run settings.
    frequencies : tuple of float
        Disturbance fundamentals, Hz (set by the web speed).
    tensions : tuple of float
        Reference tensions, N.
    damping : float
        The passive baseline's damping (the simulator calibration), N·s/m.

    Returns
    -------
    pandas.DataFrame
        Columns ``tension_N``, ``tension_lbf``, ``freq_hz``, ``speed_m_s``, ``controller``
        (``pi``, ``imc``, ``stc``, ``passive`` — the baseline — and ``passive-light``),
        ``reduction_percent`` (NaN when the run is not a working loop), ``working``,
        ``events``, ``design``, ``estimated_hz``.
    """
    rows = []
    circumference = simtools.disturbance_circumference(simtools.load("fife"))
    for tension in tensions:
        for freq in frequencies:
            speed = freq * circumference
            line = fife_line(speed=speed, tension=tension)
            lbf = tension / 4.4482216152605
            ctx.say(f"{lbf:.0f} lbf, {freq:g} Hz: design and runs")
            stream = f"fig15-{tension:.1f}-{freq:g}"
            point = run_point(ctx, line, stream=stream)
            common = {"tension_N": tension, "tension_lbf": lbf, "freq_hz": freq,
                      "speed_m_s": speed, "estimated_hz": point.estimate_hz}
            for name in FIFE_CONTROLLERS:
                ok = point.working(name)
                rows.append({**common, "controller": name,
                             "reduction_percent": point.reduction[name] if ok else math.nan,
                             "working": ok,
                             "events": "" if ok else "; ".join(point.events(name)[:3]),
                             "design": point.designs[name].describe()})
            for label, b in (("passive", damping), ("passive-light", LIGHT_DAMPING)):
                red, ok, events = passive_baseline(ctx, line, stream=stream, damping=b)
                rows.append({**common, "controller": label, "reduction_percent": red,
                             "working": ok, "events": events,
                             "design": f"passive dancer, b = {b:.4g} N·s/m"
                                       + (" (calibrated on the OSU line)"
                                          if label == "passive" else " (light)")})
    return pd.DataFrame(rows)


def judge(frame: pd.DataFrame) -> tuple[bool, str, dict[str, float]]:
    """The test of conclusion 2 (docs/reproduction.md) applied to :func:`sweep`'s table.

    Parameters
    ----------
    frame : pandas.DataFrame
        The sweep.

    Returns
    -------
    (bool, str, dict)
        Whether it holds, the evidence in words, and the numbers (``min_margin`` over the
        points of best active minus passive, points; ``advanced_minus_pi`` mean, points).
    """
    counted = frame.assign(value=frame["reduction_percent"].where(frame["working"], 0.0)
                           .fillna(0.0))
    margins, advantages, light = [], [], []
    for _, group in counted.groupby(["tension_N", "freq_hz"]):
        by = dict(zip(group["controller"], group["value"], strict=True))
        best_active = max(by[n] for n in FIFE_CONTROLLERS)
        margins.append(best_active - by["passive"])
        if "passive-light" in by:
            light.append(best_active - by["passive-light"])
        advantages.append(max(by["imc"], by["stc"]) - by["pi"])
    min_margin, advantage = float(min(margins)), float(np.mean(advantages))
    share = float(frame[frame["controller"].isin(FIFE_CONTROLLERS)]["working"].mean())
    holds = min_margin >= 10.0 and advantage > 5.0
    text = (f"Fig. 15 points ({len(margins)}): the best working active controller beats the "
            f"passive dancer on the same line by at least {min_margin:.1f} points (needs "
            f">= 10); max(IMC, STC) - PI averages {advantage:.1f} points (needs > 5); "
            f"{100 * share:.0f} % of the active runs are working loops (the others count 0 %)"
            + (f". Beside the verdict: a lightly damped passive dancer (300 N·s/m) on the same "
               f"line comes within {min(light):.1f} points of the best active controller at "
               "the worst point" if light else ""))
    return holds, text, {"min_margin": min_margin, "advanced_minus_pi": advantage,
                         "working_share": share}


def _figure(frame: pd.DataFrame) -> FigureOutput:
    tensions = sorted(frame["tension_N"].unique())
    fig, axes = new_figure(len(tensions), 1, width=8.0, height=3.0 * len(tensions),
                           sharex=True, squeeze=False)
    freqs = sorted(frame["freq_hz"].unique())
    width = 0.16
    x = np.arange(len(freqs))
    series = (*FIFE_CONTROLLERS, "passive", "passive-light")
    for ax, tension in zip(axes[:, 0], tensions, strict=True):
        sub = frame[frame["tension_N"] == tension]
        for i, name in enumerate(series):
            values = [float(sub[(sub["freq_hz"] == f) & (sub["controller"] == name)]
                            ["reduction_percent"].iloc[0]) for f in freqs]
            shown = [v if math.isfinite(v) else 0.0 for v in values]
            ax.bar(x + (i - 2) * width, np.clip(shown, -100.0, 100.0), width,
                   label={"passive": "passive (calibrated b)",
                          "passive-light": "passive (b = 300)"}.get(name, name.upper()),
                   color={"passive": "0.45", "passive-light": "0.75"}.get(name, f"C{i}"))
            for xi, v in zip(x + (i - 2) * width, values, strict=True):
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
        f"tension{'s' if len(tensions) > 1 else ''}, each controller designed for its point "
        "(Ms ≤ 1.6), beside a passive dancer simulated on the same line with the damping "
        "calibrated on the OSU line (dark grey, conclusion 2's baseline) and with a light "
        "300 N·s/m damping (light grey). Bars are clipped to ±100 %; a red cross "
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
        Earlier results (unused: every point is designed here).

    Returns
    -------
    ExperimentResult
        Metrics ``conclusion_holds`` (1/0), ``min_margin`` (best active minus passive, points),
        ``advanced_minus_pi`` (mean, points), ``working_share``, ``<controller>_mean`` (failed
        loops 0 %); evidence ``conclusion``.
    """
    result = ExperimentResult(
        key="fig15", title="Fife line: Fig. 15 sweep",
        description=(
            "Percentage reduction per controller at the paper's frequencies (3.5-15.5 Hz, set "
            "by the web speed, f = v / C) and tensions, every point designed on its own "
            "(Ms ≤ 1.6; the IMC at the frequency found in the log), beside a passive dancer "
            "simulated on the same line (conclusion 2's baseline)."))
    frequencies = (3.5, 7.5, 15.5) if ctx.quick else FIG15_FREQUENCIES_HZ
    tensions = FIG15_TENSIONS_N[:1] if ctx.quick else FIG15_TENSIONS_N
    ctx.say("the passive baseline's damping (the simulator calibration)")
    damping, _, _ = fit_simulator_passive_damping(ctx)
    frame = sweep(ctx, frequencies=frequencies, tensions=tensions, damping=damping)
    result.figures.append(_figure(frame))
    holds, text, numbers = judge(frame)
    result.metrics["conclusion_holds"] = float(holds)
    result.metrics.update(numbers)
    result.evidence["conclusion"] = text
    counted = frame["reduction_percent"].where(frame["working"], 0.0).fillna(0.0)
    failed = frame[~frame["working"]]
    if not failed.empty:
        result.notes.append("Fig. 15: not a working loop (counted as 0 %): " + "; ".join(
            f"{r.controller.upper()} {r.freq_hz:g} Hz {r.tension_lbf:.0f} lbf ({r.events})"
            for r in failed.itertuples()))
    for name in (*FIFE_CONTROLLERS, "passive", "passive-light"):
        result.metrics[f"{name}_mean"] = float(counted[frame["controller"] == name].mean())
    result.tables["fig15_points"] = frame
    for row in frame.itertuples():
        simulated: Any = row.reduction_percent
        result.comparisons.append(Comparison(
            f"fig15-{row.tension_lbf:.0f}lbf-{row.freq_hz:g}Hz",
            f"{str(row.controller).upper()} reduction", None,
            float(simulated) if math.isfinite(simulated) else None, "%",
            False if not row.working else None,
            "none: the paper's bar heights are not legible", "simulator", "Section 5.2, Fig. 15",
            f"{row.design}; the paper's text gives 30-60 % overall"
            + (f"; not a working loop: {row.events}" if not row.working else ""),
            working=bool(row.working), events=(str(row.events),) if row.events else ()))
    return result
