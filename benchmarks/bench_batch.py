"""Benchmark: 1000 parameter sets of the active dancer loop advanced together.

Each set is the loop of ``bench_closed_loop`` (eq. 9 on the OSU preset, saturating PaperPI at
1 kHz, T0 = 5 N sin(2π 0.74 t)) with its own web stiffness EA (±30 %), upstream span L1
(1.0–1.6 m) and PI gains (Kp 20–100 %, Ki 50–150 % of the single loop's); all sets are stable.
``webtension.sim.batch.simulate_batch`` advances all sets in one parallel numba kernel
(``prange`` over the sets). Throughput is in set-steps per second (sets × plant steps / wall
time; and per CPU-second summed over the threads, the one-core equivalent, which a shared
machine does not distort). Numba compile time is excluded (warm-up run); the batched ZOH
discretization of all plants is included in the total and reported separately.

Run ``python benchmarks/bench_batch.py`` (``--help`` for options).
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Sequence
from typing import Any

import _single_thread  # noqa: F401  (before numpy: single-threaded BLAS)
import bench_closed_loop as closed  # a sibling script (benchmarks/ is on sys.path)
import numpy as np

from webtension.control.pi import PaperPI
from webtension.model.presets import osu_section
from webtension.sim.batch import (
    BatchOptions,
    simulate_batch,
    stack_plants,
    zoh_discretize_stack,
)


def make_sets(n_sets: int, seed: int = 0) -> tuple[tuple[Any, ...], list[PaperPI]]:
    """Stacked plants and one controller per set.

    Parameters
    ----------
    n_sets : int
        Number of parameter sets.
    seed : int
        Seed of the parameter draw.
    """
    rng = np.random.default_rng(seed)
    base = osu_section()
    plants = []
    controllers = []
    for _ in range(n_sets):
        web = base.web.__class__(ea=base.web.EA * rng.uniform(0.7, 1.3))
        section = base.replace(web=web, L1=rng.uniform(1.0, 1.6))
        plants.append(closed.paper_active_plant(section))
        controllers.append(PaperPI(kp=closed.KP * rng.uniform(0.2, 1.0),
                                   ki=closed.KI * rng.uniform(0.5, 1.5),
                                   sample_period=closed.SAMPLE_PERIOD,
                                   output_limits=(-closed.U_LIMIT, closed.U_LIMIT)))
    return stack_plants(plants), controllers


def run(n_sets: int = 1000, duration: float = 10.0, *, repeat: int = 3) -> dict[str, Any]:
    """Time the batch; returns throughput and a spot check against the single loop.

    Parameters
    ----------
    n_sets : int
        Number of parameter sets.
    duration : float
        Simulated time per set, s.
    repeat : int
        Timed runs (best is kept).
    """
    plants, controllers = make_sets(n_sets)
    options = BatchOptions(control_input=1, measurement_output=0,
                           disturbance=closed.disturbance_signal, settle_time=duration / 2)
    simulate_batch(tuple(m[:2] for m in plants), controllers[:2], duration=0.01,
                   options=options)  # warm-up: compile
    best = best_cpu = math.inf
    result = None
    for _ in range(max(1, repeat)):
        start, start_cpu = time.perf_counter(), time.process_time()
        result = simulate_batch(plants, controllers, duration=duration, options=options)
        best = min(best, time.perf_counter() - start)
        best_cpu = min(best_cpu, time.process_time() - start_cpu)
    assert result is not None
    t_zoh = closed.best_time(
        lambda: zoh_discretize_stack(plants[0], plants[1], closed.SAMPLE_PERIOD), repeat,
        "wall")[0]
    set_steps = result.n_sets * result.n_steps
    return {
        "n_sets": result.n_sets,
        "duration": duration,
        "set_steps": set_steps,
        "seconds": best,
        "cpu_seconds": best_cpu,
        "cpu_rate": set_steps / best_cpu,
        "zoh_seconds": t_zoh,
        "rate": set_steps / best,
        "kernel_rate": set_steps / (best - t_zoh) if best > t_zoh else math.nan,
        "diverged": int(np.sum(~np.isnan(result.diverged_time))),
        "rms_range": (float(np.nanmin(result.rms_error)), float(np.nanmax(result.rms_error))),
    }


def format_report(report: dict[str, Any]) -> str:
    """Plain-text summary of :func:`run`.

    Parameters
    ----------
    report : dict
        What :func:`run` returned.
    """
    return "\n".join([
        f"Batch: {report['n_sets']} parameter sets (EA, L1, Ki) x {report['duration']:g} s at "
        f"1 kHz = {report['set_steps']:.3g} set-steps (numba compile excluded)",
        f"  wall time {report['seconds']:.4g} s (of which batched ZOH discretization "
        f"{report['zoh_seconds']:.3g} s)",
        f"  throughput {report['rate'] / 1e6:.1f} M set-steps/s "
        f"of wall time (loop alone {report['kernel_rate'] / 1e6:.1f} M/s); "
        f"{report['cpu_rate'] / 1e6:.1f} M set-steps per CPU-second (all threads); diverged sets: "
        f"{report['diverged']}; RMS T2 error {report['rms_range'][0]:.3g}.."
        f"{report['rms_range'][1]:.3g} N",
    ])


def main(argv: Sequence[str] | None = None) -> dict[str, Any]:
    """Command line: print the summary.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments (default: ``sys.argv``).
    """
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--sets", type=int, default=1000)
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args(argv)
    report = run(args.sets, args.duration, repeat=args.repeat)
    print(format_report(report))
    return report


if __name__ == "__main__":
    main()
