"""Frequency-domain figures: r(ω) of the passive dancer, and the L2/L1 map of the active dancer.

r(ω)
    The attenuation ratio of eq. (22) (the paper's simplified model) for the preset dancer and
    for the calibrated one (:mod:`~webtension.experiments.calibration`), beside the ratio the
    full linear model (18) gives, ``|T2/T0|`` with the passive dancer over ``|T2/T0|`` with the
    dancer locked; the disturbance frequencies of Figs. 11 and 12 are marked.

L2/L1 map (conclusion 3)
    For L2/L1 from 0.5 to 4 (L1 fixed), in three models — the paper's linear model (9) (with
    the X terms of eqs. 2 and 4), the mass-balance linear model without them
    (webtension.model.paper_active, ``x_terms=False``) and the nonlinear simulator (the osu
    line, L2 varied) — the PI of eq. (24) is retuned at every ratio to ``Ms <= 1.6``
    (:mod:`webtension.experiments.standard`; the simulator: on its linearization, then the
    nonlinear run must be a working loop). The right-half-plane zero (rad/s, time constant) is
    reported beside the reduction at 0.74 Hz; a ratio where nothing works is NaN.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd

from webtension.analysis import closed_loop as closed
from webtension.control.pi import PaperPI
from webtension.design import tuning
from webtension.experiments import standard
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


#: Zeros faster than this are left out, rad/s (far above the 500 Hz Nyquist frequency of the
#: 1 ms loop; the linearized line's state space has numerical zeros at 1e7-1e9 rad/s).
ZERO_LIMIT_RAD_S = 2.0 * math.pi * 5000.0


def _zero(plant: Any) -> tuple[float, float]:
    """The slowest right-half-plane zero of a plant: (rad/s, time constant s); NaN when none."""
    zeros = [z for z in tuning.rhp_zeros_hz(plant) if 2.0 * math.pi * z < ZERO_LIMIT_RAD_S]
    if not zeros:
        return math.nan, math.nan
    rad = 2.0 * math.pi * float(zeros[0])
    return rad, 1.0 / rad


def l2l1_map(ratios: np.ndarray, *, freq_hz: float = 0.74) -> tuple[pd.DataFrame, str]:
    """The L2/L1 map in the two linear models, the PI retuned at every ratio (Ms ≤ 1.6).

    Parameters
    ----------
    ratios : ndarray
        Values of L2/L1 (L1 fixed at the OSU preset's).
    freq_hz : float
        Disturbance frequency at which the reduction is read, Hz.

    Returns
    -------
    (pandas.DataFrame, str)
        One row per ratio and model (``"paper"``: eq. 9 with the X terms;
        ``"mass-balance"``: without them) with ``rhp_zero_rad_s`` and ``rhp_zero_tau_s``
        (NaN: none), ``reduction_percent`` (NaN: no design meets the bound), ``design``; and
        the tuning rule in words.
    """
    base = presets.osu_section()
    assert base.actuator is not None
    lag = closed.ActuatorLag(base.actuator.bandwidth_hz)
    rows = []
    for ratio in ratios:
        section = base.replace(L2=float(ratio) * base.L1)
        for model, x_terms in (("paper", True), ("mass-balance", False)):
            plant = active_tf(section, x_terms=x_terms)["U_to_T2"]
            rad, tau = _zero(plant)
            design = standard.LinearDesign(plant, sample_period=SAMPLE_PERIOD, actuator=lag,
                                           time_scale_s=section.time_scale_s)
            pi = design.tune_pi()
            reduction = design.reduction_percent(pi, freq_hz) if pi.feasible else math.nan
            rows.append({"L2_over_L1": float(ratio), "model": model,
                         "rhp_zero_rad_s": rad, "rhp_zero_tau_s": tau,
                         "reduction_percent": reduction, "working": bool(pi.feasible),
                         "design": pi.describe()})
    how = (f"the PI of eq. (24) retuned at every L2/L1 to Ms ≤ {standard.MS_MAX:g} on each "
           f"model (T_s = {SAMPLE_PERIOD:g} s, {base.actuator.bandwidth_hz:g} Hz actuator lag)")
    return pd.DataFrame(rows), how


def simulator_l2l1(ctx: RunContext, ratios: np.ndarray) -> pd.DataFrame:
    """The same map in the nonlinear simulator: the osu line's active dancer, L2 varied.

    The active dancer's downstream span (L2) is set to ratio × its upstream span (L1); at every
    ratio the line is linearized and the PI retuned (Ms ≤ 1.6), then run in the nonlinear line
    (switched on at 3 s); the reduction is read at load cell B against the locked run. A ratio
    without a design or without a working loop is NaN.

    Parameters
    ----------
    ctx : RunContext
        Run settings.
    ratios : ndarray
        Values of L2/L1.

    Returns
    -------
    pandas.DataFrame
        Rows with ``model = "simulator"``.
    """
    from webtension.experiments import simtools
    from webtension.experiments.calibration import osu_endless_runs

    duration, _ = osu_endless_runs(ctx)
    switch_on, start = 3.0, 5.0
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
        active_only = line.with_locked(names.passive)
        design = standard.LinearDesign.of_line(active_only)
        plant = closed.line_plant(active_only).system
        rad, tau = _zero(plant)
        pi = design.tune_pi()
        run, used = standard.run_designed(active_only, pi, duration=duration, seed=seed,
                                          switch_on=switch_on)
        reduction = math.nan
        if run is not None and run.ok:
            _, x0, fs = locked.signal(names.column("b"), start=start)
            _, x, _ = run.signal(names.column("b"), start=start)
            reduction = 100.0 * (1.0 - simtools.amplitude(x, fs, f0)
                                 / simtools.amplitude(x0, fs, f0))
        rows.append({"L2_over_L1": float(ratio), "model": "simulator", "rhp_zero_rad_s": rad,
                     "rhp_zero_tau_s": tau, "reduction_percent": reduction,
                     "working": bool(run is not None and run.ok),
                     "design": used.describe() + ("" if run is None or run.ok
                                                  else f"; not a working loop: {run.events}")})
    return pd.DataFrame(rows)


def held_displacement(ctx: RunContext, rise_n: float = 7.29) -> dict[str, float]:
    """What a held dancer displacement does to an endless loop's tension, simulated.

    The osu line (passive dancer locked) with the active dancer's PI asked for the reference
    tension + ``rise_n``: the dancer moves until the loop carries it and is then held there.
    Its final displacement X beside the closed form ``X = ΔT · L_loop / (2 · w · EA)`` (the
    loop is stretched by 2·w·X): a held displacement raises every span's tension by
    ``2·w·EA·X / L_loop`` and creates no zero in U → T2.

    Parameters
    ----------
    ctx : RunContext
        Run settings.
    rise_n : float
        Tension rise asked for, N.

    Returns
    -------
    dict
        ``reference_N``, ``final_tension_N`` (mean span tension at the end),
        ``displacement_m`` (simulated), ``closed_form_m``, ``loop_length_m``, ``ea_N``.
    """
    from webtension.experiments import simtools
    from webtension.sim import SimOptions, simulate

    base = simtools.load("osu").with_settings(speed=ENDLESS_RUNS[0].speed)
    names = simtools.endless_names(base)
    line = base.with_locked(names.passive)
    reference = float(base.control.reference)
    result = simulate(line, PaperPI(kp=1e-3, ki=1e-2, sample_period=1e-3),
                      duration=ctx.scale(12.0, 8.0),
                      options=SimOptions(seed=ctx.stream_seed("held"),
                                         reference=reference + rise_n))
    t = np.asarray(result.time)
    tail = t >= t[-1] - 1.0
    spans = [c for c in result.columns if c.endswith(".tension_N")]
    final = float(np.mean([np.mean(result[c][tail]) for c in spans]))
    x = float(np.mean(result[f"{names.active}.position_m"][tail]))
    loop = float(sum(sp.length for sp in base.spans))
    ea = float(base.web.ea)
    wrap = float(base.element(names.active).dancer.wrap)
    return {"reference_N": reference, "final_tension_N": final, "displacement_m": abs(x),
            "closed_form_m": (final - reference) * loop / (2.0 * wrap * ea),
            "loop_length_m": loop, "ea_N": ea}


def judge_span(frame: pd.DataFrame, model: str) -> tuple[bool | None, float, float, int]:
    """Conclusion 3's test in one model: (shows, mean below 2, mean above 2, NaN count).

    A ratio where nothing works (NaN) counts as 0 % above 2 and is left out below 2; "shows"
    is None when nothing works below 2 either (then there is nothing to lose).

    Parameters
    ----------
    frame : pandas.DataFrame
        The map.
    model : str
        ``"paper"``, ``"mass-balance"`` or ``"simulator"``.

    Returns
    -------
    (bool or None, float, float, int)
    """
    sub = frame[frame["model"] == model]
    below = sub[sub["L2_over_L1"] < 2.0]["reduction_percent"]
    above = sub[sub["L2_over_L1"] > 2.0]["reduction_percent"].fillna(0.0)
    nan_count = int(sub["reduction_percent"].isna().sum())
    if below.dropna().empty:
        return None, math.nan, float(above.mean()), nan_count
    low = float(below.dropna().mean())
    high = float(above.mean())
    none_above = bool(sub[sub["L2_over_L1"] > 2.0]["reduction_percent"].isna().all())
    return bool(high < 0.5 * low or none_above), low, high, nan_count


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
    fig, (ax1, ax2, ax3) = new_figure(3, 1, height=7.0, sharex=True)
    styles = {"paper": ("paper's linear model (9), with the X terms", "C0"),
              "mass-balance": ("mass-balance linear model, no X terms", "C2"),
              "simulator": ("nonlinear simulator, osu line (cell B)", "C1")}
    for model, (label, color) in styles.items():
        sub = frame[frame["model"] == model]
        ax = ax1 if model == "simulator" else ax2
        values = sub["reduction_percent"].to_numpy()
        ax.plot(sub["L2_over_L1"], values, "o-", color=color, label=label)
        bad = sub[~np.isfinite(values)]
        ax.plot(bad["L2_over_L1"], np.zeros(len(bad)), "x", color="C3", ms=9)
        zeros = sub["rhp_zero_rad_s"].to_numpy()
        if np.any(np.isfinite(zeros)):
            ax3.semilogy(sub["L2_over_L1"], zeros, "s-", color=color, label=label)
    for ax in (ax1, ax2, ax3):
        ax.axvline(2.0, color="C3", lw=1.0, ls="--")
        ax.grid(True, alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
    ax1.set_ylabel("reduction at\n0.74 Hz (%)")
    ax1.set_title("Active dancer vs L2/L1, the PI retuned at every ratio (Ms ≤ 1.6); "
                  "x: nothing works", fontsize=9)
    ax2.set_ylabel("reduction at\n0.74 Hz (%)")
    ax3.set_ylabel("RHP zero of\nU→T2 (rad/s)")
    ax3.set_xlabel("L2 / L1")
    return FigureOutput(
        "l2l1_map", "The L2/L1 map: attenuation and right-half-plane zero against L2/L1",
        "Top: the nonlinear simulator's active dancer on the osu line (L2 = the active "
        "dancer's downstream span varied), reduction at load cell B. Middle: the two linear "
        "models of U → T2 with the same retuning (their reductions are tiny: T0 and T3 are "
        "held by the boundary rollers). Bottom: the slowest right-half-plane zero where one "
        f"exists (only the paper's model has one). {how}. The dashed line is the paper's limit "
        "L2 = 2 L1; a cross marks a ratio where no design meets the bound or the nonlinear run "
        "is not a working loop (NaN in the CSV).", figure_png(fig), frame)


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
        Metrics ``r_min_above_resonance``, ``resonance_hz``, ``span_<model>_shows`` (1/0/NaN),
        ``span_<model>_below`` / ``_above`` (mean reductions, %), ``held_displacement_mm``,
        ``held_closed_form_mm``; evidence ``span``.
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
    frame, how = l2l1_map(ratios)
    frame = pd.concat([frame, simulator_l2l1(ctx, ratios)], ignore_index=True)
    words = {}
    for model in ("paper", "mass-balance", "simulator"):
        shows, low, high, nans = judge_span(frame, model)
        result.metrics[f"span_{model}_shows"] = math.nan if shows is None else float(shows)
        result.metrics[f"span_{model}_below"] = low
        result.metrics[f"span_{model}_above"] = high
        sub = frame[frame["model"] == model]
        zeros = sub["rhp_zero_rad_s"].dropna()
        first = sub[sub["rhp_zero_rad_s"].notna()]["L2_over_L1"].min()
        zero_text = (f"RHP zero from +{zeros.min():.3g} rad/s (τ = {1 / zeros.min():.3g} s) to "
                     f"+{zeros.max():.3g} rad/s (τ = {1 / zeros.max():.3g} s) where it exists "
                     f"(L2/L1 ≥ {first:g})" if not zeros.empty else "no RHP zero at any ratio")
        words[model] = (f"mean reduction {low:.3g} % below 2, {high:.3g} % above"
                        + (f", {nans} ratio(s) where nothing works (NaN)" if nans else "")
                        + f"; {zero_text}")
    held = held_displacement(ctx)
    result.metrics["held_displacement_mm"] = 1e3 * held["displacement_m"]
    result.metrics["held_closed_form_mm"] = 1e3 * held["closed_form_m"]
    finding = (
        "What the physics backs: the X terms of eqs. (2) and (4) are what make the zero; a mass "
        "balance over a span of length L + X(t) linearized about a steady point gives only "
        "dX/dt terms; in an endless loop a held displacement raises every span's tension by "
        "2·EA·X / L_loop (the simulator here: "
        f"{held['reference_N']:.1f} → {held['final_tension_N']:.1f} N with the dancer held "
        f"{1e3 * held['displacement_m']:.2f} mm off, the closed form "
        f"{1e3 * held['closed_form_m']:.2f} mm for that rise), which creates no zero either; "
        "with bearing friction (γ > 0) the zero at the origin of U → T2 moves off it. "
        "The paper's zero, where it exists, is slow: it limits integral action over tens to "
        "hundreds of seconds, not attenuation at 0.74 Hz.")
    result.evidence["span"] = (
        f"the PI retuned at every L2/L1 (Ms ≤ {standard.MS_MAX:g}); reduction at 0.74 Hz. "
        f"Nonlinear simulator (the verdict): {words['simulator']}. Paper's linear model: "
        f"{words['paper']}. Mass-balance linear model: {words['mass-balance']}. {finding}")
    result.description += "\n\n" + finding
    result.figures.append(_l2l1_figure(frame, how))
    result.tables["l2l1_map"] = frame
    return result
