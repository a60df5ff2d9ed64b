"""Long logs where the user waits: ``read_log``, the harmonic analysis and ``webtension fft``.

``python benchmarks/bench_logs.py`` (about a minute; ``--quick`` for a smoke run on small files).

Each figure has a baseline measured in the same run on the same file, and the ratio is printed
(the machine is shared; absolute times vary 2-3x, ratios much less):

- ``read_log`` of 1 M rows x 4 columns vs ``pandas.read_csv`` of the same file (target 0.5 s);
- the analysis (``spectrum.analyze``) of 1 M samples vs one ``numpy.fft.rfft`` of them;
- ``webtension fft`` end to end on a 2 M-row, 3-column CSV, as a subprocess, vs a subprocess that
  only imports numpy and pandas and reads the file with pandas (target 2 s);
- peak memory (RSS) of ``read_log(path, columns=[...])`` on 10 M rows of one column, in a fresh
  process, vs the file's size (target well under 1 GB).

The functions :func:`bench_read_log`, :func:`bench_analysis`, :func:`bench_fft` and
:func:`bench_memory` return dicts, for ``benchmarks/bench_user_edge.py``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
TARGETS = {"read_log_s": 0.5, "fft_s": 2.0, "memory_mb": 1000.0}
FS, F0 = 1000.0, 0.7437


def write_log(path: Path, rows: int, columns: int, *, seed: int = 0) -> Path:
    """A CSV log: ``time [s]``, then ``columns - 1`` tension-like columns, 6 decimals."""
    rng = np.random.default_rng(seed)
    t = np.arange(rows) / FS
    data = [t] + [36.5 + 2.0 * np.sin(2 * np.pi * F0 * t + k) + 0.05 * rng.standard_normal(rows)
                  for k in range(columns - 1)]
    names = ["time [s]"] + [f"tension{k} [N]" if k else "tension [N]" for k in range(columns - 1)]
    try:
        import pyarrow as pa
        import pyarrow.csv as pacsv

        table = pa.table({n: np.round(c, 6) for n, c in zip(names, data, strict=True)})
        with open(path, "wb") as handle:
            handle.write((",".join(names) + "\n").encode())
            pacsv.write_csv(table, handle, pacsv.WriteOptions(include_header=False))
    except ImportError:  # pragma: no cover - pyarrow is in the test extra
        np.savetxt(path, np.column_stack(data), fmt="%.6f", delimiter=",",
                   header=",".join(names), comments="")
    return path


def _best(fn: Any, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def bench_read_log(rows: int = 1_000_000, columns: int = 4, repeat: int = 3,
                   folder: Path | None = None) -> dict[str, Any]:
    """``read_log`` vs ``pandas.read_csv`` on one file; best of ``repeat`` each."""
    import pandas as pd

    from webtension.io.logs import read_log

    with tempfile.TemporaryDirectory(dir=folder) as d:
        path = write_log(Path(d) / "log.csv", rows, columns)
        read_log(path), pd.read_csv(path)  # warm the page cache and the imports
        ours = _best(lambda: read_log(path), repeat)
        pandas = _best(lambda: pd.read_csv(path), repeat)
        log = read_log(path)
        frame = pd.read_csv(path)
        same = bool(np.allclose(log.column("tension"), frame["tension [N]"], rtol=0, atol=5e-7))
    return {"rows": rows, "columns": columns, "read_log_s": ours, "pandas_s": pandas,
            "ratio": ours / pandas, "same_values": same,
            "target_met": ours <= TARGETS["read_log_s"]}


def bench_analysis(samples: int = 1_000_000, repeat: int = 3) -> dict[str, Any]:
    """``spectrum.analyze`` (5 harmonics, refined fundamental) vs one ``rfft``."""
    from webtension.analysis import spectrum as sp

    t = np.arange(samples) / FS
    x = 36.5 + 2.0 * np.sin(2 * np.pi * F0 * t) + 0.05 * np.random.default_rng(1).standard_normal(
        samples)
    sp.analyze(x[:4096], FS)
    ours = _best(lambda: sp.analyze(x, FS), repeat)
    fft = _best(lambda: np.fft.rfft(x), repeat)
    result = sp.analyze(x, FS)
    return {"samples": samples, "analyze_s": ours, "rfft_s": fft, "ratio": ours / fft,
            "fundamental_hz": result.fundamental_hz,
            "amplitude": result.fundamental_amplitude}


def _subprocess_seconds(args: list[str], repeat: int) -> tuple[float, str]:
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
    best, out = float("inf"), ""
    for _ in range(repeat):
        start = time.perf_counter()
        done = subprocess.run(args, capture_output=True, text=True, env=env, timeout=600)
        best = min(best, time.perf_counter() - start)
        if done.returncode != 0:
            raise RuntimeError(f"{args[:3]} failed: {done.stderr.strip()[-300:]}")
        out = done.stdout
    return best, out


def bench_fft(rows: int = 2_000_000, repeat: int = 2, folder: Path | None = None
              ) -> dict[str, Any]:
    """``webtension fft`` end to end (a fresh process) vs a process reading it with pandas."""
    with tempfile.TemporaryDirectory(dir=folder) as d:
        path = write_log(Path(d) / "log.csv", rows, 3)
        cli = [sys.executable, "-c", "from webtension.cli.main import main; main()", "fft",
               str(path), "--column", "tension", "--time-column", "time", "--json"]
        ours, out = _subprocess_seconds(cli, repeat)
        baseline, _ = _subprocess_seconds(
            [sys.executable, "-c", f"import numpy, pandas; pandas.read_csv({str(path)!r})"],
            repeat)
        bare, _ = _subprocess_seconds([sys.executable, "-c", "import numpy, pandas"], repeat)
    data = json.loads(out)
    return {"rows": rows, "fft_s": ours, "pandas_process_s": baseline, "bare_imports_s": bare,
            "ratio": ours / baseline, "fundamental_hz": data["fundamental_hz"],
            "amplitude": data["harmonics"][0]["amplitude"],
            "target_met": ours <= TARGETS["fft_s"]}


# Peak RSS from /proc (VmHWM): ru_maxrss would carry over the parent's peak through fork + exec.
_PEAK = """
def peak_mb():
    try:
        with open("/proc/self/status") as status:
            for line in status:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024
    except OSError:
        pass
    import resource
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
"""
_MEMORY_CHILD = _PEAK + """
import sys, time
from webtension.io.logs import read_log
start = time.perf_counter()
log = read_log(sys.argv[1], columns=["tension"])
seconds = time.perf_counter() - start
print(log.column("tension").size, seconds, peak_mb())
"""
_IMPORTS_CHILD = _PEAK + """
import numpy, pandas, pyarrow.csv
print(peak_mb())
"""


def bench_memory(rows: int = 10_000_000, folder: Path | None = None) -> dict[str, Any]:
    """Peak RSS of a fresh process reading one column of ``rows`` rows, and of the imports."""
    with tempfile.TemporaryDirectory(dir=folder) as d:
        path = write_log(Path(d) / "long.csv", rows, 2)
        size_mb = path.stat().st_size / 2**20
        _, out = _subprocess_seconds([sys.executable, "-c", _MEMORY_CHILD, str(path)], 1)
        _, bare_out = _subprocess_seconds([sys.executable, "-c", _IMPORTS_CHILD], 1)
    count, seconds, peak = out.split()
    return {"rows": int(count), "file_mb": size_mb, "read_s": float(seconds),
            "peak_rss_mb": float(peak), "imports_rss_mb": float(bare_out),
            "target_met": float(peak) <= TARGETS["memory_mb"]}


def run(quick: bool = False) -> dict[str, Any]:
    """All four measurements (``quick``: small files, a smoke test of the script).

    Parameters
    ----------
    quick : bool
        Small files and one repetition.
    """
    scale = 100 if quick else 1
    return {
        "read_log": bench_read_log(1_000_000 // scale, 4, 1 if quick else 3),
        "analysis": bench_analysis(1_000_000 // scale, 1 if quick else 3),
        "fft": bench_fft(2_000_000 // scale, 1 if quick else 2),
        "memory": bench_memory(10_000_000 // scale),
    }


def report(results: dict[str, Any]) -> str:
    """The results as text, with targets and ratios."""
    r, a, f, m = (results[k] for k in ("read_log", "analysis", "fft", "memory"))
    verdict = {True: "met", False: "NOT met"}
    lines = [
        f"read_log {r['rows']:,} rows x {r['columns']} columns: {r['read_log_s']:.3f} s; "
        f"pandas.read_csv {r['pandas_s']:.3f} s; ratio {r['ratio']:.2f}; target "
        f"<= {TARGETS['read_log_s']} s {verdict[r['target_met']]}; same values: "
        f"{r['same_values']}",
        f"analyze {a['samples']:,} samples: {a['analyze_s']:.3f} s; one rfft {a['rfft_s']:.3f} s;"
        f" ratio {a['ratio']:.1f} (f0 {a['fundamental_hz']:.6f} Hz, amplitude "
        f"{a['amplitude']:.5f})",
        f"webtension fft {f['rows']:,} rows end to end: {f['fft_s']:.2f} s; a process reading "
        f"it with pandas {f['pandas_process_s']:.2f} s (bare numpy+pandas imports "
        f"{f['bare_imports_s']:.2f} s); ratio {f['ratio']:.2f}; target <= {TARGETS['fft_s']} s "
        f"{verdict[f['target_met']]}",
        f"memory: one column of {m['rows']:,} rows ({m['file_mb']:.0f} MB file) read in "
        f"{m['read_s']:.2f} s, peak RSS {m['peak_rss_mb']:.0f} MB (imports alone "
        f"{m['imports_rss_mb']:.0f} MB); target <= {TARGETS['memory_mb']:.0f} MB "
        f"{verdict[m['target_met']]}",
    ]
    return "\n".join(lines)


def main() -> None:
    """Command line: ``python benchmarks/bench_logs.py [--quick] [--json]``."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="small files (a smoke run)")
    parser.add_argument("--json", action="store_true", help="print JSON")
    args = parser.parse_args()
    sys.path.insert(0, str(ROOT / "src"))
    results = run(args.quick)
    print(json.dumps(results, indent=2) if args.json else report(results))


if __name__ == "__main__":
    main()
