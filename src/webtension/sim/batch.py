"""Many parameter sets of the same sampled-data LTI loop, advanced together in one kernel.

Each set ``p`` has its own continuous plant ``(A_p, B_p, C_p, D_p)`` (same dimensions for all) and
its own controller parameters (the same controller law, i.e. the same step function); all sets
share the sample period, the reference and the disturbance inputs. The loop is the one of
:func:`webtension.sim.lti.simulate_loop` with exact zero-order-hold plant steps; the sets are
independent and run in parallel (``numba.prange``) when numba is available. Instead of full
traces the kernel keeps, per set, the RMS and peak of the tension error after ``settle_time``, the
final state, the time of divergence, and optionally the measurement every ``record_every`` samples.

Examples
--------
Five first-order spans with different gains, each under the same integral controller:

>>> from webtension.control.pi import PaperPI
>>> plants = [([[-2.0]], [[g]], [[1.0]], [[0.0]]) for g in (1.0, 2.0, 3.0, 4.0, 5.0)]
>>> out = simulate_batch(plants, PaperPI(kp=0.0, ki=1.0, sample_period=0.01), duration=20.0,
...                      options=BatchOptions(reference=1.0, settle_time=15.0))
>>> bool(np.all(out.peak_error < 1e-3)), out.n_sets
(True, 5)
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from webtension._jit import HAVE_NUMBA, python_function
from webtension.core.contract import (
    ENABLED,
    FEEDFORWARD,
    LINE_SPEED,
    MEASUREMENT,
    N_SIGNALS,
    REFERENCE,
    TIME,
    ControllerKernel,
    ControllerLike,
    as_controller_kernel,
)
from webtension.core.discretize import zoh_discretize
from webtension.core.results import ResultProtocol, SignalTable
from webtension.core.types import FloatArray
from webtension.errors import ParameterError
from webtension.sim.lti import (
    as_linear_plant,
    disturbance_samples,
    n_samples_of,
    signal_index,
)

__all__ = ["BatchOptions", "BatchResult", "simulate_batch", "stack_plants", "zoh_discretize_stack"]


if HAVE_NUMBA:  # pragma: no cover - depends on the environment
    import numba

    _prange: Any = numba.prange

    def _parallel_njit(func: Callable[..., Any]) -> Any:
        # Not cached on disk: the kernel specialises on the controller's step (see
        # webtension._jit.njit_specializing for why numba's cache cannot hold that).
        return numba.njit(parallel=True, cache=False, fastmath=False)(func)
else:  # pragma: no cover
    _prange = range

    def _parallel_njit(func: Callable[..., Any]) -> Any:
        return func


@dataclass(frozen=True)
class BatchOptions:
    """Options of :func:`simulate_batch` (keyword-only; SI units).

    Parameters
    ----------
    control_input : int or str
        Plant input driven by the held, clipped controller command.
    measurement_output : int or str
        Plant output the controller measures.
    substeps : int
        Exact-ZOH plant steps per controller sample.
    reference : float
        Reference (same for every set).
    feedforward : float
        Feedforward passed to every controller.
    disturbance : array or callable, optional
        Plant inputs shared by all sets, shape (n_plant_steps, n_inputs), or a function of the
        plant-step start times returning that array.
    actuator_limits : (float, float)
        The applied command is clipped to this range.
    settle_time : float
        Error statistics use the samples at or after this time, s.
    record_every : int
        Keep the measurement every this many samples (0: keep no trace).
    divergence_limit : float
        A set whose state leaves ``|x| <= divergence_limit`` (or becomes NaN) is stopped.
    compiled : bool
        Run the numba kernel; ``False`` runs the same source as Python.
    """

    control_input: int | str = 0
    measurement_output: int | str = 0
    substeps: int = 1
    reference: float = 0.0
    feedforward: float = 0.0
    disturbance: ArrayLike | Callable[[FloatArray], ArrayLike] | None = None
    actuator_limits: tuple[float, float] = (-math.inf, math.inf)
    settle_time: float = 0.0
    record_every: int = 0
    divergence_limit: float = 1e12
    compiled: bool = True

    def __post_init__(self) -> None:
        if not (isinstance(self.substeps, int | np.integer) and self.substeps >= 1):
            raise ParameterError("substeps", self.substeps, "an integer >= 1")
        if not (isinstance(self.record_every, int | np.integer) and self.record_every >= 0):
            raise ParameterError("record_every", self.record_every, "an integer >= 0")
        if not self.actuator_limits[0] < self.actuator_limits[1]:
            raise ParameterError("actuator_limits", self.actuator_limits,
                                 "(low, high) with low < high")
        if not (math.isfinite(self.reference) and math.isfinite(self.feedforward)):
            raise ParameterError("reference", (self.reference, self.feedforward),
                                 "finite reference and feedforward")
        if not self.divergence_limit > 0:
            raise ParameterError("divergence_limit", self.divergence_limit, "> 0")


@dataclass(frozen=True, repr=False)
class BatchResult(ResultProtocol):
    """Per-set summary of a batch run.

    Follows the result protocol (:class:`webtension.core.results.ResultProtocol`): over
    ``set`` (the parameter-set index), ``outputs["rms_error"]``, ``"peak_error"`` and
    ``"diverged_time"`` (s); ``to_xarray()`` adds the recorded ``measurement`` over
    ``(set, time)`` and the ``final_state`` over ``(set, state)``.

    Parameters
    ----------
    rms_error : ndarray
        RMS of ``reference - measurement`` over the samples after ``settle_time``, per set.
    peak_error : ndarray
        Largest ``|reference - measurement|`` over the same samples.
    final_state : ndarray
        Plant state at the end, shape (n_sets, n).
    diverged_time : ndarray
        Time the set diverged, s (NaN when it did not); its statistics stop there.
    time : ndarray
        Times of the recorded samples (empty when ``record_every = 0``).
    measurement : ndarray
        Recorded measurement, shape (n_sets, time.size).
    n_steps : int
        Plant steps per set (``n_sets * n_steps`` set-steps in all).
    """

    rms_error: FloatArray
    peak_error: FloatArray
    final_state: FloatArray
    diverged_time: FloatArray
    time: FloatArray
    measurement: FloatArray
    n_steps: int

    @property
    def n_sets(self) -> int:
        """Number of parameter sets."""
        return int(self.rms_error.size)

    def signal_table(self) -> SignalTable:
        """The per-set statistics as named signals over the set index.

        Returns
        -------
        SignalTable
        """
        extra: dict[str, tuple[tuple[str, ...], Any, str]] = {
            "final_state": (("set", "state"), self.final_state, "1")}
        if self.time.size:
            extra["measurement"] = (("set", "time"), self.measurement, "1")
        values = np.column_stack([self.rms_error, self.peak_error, self.diverged_time])
        return SignalTable("set", "1", np.arange(self.n_sets, dtype=np.float64),
                           ("rms_error", "peak_error", "diverged_time"), ("1", "1", "s"),
                           values, attrs={"n_steps": self.n_steps},
                           title="batch of sampled-data LTI loops", extra=extra)

    @property
    def success(self) -> bool:
        """Whether every set ran to the end without diverging."""
        return not bool(np.any(np.isfinite(self.diverged_time)))

    @property
    def message(self) -> str:
        """``""``, or how many sets diverged."""
        diverged = int(np.sum(np.isfinite(self.diverged_time)))
        return f"{diverged} of {self.n_sets} sets diverged" if diverged else ""

    def _summary(self) -> list[tuple[str, Any]]:
        diverged = int(np.sum(~np.isnan(self.diverged_time)))
        return [("sets", self.n_sets), ("steps_per_set", self.n_steps), ("diverged", diverged),
                ("rms_error_max", float(np.nanmax(self.rms_error)) if self.n_sets else math.nan)]

    def plot(self, signals: Any = None, ax: Any = None) -> Any:
        """Plot per-set statistics against the set index (default: ``rms_error``).

        Parameters
        ----------
        signals : iterable of str, optional
            Any of ``rms_error``, ``peak_error``, ``diverged_time``.
        ax : matplotlib Axes, optional
            Where to draw (default: a new figure).

        Returns
        -------
        matplotlib.axes.Axes
        """
        return super().plot(["rms_error"] if signals is None else signals, ax)


def stack_plants(plants: Sequence[Any]) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Stack plants of equal dimensions into arrays (P, n, n), (P, n, m), (P, p, n), (P, p, m).

    Parameters
    ----------
    plants : sequence
        Continuous plants in any form :func:`webtension.sim.lti.as_linear_plant` accepts.

    Returns
    -------
    a, b, c, d : ndarray
        The stacked matrices.
    """
    if len(plants) == 0:
        raise ParameterError("plants", "[]", "at least one plant")
    lins = [as_linear_plant(p) for p in plants]
    shapes = {(p.a.shape, p.b.shape, p.c.shape) for p in lins}
    if len(shapes) != 1:
        raise ParameterError("plants", f"{len(shapes)} different shapes", "equal dimensions")
    return (np.stack([p.a for p in lins]), np.stack([p.b for p in lins]),
            np.stack([p.c for p in lins]), np.stack([p.d for p in lins]))


