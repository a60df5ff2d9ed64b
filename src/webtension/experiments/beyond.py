"""Beyond the paper: better controllers, actuator bandwidth, load-cell bandwidth and placement.

1. **Controllers beyond PI/IMC/STC** (webtension.control, H4) on the Fife line at the paper's
   two speeds: the speed-following multi-harmonic IMC (fundamental and two harmonics, its
   response table from the simulator's own linearization, webtension.sim.linearize, H3) and the
   plug-in repetitive controller (period from the out-of-round roller). One free gain each,
   tuned in the simulator at 300 fpm like the paper's controllers.
2. **Actuator bandwidth** (the paper's conclusion 4): the OSU active dancer at 200 fpm
   (2.7 Hz) and 56 fpm (0.74 Hz), its electro-mechanical actuator's bandwidth varied. Each
   actuator is judged by what it permits: the best working of the PI (1-8 × the calibrated Kp)
   and the paper's IMC (eqs. 26-27, internal model at the measured fundamental, K_imc from a
   small grid of both signs).
3. **Load cell** (the paper's future work, conclusion 5): the same loop at 56 fpm with the
   controller's load cell slowed down (bandwidth varied), and with the controller reading load
   cell A (before the dancer) instead of B (after it). The reduction is read at load cell A in
   every case, so a slower or misplaced sensor shows as what the web actually sees.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
import pandas as pd

from webtension.control.harmonic_imc import HarmonicIMC
from webtension.control.imc import PaperIMC
from webtension.control.pi import PaperPI
from webtension.control.repetitive import RepetitiveController
from webtension.experiments import simtools
from webtension.experiments.calibration import ACTIVE_KI_OVER_KP, osu_endless_runs
from webtension.experiments.context import RunContext
from webtension.experiments.definitions import ENDLESS_RUNS, FIFE_RUNS, FIG15_FREQUENCIES_HZ
from webtension.experiments.fife import (
    SAMPLE_PERIOD,
    SWITCH_ON_S,
    fife_line,
    measure_switch_on,
)
from webtension.experiments.results import Assumption, Comparison, ExperimentResult, FigureOutput
from webtension.report.figures import figure_png, new_figure
from webtension.sim.linearize import linearize_line

__all__ = [
    "actuator_bandwidth_sweep",
    "beyond_controllers",
    "load_cell_study",
    "run",
    "run_controllers",
]


def _osu_reduction(ctx: RunContext, line: Any, kp: float | tuple[float, ...], spec: Any,
                   stream: str, names: simtools.EndlessNames, *,
                   imc: tuple[float, ...] = ()) -> float:
    """Reduction at load cell A with the PI; with several gains, the best working one.

    With ``imc`` the candidates are the paper's IMC instead: Kp = the (first) PI gain, K_imc =
    each value of ``imc``, internal model at the fundamental (speed / roller circumference).
    """
    duration, start = osu_endless_runs(ctx)
    seed = ctx.stream_seed(stream)
    column = names.column("a")  # always what the web sees at load cell A
    locked = simtools.run_line(line.with_locked(), duration=duration, seed=seed)
    _, x0, fs = locked.signal(column, start=start)
    f0 = spec.speed / simtools.disturbance_circumference(line)
    a0 = simtools.amplitude(x0, fs, f0)
    gains = (kp,) if isinstance(kp, float) else kp
    candidates: list[Any] = [PaperPI(kp=gain, ki=ACTIVE_KI_OVER_KP * gain, sample_period=1e-3)
                  for gain in gains]
    if imc:
        candidates = [PaperIMC(kp=gains[0], kimc=k, frequency=f0, sample_period=1e-3)
                      for k in imc]
    best = math.nan
    for controller in candidates:
        run = simtools.run_line(line.with_locked(names.passive), controller,
                                duration=duration, seed=seed)
        if not run.ok:
            continue  # slack web, end stop or divergence: not a working loop
        _, x, _ = run.signal(column, start=start)
        value = 100.0 * (1.0 - simtools.amplitude(x, fs, f0) / a0)
        best = value if not math.isfinite(best) else max(best, value)
    return best


#: The IMC's K_imc grid in the actuator study, as multiples of the calibrated Kp (both signs:
#: the sign that works is found, not assumed).
BANDWIDTH_IMC_GRID: tuple[float, ...] = (-30.0, -10.0, -3.0, 3.0)


def actuator_bandwidth_sweep(ctx: RunContext, kp: float, bandwidths: tuple[float, ...]
                             ) -> pd.DataFrame:
    """Best attainable reduction at load cell A, OSU line, against the actuator bandwidth.

    At 200 fpm (2.7 Hz) and 56 fpm (0.74 Hz), each actuator gets the calibrated PI, the best
    working PI of 1, 2, 4, 8 × Kp, and the best working paper IMC (eqs. 26-27; Kp as
    calibrated, K_imc from :data:`BANDWIDTH_IMC_GRID` × Kp, internal model at the measured
    fundamental, speed / circumference of the out-of-round roller).

    Parameters
    ----------
    ctx : RunContext
        Run settings.
    kp : float
        Calibrated PI gain (Ki = 10 1/s · Kp).
    bandwidths : tuple of float
        Actuator bandwidths, Hz.

    Returns
    -------
    pandas.DataFrame
        Columns ``speed_fpm``, ``freq_hz``, ``actuator_bandwidth_hz``, ``reduction_percent``
        (the calibrated PI), ``retuned_reduction_percent`` (best working PI),
        ``imc_reduction_percent`` (best working IMC) and ``best_reduction_percent`` (the better
        of the two: what the actuator permits). NaN: no working loop.
    """
    rows = []
    grid = tuple(kp * m for m in ((1.0, 8.0) if ctx.quick else (1.0, 2.0, 4.0, 8.0)))
    imc_grid = tuple(kp * m for m in ((-10.0, 3.0) if ctx.quick else BANDWIDTH_IMC_GRID))
    for spec in (ENDLESS_RUNS[1], ENDLESS_RUNS[0]):
        base = simtools.load("osu").with_settings(speed=spec.speed)
        names = simtools.endless_names(base)
        freq = spec.speed / simtools.disturbance_circumference(base)
        for bandwidth in bandwidths:
            ctx.say(f"{spec.speed_fpm:g} fpm, actuator bandwidth {bandwidth:g} Hz")
            line = simtools.with_actuator(base, names.active, bandwidth=float(bandwidth))
            pi = _osu_reduction(ctx, line, grid, spec, "bandwidth", names)
            imc = _osu_reduction(ctx, line, (kp,), spec, "bandwidth", names, imc=imc_grid)
            finite = [v for v in (pi, imc) if math.isfinite(v)]
            rows.append({"speed_fpm": float(spec.speed_fpm), "freq_hz": float(freq),
                         "actuator_bandwidth_hz": float(bandwidth),
                         "reduction_percent": _osu_reduction(ctx, line, kp, spec, "bandwidth",
                                                             names),
                         "retuned_reduction_percent": pi, "imc_reduction_percent": imc,
                         "best_reduction_percent": max(finite) if finite else math.nan})
    return pd.DataFrame(rows)


def load_cell_study(ctx: RunContext, kp: float, bandwidths: tuple[float, ...]
                    ) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Reduction at load cell A, OSU 56 fpm, against the controller's load cell.

    Parameters
    ----------
    ctx : RunContext
        Run settings.
    kp : float
        PI gain.
    bandwidths : tuple of float
        Bandwidths of the controller's load cell (B), Hz.

    Returns
    -------
    (pandas.DataFrame, pandas.DataFrame)
        Bandwidth study (``load_cell_bandwidth_hz``, ``reduction_percent``) and placement
        study (``sensor``, ``reduction_percent``).
    """
    spec = ENDLESS_RUNS[0]
    base = simtools.load("osu").with_settings(speed=spec.speed)
    names = simtools.endless_names(base)
    rows = []
    for bandwidth in bandwidths:
        ctx.say(f"load cell bandwidth {bandwidth:g} Hz")
        line = simtools.with_load_cell(base, names.cell_b, bandwidth=float(bandwidth))
        rows.append({"load_cell_bandwidth_hz": float(bandwidth),
                     "reduction_percent": _osu_reduction(ctx, line, kp, spec, "loadcell",
                                                         names)})
    placement = []
    for sensor, where in ((names.cell_b, "B, after the active dancer (paper)"),
                          (names.cell_a, "A, before the active dancer")):
        ctx.say(f"controller reads load cell {sensor}")
        line = dataclasses.replace(base, control=dataclasses.replace(base.control,
                                                                     sensor=sensor))
        placement.append({"sensor": where,
                          "reduction_percent": _osu_reduction(ctx, line, kp, spec, "place",
                                                              names)})
    return pd.DataFrame(rows), pd.DataFrame(placement)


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
    table comes from the simulator's linearization at each speed (webtension.sim.linearize).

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
                         "reduction_percent": best[1] if best[1] > -1e9 else math.nan,
                         "events": best[3]})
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
        "Reduction at the Fig. 15 frequencies (15 lbf): the paper's PI, IMC and STC (from the "
        "Fig. 15 runs) beside the speed-following harmonic IMC (fundamental and two harmonics) "
        "and the repetitive controller, each with one gain tuned at 300 fpm and kept. Clipped "
        "to ±100 %; 0 where a run diverged (see the CSV).", figure_png(fig), pd.DataFrame(rows))


