"""Benchmark: speed where the user waits, measured from the command line (issue 12).

Every figure runs the installed ``webtension`` command (``python -m webtension`` with this
checkout's ``src`` first on ``PYTHONPATH``) in a child process, and is reported beside its target
and a baseline measured in the same run:

- **result files**: ``simulate fife --duration D --out DIR`` (default format, then ``--format
  csv``) for two durations; the *marginal* real-time factor is the extra simulated time over the
  extra wall time (start-up cancels). Baseline: the engine alone (``simulate`` in this process,
  warm, no file), and pandas reading the file written. Peak RSS of the child (``wait4``), also
  for an hour of line time (not in ``--tiny``);
- **start-up**: ``python -c "import numpy, pandas"`` (the baseline), ``webtension --help``,
  ``webtension analyze --help``, ``webtension fft --help`` and a warm ``simulate fife
  --duration 1``: best of N, wall and CPU time of the child (CPU time: what other work on a
  shared machine distorts least). The targets are excesses over the baseline;
- **first run**: ``simulate fife`` (30 s) with an empty numba cache (``NUMBA_CACHE_DIR`` set to a
  new folder: what a fresh install sees), and, with ``--reproduce``, a cold ``webtension
  reproduce``;
- **logs**: ``read_log`` on 1 M rows x 4 columns against ``pandas.read_csv`` of the same file,
  and ``webtension fft`` end to end on 2 M samples.

Timings are printed, never asserted. ``--tiny`` is the seconds-long smoke run CI uses.
Run ``python benchmarks/bench_user_edge.py`` (``--help`` for options).
"""

from __future__ import annotations

import argparse
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

SRC = Path(__file__).resolve().parents[1] / "src"

#: Targets of issue 12 (ratios are "at least", seconds "at most").
TARGETS = {
    "files_default": 200.0,  # x real time, marginal
    "files_csv": 60.0,
    "startup_simulate": 0.5,  # s over the numpy+pandas baseline
    "startup_help": 0.3,
    "first_simulate": 5.0,  # s
    "reproduce_cold": 60.0,
    "read_log": 0.5,
    "fft": 2.0,
}


def _env(extra: dict[str, str] | None = None) -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(SRC), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    env.setdefault("OPENBLAS_NUM_THREADS", "1")
    env.update(extra or {})
    return env


#: Runs a command and prints its peak RSS (KB): ``ru_maxrss`` survives ``exec``, so a child
#: forked from this (large) process would report this process's size; a small wrapper's
#: child reports its own.
_RSS_WRAPPER = ("import resource, subprocess, sys; code = subprocess.call(sys.argv[1:], "
                "stdout=subprocess.DEVNULL); sys.stderr.write('maxrss=%d\\n' % "
                "resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss); sys.exit(code)")


def run_child(args: Sequence[str], env: dict[str, str] | None = None, rss: bool = False
              ) -> dict[str, float]:
    """Run a command; returns wall and CPU seconds, peak RSS (MB) and the exit code.

    Parameters
    ----------
    args : sequence of str
        The command.
    env : dict, optional
        Its environment (default: this one with ``src`` on ``PYTHONPATH``).
    rss : bool
        Measure the command's own peak RSS (through a small wrapper process, whose start-up
        then counts in the wall time: use it where a difference of two runs is taken).
    """
    command = [sys.executable, "-c", _RSS_WRAPPER, *args] if rss else list(args)
    t0 = time.perf_counter()
    proc = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            env=env or _env())
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    proc.returncode = os.waitstatus_to_exitcode(status)
    err = proc.stderr.read().decode(errors="replace") if proc.stderr else ""
    if proc.stderr:
        proc.stderr.close()
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(args)} exited {proc.returncode}: {err.strip()[-300:]}")
    peak_kb = float(usage.ru_maxrss)
    if rss:
        peak_kb = float(err.rsplit("maxrss=", 1)[1].split()[0])
    return {"wall": wall, "cpu": usage.ru_utime + usage.ru_stime,
            "rss_mb": peak_kb / 1024.0, "code": float(proc.returncode)}


def best_of(args: Sequence[str], repeat: int, env: dict[str, str] | None = None,
            rss: bool = False) -> dict[str, float]:
    """The fastest of ``repeat`` runs (wall and CPU minimized separately).

    Parameters
    ----------
    args : sequence of str
        The command.
    repeat : int
        How many runs.
    env : dict, optional
        Environment.
    rss : bool
        Measure peak RSS (see :func:`run_child`).
    """
    runs = [run_child(args, env, rss) for _ in range(repeat)]
    return {"wall": min(r["wall"] for r in runs), "cpu": min(r["cpu"] for r in runs),
            "rss_mb": max(r["rss_mb"] for r in runs)}


