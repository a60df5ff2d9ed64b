"""The study engine's per-sample design time, against a baseline source tree in the same run.

A Fife sample's design set is what conclusion 2 does at each point: the line linearized, the
PI, the IMC (at the fundamental) and the STC designed to Ms <= 1.6. This times it on K sampled
Fife lines with this tree's ``src`` and, alternately, with a baseline tree's (for example
main before a change: ``git archive main src | tar -x -C /tmp/base``), in fresh
processes, and prints the ratio and whether both trees designed the same gains (a hash of
every gain).

    python benchmarks/bench_study_design.py --baseline /tmp/base/src
    python benchmarks/bench_study_design.py --baseline /tmp/base/src --lines 6 --rounds 2
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
SRC = HERE.parent / "src"

_CHILD = r"""
import hashlib, sys, time
sys.path.insert(0, {here!r})
import _single_thread  # noqa: F401  (before numpy)
import numpy as np
from webtension.experiments import standard
from webtension.experiments.ensemble_fife import point_line
from webtension.experiments.ensemble_lines import FIFE_PRIORS
rng = np.random.default_rng(7)
lines = []
for k in range({lines}):
    p = {{q.name: q.a + (q.b - q.a) * rng.uniform() for q in FIFE_PRIORS}}
    lines.append(point_line(p, "300fpm", k))
standard.LinearDesign.of_line(lines[0]).tune_pi()  # imports and caches out of the timing
t = time.perf_counter()
gains = []
for line in lines:
    d = standard.LinearDesign.of_line(line)
    pi = d.tune_pi()
    imc = d.tune_imc(5.5)
    stc = d.tune_stc(pi)
    gains.append((pi.kp, pi.ki, imc.kp, imc.kimc, stc.frequency_hz))
print((time.perf_counter() - t) / len(lines),
      int(hashlib.sha256(repr(gains).encode()).hexdigest()[:12], 16))
"""


def _time(src: Path, lines: int) -> tuple[float, int]:
    env = {**os.environ, "PYTHONPATH": str(src), "MPLBACKEND": "Agg"}
    out = subprocess.run([sys.executable, "-c", _CHILD.format(here=str(HERE), lines=lines)],
                         env=env, capture_output=True, text=True, check=True).stdout.split()
    return float(out[0]), int(out[1])


def main() -> None:
    """Run the comparison and print it."""
    parser = argparse.ArgumentParser()
    parser.add_argument("--baseline", type=Path, required=True,
                        help="the baseline tree's src directory")
    parser.add_argument("--lines", type=int, default=6)
    parser.add_argument("--rounds", type=int, default=2)
    args = parser.parse_args()
    print(f"load average before: {os.getloadavg()[0]:.1f} (2 cores)")
    base, this = [], []
    for _ in range(args.rounds):  # alternate, so a change of load hits both
        base.append(_time(args.baseline, args.lines))
        this.append(_time(SRC, args.lines))
    b = min(t for t, _ in base)
    n = min(t for t, _ in this)
    same = {h for _, h in base} == {h for _, h in this}
    print(f"baseline {args.baseline}: {b:.3f} s per design set (best of {args.rounds})")
    print(f"this tree {SRC}: {n:.3f} s per design set")
    print(f"speed-up {b / n:.2f}x; same gains on all {args.lines} lines: {same}")
    print(f"load average after: {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