def _figure(bandwidth: pd.DataFrame, cells: pd.DataFrame, placement: pd.DataFrame
            ) -> FigureOutput:
    fig, (ax1, ax2) = new_figure(1, 2, width=9.0, height=3.4)
    for (_speed, group), color in zip(bandwidth.groupby("speed_fpm", sort=False), ("C0", "C3"),
                                     strict=False):
        where = f"{group['freq_hz'].iloc[0]:.3g} Hz"
        ax1.semilogx(group["actuator_bandwidth_hz"], group["best_reduction_percent"], "o-",
                     color=color, label=f"{where}: best of PI and IMC")
        ax1.semilogx(group["actuator_bandwidth_hz"], group["retuned_reduction_percent"], "s--",
                     color=color, alpha=0.6, label=f"{where}: best PI (1-8 × Kp)")
    ax1.legend(fontsize=6)
    ax1.axvline(7.0, color="0.5", ls=":", lw=0.8)
    ax1.set_xlabel("actuator bandwidth (Hz)")
    ax1.set_ylabel("reduction at the fundamental (%)")
    ax1.set_title("OSU, 200 and 56 fpm: actuator bandwidth", fontsize=9)
    ax2.semilogx(cells["load_cell_bandwidth_hz"], cells["reduction_percent"], "s-",
                 label="controller reads B")
    for row, marker in zip(placement.itertuples(), ("o", "^"), strict=False):
        ax2.axhline(float(row.reduction_percent), ls="--", lw=0.8, color="C1" if
                    marker == "^" else "C2", label=f"reads {row.sensor}")
    ax2.set_xlabel("controller's load-cell bandwidth (Hz)")
    ax2.set_ylabel("reduction at 0.74 Hz, cell A (%)")
    ax2.set_title("OSU, 56 fpm: load cell bandwidth and placement", fontsize=9)
    ax2.legend(fontsize=7)
    from matplotlib.ticker import NullFormatter, ScalarFormatter

    for ax, xs in ((ax1, bandwidth["actuator_bandwidth_hz"].drop_duplicates()),
                   (ax2, cells["load_cell_bandwidth_hz"])):
        ax.grid(True, which="both", alpha=0.3)
        ax.set_xticks(list(xs))
        ax.xaxis.set_major_formatter(ScalarFormatter())
        ax.xaxis.set_minor_formatter(NullFormatter())
    for ax, xs, ys in ((ax1, bandwidth["actuator_bandwidth_hz"],
                        bandwidth["best_reduction_percent"]),
                       (ax2, cells["load_cell_bandwidth_hz"], cells["reduction_percent"])):
        for x, y in zip(xs, ys, strict=True):
            if not math.isfinite(y):
                ax.annotate("not a working loop", (x, 0.02), xycoords=("data", "axes fraction"),
                            fontsize=7, color="C3", rotation=90, ha="center", va="bottom")
    data = pd.concat([bandwidth.assign(study="actuator bandwidth"),
                      cells.assign(study="load-cell bandwidth"),
                      placement.assign(study="load-cell placement")], ignore_index=True)
    return FigureOutput(
        "beyond_bandwidth_loadcell", "Actuator bandwidth and load cell (the paper's future "
        "work)", "Left: the active dancer's best attainable reduction at 200 fpm (2.7 Hz) and "
        "56 fpm (0.74 Hz) against its actuator's bandwidth: the better of the best working PI "
        "(1-8 times the calibrated Kp) and the best working paper IMC (eqs. 26-27, internal "
        "model at the measured fundamental, K_imc from a grid of both signs); dashed, the best "
        "PI alone. The CSV also has the calibrated PI and the IMC alone. Right: the reduction "
        "at 56 fpm against the "
        "bandwidth of the load cell the controller reads, and with the controller reading the "
        "load cell before the dancer instead of after it. A missing point is a run that was "
        "not a working loop (slack web, end stop or divergence).", figure_png(fig), data)