#: :func:`webtension.core.discretize.zoh_discretize` discretizes stacks in one batched call.
zoh_discretize_stack = zoh_discretize


@_parallel_njit
def _batch_kernel(step: Any, cparams: FloatArray, cstates: FloatArray, ad: FloatArray,
                  bd: FloatArray, c: FloatArray, d: FloatArray, substeps: int, n_samples: int,
                  ctrl: int, meas: int, reference: float, feedforward: float,
                  dist: FloatArray, u_lo: float, u_hi: float, ts: float, settle_index: int,
                  record_every: int, limit: float, n_chunks: int, x_out: FloatArray,
                  rms: FloatArray, peak: FloatArray, diverged: NDArray[np.int64],
                  rec: FloatArray) -> None:
    n_sets = ad.shape[0]
    n = ad.shape[1]
    m = bd.shape[2]
    # The sets are split into n_chunks contiguous chunks (one per thread). Inside a chunk all
    # sets advance together, one sample at a time: consecutive sets are independent, so the
    # processor overlaps them instead of waiting on one set's chain of dependent operations.
    for chunk in _prange(n_chunks):
        lo = chunk * n_sets // n_chunks
        hi = (chunk + 1) * n_sets // n_chunks
        x = np.zeros((hi - lo, n))
        pre = np.zeros(n)
        command = np.zeros(hi - lo)
        sum_sq = np.zeros(hi - lo)
        worst = np.zeros(hi - lo)
        bad = np.full(hi - lo, -1, dtype=np.int64)
        sig = np.zeros(N_SIGNALS)
        count = 0
        for k in range(n_samples):
            j0 = k * substeps
            if k >= settle_index:
                count += 1
            sig[REFERENCE] = reference
            sig[FEEDFORWARD] = feedforward
            sig[LINE_SPEED] = 0.0
            sig[TIME] = k * ts
            sig[ENABLED] = 1.0
            for r in range(hi - lo):
                if bad[r] >= 0:
                    continue
                p = lo + r
                y = 0.0
                for i in range(n):
                    y += c[p, meas, i] * x[r, i]
                for i in range(m):
                    if d[p, meas, i] != 0.0:
                        y += d[p, meas, i] * (dist[j0, i] + (command[r] if i == ctrl else 0.0))
                if record_every > 0 and k % record_every == 0:
                    rec[p, k // record_every] = y
                error = reference - y
                if k >= settle_index:
                    sum_sq[r] += error * error
                    if abs(error) > worst[r]:
                        worst[r] = abs(error)
                for i in range(n):
                    acc = 0.0
                    for q in range(n):
                        acc += ad[p, i, q] * x[r, q]
                    for q in range(m):
                        if q != ctrl:
                            acc += bd[p, i, q] * dist[j0, q]
                    pre[i] = acc
                sig[MEASUREMENT] = y
                u_cmd = min(max(step(cstates[p], cparams[p], sig), u_lo), u_hi)
                command[r] = u_cmd
                for s in range(substeps):
                    j = j0 + s
                    if s > 0:
                        for i in range(n):
                            acc = 0.0
                            for q in range(n):
                                acc += ad[p, i, q] * x[r, q]
                            for q in range(m):
                                if q != ctrl:
                                    acc += bd[p, i, q] * dist[j, q]
                            pre[i] = acc
                    u_c = u_cmd + dist[j, ctrl]
                    for i in range(n):
                        value = pre[i] + bd[p, i, ctrl] * u_c
                        if not (abs(value) <= limit):
                            bad[r] = j
                        x[r, i] = value
                    if bad[r] >= 0:
                        break
        for r in range(hi - lo):
            p = lo + r
            for i in range(n):
                x_out[p, i] = x[r, i]
            # a diverged set's statistics stop at its divergence
            n_stat = count
            if bad[r] >= 0:
                n_stat = max(0, bad[r] // substeps + 1 - settle_index)
            rms[p] = math.sqrt(sum_sq[r] / n_stat) if n_stat > 0 else math.nan
            peak[p] = worst[r] if n_stat > 0 else math.nan
            diverged[p] = bad[r]


def _n_chunks(n_sets: int, parallel: bool) -> int:
    """Chunks of sets: one per thread (numba's thread count) when parallel, else one."""
    if not parallel or not HAVE_NUMBA:
        return 1
    return max(1, min(n_sets, int(numba.get_num_threads())))


def _controller_arrays(controllers: Any, n_sets: int) -> tuple[Any, FloatArray, FloatArray, float]:
    if isinstance(controllers, Sequence) and not isinstance(controllers, ControllerKernel):
        kernels = [as_controller_kernel(c) for c in controllers]
        if len(kernels) != n_sets:
            raise ParameterError("controllers", f"{len(kernels)} controllers",
                                 f"one controller, or one per set ({n_sets})")
    else:
        kernels = [as_controller_kernel(controllers)] * n_sets
    first = kernels[0]
    if any(python_function(k.step) is not python_function(first.step) for k in kernels):
        raise ParameterError("controllers", "different control laws",
                             "the same step function for every set")
    if any(k.sample_period != first.sample_period or k.params.shape != first.params.shape
           for k in kernels):
        raise ParameterError("controllers", "different sample periods or parameter shapes",
                             "equal sample periods and parameter shapes")
    params = np.ascontiguousarray(np.stack([k.params for k in kernels]), dtype=np.float64)
    states = np.ascontiguousarray(np.stack([k.initial_state for k in kernels]),
                                  dtype=np.float64)
    return first.step, params, states, float(first.sample_period)


def simulate_batch(plants: Any, controllers: ControllerLike | Sequence[ControllerLike], *,
                   duration: float, options: BatchOptions = BatchOptions()) -> BatchResult:
    """Run the same sampled-data loop for many parameter sets at once.

    Parameters
    ----------
    plants : sequence of plants, or tuple (A, B, C, D) of stacked arrays
        One continuous plant per set (any form ``as_linear_plant`` accepts), or stacked
        matrices of shapes (P, n, n), (P, n, m), (P, p, n), (P, p, m).
    controllers : controller, or sequence of controllers
        One controller for all sets, or one per set (same law, e.g. PaperPI with different
        gains).
    duration : float
        Simulated time, s.
    options : BatchOptions
        Inputs, limits, statistics and recording.

    Returns
    -------
    BatchResult
        Per-set error statistics, final states and divergence times.

    Raises
    ------
    ParameterError
        For plants of different dimensions, an input or output that does not exist, or
        controllers of different kernels or sample periods.

    See Also
    --------
    webtension.sim.lti.simulate_loop : one set, with the full time series.
    """
    if isinstance(plants, tuple) and len(plants) == 4 and np.ndim(plants[0]) == 3:
        a, b, c, d = (np.ascontiguousarray(np.asarray(m, dtype=np.float64)) for m in plants)
    else:
        a, b, c, d = stack_plants(list(plants))
    n_sets, n, _ = a.shape
    m = b.shape[2]
    names_in = tuple(f"u{i}" for i in range(m))
    names_out = tuple(f"y{i}" for i in range(c.shape[1]))
    ctrl = signal_index(options.control_input, names_in, "control_input")
    meas = signal_index(options.measurement_output, names_out, "measurement_output")
    step, cparams, cstates, ts = _controller_arrays(controllers, n_sets)
    n_samples = n_samples_of(duration, ts)
    substeps = int(options.substeps)
    h = ts / substeps
    plant_times: FloatArray = np.arange(n_samples * substeps, dtype=np.float64) * h
    dist = disturbance_samples(options.disturbance, plant_times, m)
    ad, bd = zoh_discretize_stack(a, b, h)
    settle_index = int(math.ceil(options.settle_time / ts - 1e-9)) if options.settle_time > 0 else 0
    every = int(options.record_every)
    n_rec = (n_samples + every - 1) // every if every > 0 else 0
    rec = np.zeros((n_sets, n_rec))
    x_out = np.zeros((n_sets, n))
    rms = np.zeros(n_sets)
    peak = np.zeros(n_sets)
    diverged = np.full(n_sets, -1, dtype=np.int64)
    run: Any = _batch_kernel
    if not (options.compiled and HAVE_NUMBA):
        run = python_function(_batch_kernel)
        step = python_function(step)
    run(step, cparams, cstates, ad, bd, c, d, substeps, n_samples, ctrl, meas,
        float(options.reference), float(options.feedforward), dist,
        float(options.actuator_limits[0]), float(options.actuator_limits[1]), ts, settle_index,
        every, float(options.divergence_limit), _n_chunks(n_sets, run is _batch_kernel), x_out,
        rms, peak, diverged, rec)
    diverged_time = np.where(diverged >= 0, (diverged + 1) * h, np.nan)
    times: FloatArray = (np.arange(n_rec, dtype=np.float64) * every * ts if every > 0
                         else np.zeros(0))
    return BatchResult(rms_error=rms, peak_error=peak, final_state=x_out,
                       diverged_time=diverged_time, time=times, measurement=rec,
                       n_steps=n_samples * substeps)
