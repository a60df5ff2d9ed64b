"""Benchmark: real-time quality of the Fife line served over OPC UA.

The built-in Fife line (``load_line("fife")``, RK4 with its internal step of 1 ms, a PaperPI on
the dancer) is served by ``webtension.opcua.LineServer`` in real time (speedup 1) at each
publishing rate (50 and 100 Hz by default) while a client in another process subscribes to
a span tension and the simulated time at the publishing period. Measured, after a warm-up:

- **start lateness** of every cycle (how late the cycle began after its deadline), p50, p90,
  p99, p99.9 and max: the server-side jitter;
- **late cycles**: cycles whose publication finished after the next cycle's deadline (plus the
  cycles merged into a late one), and the cycles of line time that slipped;
- **work** per cycle (advance the line + write every variable), p50 and p99, and its share of
  the period;
- **update jitter** (client side): the deviation of the intervals between the server
  timestamps the client received from the period, p50/p99/max of its absolute value, and the
  gaps (intervals longer than 1.5 periods: a sample missed or late);
- the machine's **load average** (1 min) before and after each rate: the numbers are the
  scheduler's under that load as much as the server's.

A throwaway pass runs first (the first pass of a process showed a one-off stall, not the
steady state). The baseline, measured in the same run
and process, is a bare asyncio loop with the same period and no work: the jitter this
machine's scheduler gives any Python timer. The ratio served / bare of the p99 lateness is
what serving the line adds.

Run ``python benchmarks/bench_opcua.py`` (``--help`` for options; ``--quick`` for a smoke run).
"""

from __future__ import annotations

import argparse
import asyncio
import math
import multiprocessing as mp
import os
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

KP = 3e-3  # m/s per N (docs/line-schema.md's Fife example)
KI = 3e-2  # m/s per N s
PERCENTILES = (50, 90, 99, 99.9, 100)


def _client(url: str, period: float, duration: float, ready: Any, out: Any) -> None:
    """Another process: subscribe to span11's tension and SimulatedTime, return the stamps."""
    from asyncua import Client

    async def main() -> list[float]:
        stamps: list[float] = []

        class Handler:
            def datachange_notification(self, node: Any, val: Any, data: Any) -> None:
                if node.nodeid.Identifier == "fife.SimulatedTime":
                    stamps.append(data.monitored_item.Value.ServerTimestamp.timestamp())

        async with Client(url, timeout=30) as client:
            nodes = [client.get_node("ns=2;s=fife.Spans.span11.Tension"),
                     client.get_node("ns=2;s=fife.SimulatedTime")]
            sub = await client.create_subscription(period * 1e3, Handler())
            await sub.subscribe_data_change(nodes, queuesize=100,
                                            sampling_interval=period * 1e3)
            ready.set()
            await asyncio.sleep(duration)
        return stamps

    out.put(asyncio.run(main()))


def _percentiles(values: Any) -> dict[str, float]:
    data = np.asarray(values, dtype=float)
    if data.size == 0:
        return {f"p{q:g}": math.nan for q in PERCENTILES}
    return {f"p{q:g}": float(np.percentile(data, q)) for q in PERCENTILES}


async def _bare(rate: float, duration: float) -> dict[str, float]:
    """The baseline: an asyncio loop that only sleeps to its deadlines."""
    loop = asyncio.get_running_loop()
    period = 1.0 / rate
    start = loop.time()
    lateness = []
    k = 0
    while loop.time() - start < duration:
        k += 1
        delay = start + k * period - loop.time()
        if delay > 0:
            await asyncio.sleep(delay)
        lateness.append(loop.time() - (start + k * period))
    return _percentiles(lateness)


