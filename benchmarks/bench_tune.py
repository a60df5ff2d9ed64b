"""Where a user waits on the gain searches: the page's auto-tune and ``design active``.

Times, in fresh processes with this tree's ``src`` and, alternately, a baseline tree's (for
example main before a change: ``git archive 4c6970c src | tar -x -C /tmp/base``):

- ``POST /api/tune`` of the page's defaults (``app.server.handle_tune``: the ladder of
  bounds max|S| 1.6, 2, 3 with the settling rule, then 1.6 without it);
- ``webtension design active --line 2.7:1 --tension "8.2 lbf" --tolerance 0.5
  --sample-period 1e-4`` (the CLI's ``run``; PI and IMC tried from 1 Hz up), the case the
  CLI fuzz once judged a hang.

Imports are outside the timings. Prints each tree's seconds, the speed-up and whether both
trees gave the same answer (the tuned values; the command's stdout).

    python benchmarks/bench_tune.py --baseline /tmp/base/src
    python benchmarks/bench_tune.py --baseline /tmp/base/src --rounds 2
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
SRC = HERE.parent / "src"

_CHILD = r"""
import contextlib, io, json, sys, time
sys.path.insert(0, {here!r})
import _single_thread  # noqa: F401  (before numpy)
from webtension.app import compute, server
from webtension.cli.main import run
import webtension.design.tuning  # noqa: F401  (imports out of the timing)
t = time.perf_counter()
code, body = server.handle_tune({{**compute.DEFAULTS, "dancer": "active"}})
tune_s = time.perf_counter() - t
out = io.StringIO()
t = time.perf_counter()
with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()):
    rc = run(["design", "active", "--line", "2.7:1", "--tension", "8.2 lbf", "--tolerance",
              "0.5", "--sample-period", "1e-4"])
design_s = time.perf_counter() - t
print(json.dumps({{"tune_s": tune_s, "design_s": design_s, "tuned": body.get("values"),
                  "design": out.getvalue(), "rc": rc}}))
"""


def _child(src: Path) -> dict[str, object]:
    env = {**os.environ, "PYTHONPATH": str(src)}
    done = subprocess.run([sys.executable, "-c", _CHILD.format(here=str(HERE))], env=env,
                          capture_output=True, text=True, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    """Run the benchmark and print the table."""
    parser = argparse.ArgumentParser()
    parser.add_argument("--baseline", type=Path, required=True,
                        help="a baseline tree's src directory")
    parser.add_argument("--rounds", type=int, default=1)
    args = parser.parse_args()
    print(f"load average before: {os.getloadavg()[0]:.1f} (2 cores)")
    runs: dict[str, list[dict[str, object]]] = {"baseline": [], "this tree": []}
    for _ in range(args.rounds):
        runs["baseline"].append(_child(args.baseline))
        runs["this tree"].append(_child(SRC))
    for key in ("tune_s", "design_s"):
        base = min(float(r[key]) for r in runs["baseline"])  # type: ignore[arg-type]
        this = min(float(r[key]) for r in runs["this tree"])  # type: ignore[arg-type]
        label = "POST /api/tune (page defaults)" if key == "tune_s" else "design active case"
        print(f"{label:<32} baseline {base:7.2f} s   this tree {this:7.2f} s   "
              f"speed-up {base / this:.2f}x")
    same_tune = runs["baseline"][0]["tuned"] == runs["this tree"][0]["tuned"]
    same_design = runs["baseline"][0]["design"] == runs["this tree"][0]["design"]
    print(f"same tuned values: {same_tune}; same design active output: {same_design}")
    print(f"load average after: {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
