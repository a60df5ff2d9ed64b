"""Where the study engine's samples run: here, in a process pool, or on a Dask cluster.

Each task is ``evaluate(params, noise_seed)`` for one sample; results come back in the order
the samples were given, whatever order they finished in, so a study does not depend on where
its samples ran.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from webtension.core.interrupts import check as check_interrupt
from webtension.core.interrupts import wait_for
from webtension.core.scheduler import check_scheduler_reachable
from webtension.errors import ParameterError

__all__ = ["SamplePool", "map_samples"]

#: ``progress(done, total)`` after every finished sample.
Progress = Callable[[int, int], None]


def _one(evaluate: Callable[..., Any], params: dict[str, float], noise_seed: int) -> Any:
    return evaluate(params, noise_seed)


def _ignore_ctrl_c() -> None:
    """In a worker: Ctrl-C reaches the whole process group; the parent stops the pool."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


class SamplePool:
    """A process pool kept for a whole study (spawning and importing costs seconds).

    Parameters
    ----------
    workers : int
        Processes (1: no pool; samples run in the caller's process).
    """

    def __init__(self, workers: int) -> None:
        self.workers = int(workers)
        self.executor: Any = None

    def get(self) -> Any:
        """The executor, started on first use."""
        if self.executor is None:
            import concurrent.futures
            import multiprocessing

            self.executor = concurrent.futures.ProcessPoolExecutor(
                max_workers=self.workers, mp_context=multiprocessing.get_context("spawn"),
                initializer=_ignore_ctrl_c)
        return self.executor

    def close(self, *, kill: bool = False) -> None:
        """Stop the workers (``kill``: now, without waiting for running samples)."""
        if self.executor is None:
            return
        if kill:
            for process in list((getattr(self.executor, "_processes", None) or {}).values()):
                process.terminate()
            self.executor.shutdown(wait=False, cancel_futures=True)
        else:
            self.executor.shutdown()
        self.executor = None


def map_samples(evaluate: Callable[..., Any], tasks: Sequence[tuple[dict[str, float], int]], *,
                workers: int = 1, scheduler: Any = None, progress: Progress | None = None,
                offset: int = 0, total: int | None = None,
                pool: SamplePool | None = None) -> list[Any]:
    """Evaluate every ``(params, noise_seed)`` task; results in task order.

    Parameters
    ----------
    evaluate : callable
        ``evaluate(params, noise_seed)``; picklable (a module-level function or a partial of
        one) when it runs in other processes.
    tasks : sequence of (dict, int)
        The samples.
    workers : int
        Processes of the local pool (1: run here, in this process).
    scheduler : str or distributed.Client, optional
        A Dask scheduler address (``tcp://…``) or client: run there instead.
    progress : callable, optional
        ``progress(offset + done, total)`` after every sample.
    offset, total : int
        Progress already made and the study's whole size (for one bar over several maps).
    pool : SamplePool, optional
        A pool kept across calls (default: one started and stopped here).

    Returns
    -------
    list
        ``evaluate``'s results, in task order.
    """
    total = len(tasks) + offset if total is None else total
    results: list[Any] = [None] * len(tasks)

    def tick(done: int) -> None:
        if progress is not None:
            progress(offset + done, total)

    if scheduler is not None:
        return _on_dask(evaluate, tasks, scheduler, results, tick)
    if workers <= 1 or len(tasks) <= 1:
        for i, (params, seed) in enumerate(tasks):
            check_interrupt()  # a signal whose KeyboardInterrupt was lost: stop here
            results[i] = evaluate(params, seed)
            tick(i + 1)
        return results
    import concurrent.futures

    own = pool is None
    runner = SamplePool(workers) if pool is None else pool
    try:
        executor = runner.get()
        futures = {executor.submit(_one, evaluate, params, seed): i
                   for i, (params, seed) in enumerate(tasks)}
        waiting = set(futures)
        done = 0
        while waiting:
            # Polled, not as_completed: a signal the kernel gave to another thread does not
            # end a blocking wait here (webtension.core.interrupts).
            finished = wait_for(lambda t: concurrent.futures.wait(
                waiting, t, return_when=concurrent.futures.FIRST_COMPLETED).done or None)
            for future in finished:
                waiting.discard(future)
                results[futures[future]] = future.result()
                done += 1
                tick(done)
    except BaseException:
        runner.close(kill=True)
        raise
    if own:
        runner.close()
    return results


def _on_dask(evaluate: Callable[..., Any], tasks: Sequence[tuple[dict[str, float], int]],
             scheduler: Any, results: list[Any], tick: Callable[[int], None]) -> list[Any]:
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise ParameterError("--scheduler", scheduler,
                             "used with Dask installed: pip install 'webtension[sweep]'") from None
    own = not isinstance(scheduler, Client)
    if own:
        check_scheduler_reachable(str(scheduler), require_tcp=True)
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError, ValueError) as exc:
            raise ParameterError("--scheduler", str(scheduler),
                                 f"the address of a running Dask scheduler ({exc})") from None
    else:
        client = scheduler
    try:
        futures = client.map(_one, [evaluate] * len(tasks), [t[0] for t in tasks],
                             [t[1] for t in tasks], pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        for done, future in enumerate(as_completed(futures), start=1):
            results[index[future.key]] = future.result()
            tick(done)
    finally:
        if own:
            client.close()
    return results