def run(ctx: RunContext, done: dict[str, ExperimentResult]) -> ExperimentResult:
    """Actuator bandwidth and load cell: the hardware studies beyond the paper (OSU line).

    Parameters
    ----------
    ctx : RunContext
        Run settings.
    done : dict
        Earlier results (the calibrated PI gain from ``done["calibration"]``).

    Returns
    -------
    ExperimentResult
        Key ``beyond``; metrics ``bandwidth_low_reduction``, ``bandwidth_high_reduction``,
        ``bandwidth_monotone`` (best of PI and IMC at 2.7 Hz; ``_slow``: at 0.74 Hz;
        ``bandwidth_pi_*``: the best PI alone), ``loadcell_bandwidth_effect`` (points, over the
        stable runs),
        ``loadcell_unstable_count``, ``loadcell_placement_effect``.
    """
    result = ExperimentResult(
        key="beyond", title="Beyond the paper: actuator bandwidth and load cell",
        description=(
            "The two effects the paper names but does not study: the actuator's bandwidth and "
            "the load cell's bandwidth and placement, on the OSU line's active dancer."))
    calibration = done.get("calibration")
    kp = calibration.metrics.get("sim_active_kp") if calibration is not None else None
    if kp is None:
        kp = 1e-3
        result.missing.append("no calibrated OSU PI gain: Kp = 1e-3 m/s/N is used")
    bandwidths = (3.5, 14.0, 56.0) if ctx.quick else (3.5, 7.0, 14.0, 28.0, 56.0)
    bw = actuator_bandwidth_sweep(ctx, kp, bandwidths)
    for speed, suffix in ((ENDLESS_RUNS[1].speed_fpm, ""), (ENDLESS_RUNS[0].speed_fpm, "_slow")):
        group = bw[bw["speed_fpm"] == speed]
        values = group["best_reduction_percent"].to_numpy()
        result.metrics[f"bandwidth_low_reduction{suffix}"] = float(values[0])
        result.metrics[f"bandwidth_high_reduction{suffix}"] = float(values[-1])
        result.metrics[f"bandwidth_monotone{suffix}"] = float(bool(
            np.all(np.isfinite(values)) and np.all(np.diff(values) >= -2.0)))
        pi = group["retuned_reduction_percent"].to_numpy()
        result.metrics[f"bandwidth_pi_low_reduction{suffix}"] = float(pi[0])
        result.metrics[f"bandwidth_pi_high_reduction{suffix}"] = float(pi[-1])
    cell_bw = (2.0, 10.0, 200.0) if ctx.quick else (2.0, 5.0, 10.0, 50.0, 200.0)
    cells, placement = load_cell_study(ctx, kp, cell_bw)
    finite_cells = cells["reduction_percent"].dropna()
    result.metrics["loadcell_unstable_count"] = float(len(cells) - len(finite_cells))
    result.metrics["loadcell_bandwidth_effect"] = (
        float(finite_cells.max() - finite_cells.min()) if len(finite_cells) else 0.0)
    result.metrics["loadcell_placement_effect"] = float(
        abs(placement["reduction_percent"].iloc[0] - placement["reduction_percent"].iloc[1]))
    result.figures.append(_figure(bw, cells, placement))
    result.assumptions.append(Assumption(
        "actuator and load-cell studies",
        "OSU line, 200 and 56 fpm (actuator) and 56 fpm (load cell)",
        "the load-cell study keeps the PI calibrated at 56 fpm; the actuator study judges each "
        "actuator by the best working of the PI (1-8 times the calibrated Kp) and the paper's "
        "IMC (Kp as calibrated, K_imc = -30, -10, -3, +3 times it; internal model at the "
        "measured fundamental, exactly known in simulation)"))
    return result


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