WT = [sys.executable, "-m", "webtension"]


def bench_files(durations: tuple[float, float], repeat: int, hour: bool) -> dict[str, Any]:
    """Result files: marginal real-time factor of ``simulate --out`` per format.

    Parameters
    ----------
    durations : (float, float)
        The short and the long run, s of line time.
    repeat : int
        Runs per measurement (best kept).
    hour : bool
        Also run an hour of line time for its peak RSS.
    """
    import pandas as pd

    from webtension.sim import load_line, simulate

    short, long_ = durations
    line = load_line("fife")
    simulate(line, duration=0.1)  # warm: compile or load the cache
    engine = min(simulate(line, duration=long_ - short).wall_time for _ in range(repeat))
    engine_call = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        simulate(line, duration=long_ - short)
        engine_call.append(time.perf_counter() - t0)
    out: dict[str, Any] = {"durations": durations, "engine_loop_x": (long_ - short) / engine,
                           "engine_call_x": (long_ - short) / min(engine_call), "formats": {}}
    with tempfile.TemporaryDirectory() as tmp:
        for label, extra in (("default", []), ("csv", ["--format", "csv"])):
            rows = {}
            for d in (short, long_):
                folder = Path(tmp) / f"{label}-{d:g}"
                rows[d] = best_of([*WT, "simulate", "fife", "--duration", f"{d:g}", "--out",
                                   str(folder), "--no-progress", *extra], repeat, rss=True)
            written = next(p for p in (Path(tmp) / f"{label}-{long_:g}").iterdir()
                           if p.name.startswith("result."))
            t0 = time.perf_counter()
            frame = (pd.read_parquet(written) if written.suffix == ".parquet"
                     else pd.read_csv(written, index_col="time_s"))
            read = time.perf_counter() - t0
            extra_wall = rows[long_]["wall"] - rows[short]["wall"]
            extra_cpu = rows[long_]["cpu"] - rows[short]["cpu"]
            out["formats"][label] = {
                "file": written.name, "mb": written.stat().st_size / 1e6,
                "shape": frame.shape,  # nan: the longer run was not slower (noise, tiny runs)
                "marginal_x": (long_ - short) / extra_wall if extra_wall > 0 else math.nan,
                "marginal_cpu_x": (long_ - short) / extra_cpu if extra_cpu > 0 else math.nan,
                "pandas_read_s": read, "rss_mb": rows[long_]["rss_mb"],
                "wall": {d: r["wall"] for d, r in rows.items()}}
        if hour:
            r = run_child([*WT, "simulate", "fife", "--duration", "3600", "--out",
                           str(Path(tmp) / "hour"), "--no-progress"], rss=True)
            out["hour"] = {"wall": r["wall"], "rss_mb": r["rss_mb"]}
    return out


def bench_startup(repeat: int) -> dict[str, Any]:
    """Start-up of the commands against ``import numpy, pandas``.

    Parameters
    ----------
    repeat : int
        Runs per command (best kept).
    """
    commands = {
        "python -c 'import numpy, pandas'": [sys.executable, "-c", "import numpy, pandas"],
        "webtension --help": [*WT, "--help"],
        "webtension analyze --help": [*WT, "analyze", "--help"],
        "webtension fft --help": [*WT, "fft", "--help"],
        "webtension simulate fife --duration 1": [*WT, "simulate", "fife", "--duration", "1"],
    }
    run_child(commands["webtension simulate fife --duration 1"])  # warm the numba cache
    rows: dict[str, dict[str, float]] = {name: {"wall": [], "cpu": []} for name in commands}  # type: ignore[misc]
    for _ in range(repeat):  # interleaved, so that a burst of load hits every command alike
        for name, args in commands.items():
            r = run_child(args)
            rows[name]["wall"].append(r["wall"])  # type: ignore[attr-defined]
            rows[name]["cpu"].append(r["cpu"])  # type: ignore[attr-defined]
    return {name: {"wall": min(v["wall"]), "cpu": min(v["cpu"])}  # type: ignore[type-var]
            for name, v in rows.items()}


