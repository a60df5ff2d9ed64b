"""Run every benchmark and print one report with the issue's targets.

``python benchmarks/run_all.py`` (a few minutes: it ends with the user's-edge benchmark,
``bench_user_edge.py``, which runs the command line; ``--quick`` for a smoke run).
Numba compile time is excluded everywhere (each benchmark warms up first). Single-threaded
comparisons use CPU time (``time.process_time``), so that other work on a shared machine does
not distort the ratios; the batch reports set-steps per CPU-second (summed over its threads:
the rate of one dedicated core, which the target is checked on) and per second of wall time.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
from collections.abc import Sequence
from typing import Any

import _single_thread  # noqa: F401  (before numpy: single-threaded BLAS)
import bench_batch
import bench_closed_loop
import bench_line
import bench_user_edge
import numba
import numpy as np

TARGETS = {
    "python_control": 1000.0,
    "numpy_loop": 50.0,
    "fife_realtime": 500.0,
    "batch_rate": 1e7,
    "max_diff": 1e-9,
}


def _verdict(ok: bool) -> str:
    return "met" if ok else "NOT met"


def run(quick: bool = False) -> dict[str, Any]:
    """Run the three benchmarks; returns their reports and the verdicts.

    Parameters
    ----------
    quick : bool
        Tiny durations (a smoke test of the scripts, not a measurement).
    """
    if quick:
        closed = bench_closed_loop.run(0.5, pc_duration=0.2, repeat=1)
        line = bench_line.run(0.2, repeat=1)
        batch = bench_batch.run(20, 0.2, repeat=1)
        edge = bench_user_edge.run(tiny=True)
    else:
        closed = bench_closed_loop.run(60.0, pc_duration=5.0, repeat=5)
        line = bench_line.run(30.0, repeat=3)
        batch = bench_batch.run(1000, 10.0, repeat=3)
        edge = bench_user_edge.run()
    rows = {name: (seconds, ratio, diff) for name, seconds, ratio, diff, _ in closed["rows"]}
    ratio_pc = rows["python-control input_output_response"][1]
    ratio_np = rows["plain numpy loop"][1]
    max_diff = max(diff for _, _, diff in rows.values())
    verdicts = {
        "python_control": ratio_pc >= TARGETS["python_control"],
        "numpy_loop": ratio_np >= TARGETS["numpy_loop"],
        "max_diff": max_diff <= TARGETS["max_diff"],
        "fife_realtime": line["pi"]["realtime_loop_cpu"] >= TARGETS["fife_realtime"],
        "batch_rate": batch["cpu_rate"] >= TARGETS["batch_rate"],
    }
    return {"closed": closed, "line": line, "batch": batch, "edge": edge, "verdicts": verdicts,
            "ratio_pc": ratio_pc, "ratio_np": ratio_np, "max_diff": max_diff}


def format_report(report: dict[str, Any]) -> str:
    """The whole report as text.

    Parameters
    ----------
    report : dict
        What :func:`run` returned.
    """
    v = report["verdicts"]
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return "\n".join([
        f"webtension benchmarks - Python {platform.python_version()}, numpy {np.__version__}, "
        f"numba {numba.__version__}, {os.cpu_count()} CPUs, load average {load:.1f}",
        "",
        bench_closed_loop.format_report(report["closed"]),
        "",
        bench_line.format_report(report["line"]),
        "",
        bench_batch.format_report(report["batch"]),
        "",
        "Targets:",
        f"  >= 1000x faster than python-control: {report['ratio_pc']:.0f}x "
        f"({_verdict(v['python_control'])})",
        f"  >= 50x faster than a numpy loop:     {report['ratio_np']:.0f}x "
        f"({_verdict(v['numpy_loop'])})",
        f"  same output to 1e-9:                 max |dT2| = {report['max_diff']:.1e} N "
        f"({_verdict(v['max_diff'])})",
        f"  Fife line >= 500x real time:         {report['line']['pi']['realtime_loop_cpu']:.0f}x "
        f"(CPU time of the loop; {_verdict(v['fife_realtime'])})",
        f"  batch >= 10 M set-steps/s:           {report['batch']['cpu_rate'] / 1e6:.1f} M per "
        f"CPU-second, i.e. on one core ({_verdict(v['batch_rate'])}); "
        f"{report['batch']['rate'] / 1e6:.1f} M/s of wall time on this machine",
        "",
        bench_user_edge.format_report(report["edge"]),
    ])


def main(argv: Sequence[str] | None = None) -> dict[str, Any]:
    """Command line.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments (default: ``sys.argv``).
    """
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="seconds-long smoke run")
    args = parser.parse_args(argv)
    report = run(quick=args.quick)
    print(format_report(report))
    sys.stdout.flush()
    return report


if __name__ == "__main__":
    main()
