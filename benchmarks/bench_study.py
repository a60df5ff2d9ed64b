"""The study engine's speed: Fife samples of 30 s with retuning, on 2 cores and on Dask.

Each sample is the Fife line at 300 fpm / 15 lbf with the sample's unknowns
(webtension.experiments.ensemble_lines.FIFE_PRIORS): 10 s with the dancer held, then PI, IMC
and STC designed on the sample's own linearization (Ms <= 1.6) and each run for 30 s, plus the
passive dancer in place — the per-point work of conclusion 2. Prints wall time for N samples
serially, on a 2-process pool, and on a Dask LocalCluster of 1 and 2 workers, with the ratios
(the serial run is the baseline of the same run). The machine's load average is printed: on
a shared machine the absolute times mean little, the ratios more.

    python benchmarks/bench_study.py            # 256 samples (the issue's target: <= 60 s)
    python benchmarks/bench_study.py --samples 16
"""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Mapping
from typing import Any

import _single_thread  # noqa: F401  (before numpy)

from webtension.design.study import SampleOutcome, run_study
from webtension.experiments.ensemble_fife import compare_point, point_line
from webtension.experiments.ensemble_lines import FIFE_PRIORS, OSU_PRIORS, nominal

#: The passive dancer of every sample (a kept-like OSU dancer: 28 % at 0.74 Hz).
PASSIVE = nominal(OSU_PRIORS) | {"passive_damping": 4500.0, "air_volume": 0.2e-3}


def one_sample(params: Mapping[str, float], noise_seed: int) -> SampleOutcome:
    """One Fife point with retuning (30 s runs: the quick=False 20 s plus 10 s)."""
    out = SampleOutcome()
    working, red = compare_point(point_line(params, "300fpm", noise_seed), PASSIVE, noise_seed,
                                 False, out, "300fpm")
    out.margins["t"] = max(red["pi"], red["imc"], red["stc"]) - red["passive"] - 10.0
    out.untestable["t"] = not working
    return out


def _time(label: str, n: int, **kwargs: Any) -> float:
    start = time.perf_counter()
    run_study(one_sample, list(FIFE_PRIORS), ["t"], n=n, seed=0, variants=False, n_floor=0,
              **kwargs)
    wall = time.perf_counter() - start
    print(f"{label:<34} {n:4d} samples  {wall:8.1f} s  ({wall / n:.2f} s/sample)", flush=True)
    return wall


def main() -> None:
    """Run the benchmark and print the table."""
    parser = argparse.ArgumentParser()
    parser.add_argument("--samples", type=int, default=256)
    parser.add_argument("--no-dask", action="store_true")
    args = parser.parse_args()
    n = args.samples
    print(f"load average before: {os.getloadavg()[0]:.1f} (2 cores)")
    serial = _time("serial (this process)", max(4, n // 8))
    per = serial / max(4, n // 8)
    pool = _time("process pool, 2 workers", n, workers=2)
    print(f"  pool speed-up over serial: {per * n / pool:.2f}x "
          f"(target for {n} samples: <= 60 s; measured {pool:.1f} s)")
    if not args.no_dask:
        from distributed import Client, LocalCluster

        walls = {}
        for workers in (1, 2):
            with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                              dashboard_address=None) as cluster, Client(cluster) as client:
                walls[workers] = _time(f"Dask LocalCluster, {workers} worker(s)",
                                       max(8, n // 4), scheduler=client)
        print(f"  Dask scaling 1 -> 2 workers: {walls[1] / walls[2]:.2f}x")
    print(f"load average after: {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