def bench_first_run(reproduce: bool) -> dict[str, Any]:
    """First ``simulate fife`` (and ``reproduce``) with an empty numba cache.

    Parameters
    ----------
    reproduce : bool
        Also time a cold ``webtension reproduce``.
    """
    out: dict[str, Any] = {}
    with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as tmp:
        env = _env({"NUMBA_CACHE_DIR": cache})
        out["first_simulate"] = run_child([*WT, "simulate", "fife", "--no-progress"], env)
        out["second_simulate"] = run_child([*WT, "simulate", "fife", "--no-progress"], env)
        if reproduce:
            shutil.rmtree(cache)
            os.makedirs(cache)
            out["reproduce"] = run_child([*WT, "reproduce", "--out", str(Path(tmp) / "rep")],
                                         env)
    return out


def bench_numba_tweaks(rounds: int) -> str:
    """The first run with numba's start-up tweaks on and off (``WEBTENSION_NUMBA_TWEAKS``).

    Alternates the two, ``rounds`` times each, and reports CPU time (what other work on a shared
    machine distorts least), wall time and the load average of each run.

    Parameters
    ----------
    rounds : int
        Runs of each setting.

    Returns
    -------
    str
        One line per run, then the mean CPU times and their ratio.
    """
    lines = ["First run, numba's start-up tweaks on (unset) and off (WEBTENSION_NUMBA_TWEAKS=0):"]
    cpu: dict[str, list[float]] = {"on": [], "off": []}
    saved = os.environ.pop("WEBTENSION_NUMBA_TWEAKS", None)
    try:
        for _ in range(rounds):
            for label in ("on", "off"):
                if label == "off":
                    os.environ["WEBTENSION_NUMBA_TWEAKS"] = "0"
                else:
                    os.environ.pop("WEBTENSION_NUMBA_TWEAKS", None)
                r = bench_first_run(False)
                first, second = r["first_simulate"], r["second_simulate"]
                cpu[label].append(first["cpu"])
                lines.append(f"  tweaks {label:3s}: first {first['wall']:5.1f} s wall, "
                             f"{first['cpu']:5.2f} s CPU, {first['rss_mb']:.0f} MB; second "
                             f"{second['wall']:5.2f} s wall, {second['cpu']:5.2f} s CPU; load "
                             f"average {os.getloadavg()[0]:.1f}")
    finally:
        os.environ.pop("WEBTENSION_NUMBA_TWEAKS", None)
        if saved is not None:
            os.environ["WEBTENSION_NUMBA_TWEAKS"] = saved
    on, off = (sum(v) / len(v) for v in (cpu["on"], cpu["off"]))
    lines.append(f"  mean first-run CPU: on {on:.2f} s, off {off:.2f} s (off/on {off / on:.3f})")
    return "\n".join(lines)


def bench_logs(rows: int, fft_rows: int) -> dict[str, Any]:
    """``read_log`` and ``webtension fft`` on long CSV logs (the functions of bench_logs.py,
    which the logs helper maintains), against pandas on the same file.

    Parameters
    ----------
    rows : int
        Rows of the 4-column log given to ``read_log``.
    fft_rows : int
        Samples of the log given to ``webtension fft``.
    """
    import bench_logs

    repeat = 1 if rows < 100_000 else 3
    read = bench_logs.bench_read_log(rows, 4, repeat)
    fft = bench_logs.bench_fft(fft_rows, 1 if fft_rows < 100_000 else 2)
    return {"rows": rows, "fft_rows": fft_rows, "read_log_s": read["read_log_s"],
            "pandas_read_s": read["pandas_s"], "fft_s": fft["fft_s"],
            "fft_pandas_process_s": fft["pandas_process_s"]}


def run(tiny: bool = False, reproduce: bool = False) -> dict[str, Any]:
    """Run every section; returns the measurements.

    Parameters
    ----------
    tiny : bool
        Seconds-long durations (a smoke test of the script, not a measurement).
    reproduce : bool
        Include a cold ``webtension reproduce`` (minutes).
    """
    if tiny:
        return {"tiny": True,
                "files": bench_files((0.5, 2.0), 1, hour=False),
                "startup": bench_startup(1),
                "first": {}, "logs": bench_logs(20_000, 20_000)}
    return {"tiny": False,
            "files": bench_files((10.0, 130.0), 2, hour=True),
            "startup": bench_startup(5),
            "first": bench_first_run(reproduce),
            "logs": bench_logs(1_000_000, 2_000_000)}


def _verdict(ok: bool) -> str:
    return "met" if ok else "NOT met"


