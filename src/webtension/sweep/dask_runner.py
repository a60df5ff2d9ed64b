"""Spread a sweep's chunks over a Dask cluster (``distributed``).

Each chunk of grid points becomes one task running
:func:`webtension.sweep.runner.evaluate_chunk` on a worker; the spec is scattered once. Results
are collected as they complete (so the progress bar moves), and written into the full arrays by
the chunk's indices, so the result does not depend on the order tasks finish in. Workers need
webtension installed (same version); nothing else is shipped.

Before the map, every worker runs :func:`warm_up` once (``client.run``): a one-point,
ten-sample evaluation that imports the models and compiles the batch kernel, so that each
worker compiles once rather than the first task on each worker paying for it inside the timed
sweep. Its wall time is the sweep's ``warmup_s``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from webtension.core.scheduler import check_scheduler_reachable
from webtension.errors import ParameterError
from webtension.sweep.spec import SweepSpec

__all__ = ["run_on_dask"]


#: What a worker runs on one chunk: ``evaluate(spec, indices) -> {metric: values}``. The runner
#: passes its ``evaluate_chunk`` in, so this module needs no import of the runner (which
#: imports this one): the two stay one-way.
Evaluate = Callable[[SweepSpec, list[int]], dict[str, Any]]


def _evaluate(spec: SweepSpec, indices: list[int], evaluate: Evaluate
              ) -> tuple[list[int], dict[str, Any]]:
    return indices, evaluate(spec, indices)


def warm_up(spec: SweepSpec, evaluate: Evaluate) -> float:
    """Import the models and compile the kernels for ``spec`` here; returns seconds taken.

    Parameters
    ----------
    spec : SweepSpec
        The sweep; a one-point, ten-sample version of it is evaluated.
    evaluate : callable
        ``evaluate(spec, indices)``, the chunk evaluation
        (:func:`webtension.sweep.runner.evaluate_chunk`).

    Returns
    -------
    float
        Seconds the warm-up took on this process.
    """
    import dataclasses
    import time

    start = time.perf_counter()
    if spec.model in ("active", "passive"):
        evaluate(dataclasses.replace(spec, duration=10 * spec.sample_period,
                                           settle_time=0.0), [0])
    return time.perf_counter() - start


def run_on_dask(spec: SweepSpec, scheduler: Any, out: dict[str, NDArray[np.float64]],
                chunk_size: int | None, progress: Callable[[int, int], None] | None,
                *, evaluate: Evaluate) -> tuple[list[list[int]], str, float]:
    """Evaluate ``spec`` on the cluster at ``scheduler``, filling ``out`` in place.

    Parameters
    ----------
    spec : SweepSpec
        The sweep.
    scheduler : str or distributed.Client
        Scheduler address, or a connected client (used as is, not closed).
    out : dict
        Metric name -> flat array of length ``spec.n_points``, filled here.
    chunk_size : int, optional
        Points per task (default: about four tasks per worker thread).
    progress : callable, optional
        ``progress(done_points, total_points)`` after each finished task.
    evaluate : callable
        ``evaluate(spec, indices) -> {metric: values}`` run by the workers on each chunk
        (:func:`webtension.sweep.runner.evaluate_chunk`).

    Returns
    -------
    chunks : list of list of int
        The chunks that were run.
    address : str
        The scheduler's address.
    warmup_s : float
        Wall time of :func:`warm_up` on every worker at once (``client.run``), s.
    """
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise ParameterError("--scheduler", scheduler,
                             "used with Dask installed: pip install 'webtension[sweep]'") from None

    import time

    from webtension.sweep.spec import chunk_indices

    own = not isinstance(scheduler, Client)
    if own:
        check_scheduler_reachable(str(scheduler))
    try:
        client = Client(scheduler, timeout="10s") if own else scheduler
    except (OSError, TimeoutError, ValueError) as exc:
        raise ParameterError("--scheduler", str(scheduler),
                             f"the address of a running Dask scheduler ({exc})") from None
    try:
        n = spec.n_points
        threads = max(1, sum(client.nthreads().values()))
        size = chunk_size or max(1, math.ceil(n / (4 * threads)))
        chunks = chunk_indices(n, size)
        t_warm = time.perf_counter()
        # Once per worker, in parallel; raises what a worker raised.
        client.run(warm_up, spec, evaluate)
        warmup = time.perf_counter() - t_warm
        [spec_future] = client.scatter([spec], broadcast=True)
        futures = client.map(_evaluate, [spec_future] * len(chunks), chunks, evaluate=evaluate,
                             pure=False)
        done = 0
        for future in as_completed(futures):
            indices, values = future.result()
            for name, array in values.items():
                out[name][indices] = array
            done += len(indices)
            if progress is not None:
                progress(done, n)
        address = str(getattr(client.scheduler, "address", scheduler))
    finally:
        if own:
            client.close()
    return chunks, address, warmup
