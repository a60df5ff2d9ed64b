"""Benchmark: the built-in Fife line, nonlinear with all its elements, against real time.

The line (``webtension.sim.load_line("fife")``: unwind roll with a tension-controlled brake and a
shrinking radius, 17 rollers with bearing friction, an out-of-round roller, the electro-hydraulic
active dancer with its inner PI loop and ram sensor, load cells with their filters, pull nip,
rewind through a clutch) is simulated by ``webtension.sim.simulate`` with its plant step (1 ms,
RK4), once with the dancer held by its inner loop (no outer controller) and once with a
saturating PaperPI on the dancer switched on at 10 s, as in the paper. One core (the engine's
kernel is serial). Numba compile time is excluded (warm-up run). The real-time factor is
simulated time / wall time of the compiled loop (``SimResult.realtime_factor``) and, for the
whole ``simulate`` call (compile of the line's tables, step check, recording), / its wall time
and / its CPU time (``time.process_time``: what a shared machine does not distort). The loop's
CPU time is the whole call's minus that of a ten-step call (the per-call setup).

Run ``python benchmarks/bench_line.py`` (``--help`` for options). ``--baseline-src DIR`` also
times the ``src`` tree ``DIR`` (another checkout, e.g. main before a change) in a subprocess,
alternating with this one, and prints the loop's CPU-time ratio of the two from the same run.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
import warnings
from collections.abc import Sequence
from typing import Any

import _single_thread  # noqa: F401  (before numpy: single-threaded BLAS)

from webtension.control.pi import PaperPI
from webtension.sim import SimOptions, load_line, simulate

KP = 1e-4  # m/s per N
KI = 1e-2  # m/s per N s
U_LIMIT = 0.2  # m/s


def _setup_cpu(line: Any, controller: Any, repeat: int) -> float:
    """CPU time of a ``simulate`` call of ten steps: the per-call setup (tables, step check)."""
    best = float("inf")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for _ in range(max(3, repeat)):
            start = time.process_time()
            simulate(line, controller, duration=10 * line.settings.dt)
            best = min(best, time.process_time() - start)
    return best


def _one(line: Any, controller: Any, duration: float, repeat: int) -> dict[str, Any]:
    options = SimOptions(switch_on_time=10.0)
    setup = _setup_cpu(line, controller, repeat)
    best_loop = best_total = best_cpu = float("inf")
    events: list[str] = []
    for _ in range(max(1, repeat)):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            start, start_cpu = time.perf_counter(), time.process_time()
            result = simulate(line, controller, duration=duration, options=options)
            total = time.perf_counter() - start
            best_cpu = min(best_cpu, time.process_time() - start_cpu)
        events = [str(w.message) for w in caught]
        best_total = min(best_total, total)
        best_loop = min(best_loop, result.wall_time)
    return {"loop_seconds": best_loop, "total_seconds": best_total,
            "realtime": duration / best_loop, "realtime_total": duration / best_total,
            "cpu_seconds": best_cpu, "realtime_cpu": duration / best_cpu,
            "setup_cpu_seconds": setup,
            "realtime_loop_cpu": duration / max(best_cpu - setup, 1e-12),
            "events": events}


def run(duration: float = 30.0, *, repeat: int = 3) -> dict[str, Any]:
    """Time the Fife line; returns real-time factors.

    Parameters
    ----------
    duration : float
        Simulated time, s.
    repeat : int
        Timed runs (best is kept).
    """
    line = load_line("fife")
    plant = line.compile()
    pi = PaperPI(kp=KP, ki=KI, sample_period=1e-3, output_limits=(-U_LIMIT, U_LIMIT))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        simulate(line, None, duration=0.01)  # warm-up: compile
        simulate(line, pi, duration=0.01)
    return {
        "duration": duration,
        "n_states": plant.n_states,
        "n_elements": len(line.elements),
        "n_spans": len(line.spans),
        "dt": line.settings.dt,
        "held": _one(line, None, duration, repeat),
        "pi": _one(line, pi, duration, repeat),
    }


def format_report(report: dict[str, Any]) -> str:
    """Plain-text summary of :func:`run`.

    Parameters
    ----------
    report : dict
        What :func:`run` returned.
    """
    lines = [
        f"Fife line (built-in 'fife'): {report['n_elements']} elements, {report['n_spans']} "
        f"spans, {report['n_states']} states, RK4 at {report['dt'] * 1e3:g} ms, "
        f"{report['duration']:g} s simulated, one core, numba compile excluded",
    ]
    for key, label in (("held", "dancer held by its inner loop"),
                       ("pi", "PaperPI on the dancer from 10 s")):
        row = report[key]
        note = f"; events: {row['events'][0][:90]}" if row["events"] else ""
        lines.append(f"  {label:32s} loop {row['realtime_loop_cpu']:.0f}x real time (CPU time, "
                     f"setup of {row['setup_cpu_seconds'] * 1e3:.0f} ms excluded), "
                     f"{row['realtime']:.0f}x (wall); whole call {row['realtime_cpu']:.0f}x (CPU)"
                     f"{note}")
    return "\n".join(lines)


def _baseline(src: str, duration: float, repeat: int) -> dict[str, Any]:
    """:func:`run` of the ``src`` tree ``src``, in a subprocess (its numba cache is its own)."""
    env = dict(os.environ, PYTHONPATH=os.path.abspath(src))
    out = subprocess.run([sys.executable, __file__, "--duration", str(duration), "--repeat",
                          str(repeat), "--json"], env=env, check=True, capture_output=True,
                         text=True).stdout
    return dict(json.loads(out.strip().splitlines()[-1]))


def main(argv: Sequence[str] | None = None) -> dict[str, Any]:
    """Command line: print the summary.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments (default: ``sys.argv``).
    """
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--duration", type=float, default=30.0)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--baseline-src", default=None,
                        help="also time this src tree (alternating), print the ratio")
    parser.add_argument("--json", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.json:
        report = run(args.duration, repeat=args.repeat)
        print(json.dumps({k: v for k, v in report.items()}))
        return report
    if args.baseline_src is None:
        report = run(args.duration, repeat=args.repeat)
        print(format_report(report))
        return report
    # alternate: baseline, this tree, baseline, this tree (a shared machine's load drifts)
    base = [_baseline(args.baseline_src, args.duration, args.repeat) for _ in range(1)]
    report = run(args.duration, repeat=args.repeat)
    base.append(_baseline(args.baseline_src, args.duration, args.repeat))
    print(format_report(report))
    print(f"baseline {args.baseline_src}:")
    print(format_report(max(base, key=lambda b: b["held"]["realtime_loop_cpu"])))
    for key in ("held", "pi"):
        best = max(b[key]["realtime_loop_cpu"] for b in base)
        print(f"  ratio this / baseline ({key}): {report[key]['realtime_loop_cpu'] / best:.2f}"
              " (loop CPU time real-time factors, best of each)")
    return report


if __name__ == "__main__":
    main()