def format_report(report: dict[str, Any]) -> str:
    """The report as text: each figure, its target, its baseline and the verdict.

    Parameters
    ----------
    report : dict
        What :func:`run` returned.
    """
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    lines = [f"User's-edge benchmark ({'tiny: not a measurement' if report['tiny'] else 'full'}"
             f"; {os.cpu_count()} CPUs, load average {load:.1f})", ""]
    f = report["files"]
    short, long_ = f["durations"]
    lines.append(f"Result files: simulate fife --out, marginal {short:g} s -> {long_:g} s "
                 f"(baseline: engine alone {f['engine_loop_x']:.0f}x real time for its loop, "
                 f"{f['engine_call_x']:.0f}x for the whole simulate() call)")
    for label, target in (("default", TARGETS["files_default"]), ("csv", TARGETS["files_csv"])):
        r = f["formats"][label]
        lines.append(
            f"  {label:8s} {r['file']:15s} {r['mb']:7.1f} MB  {r['marginal_x']:6.0f}x real time "
            f"(CPU {r['marginal_cpu_x']:.0f}x) target >= {target:.0f}x: wall "
            f"{_verdict(r['marginal_x'] >= target)}, CPU {_verdict(r['marginal_cpu_x'] >= target)}"
            f"; peak RSS {r['rss_mb']:.0f} MB; pandas reads it in {r['pandas_read_s']:.2f} s")
    if "hour" in f:
        lines.append(f"  an hour of line time: {f['hour']['wall']:.1f} s, peak RSS "
                     f"{f['hour']['rss_mb']:.0f} MB (bounded: vs "
                     f"{f['formats']['default']['rss_mb']:.0f} MB for {long_:g} s)")
    s = report["startup"]
    base_name = "python -c 'import numpy, pandas'"
    base = s[base_name]
    lines += ["", f"Start-up (best of N; baseline {base_name}: {base['wall']:.2f} s wall, "
              f"{base['cpu']:.2f} s CPU)"]
    for name, r in s.items():
        if name == base_name:
            continue
        target = TARGETS["startup_simulate" if "simulate" in name else "startup_help"]
        dw, dc = r["wall"] - base["wall"], r["cpu"] - base["cpu"]
        lines.append(f"  {name:40s} {r['wall']:5.2f} s (+{dw:5.2f} s; CPU {r['cpu']:.2f} s, "
                     f"+{dc:5.2f} s) target <= +{target:.1f} s: wall {_verdict(dw <= target)}, "
                     f"CPU {_verdict(dc <= target)}")
    first = report["first"]
    if first:
        r = first["first_simulate"]
        lines += ["", "First run (empty numba cache, as after a fresh install)",
                  f"  webtension simulate fife (30 s)  {r['wall']:5.1f} s (CPU {r['cpu']:.1f} s; "
                  f"target <= {TARGETS['first_simulate']:.0f} s: "
                  f"{_verdict(r['wall'] <= TARGETS['first_simulate'])}); the second run "
                  f"{first['second_simulate']['wall']:.1f} s"]
        if "reproduce" in first:
            r = first["reproduce"]
            lines.append(f"  webtension reproduce (cold)      {r['wall']:5.1f} s (CPU "
                         f"{r['cpu']:.1f} s; target <= {TARGETS['reproduce_cold']:.0f} s: "
                         f"{_verdict(r['wall'] <= TARGETS['reproduce_cold'])})")
    g = report["logs"]
    lines += ["", f"Logs ({g['rows']} rows x 4 columns; fft on {g['fft_rows']} samples)",
              f"  read_log        {g['read_log_s']:5.2f} s (pandas.read_csv of the same file: "
              f"{g['pandas_read_s']:.2f} s; target <= {TARGETS['read_log']:.1f} s: "
              f"{_verdict(g['read_log_s'] <= TARGETS['read_log'])})",
              f"  webtension fft  {g['fft_s']:5.2f} s end to end (a process reading the file "
              f"with pandas: {g['fft_pandas_process_s']:.2f} s; target <= {TARGETS['fft']:.0f} "
              f"s: {_verdict(g['fft_s'] <= TARGETS['fft'])})"]
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> dict[str, Any]:
    """Command line.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments (default: ``sys.argv``).
    """
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--tiny", action="store_true", help="seconds-long smoke run (CI)")
    parser.add_argument("--reproduce", action="store_true",
                        help="also time a cold 'webtension reproduce' (minutes)")
    parser.add_argument("--numba-tweaks", type=int, metavar="ROUNDS", default=0,
                        help="only compare the first run with numba's start-up tweaks on and "
                             "off, ROUNDS runs each")
    args = parser.parse_args(argv)
    if args.numba_tweaks:
        print(bench_numba_tweaks(args.numba_tweaks))
        return {}
    report = run(tiny=args.tiny, reproduce=args.reproduce)
    print(format_report(report))
    sys.stdout.flush()
    return report


if __name__ == "__main__":
    main()
