"""Benchmark table: disturbance reduction of each controller on the built-in lines, 0.5–20 Hz.

For each built-in line (``osu``, ``fife``) the plant is the line's linearisation
(:func:`webtension.analysis.closed_loop.line_plant`: the controlled actuator's velocity command
→ the filtered load-cell reading, the line's actuator and load-cell dynamics included, other
dancers locked). A sinusoidal tension disturbance of 1 N at frequency f is added to the
measured tension (an output disturbance: what an out-of-round roller upstream produces at the
load cell), and each controller runs in a fast sampled-data simulation
(:func:`webtension.sim.lti.simulate_loop`, 1 kHz, exact ZOH). The *reduction* is
``100 (1 − A_closed / A_open)`` %, with A the amplitude at f (lock-in over the last whole
periods, after the transient); negative means the loop amplifies. For the linear controllers
the same number follows from ``|S(e^{jωT_s})|`` (closed-loop analysis); the script checks the
two agree.

The table values are the steady state: for the linear controllers ``100 (1 − |S|)`` from the
closed-loop analysis (checked against the simulation for PI-AT, to the printed tolerance), for
the STC and the repetitive controller the simulation after a stated settling time.

Controllers (the paper publishes no gains, so every gain is set by a stated rule):

- ``PI``     the paper's PI (eq. 24) tuned by hand the way the reproduction does: integral time
  0.1 s (Ki = 10 Kp, as ``webtension.experiments.calibration``), Kp raised until max|S| = 2
  (the usual commissioning target: it guarantees 6 dB gain and 29° phase margin);
- ``IMC``    the paper's IMC (eq. 26), same Kp, K_imc raised until max|S| = 2, with its
  internal model at f/1.05: the line runs 5 % faster than when it was commissioned (at the
  design frequency itself the IMC removes the sinusoid completely, |S| = 0, by construction);
- ``STC``    the paper's direct self-tuning regulator (eqs. 28–32; Åström & Wittenmark) at
  T_s = 20 ms: na = 3, nb = 1, d = 1, integral action, reference model of 3 Hz bandwidth
  (ζ = 0.8), b0 from the plant's first Markov parameter, forgetting 0.995; simulated for 20 s
  before the measurement window;
- ``PI-AT``  auto-tuned PI (6c): max Ki subject to max|S| ≤ 1.6;
- ``IMC-AT`` auto-tuned IMC (6c): Kp and K_imc for max |K_imc| subject to max|S| ≤ 1.6, model
  at f/1.05 like ``IMC``;
- ``HIMC``   harmonic IMC following the line speed (6a), harmonics 1–3, on the PI-AT Kp,
  adaptation gain set for max|S| ≤ 1.6 at the commissioning speed; the line then runs 5 %
  faster and the internal models follow the measured speed to f;
- ``REP``    repetitive controller (6b) of period 1.05/f (commissioning speed) on the PI-AT base,
  lead and learning gain chosen for the smallest contraction factor; simulated for 30 s.

Run::

    python benchmarks/controller_table.py            # both lines, all frequencies (minutes)
    python benchmarks/controller_table.py --quick    # one line, three frequencies
    python benchmarks/controller_table.py --markdown # also print the Markdown table
    python benchmarks/controller_table.py --line fife --save fife.json   # one line, saved
    python benchmarks/controller_table.py --load osu.json --load fife.json --markdown

"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import control
import numpy as np

from webtension.analysis.closed_loop import (
    LinePlant,
    analyze_loop,
    line_plant,
    pi_transfer_function,
)
from webtension.control.pi import PaperPI
from webtension.design.tuning import MarginSpec, tune_gain_scale, tune_imc, tune_pi
from webtension.errors import WebtensionError
from webtension.sim.lti import LoopOptions, simulate_loop

LINES = ("osu", "fife")
FREQS = (0.5, 1.0, 2.0, 3.5, 5.5, 7.5, 13.5, 15.5, 20.0)
TS = 1e-3
MARGIN = MarginSpec(max_sensitivity=1.6)
HAND = MarginSpec(max_sensitivity=2.0)
#: The line runs this much faster than when the fixed-frequency controllers were designed.
SPEED_CHANGE = 1.05
CONTROLLERS = ("PI", "IMC", "STC", "PI-AT", "IMC-AT", "HIMC", "REP")
PAPER = ("PI", "IMC", "STC")
BEYOND = ("PI-AT", "IMC-AT", "HIMC", "REP")


@dataclass
class Cell:
    """One table entry: reduction % (NaN: no design) and a note."""

    reduction: float
    note: str = ""


def _with_output_disturbance(plant: control.StateSpace) -> control.StateSpace:
    a, b, c = np.asarray(plant.A), np.asarray(plant.B), np.asarray(plant.C)
    return control.ss(a, np.hstack([b, np.zeros((a.shape[0], 1))]), c, [[0.0, 1.0]])


def _amplitude(x: np.ndarray, t: np.ndarray, f: float) -> float:
    """Amplitude at f by least squares on sin, cos and a constant (no window leakage)."""
    basis = np.column_stack([np.sin(2 * np.pi * f * t), np.cos(2 * np.pi * f * t),
                             np.ones_like(t)])
    coef, *_ = np.linalg.lstsq(basis, x, rcond=None)
    return float(math.hypot(coef[0], coef[1]))


def simulated_reduction(plant: control.StateSpace, controller: Any, f: float, *,
                        line_speed: float, periods: int = 8, settle: float = 6.0) -> float:
    """Reduction % at f from a closed-loop simulation with a 1 N output disturbance."""
    ts = float(controller.sample_period)
    n_per = max(1, round(1.0 / (f * ts)))
    period = n_per * ts
    window = periods * period
    duration = settle + window
    aug = _with_output_disturbance(plant)

    def disturbance(times: np.ndarray) -> np.ndarray:
        out = np.zeros((times.size, 2))
        out[:, 1] = np.sin(2 * np.pi * f * times)
        return out

    opts = LoopOptions(control_input=0, measurement_output=0, disturbance=disturbance,
                       line_speed=line_speed, on_divergence="flag", divergence_limit=1e9)
    res = simulate_loop(aug, controller, duration=duration, options=opts)
    if res.diverged_time is not None:
        return -math.inf
    t, y = res.time, res.measurement
    keep = t >= duration - window - 1e-12
    amp = _amplitude(y[keep], t[keep], f)
    if not math.isfinite(amp) or amp > 1e6:
        return -math.inf
    return 100.0 * (1.0 - amp)


def _stc(plant: control.StateSpace, ts: float = 0.02) -> Any:
    from webtension.control.stc import DirectSTR

    bw = 3.0 * 2 * math.pi
    zeta = 0.8
    r = math.exp(-zeta * bw * ts)
    wd = bw * math.sqrt(1 - zeta**2) * ts
    am = [1.0, -2 * r * math.cos(wd), r * r]
    pd = control.sample_system(plant, ts, method="zoh")
    b0 = float(np.ravel(control.impulse_response(pd, T=np.arange(3) * ts).outputs)[1]) * ts
    return DirectSTR(am=am, bm=[sum(am)], sample_period=ts, na=3, nb=1, delay=1,
                     b0=b0 if b0 != 0 else 1e-3, forgetting=0.995, fixed_factor=[1.0, -1.0],
                     warmup=50)


def hand_tuned_pi(plant: control.StateSpace) -> tuple[float, float]:
    """Integral time 0.1 s, Kp raised until max|S| = 2."""
    g, _ = tune_gain_scale(lambda g: pi_transfer_function(g, 10.0 * g, TS), plant,
                           sample_period=TS, margins=HAND, bounds=(1e-7, 10.0), n_grid=300)
    return g, 10.0 * g


def _guard(fn: Callable[[], float]) -> Cell:
    try:
        return Cell(fn())
    except WebtensionError as exc:
        return Cell(math.nan, str(exc)[:100])


def line_table(name: str, freqs: Sequence[float], *, log: Callable[[str], None]
               ) -> dict[str, dict[float, Cell]]:
    lp: LinePlant = line_plant(name)
    plant = lp.system
    speed = lp.speed
    table: dict[str, dict[float, Cell]] = {c: {} for c in CONTROLLERS}
    checks: list[tuple[str, float, float, float]] = []

    def linear(ctf: control.TransferFunction) -> float:
        loop = analyze_loop(ctf, plant, freq_hz=[f_now[0]])
        if not loop.stable:
            raise WebtensionError("unstable loop")
        return float(loop.reduction_percent[0])

    f_now = [0.0]
    log(f"{name}: {lp.label}")
    try:
        kp_h, ki_h = hand_tuned_pi(plant)
        hand_note = ""
        log(f"{name}: hand-tuned PI Kp={kp_h:.4g} Ki={ki_h:.4g}")
    except WebtensionError as exc:
        # The 0.1 s integral-time rule has no gain meeting max|S| <= 2 on this line.
        kp_h, ki_h, hand_note = 0.0, 0.0, f"no hand-tuned PI: {exc}"
        log(f"{name}: {hand_note}; the IMC row uses Kp = 0")
    pi_at = tune_pi(plant, sample_period=TS, margins=MARGIN, n_grid=300)
    log(f"{name}: auto-tuned PI Kp={pi_at.kp:.4g} Ki={pi_at.ki:.4g} "
        f"(Ms {pi_at.analysis.peak_sensitivity:.3f})")
    stc = _stc(plant)
    for f in freqs:
        t0 = time.perf_counter()
        f_now[0] = f
        table["PI"][f] = (Cell(math.nan, hand_note) if hand_note else
                          _guard(lambda: linear(pi_transfer_function(kp_h, ki_h, TS))))
        table["PI-AT"][f] = _guard(lambda: linear(pi_at.transfer_function()))
        sim = simulated_reduction(plant, PaperPI(**pi_at.gains()), f, line_speed=speed)
        checks.append(("PI-AT", f, sim, table["PI-AT"][f].reduction))

        f0 = f / SPEED_CHANGE  # what the fixed-frequency controllers were designed for

        def at_f(ctf: control.TransferFunction, f: float = f) -> float:
            loop = analyze_loop(ctf, plant, freq_hz=[f])
            if not loop.stable:
                raise WebtensionError("unstable loop")
            return float(loop.reduction_percent[0])

        def imc_hand(f0: float = f0) -> float:
            res = tune_imc(plant, sample_period=TS, frequency_hz=f0, margins=HAND, kp=kp_h,
                           n_grid=300)
            return at_f(res.transfer_function())

        def imc_at(f0: float = f0) -> float:
            res = tune_imc(plant, sample_period=TS, frequency_hz=f0, margins=MARGIN, n_grid=300)
            return at_f(res.transfer_function())

        def himc(f0: float = f0, f: float = f) -> float:
            from webtension.control.harmonic_imc import HarmonicIMC

            harmonics = tuple(h for h in (1, 2, 3) if h * f * 1.1 < 0.45 / TS)
            kwargs: dict[str, Any] = {
                "kp": pi_at.kp, "circumference": speed / f0, "harmonics": harmonics,
                "sample_period": TS,
                "freq_range": (0.5 * f0, min(0.45 / TS, (harmonics[-1] + 0.5) * f))}

            def build(g: float, v: float = speed) -> Any:
                ctrl = HarmonicIMC.from_plant(plant, gains=[g] * len(harmonics), **kwargs)
                return ctrl.transfer_function(line_speed=v)

            # Commissioned at the design speed; the line then runs SPEED_CHANGE faster and
            # the internal models follow the measured speed.
            g, _ = tune_gain_scale(build, plant, sample_period=TS, margins=MARGIN,
                                   bounds=(1e-7, 1.0), n_grid=300)
            return at_f(build(g, speed * SPEED_CHANGE))

        def rep(f0: float = f0, f: float = f) -> float:
            from webtension.control.repetitive import RepetitiveController

            n = round(1.0 / (f0 * TS))
            best: tuple[float, Any] | None = None
            for lead in (0, 2, 10, 20):
                if lead > n - 2:
                    continue
                for gain in np.geomspace(1e-6, 1e-1, 6):
                    ctrl = RepetitiveController(kp=pi_at.kp, ki=pi_at.ki, gain=float(gain),
                                                sample_period=TS, period_samples=n, lead=lead)
                    k = ctrl.contraction(plant, points=1000)
                    if best is None or k < best[0]:
                        best = (k, ctrl)
            assert best is not None
            if not best[0] < 1.0:
                raise WebtensionError("no lead/gain contracts")
            return simulated_reduction(plant, best[1], f, line_speed=speed, settle=30.0)

        table["IMC"][f] = _guard(imc_hand)
        table["IMC-AT"][f] = _guard(imc_at)
        table["HIMC"][f] = _guard(himc)
        table["REP"][f] = _guard(rep)
        table["STC"][f] = _guard(lambda f=f: simulated_reduction(plant, stc, f, line_speed=speed,
                                                                 settle=20.0))
        notes = [f"{c}: {table[c][f].note}" for c in CONTROLLERS if table[c][f].note]
        log(f"{name}: {f:g} Hz done in {time.perf_counter() - t0:.1f} s"
            + (f" ({'; '.join(notes)})" if notes else ""))
    worst = max((abs(s - a) for _, _, s, a in checks if math.isfinite(s) and math.isfinite(a)),
                default=0.0)
    log(f"{name}: PI-AT simulated vs |S| analysis, largest difference {worst:.3f} points "
        f"over {len(checks)} frequencies")
    return table


def _fmt(cell: Cell) -> str:
    if math.isnan(cell.reduction):
        return "unstable" if cell.note.startswith("unstable") else "n/a"
    if math.isinf(cell.reduction):
        return "diverged"
    return f"{cell.reduction:.0f}"


def markdown(tables: dict[str, dict[str, dict[float, Cell]]], freqs: Sequence[float]) -> str:
    lines = []
    for name, table in tables.items():
        lines.append(f"**{name}** (reduction %, 1 N output disturbance at f)\n")
        lines.append("| controller | " + " | ".join(f"{f:g} Hz" for f in freqs) + " |")
        lines.append("|---|" + "---|" * len(freqs))
        for ctrl in CONTROLLERS:
            lines.append(f"| {ctrl} | " + " | ".join(_fmt(table[ctrl][f]) for f in freqs) + " |")
        lines.append("")
    return "\n".join(lines)


def verdicts(tables: dict[str, dict[str, dict[float, Cell]]], freqs: Sequence[float]
             ) -> list[str]:
    """Where each beyond-paper controller beats the best of PI, IMC, STC (and where not)."""
    out = []
    for name, table in tables.items():
        for ctrl in BEYOND:
            wins, losses = [], []
            for f in freqs:
                mine = table[ctrl][f].reduction
                paper = [table[p][f].reduction for p in PAPER]
                paper = [p for p in paper if math.isfinite(p)]
                best = max(paper) if paper else -math.inf
                if not math.isfinite(mine):
                    losses.append(f"{f:g}")
                elif mine > best + 1.0:
                    wins.append(f"{f:g}")
                elif mine < best - 1.0:
                    losses.append(f"{f:g}")
            out.append(f"{name} {ctrl}: beats the paper's best at {', '.join(wins) or 'none'} Hz;"
                       f" worse at {', '.join(losses) or 'none'} Hz")
    return out


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="osu only, three frequencies")
    parser.add_argument("--markdown", action="store_true", help="print the Markdown table")
    parser.add_argument("--line", action="append", choices=LINES,
                        help="run only this line (repeatable)")
    parser.add_argument("--save", help="write the table(s) to this JSON file")
    parser.add_argument("--load", action="append", default=[],
                        help="read tables saved with --save instead of computing (repeatable)")
    args = parser.parse_args(argv)
    lines = ("osu",) if args.quick else tuple(args.line or LINES)
    freqs = (0.5, 2.0, 7.5) if args.quick else FREQS
    t0 = time.perf_counter()
    tables: dict[str, dict[str, dict[float, Cell]]] = {}
    if args.load:
        for path in args.load:
            with open(path) as fh:
                for name, table in json.load(fh).items():
                    tables[name] = {c: {float(f): Cell(v[0] if v[0] is not None else math.nan,
                                                       v[1]) for f, v in row.items()}
                                    for c, row in table.items()}
    else:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            for name in lines:
                tables[name] = line_table(name, freqs, log=lambda s: print(s, file=sys.stderr))
    if args.save:
        with open(args.save, "w") as fh:
            json.dump({name: {c: {str(f): [cell.reduction if not math.isnan(cell.reduction)
                                           else None, cell.note] for f, cell in row.items()}
                              for c, row in table.items()} for name, table in tables.items()},
                      fh)
    for name, table in tables.items():
        print(f"\n{name}: reduction % at the disturbance frequency")
        print(f"{'controller':>10} " + " ".join(f"{f:>7g}" for f in freqs))
        for ctrl in CONTROLLERS:
            print(f"{ctrl:>10} " + " ".join(f"{_fmt(table[ctrl][f]):>7}" for f in freqs))
    print()
    for line in verdicts(tables, freqs):
        print(line)
    if args.markdown:
        print()
        print(markdown(tables, freqs))
    print(f"\n({time.perf_counter() - t0:.0f} s)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
