"""Frequency-domain figures: r(ω) of the passive dancer, and the L2/L1 map of the active dancer.

r(ω)
    The attenuation ratio of eq. (22) (the paper's simplified model) for the preset dancer and
    for the calibrated one (:mod:`~webtension.experiments.calibration`), beside the ratio the
    full linear model (18) gives, ``|T2/T0|`` with the passive dancer over ``|T2/T0|`` with the
    dancer locked; the disturbance frequencies of Figs. 11 and 12 are marked.

L2/L1 map
    For L2/L1 from 0.5 to 4 (L1 fixed), the active dancer's transfer function U → T2 in the
    paper's model (9) (with the X terms of eqs. 2 and 4) and in the first-principles model
    without them (webtension.model.paper_active, ``x_terms=False``): its right-half-plane zeros,
    and the closed loop with the paper's PI (24) tuned once, at the platform's own geometry, for
    ``max|S| <= 1.6`` (webtension.design.tuning) — stability and reduction at 0.74 Hz. The
    "loss past 2" is 1 when the loop that works below L2/L1 = 2 fails above it.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd

from webtension.analysis import closed_loop as closed
from webtension.control.pi import PaperPI
from webtension.design import tuning
from webtension.errors import WebtensionError
from webtension.experiments.calibration import calibrated_osu_section
from webtension.experiments.context import RunContext
from webtension.experiments.definitions import ENDLESS_RUNS, paper_number
from webtension.experiments.results import Comparison, ExperimentResult, FigureOutput
from webtension.model import presets, simplified_passive
from webtension.model.paper_active import active_transfer_functions as active_tf
from webtension.model.paper_passive import passive_transfer_functions as passive_tf
from webtension.model.simplified_passive import attenuation_ratio
from webtension.report.figures import figure_png, new_figure

__all__ = ["l2l1_map", "passive_ratio_curves", "run"]

#: Sample period of the outer loop in the L2/L1 map, s.
SAMPLE_PERIOD = 0.002


def passive_ratio_curves(freq_hz: np.ndarray, damping: float | None) -> pd.DataFrame:
    """r(ω) of eq. (22) and the full-model ratio of eq. (18), preset and calibrated dancer.

    Parameters
    ----------
    freq_hz : ndarray
        Frequencies, Hz.
    damping : float or None
        Calibrated damping b (N·s/m); None leaves the calibrated columns out.

    Returns
    -------
    pandas.DataFrame
        Columns ``freq_hz``, ``r_simplified_preset``, ``r_full_preset`` and, with a
        calibration, ``r_simplified_calibrated``, ``r_full_calibrated``.
    """
    s = 2j * np.pi * np.asarray(freq_hz, dtype=float)
    columns: dict[str, Any] = {"freq_hz": np.asarray(freq_hz, dtype=float)}
    sections = {"preset": presets.osu_section()}
    if damping is not None:
        sections["calibrated"] = calibrated_osu_section(damping)
    for label, section in sections.items():
        columns[f"r_simplified_{label}"] = np.asarray(attenuation_ratio(freq_hz, section),
                                                      dtype=float)
        locked = active_tf(section)["T0_to_T2"]
        passive = passive_tf(section)["T0_to_T2"]
        columns[f"r_full_{label}"] = np.abs(passive(s)) / np.abs(locked(s))
    return pd.DataFrame(columns)


def l2l1_map(ratios: np.ndarray, *, freq_hz: float = 0.74) -> tuple[pd.DataFrame, str]:
    """The L2/L1 map of the active dancer (OSU platform preset, L1 fixed).

    Parameters
    ----------
    ratios : ndarray
        Values of L2/L1.
    freq_hz : float
        Disturbance frequency at which the reduction is read, Hz.

    Returns
    -------
    (pandas.DataFrame, str)
        One row per ratio and model (``model``: ``"paper"`` or ``"first-principles"``) with
        ``rhp_zero_hz`` (NaN: none), ``stable``, ``reduction_percent``; and the tuning used.
    """
    base = presets.osu_section()
    assert base.actuator is not None
    lag = closed.ActuatorLag(base.actuator.bandwidth_hz)
    nominal = active_tf(base, x_terms=True)["U_to_T2"]
    tuned = tuning.tune_pi(nominal, sample_period=SAMPLE_PERIOD, actuator=lag, n_grid=300)
    controller = tuned.transfer_function()
    rows = []
    for ratio in ratios:
        section = base.replace(L2=float(ratio) * base.L1)
        for model, x_terms in (("paper", True), ("first-principles", False)):
            plant = active_tf(section, x_terms=x_terms)["U_to_T2"]
            zeros = tuning.rhp_zeros_hz(plant)
            loop = closed.analyze_loop(controller, plant, freq_hz=[freq_hz], actuator=lag,
                                       n_grid=100)
            rows.append({"L2_over_L1": float(ratio), "model": model,
                         "rhp_zero_hz": float(zeros[0]) if zeros else math.nan,
                         "stable": bool(loop.stable),
                         "reduction_percent": float(loop.reduction_percent[0]),
                         "peak_sensitivity": float(loop.peak_sensitivity)})
    how = (f"PI of eq. (24) tuned once on the paper's model at L2/L1 = {base.L2 / base.L1:.2f} "
           f"(kp = {tuned.kp:.3g}, ki = {tuned.ki:.3g}; {tuned.method}), T_s = "
           f"{SAMPLE_PERIOD:g} s, {base.actuator.bandwidth_hz:g} Hz actuator lag")
    return pd.DataFrame(rows), how


def simulator_l2l1(ctx: RunContext, ratios: np.ndarray, kp: float) -> pd.DataFrame:
    """The same map in the nonlinear simulator: the osu line's active dancer, L2 varied.

    The active dancer's downstream span (L2) is set to ratio × its upstream span (L1, 1.2 m on
    the built-in line); the PI calibrated at 56 fpm runs unchanged; the reduction is read
    at load cell B (span 2 of the paper's subsystem) against the locked run.

    Parameters
    ----------
    ctx : RunContext
        Run settings.
    ratios : ndarray
        Values of L2/L1.
    kp : float
        PI gain (Ki = 10 1/s · Kp).

    Returns
    -------
    pandas.DataFrame
        Rows with ``model = "simulator"``.
    """
    from webtension.experiments import simtools
    from webtension.experiments.calibration import ACTIVE_KI_OVER_KP, osu_endless_runs

    duration, start = osu_endless_runs(ctx)
    base = simtools.load("osu").with_settings(speed=ENDLESS_RUNS[0].speed)
    names = simtools.endless_names(base)
    l1 = next(sp.length for sp in base.spans if sp.name == names.l1_span)
    f0 = ENDLESS_RUNS[0].speed / simtools.disturbance_circumference(base)
    rows = []
    for ratio in ratios:
        ctx.say(f"simulator, L2/L1 = {ratio:g}")
        line = simtools.with_span_length(base, names.l2_span, float(ratio) * l1)
        seed = ctx.stream_seed("l2l1")
        locked = simtools.run_line(line.with_locked(), duration=duration, seed=seed)
        controller = PaperPI(kp=kp, ki=ACTIVE_KI_OVER_KP * kp, sample_period=1e-3)
        run = simtools.run_line(line.with_locked(names.passive), controller, duration=duration,
                                seed=seed)
        _, x0, fs = locked.signal(names.column("b"), start=start)
        _, x, _ = run.signal(names.column("b"), start=start)
        reduction = 100.0 * (1.0 - simtools.amplitude(x, fs, f0) / simtools.amplitude(x0, fs, f0))
        rows.append({"L2_over_L1": float(ratio), "model": "simulator", "rhp_zero_hz": math.nan,
                     "stable": bool(run.ok), "reduction_percent": float(reduction),
                     "peak_sensitivity": math.nan})
    return pd.DataFrame(rows)


def _loss_past_2(frame: pd.DataFrame, model: str) -> float:
    sub = frame[frame["model"] == model]
    below = sub[sub["L2_over_L1"] < 2.0]
    above = sub[sub["L2_over_L1"] > 2.0]
    if below.empty or above.empty:
        return math.nan
    def attenuation(part: pd.DataFrame) -> float:
        return float(np.mean(np.where(part["stable"], np.maximum(part["reduction_percent"], 0.0),
                                      0.0)))

    ref = attenuation(below)
    if ref <= 0.0:
        # Nothing works below 2 either: whatever is lost is not lost at 2.
        return 0.0
    return float(np.clip(1.0 - attenuation(above) / ref, 0.0, 1.0))


def _passive_figure(curves: pd.DataFrame, resonance: float,
                    simulated: dict[float, float] | None = None) -> FigureOutput:
    fig, ax = new_figure(height=3.8)
    f = curves["freq_hz"]
    styles = {"r_simplified_preset": ("eq. (22), preset b", "C0", "--"),
              "r_simplified_calibrated": ("eq. (22), calibrated b", "C0", "-"),
              "r_full_preset": ("full model (18) / locked, preset b", "C1", "--"),
              "r_full_calibrated": ("full model (18) / locked, calibrated b", "C1", "-")}
    for column, (label, color, style) in styles.items():
        if column in curves:
            ax.loglog(f, curves[column], style, color=color, label=label)
    for run in ENDLESS_RUNS:
        ax.axvline(run.fundamental_hz, color="0.3", lw=0.8, ls=":")
        ax.annotate(f" {run.fundamental_hz:g} Hz", (run.fundamental_hz, 0.03),
                    xycoords=("data", "axes fraction"), fontsize=8)
    ax.axvline(resonance, color="C3", lw=0.8, ls="-.")
    ax.annotate(f" resonance {resonance:.1f} Hz", (resonance, 0.97),
                xycoords=("data", "axes fraction"), fontsize=8, color="C3", va="top")
    if simulated:
        freqs = sorted(simulated)
        ax.plot(freqs, [max(1.0 - simulated[f] / 100.0, 1e-3) for f in freqs], "D", color="C3",
                ms=6, label="simulator, osu line (1 − reduction at cell A)")
    ax.axhline(1.0, color="0.5", lw=0.8)
    ax.set_xlabel("disturbance frequency (Hz)")
    ax.set_ylabel("attenuation ratio r(ω)")
    ax.set_title("Passive dancer, OSU platform: r(ω), smaller is better")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    return FigureOutput(
        "passive_r_omega", "r(ω) of the passive dancer with the disturbance frequencies",
        "Eq. (22) of the paper for the preset dancer guess and the dancer whose damping is "
        "calibrated to the 28 % of Fig. 11; beside it the full linear model (18), as the "
        "ratio of |T2/T0| with the passive dancer to |T2/T0| with the dancer locked, and the "
        "nonlinear simulator's result (diamonds, its own calibrated damping). Dotted: the "
        "0.74 Hz and 2.7 Hz fundamentals of Figs. 11 and 12.", figure_png(fig), curves)


def _l2l1_figure(frame: pd.DataFrame, how: str) -> FigureOutput:
    fig, (ax1, ax2) = new_figure(2, 1, height=5.2, sharex=True)
    labels = {"paper": "paper's linear model (9)", "first-principles":
              "first-principles linear model", "simulator": "nonlinear simulator (cell B)"}
    for model, color in (("paper", "C0"), ("first-principles", "C2"), ("simulator", "C1")):
        sub = frame[frame["model"] == model]
        if sub.empty:
            continue
        shown = np.where(sub["stable"], np.maximum(sub["reduction_percent"], 0.0), 0.0)
        scale = float(np.max(shown)) if np.max(shown) > 0 else 1.0
        note = f"max {scale:.3g} %" if np.max(shown) > 0 else "no working loop"
        ax1.plot(sub["L2_over_L1"], shown / scale, "o-", color=color,
                 label=f"{labels[model]} ({note})")
        bad = sub[~sub["stable"]]
        ax1.plot(bad["L2_over_L1"], np.zeros(len(bad)), "x", color=color, ms=9)
        if model != "simulator":
            zeros = sub["rhp_zero_hz"].to_numpy()
            ax2.plot(sub["L2_over_L1"], np.where(np.isfinite(zeros), zeros, np.nan), "s-",
                     color=color, label=labels[model])
    for ax in (ax1, ax2):
        ax.axvline(2.0, color="C3", lw=1.0, ls="--")
        ax.grid(True, alpha=0.3)
    ax1.set_ylabel("reduction at 0.74 Hz,\nrelative to its max (x: unstable)")
    ax1.set_title("Active dancer vs L2/L1 (fixed PI tuned at the platform's geometry)")
    ax1.legend(fontsize=8)
    ax2.set_ylabel("RHP zero of U→T2 (Hz)")
    ax2.set_xlabel("L2 / L1")
    ax2.legend(fontsize=8)
    return FigureOutput(
        "l2l1_map", "The L2/L1 map: attenuation and right-half-plane zero against L2/L1",
        f"Both models of U → T2, the paper's (with the X terms) and the first-principles one "
        f"(without them), and the nonlinear simulator's active dancer on the osu line (L2 = "
        f"the active dancer's downstream span varied, the calibrated PI unchanged, "
        f"reduction at load cell B). {how}. Each "
        "curve is scaled by its own maximum (in the legend; the linear models' T0/T3 "
        "boundaries make their absolute reductions tiny); a cross marks a closed loop that "
        "does not work (unstable, or slack web/end stop in the simulator). The dashed line is "
        "the paper's limit L2 = 2 L1. For the first-principles linear model the PI's "
        "integrator is cancelled by the zero of U → T2 at s = 0, so its loop is only "
        "marginally stable at every L2/L1.", figure_png(fig), frame)


def run(ctx: RunContext, done: dict[str, ExperimentResult]) -> ExperimentResult:
    """Compute both maps.

    Parameters
    ----------
    ctx : RunContext
        Run settings.
    done : dict
        Earlier results (the calibrated damping from ``done["calibration"]``, the simulated
        passive reductions from ``done["endless"]``).

    Returns
    -------
    ExperimentResult
        Metrics ``r_min_above_resonance``, ``paper_loss_past_2``,
        ``first_principles_loss_past_2``.
    """
    simplified = simplified_passive
    calibration = done.get("calibration")
    damping = calibration.metrics.get("passive_damping") if calibration else None
    result = ExperimentResult(
        key="frequency_maps", title="Passive dancer r(ω) and the L2/L1 constraint",
        description=(
            "The paper's two analytical results. r(ω) (eq. 22) says a passive dancer attenuates "
            "low-frequency disturbances only; the right-half-plane zero of U → T2 (eq. 13) says "
            "an active dancer needs L2 < 2 L1. The paper's linear model keeps the X terms of "
            "eqs. (2) and (4); a derivation from conservation of mass in a span of varying "
            "length has no such terms (docs/linearization.md), and without them U → T2 has no "
            "right-half-plane zero for any L2/L1. Both are shown."))
    ctx.say("r(ω)")
    freq = np.geomspace(0.1, 200.0, 120 if ctx.quick else 400)
    curves = passive_ratio_curves(freq, damping)
    section = (calibrated_osu_section(damping) if damping is not None
               else presets.osu_section())
    f_res = float(simplified.resonance_hz(section))
    column = "r_simplified_calibrated" if damping is not None else "r_simplified_preset"
    above = curves[(curves["freq_hz"] >= f_res) & (curves["freq_hz"] <= 10 * f_res)]
    result.metrics["r_min_above_resonance"] = float(above[column].min())
    result.metrics["resonance_hz"] = f_res
    endless = done.get("endless")
    simulated = {}
    if endless is not None:
        for run_spec, key in zip(ENDLESS_RUNS, ("passive_56", "passive_200"), strict=True):
            if key in endless.metrics:
                simulated[run_spec.fundamental_hz] = endless.metrics[key]
    result.figures.append(_passive_figure(curves, f_res, simulated))
    for run56 in ENDLESS_RUNS:
        key = "calibrated" if damping is not None else "preset"
        speed_section = (calibrated_osu_section(damping, speed=run56.speed)
                         if damping is not None else section.replace(speed=run56.speed))
        r = float(simplified.attenuation_ratio([run56.fundamental_hz], speed_section)[0])
        number = paper_number(run56.key, "passive reduction")
        fitted = run56 is ENDLESS_RUNS[0] and damping is not None
        result.comparisons.append(Comparison.against(
            number, 100.0 * (1.0 - r), model=f"eq. (22), {key} b",
            note="fitted to this number (calibration)" if fitted else "",
            role="calibrated" if fitted else "prediction"))
    ctx.say("L2/L1 map")
    ratios = np.array([0.5, 1.5, 2.5, 3.5]) if ctx.quick else np.array(
        [0.5, 0.8, 1.0, 1.3, 1.6, 1.9, 2.1, 2.4, 2.8, 3.2, 4.0])
    try:
        frame, how = l2l1_map(ratios)
    except WebtensionError as exc:
        result.missing.append(f"L2/L1 map: {exc}")
        return result
    calibration = done.get("calibration")
    kp = calibration.metrics.get("sim_active_kp") if calibration is not None else None
    if kp is not None:
        try:
            frame = pd.concat([frame, simulator_l2l1(ctx, ratios, kp)], ignore_index=True)
        except WebtensionError as exc:
            result.missing.append(f"L2/L1 map in the simulator: {exc}")
    else:
        result.missing.append("L2/L1 map in the simulator: no calibrated PI gain")
    result.metrics["paper_loss_past_2"] = _loss_past_2(frame, "paper")
    result.metrics["first_principles_loss_past_2"] = _loss_past_2(frame, "first-principles")
    if (frame["model"] == "simulator").any():
        sim_loss = _loss_past_2(frame, "simulator")
        result.metrics["simulator_loss_past_2"] = sim_loss
        paper_loss = result.metrics["paper_loss_past_2"]
        agree = (paper_loss > 0.5) == (sim_loss > 0.5)
        result.description += (
            f"\n\nWhat the evidence supports: with the same PI, the paper's linear model loses "
            f"{100 * paper_loss:.0f} % of its attenuation past L2/L1 = 2, the nonlinear "
            f"simulator {100 * sim_loss:.0f} %. "
            + ("The two agree." if agree else
               "They disagree; the simulator (conservation of mass in spans of varying length, "
               "the physics the paper's own derivation starts from) is the better evidence, so "
               "the report follows it: the L2 < 2 L1 constraint comes from the X terms of the "
               "paper's eqs. (2) and (4), not from the line."))
    result.figures.append(_l2l1_figure(frame, how))
    stable = frame.pivot(index="L2_over_L1", columns="model", values="stable")
    result.tables["l2l1_stability"] = stable.reset_index()
    return result
