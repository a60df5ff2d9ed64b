"""Conclusions 4 and 5: actuator bandwidth and force capacity, load-cell bandwidth and location.

Both studies use the OSU endless platform's active dancer (passive dancer locked) and the one
standard of :mod:`webtension.experiments.standard`: for every configuration the line is
linearized again and the PI, IMC and STC are retuned to Ms ≤ 1.6 (the STC to the PI's
crossover); the IMC's internal model is at the frequency estimated from the first seconds of
the log (before the switch-on at :data:`SWITCH_ON_S`); each nonlinear run is judged by
:func:`webtension.analysis.working_loop.assess_loop`, and a run that is not a working loop
counts as no attenuation.

Actuator study (conclusion 4), at 200 fpm: :data:`BANDWIDTHS_HZ` × :data:`force_limits` ×
PI/IMC/STC under the :data:`DISTURBANCES`: tones at the Fig. 15 frequencies (the out-of-round
roller's radius set for each at the fixed speed, its eccentricity kept), a runout with 2nd and
3rd harmonics, and a speed ramp 56 → 200 fpm (the runout sweeping 0.74 → 2.7 Hz). Figure of
merit: peak-to-peak tension at load cell A in % of the reference (what a line engineer calls
the tolerance) and the reduction against the locked run (tones: FFT amplitude at the tone;
others: RMS of the deviation).

Load-cell study (conclusion 5), at 56 and 200 fpm: the controller's load cell at
:data:`LOAD_CELL_BANDWIDTHS_HZ` and at the other location (before the dancer), the PI retuned
per load cell.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from webtension.experiments import simtools, standard
from webtension.experiments.context import RunContext
from webtension.experiments.definitions import ENDLESS_RUNS, FIG15_FREQUENCIES_HZ
from webtension.experiments.results import Assumption, ExperimentResult, FigureOutput
from webtension.report.figures import figure_png, new_figure

__all__ = [
    "BANDWIDTHS_HZ",
    "DISTURBANCES",
    "LOAD_CELL_BANDWIDTHS_HZ",
    "Disturbance",
    "actuator_study",
    "force_limits",
    "judge_actuator",
    "judge_load_cell",
    "load_cell_study",
    "run",
]

#: Actuator bandwidths, Hz: from below the disturbances (0.74-15.5 Hz) to far above them.
BANDWIDTHS_HZ: tuple[float, ...] = (1.0, 3.0, 10.0, 30.0, 100.0)
#: Bandwidths of the controller's load cell, Hz.
LOAD_CELL_BANDWIDTHS_HZ: tuple[float, ...] = (2.0, 5.0, 10.0, 50.0, 200.0)
#: Controller switch-on, s (the log before it is what the IMC's frequency is estimated from).
SWITCH_ON_S = 3.0
#: Part of the open-loop log the frequency is estimated from, s.
ESTIMATE_WINDOW_S = (0.5, SWITCH_ON_S)
#: Start of the measurement window, s (2 s of switch-on transient left out).
MEASURE_FROM_S = SWITCH_ON_S + 2.0


@dataclass(frozen=True)
class Disturbance:
    """One disturbance of the actuator study.

    Parameters
    ----------
    name : str
        Label (``"tone 7.5 Hz"``, ``"harmonics 2.7 Hz ×1,2,3"``, ``"speed ramp 56-200 fpm"``).
    kind : str
        ``"tone"``, ``"harmonics"`` or ``"ramp"``.
    freq_hz : float
        Fundamental at 200 fpm, Hz (the ramp: at its end).
    """

    name: str
    kind: str
    freq_hz: float


#: The disturbances of the actuator study.
DISTURBANCES: tuple[Disturbance, ...] = (
    *(Disturbance(f"tone {f:g} Hz", "tone", f) for f in FIG15_FREQUENCIES_HZ),
    Disturbance("harmonics 2.7 Hz ×1,2,3", "harmonics", 2.67),
    Disturbance("speed ramp 56-200 fpm", "ramp", 2.67),
)


def force_limits(line: Any) -> tuple[float, float]:
    """The two force capacities: the static load 2·T plus 5 N, and 300 N (the line's own).

    Parameters
    ----------
    line : webtension.sim.Line
        The osu line.

    Returns
    -------
    (float, float)
        Force limits, N.
    """
    reference = float(line.control.reference)
    return (round(2.0 * reference + 5.0, 1), 300.0)


def _disturbed(base: Any, names: simtools.EndlessNames, dist: Disturbance) -> tuple[Any, Any]:
    """The line with the disturbance, and the speed profile (None for a constant speed)."""
    ecc = next(e for e in base.elements if e.runout is not None)
    eccentricity = max(abs(a) for _, a, _ in ecc.runout.harmonics)
    if dist.kind == "tone":
        # The eccentricity scales with the radius (same relative runout, so the same speed
        # modulation and a comparable tension disturbance at every tone).
        radius = base.settings.speed / (2.0 * math.pi * dist.freq_hz)
        runout = dataclasses.replace(ecc.runout, harmonics=(
            (1.0, eccentricity * radius / ecc.radius, 0.0),))
        return simtools.replace_element(base, ecc.name, radius=radius, runout=runout), None
    if dist.kind == "harmonics":
        runout = dataclasses.replace(ecc.runout, harmonics=(
            (1.0, eccentricity, 0.0), (2.0, eccentricity / 2.0, 0.7),
            (3.0, eccentricity / 3.0, 1.9)))
        return simtools.replace_element(base, ecc.name, runout=runout), None
    slow = ENDLESS_RUNS[0].speed
    return base.with_settings(speed=slow), ((MEASURE_FROM_S - 1.0, slow),
                                            (None, base.settings.speed))


def _window(ctx: RunContext) -> float:
    return ctx.scale(13.0, 9.0)


def _profile(profile: Any, duration: float) -> Any:
    if profile is None:
        return None
    (t0, v0), (_, v1) = profile
    return ((t0, v0), (duration, v1))


def _measure(run: simtools.Run, column: str, fs: float, dist_kind: str, f0: float,
             locked: np.ndarray) -> tuple[float, float]:
    """(reduction %, p2p in N) of the measurement window against the locked run."""
    _, y, _ = run.signal(column, start=MEASURE_FROM_S)
    p2p = float(np.ptp(y))
    if dist_kind == "tone":
        red = 100.0 * (1.0 - simtools.amplitude(y, fs, f0) / simtools.amplitude(locked, fs, f0))
    else:
        red = 100.0 * (1.0 - float(np.std(y)) / float(np.std(locked)))
    return red, p2p


def actuator_study(ctx: RunContext) -> pd.DataFrame:
    """Every actuator × force capacity × disturbance × controller (the module docstring).

    Parameters
    ----------
    ctx : RunContext
        Run settings (``quick``: 3 bandwidths, 3 disturbances).

    Returns
    -------
    pandas.DataFrame
        Columns ``bandwidth_hz``, ``force_limit_N``, ``disturbance``, ``controller``,
        ``reduction_percent`` (NaN: not a working loop), ``tension_p2p_percent``, ``working``,
        ``events``, ``design``, ``estimated_hz``, ``locked_p2p_percent``.
    """
    spec = ENDLESS_RUNS[1]
    base = simtools.load("osu").with_settings(speed=spec.speed)
    names = simtools.endless_names(base)
    reference = float(base.control.reference)
    column = names.column("a")
    duration = _window(ctx)
    bandwidths = (1.0, 10.0, 100.0) if ctx.quick else BANDWIDTHS_HZ
    dists = ((DISTURBANCES[0], DISTURBANCES[-3], DISTURBANCES[-1]) if ctx.quick
             else DISTURBANCES)
    limits = force_limits(base)
    seed = ctx.stream_seed("actuator")
    rows = []
    designs_at: dict[tuple[float, float], tuple[standard.LinearDesign, standard.Design,
                                                standard.Design]] = {}
    for dist in dists:
        line0, profile = _disturbed(base, names, dist)
        profile = _profile(profile, duration)
        locked = simtools.run_line(line0.with_locked(), duration=duration, seed=seed,
                                   speed_profile=profile)
        t, x, fs = locked.signal(column)
        estimate = standard.estimate_frequency(x, fs, seconds=ESTIMATE_WINDOW_S[1]
                                               - ESTIMATE_WINDOW_S[0],
                                               start_s=ESTIMATE_WINDOW_S[0], time0=float(t[0]))
        _, x_win, _ = locked.signal(column, start=MEASURE_FROM_S)
        f_true = (float(line0.settings.speed / simtools.disturbance_circumference(line0))
                  if dist.kind != "ramp" else math.nan)
        locked_p2p = 100.0 * float(np.ptp(x_win)) / reference
        for bandwidth in bandwidths:
            ctx.say(f"actuator {bandwidth:g} Hz, {dist.name}")
            tuned = simtools.with_actuator(line0, names.active, bandwidth=float(bandwidth))
            key = (float(bandwidth), float(line0.settings.speed))
            if key not in designs_at:  # the plant depends on the actuator and the speed only
                design = standard.LinearDesign.of_line(
                    simtools.with_actuator(base.with_settings(speed=key[1]), names.active,
                                           bandwidth=key[0]).with_locked(names.passive))
                pi = design.tune_pi()
                designs_at[key] = (design, pi, design.tune_stc(pi))
            design, pi, stc = designs_at[key]
            designs = {"pi": pi, "imc": design.tune_imc(estimate), "stc": stc}
            for limit in limits:
                line = simtools.with_actuator(tuned, names.active,
                                              max_force=float(limit)).with_locked(names.passive)
                for name, d in designs.items():
                    run, used = standard.run_designed(line, d, duration=duration, seed=seed,
                                                      switch_on=SWITCH_ON_S,
                                                      speed_profile=profile)
                    if run is None:
                        red, p2p, ok, events = math.nan, math.nan, False, d.reason
                    else:
                        red, p2p = _measure(run, column, fs, dist.kind, f_true, x_win)
                        ok, events = run.ok, run.events
                    rows.append({
                        "bandwidth_hz": float(bandwidth), "force_limit_N": float(limit),
                        "disturbance": dist.name, "controller": name,
                        "reduction_percent": red if ok else math.nan,
                        "tension_p2p_percent": 100.0 * p2p / reference if ok else math.nan,
                        "working": bool(ok), "events": events if not ok else "",
                        "design": used.describe(), "estimated_hz": estimate,
                        "true_hz": f_true, "locked_p2p_percent": locked_p2p})
    return pd.DataFrame(rows)


def achieved_tolerance(frame: pd.DataFrame) -> pd.DataFrame:
    """Per actuator and disturbance: the best working controller's p2p (none: the locked p2p).

    Parameters
    ----------
    frame : pandas.DataFrame
        :func:`actuator_study`'s table.

    Returns
    -------
    pandas.DataFrame
        Columns ``bandwidth_hz``, ``force_limit_N``, ``disturbance``, ``tolerance_percent``,
        ``best``.
    """
    rows = []
    for key, group in frame.groupby(["bandwidth_hz", "force_limit_N", "disturbance"],
                                    sort=True):
        ok = group[group["working"]]
        if ok.empty:
            value, best = float(group["locked_p2p_percent"].iloc[0]), "none works"
        else:
            i = ok["tension_p2p_percent"].idxmin()
            value, best = float(ok.loc[i, "tension_p2p_percent"]), str(ok.loc[i, "controller"])
        rows.append({"bandwidth_hz": key[0], "force_limit_N": key[1], "disturbance": key[2],
                     "tolerance_percent": value, "best": best})
    return pd.DataFrame(rows)


def judge_actuator(frame: pd.DataFrame) -> tuple[bool, bool, str]:
    """The test of conclusion 4 (docs/reproduction.md), applied to :func:`actuator_study`.

    Parameters
    ----------
    frame : pandas.DataFrame
        The study's table.

    Returns
    -------
    (bool, bool, str)
        The bandwidth part, the capacity part, and the evidence in words.
    """
    tol = achieved_tolerance(frame)
    strong = tol["force_limit_N"].max()
    weak = tol["force_limit_N"].min()
    tighter = 0
    words = []
    dists = list(dict.fromkeys(tol["disturbance"]))
    for dist in dists:
        seq = tol[(tol["disturbance"] == dist) & (tol["force_limit_N"] == strong)].sort_values(
            "bandwidth_hz")["tolerance_percent"].to_numpy()
        gain = seq[-1] <= 0.8 * seq[0]
        mono = bool(np.all(seq[1:] <= 1.05 * seq[:-1]))
        tighter += int(gain and mono)
        words.append(f"{dist}: {seq[0]:.2f} → {seq[-1]:.2f} %")
    bandwidth_holds = tighter * 2 >= len(dists)
    pivot = tol.pivot_table(index=["bandwidth_hz", "disturbance"], columns="force_limit_N",
                            values="tolerance_percent")
    ratio = pivot[strong] / pivot[weak]
    capacity_holds = bool(np.all(ratio <= 1.05) and np.any(ratio <= 0.8))
    evidence = (f"achieved p2p tolerance (best working controller, % of the reference) from the "
                f"slowest to the fastest actuator at {strong:g} N: " + "; ".join(words)
                + f" — tighter by ≥ 20 % and monotone in {tighter} of {len(dists)} "
                f"disturbances; {weak:g} N vs {strong:g} N capacity: the larger is tighter by "
                f"≥ 20 % at {int(np.sum(ratio <= 0.8))} of {len(ratio)} points and looser by "
                f"> 5 % at {int(np.sum(ratio > 1.05))}")
    return bandwidth_holds, capacity_holds, evidence


def load_cell_study(ctx: RunContext) -> pd.DataFrame:
    """The controller's load cell: bandwidth and location, the PI retuned per load cell.

    Parameters
    ----------
    ctx : RunContext
        Run settings.

    Returns
    -------
    pandas.DataFrame
        Columns ``speed_fpm``, ``load_cell``, ``load_cell_bandwidth_hz``,
        ``reduction_percent`` (at load cell A; NaN: not a working loop), ``tension_p2p_percent``,
        ``working``, ``events``, ``design``.
    """
    rows = []
    duration = _window(ctx)
    bandwidths = (2.0, 10.0, 200.0) if ctx.quick else LOAD_CELL_BANDWIDTHS_HZ
    for spec in ENDLESS_RUNS:
        base = simtools.load("osu").with_settings(speed=spec.speed)
        names = simtools.endless_names(base)
        reference = float(base.control.reference)
        column = names.column("a")
        seed = ctx.stream_seed(f"loadcell-{spec.key}")
        locked = simtools.run_line(base.with_locked(), duration=duration, seed=seed)
        _, x_win, fs = locked.signal(column, start=MEASURE_FROM_S)
        f0 = spec.speed / simtools.disturbance_circumference(base)
        cell_b = next(c for c in base.load_cells if c.name == names.cell_b)
        configs: list[tuple[str, float, Any]] = [
            (f"B (after the dancer), {bw:g} Hz", bw,
             simtools.with_load_cell(base, names.cell_b, bandwidth=float(bw)))
            for bw in bandwidths]
        configs.append((f"A (before the dancer), {cell_b.bandwidth:g} Hz", cell_b.bandwidth,
                        dataclasses.replace(base, control=dataclasses.replace(
                            base.control, sensor=names.cell_a))))
        for label, bandwidth, line in configs:
            ctx.say(f"{spec.speed_fpm:g} fpm, load cell {label}")
            line = line.with_locked(names.passive)
            pi = standard.LinearDesign.of_line(line).tune_pi()
            run, used = standard.run_designed(line, pi, duration=duration, seed=seed,
                                              switch_on=SWITCH_ON_S)
            ok = run is not None and run.ok
            red, p2p = (_measure(run, column, fs, "tone", f0, x_win) if run is not None
                        else (math.nan, math.nan))
            rows.append({"speed_fpm": spec.speed_fpm, "load_cell": label,
                         "load_cell_bandwidth_hz": float(bandwidth),
                         "reduction_percent": red if ok else math.nan,
                         "tension_p2p_percent": 100.0 * p2p / reference if ok else math.nan,
                         "working": ok,
                         "events": "" if ok else (run.events if run is not None
                                                  else pi.reason),
                         "design": used.describe()})
    return pd.DataFrame(rows)


def judge_load_cell(frame: pd.DataFrame) -> tuple[bool, str]:
    """The test of conclusion 5 (docs/reproduction.md): > 5 points or > 20 % p2p, either speed.

    Parameters
    ----------
    frame : pandas.DataFrame
        :func:`load_cell_study`'s table.

    Returns
    -------
    (bool, str)
    """
    holds = False
    words = []
    for speed, group in frame.groupby("speed_fpm", sort=False):
        counted = group["reduction_percent"].where(group["working"], 0.0).fillna(0.0)
        p2p = group["tension_p2p_percent"]
        points = float(counted.max() - counted.min())
        finite = p2p[np.isfinite(p2p)]
        relative = (float(finite.max() / finite.min() - 1.0) if len(finite) >= 2
                    and finite.min() > 0 else math.nan)
        failed = int((~group["working"]).sum())
        holds = holds or points > 5.0 or (math.isfinite(relative) and relative > 0.2)
        words.append(f"{speed:g} fpm: reduction {counted.min():.1f}-{counted.max():.1f} % "
                     f"({points:.1f} points), p2p {finite.min():.2f}-{finite.max():.2f} % of "
                     f"the reference (+{100 * relative:.0f} %)"
                     + (f", {failed} load cell(s) without a working loop (0 %)" if failed
                        else ""))
    return holds, "PI retuned per load cell (Ms ≤ 1.6): " + "; ".join(words)


def _figure(actuator: pd.DataFrame, cells: pd.DataFrame) -> FigureOutput:
    tol = achieved_tolerance(actuator)
    fig, (ax1, ax2) = new_figure(1, 2, width=10.0, height=3.8)
    strong = tol["force_limit_N"].max()
    for i, dist in enumerate(dict.fromkeys(tol["disturbance"])):
        for limit, style in ((strong, "-"), (tol["force_limit_N"].min(), ":")):
            sub = tol[(tol["disturbance"] == dist) & (tol["force_limit_N"] == limit)]
            ax1.loglog(sub["bandwidth_hz"], sub["tolerance_percent"], style, marker="o",
                       color=f"C{i % 10}", ms=3,
                       label=f"{dist}" if limit == strong else None)
    ax1.set_xlabel("actuator bandwidth (Hz)")
    ax1.set_ylabel("p2p tension at cell A (% of reference)")
    ax1.set_title(f"OSU 200 fpm: best working controller; solid {strong:g} N, dotted "
                  f"{tol['force_limit_N'].min():g} N", fontsize=8)
    ax1.grid(True, which="both", alpha=0.3)
    ax1.legend(fontsize=6)
    for i, (speed, group) in enumerate(cells.groupby("speed_fpm", sort=False)):
        b = group[group["load_cell"].str.startswith("B")]
        shown = b["reduction_percent"].where(b["working"], 0.0).fillna(0.0)
        ax2.semilogx(b["load_cell_bandwidth_hz"], shown, "o-", color=f"C{i}",
                     label=f"{speed:g} fpm, reads B")
        bad = b[~b["working"]]
        ax2.plot(bad["load_cell_bandwidth_hz"], np.zeros(len(bad)), "x", color="C3", ms=9)
        a = group[group["load_cell"].str.startswith("A")]
        ax2.axhline(float(a["reduction_percent"].where(a["working"], 0.0).fillna(0.0).iloc[0]),
                    color=f"C{i}", ls="--", lw=0.8, label=f"{speed:g} fpm, reads A")
    ax2.set_xlabel("controller's load-cell bandwidth (Hz)")
    ax2.set_ylabel("reduction at cell A (%)")
    ax2.set_title("PI retuned per load cell (x: not a working loop = 0 %)", fontsize=8)
    ax2.grid(True, which="both", alpha=0.3)
    ax2.legend(fontsize=7)
    return FigureOutput(
        "actuator_loadcell", "Actuator bandwidth and capacity; load-cell bandwidth and location",
        "Left: the tension tolerance (peak-to-peak at load cell A, % of the 36.5 N reference) "
        "that the best working controller (PI, IMC or STC, each retuned per actuator to "
        "Ms ≤ 1.6) achieves on the OSU line at 200 fpm, against the actuator's bandwidth, for "
        "each disturbance; solid: the larger force capacity, dotted: the smaller. When no "
        "controller works the locked line's p2p is drawn. Right: the reduction at load cell A "
        "with the PI retuned for each load cell the controller reads (after the dancer at "
        "several bandwidths; dashed: before it). Data: actuator_bandwidth.csv, "
        "load_cell.csv.", figure_png(fig), tol)


def run(ctx: RunContext, done: dict[str, ExperimentResult]) -> ExperimentResult:
    """Conclusions 4 and 5 on the OSU line (the module docstring).

    Parameters
    ----------
    ctx : RunContext
        Run settings.
    done : dict
        Earlier results (unused: everything is retuned here).

    Returns
    -------
    ExperimentResult
        Key ``hardware``; metrics ``actuator_bandwidth_holds``, ``actuator_capacity_holds``,
        ``load_cell_holds`` (1/0); tables ``actuator_bandwidth`` and ``load_cell``.
    """
    result = ExperimentResult(
        key="hardware", title="Actuator and load cell (conclusions 4 and 5)",
        description=(
            "The two hardware effects the paper names (actuator bandwidth and load capacity; "
            "load-cell bandwidth and location) on the OSU line's active dancer, every "
            "controller retuned per configuration to the same robustness bound (Ms ≤ 1.6 on "
            "the linearized line), the IMC's frequency estimated from the first seconds of "
            "the log, failed loops counted as no attenuation."))
    actuator = actuator_study(ctx)
    bandwidth_ok, capacity_ok, evidence = judge_actuator(actuator)
    result.metrics["actuator_bandwidth_holds"] = float(bandwidth_ok)
    result.metrics["actuator_capacity_holds"] = float(capacity_ok)
    result.evidence["actuator"] = evidence
    cells = load_cell_study(ctx)
    cell_ok, cell_evidence = judge_load_cell(cells)
    result.metrics["load_cell_holds"] = float(cell_ok)
    result.evidence["load_cell"] = cell_evidence
    result.tables["actuator_bandwidth"] = actuator
    result.tables["load_cell"] = cells
    result.figures.append(_figure(actuator, cells))
    failed = actuator[~actuator["working"]]
    if not failed.empty:
        result.notes.append(f"actuator study: {len(failed)} of {len(actuator)} runs are not a "
                            "working loop (counted as 0 %; see actuator_bandwidth.csv)")
    limits = force_limits(simtools.load("osu"))
    result.assumptions.append(Assumption(
        "actuator study", "OSU line, 200 fpm; bandwidths "
        f"{', '.join(f'{b:g}' for b in BANDWIDTHS_HZ)} Hz; force capacities {limits[0]:g} N "
        f"(the static 2·T load + 5 N) and {limits[1]:g} N",
        "tones set by the out-of-round roller's radius at the fixed speed (its 0.15 mm "
        "eccentricity kept); the harmonics disturbance adds a 2nd and 3rd harmonic of 1/2 and "
        "1/3 the eccentricity; the ramp runs 56 → 200 fpm after the switch-on"))
    return result