async def _served(rate: float, duration: float, warmup: float) -> dict[str, Any]:
    from webtension.control.pi import PaperPI
    from webtension.opcua import LineServer, ServeOptions, build_nodes
    from webtension.sim import load_line
    from webtension.sim.stepper import LineStepper

    line = load_line("fife")
    stepper = LineStepper(line, PaperPI(kp=KP, ki=KI, sample_period=line.control.sample_period))
    server = LineServer(stepper, build_nodes(stepper, "pi", {"kp": KP, "ki": KI}),
                        ServeOptions(port=0, speedup=1.0, publish_rate=rate))
    await server.start()
    ctx = mp.get_context("spawn")
    ready, queue = ctx.Event(), ctx.Queue()
    proc = ctx.Process(target=_client, args=(server.url, 1.0 / rate, duration + warmup, ready,
                                             queue), daemon=True)
    proc.start()
    try:
        loop = asyncio.get_running_loop()
        t_ready = loop.time()
        while not ready.is_set():
            if loop.time() - t_ready > 120 or not proc.is_alive():
                raise RuntimeError("the client process did not subscribe")
            await asyncio.sleep(0.05)
        await asyncio.sleep(warmup)
        st = server.stats
        st.lateness.clear()
        st.work.clear()
        cycles0, late0, slip0, line0 = st.cycles, st.late, st.slipped_cycles, stepper.time
        wall0 = loop.time()
        await asyncio.sleep(duration)
        wall = loop.time() - wall0
        lateness, work = list(st.lateness), list(st.work)
        cycles, late = st.cycles - cycles0, st.late - late0
        slipped, line_time = st.slipped_cycles - slip0, stepper.time - line0
        stamps = await loop.run_in_executor(None, queue.get, True, 120)
    finally:
        await server.stop()
        proc.join(timeout=30)
    period = 1.0 / rate
    intervals = np.diff(np.asarray(stamps[len(stamps) // 10:]))  # past the warm-up
    return {
        "rate": rate, "cycles": cycles, "late": late, "slipped": slipped,
        "line_time": line_time, "wall": wall,
        "lateness": _percentiles(lateness),
        "work": _percentiles(work),
        "work_share": float(np.mean(work) / period) if work else math.nan,
        "client_jitter": _percentiles(np.abs(intervals - period)),
        "client_samples": int(intervals.size + 1),
        "client_gaps": int(np.sum(intervals > 1.5 * period)),
        "diverged": server.diverged,
    }


def run(duration: float = 10.0, rates: Sequence[float] = (50.0, 100.0),
        warmup: float = 1.0, throwaway: bool = True) -> dict[str, Any]:
    """Serve the Fife line at each rate for ``duration`` s, with the bare-loop baseline.

    Parameters
    ----------
    duration : float
        Measured wall-clock seconds per rate.
    rates : sequence of float
        Publishing rates, Hz.
    warmup : float
        Seconds served before the measurement starts.
    throwaway : bool
        Serve once, unmeasured, before the first rate.
    """
    # One throwaway pass first: the first pass of a process showed a one-off stall of up to
    # 1.8 s on the loaded machine (first client session, first spawned client importing
    # asyncua next to it), which is not the steady-state jitter.
    if throwaway:
        asyncio.run(_served(rates[0], min(duration, 1.0), warmup))
    rows = []
    for rate in rates:
        load_before = os.getloadavg()[0]
        served = asyncio.run(_served(rate, duration, warmup))
        served["bare"] = asyncio.run(_bare(rate, duration))
        served["load"] = (load_before, os.getloadavg()[0])
        rows.append(served)
    return {"duration": duration, "rows": rows, "cpus": mp.cpu_count(),
            "when": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())}


def format_report(report: dict[str, Any]) -> str:
    """The benchmark's table, milliseconds.

    Parameters
    ----------
    report : dict
        What :func:`run` returned.
    """
    lines = [f"Fife line over OPC UA, internal step 1 ms (RK4), real time, {report['duration']:g} s"
             f" per rate, {report['cpus']} CPUs, {report['when']}",
             "start lateness (ms) of the publishing cycles; baseline: a bare asyncio loop",
             f"{'rate':>6} {'cycles':>7} {'late':>5} {'slip':>5} {'p50':>7} {'p90':>7} "
             f"{'p99':>7} {'p99.9':>7} {'max':>7} {'bare p99':>9} {'ratio':>6} "
             f"{'work p50':>9} {'work p99':>9} {'share':>6} {'client p50':>11} "
             f"{'client p99':>11} {'gaps':>5}"]
    for r in report["rows"]:
        la, wo, cj, bare = r["lateness"], r["work"], r["client_jitter"], r["bare"]
        ratio = la["p99"] / bare["p99"] if bare["p99"] > 0 else math.inf
        lines.append(
            f"{r['rate']:>4.0f}Hz {r['cycles']:>7d} {r['late']:>5d} {r['slipped']:>5d} "
            f"{la['p50'] * 1e3:>7.2f} {la['p90'] * 1e3:>7.2f} {la['p99'] * 1e3:>7.2f} "
            f"{la['p99.9'] * 1e3:>7.2f} {la['p100'] * 1e3:>7.2f} {bare['p99'] * 1e3:>9.2f} "
            f"{ratio:>6.1f} {wo['p50'] * 1e3:>9.2f} {wo['p99'] * 1e3:>9.2f} "
            f"{r['work_share']:>6.0%} {cj['p50'] * 1e3:>11.2f} {cj['p99'] * 1e3:>11.2f} "
            f"{r['client_gaps']:>5d}")
        if r["diverged"]:
            lines.append(f"  diverged: {r['diverged']}")
        drift = r["line_time"] / r["wall"] if r["wall"] > 0 else math.nan
        lines.append(f"       line time / wall time {drift:.4f}")
    lines.append("update jitter: |interval between received server timestamps - period|, ms")
    for r in report["rows"]:
        cj = r["client_jitter"]
        lines.append(f"{r['rate']:>4.0f}Hz  p50 {cj['p50'] * 1e3:.2f}  p99 {cj['p99'] * 1e3:.2f}"
                     f"  max {cj['p100'] * 1e3:.2f}  ({r['client_samples']} updates, "
                     f"{r['client_gaps']} gaps; load average {r['load'][0]:.1f} before, "
                     f"{r['load'][1]:.1f} after)")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> None:
    """Command line: ``python benchmarks/bench_opcua.py [--duration S] [--rates 50,100]``.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments (default: ``sys.argv[1:]``).
    """
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, default=10.0, help="seconds per rate")
    parser.add_argument("--rates", default="50,100", help="publishing rates, Hz")
    parser.add_argument("--quick", action="store_true", help="1.5 s per rate (smoke run)")
    args = parser.parse_args(argv)
    duration = 1.5 if args.quick else args.duration
    rates = [float(r) for r in args.rates.split(",")]
    print(format_report(run(duration, rates, warmup=0.5 if args.quick else 1.0)))


if __name__ == "__main__":
    main()
