"""Sampled-data loop of a continuous LTI plant and a controller kernel, in one compiled kernel.

The plant ``dx/dt = A x + B u``, ``y = C x + D u`` is continuous; the controller (any
:class:`~webtension.control.base.ControllerKernel`) runs at its own sample period ``T_s`` and its
command is held constant between samples (zero-order hold). Each sample period is split into
``substeps`` plant steps of length ``h = T_s / substeps``; over each plant step all plant inputs
are constant (the command by the hold, the disturbances by their value at the start of the
step), and the plant is advanced either

- ``method="zoh"``: exactly, ``x+ = A_d x + B_d u`` with ``[[A_d, B_d], [0, I]] = expm(h [[A, B],
  [0, 0]])`` (see :func:`zoh_discretize`), or
- ``method="rk4"``: by one classical fourth-order Runge–Kutta step.

At the sample instant ``t_k = k T_s`` the measurement ``y_m = C[m] x(t_k) + D[m] u + noise`` is
taken with the input still holding the previous command (the new one is not yet applied), the
controller computes the new command, the actuator limits its rate (``actuator_rate_limit``) and
clips it to ``actuator_limits``, and the plant runs to ``t_{k+1}``. The loop, controller call
included, is one numba kernel (:func:`webtension._jit.njit_specializing`) that receives the
controller's step function as an argument; with ``compiled=False`` (or
``WEBTENSION_NO_NUMBA=1``) the same source runs as plain Python and gives the same numbers.

Divergence (a non-finite state, or a state beyond ``divergence_limit``) stops the loop; it is
reported with its time and the state's name, as a
:class:`~webtension.errors.SimulationDivergedError` or, with ``on_divergence="flag"``, in the
result (arrays truncated before the bad sample, never a NaN column).

Examples
--------
A first-order span (tension T, time constant 0.5 s, gain 2 N per unit command) under an
integral controller reaches the reference:

>>> from webtension.control.pi import PaperPI
>>> plant = ([[-2.0]], [[4.0]], [[1.0]], [[0.0]])
>>> result = simulate_loop(plant, PaperPI(kp=0.0, ki=2.0, sample_period=0.01), duration=10.0,
...                        options=LoopOptions(reference=1.0))
>>> round(float(result.measurement[-1]), 4)
1.0
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from webtension._jit import HAVE_NUMBA, njit, njit_specializing, python_function
from webtension.core.contract import (
    DANCER_POSITION,
    ENABLED,
    FEEDFORWARD,
    LINE_SPEED,
    MEASUREMENT,
    N_SIGNALS,
    REFERENCE,
    TIME,
    ControllerLike,
    as_controller_kernel,
)
from webtension.core.discretize import balanced_expm, zoh_discretize
from webtension.core.results import (
    NamedSignal,
    ResultProtocol,
    SignalTable,
    check_on_divergence,
)
from webtension.core.types import FloatArray
from webtension.errors import ParameterError, SimulationDivergedError
from webtension.sim._lti_inputs import (
    LinearPlant,
    as_linear_plant,
    disturbance_samples,
    n_samples_of,
    per_sample,
    signal_index,
)
from webtension.sim.result import SimulationWarning

__all__ = [
    "LinearPlant",
    "LoopOptions",
    "LoopResult",
    "as_linear_plant",
    "as_controller_kernel",
    "zoh_discretize",
    "balanced_expm",
    "disturbance_samples",
    "signal_index",
    "simulate_loop",
    "METHODS",
]

SignalSpec = float | ArrayLike | Callable[[FloatArray], ArrayLike]

#: Plant integration methods and their codes inside the kernel.
METHODS: dict[str, int] = {"zoh": 0, "rk4": 1}


@dataclass(frozen=True)
class LoopOptions:
    """Options of :func:`simulate_loop` (keyword-only; SI units).

    Parameters
    ----------
    control_input : int or str
        Plant input driven by the (held, clipped) controller command.
    measurement_output : int or str
        Plant output the controller measures.
    method : {"zoh", "rk4"}
        Exact zero-order-hold discretization, or fixed-step RK4.
    substeps : int
        Plant steps per controller sample (``h = T_s / substeps``).
    reference : float, array or callable
        Reference at each sample: a constant, an array of one value per sample, or a function of
        the sample times returning such an array.
    feedforward : float, array or callable
        Feedforward passed to the controller, same forms as ``reference``.
    disturbance : array or callable, optional
        Plant inputs added at each plant step, shape (n_plant_steps, n_inputs), or a function of
        the plant-step start times returning that array. Its column ``control_input`` is an
        input disturbance added to the command.
    line_speed : float
        Value of the controller's ``LINE_SPEED`` signal, m/s.
    actuator_limits : (float, float)
        The applied command is clipped to this range (actuator saturation).
    actuator_rate_limit : float
        Largest rate of change of the applied command (command unit per second): from one
        sample to the next it moves by at most ``actuator_rate_limit * T_s`` (default: none).
    enable_time : float
        The controller's ``ENABLED`` signal becomes 1 at this time (before: feedforward, tracking).
    x0 : array_like, optional
        Initial plant state (default zeros).
    measurement_noise : float
        Standard deviation of white Gaussian noise added to the measurement (default 0).
    seed : int
        Seed of the noise generator (a run is deterministic for a given seed).
    divergence_limit : float
        A state whose magnitude exceeds this (or is not finite) stops the run.
    on_divergence : {"raise", "warn", "flag"}
        Raise :class:`~webtension.errors.SimulationDivergedError`, or return a truncated result
        with ``diverged_time`` and ``diverged_element`` set, with a
        :class:`~webtension.sim.result.SimulationWarning` (``"warn"``) or silently (``"flag"``);
        :data:`webtension.core.results.ON_DIVERGENCE`.
    record_states : bool
        Also record the plant state at each sample.
    compiled : bool
        Run the numba kernel (when numba is available); ``False`` runs the same source as Python.
    """

    control_input: int | str = 0
    measurement_output: int | str = 0
    method: Literal["zoh", "rk4"] = "zoh"
    substeps: int = 1
    reference: SignalSpec = 0.0
    feedforward: SignalSpec = 0.0
    disturbance: ArrayLike | Callable[[FloatArray], ArrayLike] | None = None
    line_speed: float = 0.0
    actuator_limits: tuple[float, float] = (-math.inf, math.inf)
    actuator_rate_limit: float = math.inf
    enable_time: float = 0.0
    x0: ArrayLike | None = None
    measurement_noise: float = 0.0
    seed: int = 0
    divergence_limit: float = 1e12
    on_divergence: Literal["raise", "warn", "flag"] = "raise"
    record_states: bool = False
    compiled: bool = True

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ParameterError("method", self.method, f"one of {sorted(METHODS)}")
        if not (isinstance(self.substeps, int | np.integer) and self.substeps >= 1):
            raise ParameterError("substeps", self.substeps, "an integer >= 1")
        lo, hi = self.actuator_limits
        if not lo < hi:
            raise ParameterError("actuator_limits", self.actuator_limits,
                                 "(low, high) with low < high")
        if not self.actuator_rate_limit > 0:
            raise ParameterError("actuator_rate_limit", self.actuator_rate_limit,
                                 "> 0 (command unit per second)")
        if not (self.measurement_noise >= 0 and math.isfinite(self.measurement_noise)):
            raise ParameterError("measurement_noise", self.measurement_noise, "a finite value >= 0")
        if not self.divergence_limit > 0:
            raise ParameterError("divergence_limit", self.divergence_limit, "> 0")
        check_on_divergence(self.on_divergence)


@dataclass(frozen=True, repr=False)
class LoopResult(ResultProtocol):
    """Samples of a closed-loop run, one row per controller sample ``t_k = k T_s``.

    Follows the result protocol (:class:`webtension.core.results.ResultProtocol`):
    ``outputs["y0"]`` selects a plant output by name (``outputs`` is still the
    ``(n_samples, p)`` array); the signals ``measurement``, ``command``, ``flags`` and every
    output and recorded state are in ``to_xarray()`` and ``plot()``.

    Parameters
    ----------
    time : ndarray
        Sample times, s.
    outputs : ndarray
        All plant outputs at each sample, shape (n_samples, p).
    measurement : ndarray
        What the controller measured (the chosen output, plus noise).
    command : ndarray
        The applied (clipped) command, held from ``t_k`` to ``t_{k+1}``.
    flags : ndarray
        The controller's status word after each sample (``FLAG_*`` bits).
    states : ndarray or None
        Plant state at each sample, shape (n_samples, n), when recorded.
    output_names, state_names : tuple of str
        Column names.
    diverged_time : float or None
        Time at which the run diverged (``on_divergence="flag"``), else None.
    diverged_element : str or None
        Name of the state that diverged.
    extra : dict
        Run settings: ``sample_period``, ``plant_step`` (s) and ``method``.
    """

    time: FloatArray
    # field(): the inherited ``outputs`` descriptor is not a default. A NamedSignal once built.
    outputs: FloatArray = field()  # type: ignore[assignment]
    measurement: FloatArray
    command: FloatArray
    flags: NDArray[np.int64]
    states: FloatArray | None
    output_names: tuple[str, ...]
    state_names: tuple[str, ...]
    diverged_time: float | None = None
    diverged_element: str | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not isinstance(self.outputs, NamedSignal):
            object.__setattr__(self, "outputs", NamedSignal(self.outputs, self.output_names))

    def signal_table(self) -> SignalTable:
        """Outputs, ``measurement``, ``command``, ``flags`` and ``state.<name>`` by name.

        The plant's signals carry no units (an LTI plant is given as matrices): ``"1"``.

        Returns
        -------
        SignalTable
        """
        names = [*self.output_names, "measurement", "command", "flags"]
        cols = [np.asarray(self.outputs), self.measurement[:, None], self.command[:, None],
                self.flags[:, None].astype(np.float64)]
        if self.states is not None:
            names += [f"state.{n}" for n in self.state_names]
            cols.append(self.states)
        attrs = {**self.extra, "diverged_time_s": self.diverged_time,
                 "diverged_element": self.diverged_element}
        return SignalTable("time", "s", self.time, tuple(names), ("1",) * len(names),
                           np.hstack(cols), attrs=attrs, title="sampled-data LTI loop")

    @property
    def success(self) -> bool:
        """Whether the run reached its end without diverging."""
        return self.diverged_time is None

    @property
    def message(self) -> str:
        """``""``, or when and where the run diverged."""
        if self.diverged_time is None:
            return ""
        return f"diverged at {self.diverged_time:.6g} s ({self.diverged_element})"

    def _summary(self) -> list[tuple[str, Any]]:
        n = len(self.time)
        span = f"{self.time[0]:.4g}–{self.time[-1]:.4g} s" if n else "empty"
        return [("time", f"{n} samples, {span}"), ("outputs", len(self.output_names)),
                ("diverged", "no" if self.diverged_time is None
                 else f"at {self.diverged_time:.4g} s ({self.diverged_element})")]

    def plot(self, signals: Any = None, ax: Any = None) -> Any:
        """Plot signals against time (default: ``measurement`` and ``command``).

        Parameters
        ----------
        signals : iterable of str, optional
            Signal names of :meth:`signal_table`.
        ax : matplotlib Axes, optional
            Where to draw (default: a new figure).

        Returns
        -------
        matplotlib.axes.Axes
        """
        return super().plot(["measurement", "command"] if signals is None else signals, ax)

    def to_pandas(self) -> Any:
        """A DataFrame indexed by time (s): outputs, ``measurement``, ``command``, ``flags``.

        Returns
        -------
        pandas.DataFrame
        """
        import pandas as pd

        frame = pd.DataFrame(self.outputs, columns=list(self.output_names),
                             index=pd.Index(self.time, name="time_s"))
        frame["measurement"] = self.measurement
        frame["command"] = self.command
        frame["flags"] = self.flags
        if self.states is not None:
            for i, name in enumerate(self.state_names):
                frame[f"state.{name}"] = self.states[:, i]
        frame.attrs["units"] = {str(c): "1" for c in frame.columns}
        return frame


@njit
def _affine_rate(a: FloatArray, x: FloatArray, bu: FloatArray, out: FloatArray) -> None:
    """out = A x + (B u): one RK4 stage of the linear plant."""
    n = a.shape[0]
    for i in range(n):
        acc = bu[i]
        for q in range(n):
            acc += a[i, q] * x[q]
        out[i] = acc


@njit_specializing
def _loop_kernel(step: Any, cparams: FloatArray, cstate: FloatArray,
                 a: FloatArray, b: FloatArray, c: FloatArray, d: FloatArray,
                 ad: FloatArray, bd: FloatArray, method: int, h: float, substeps: int,
                 x: FloatArray, ctrl: int, meas: int,
                 reference: FloatArray, feedforward: FloatArray, noise: FloatArray,
                 dist: FloatArray, u_lo: float, u_hi: float, du_max: float,
                 enable_index: int, line_speed: float, ts: float, limit: float,
                 out_y: FloatArray, out_meas: FloatArray, out_u: FloatArray,
                 out_flags: FloatArray, out_x: FloatArray, record_states: bool) -> tuple[int, int]:
    """The whole sampled-data loop; returns (plant step of divergence or -1, state index)."""
    n = a.shape[0]
    m = b.shape[1]
    p = c.shape[0]
    n_samples = out_y.shape[0]
    sig = np.zeros(N_SIGNALS)
    u = np.zeros(m)
    xn = np.zeros(n)
    k1 = np.zeros(n)
    k2 = np.zeros(n)
    k3 = np.zeros(n)
    k4 = np.zeros(n)
    xt = np.zeros(n)
    bu = np.zeros(n)
    pre = np.zeros(n)
    command = 0.0
    feedthrough = False
    for r in range(p):
        for i in range(m):
            if d[r, i] != 0.0:
                feedthrough = True
    for k in range(n_samples):
        j0 = k * substeps
        for r in range(p):
            acc = 0.0
            for i in range(n):
                acc += c[r, i] * x[i]
            out_y[k, r] = acc
        if feedthrough:
            # Inputs in effect at t_k, before the new command: previous command + disturbances.
            for i in range(m):
                u[i] = dist[j0, i]
            u[ctrl] += command
            for r in range(p):
                acc = out_y[k, r]
                for i in range(m):
                    acc += d[r, i] * u[i]
                out_y[k, r] = acc
        if record_states:
            for i in range(n):
                out_x[k, i] = x[i]
        if method == 0:
            # The part of the first plant step that does not depend on the new command, computed
            # before the controller runs (it shortens the loop's dependency chain).
            for i in range(n):
                acc = 0.0
                for q in range(n):
                    acc += ad[i, q] * x[q]
                for q in range(m):
                    if q != ctrl:
                        acc += bd[i, q] * dist[j0, q]
                pre[i] = acc
        y_m = out_y[k, meas] + noise[k]
        out_meas[k] = y_m
        sig[MEASUREMENT] = y_m
        sig[REFERENCE] = reference[k]
        sig[FEEDFORWARD] = feedforward[k]
        sig[LINE_SPEED] = line_speed
        sig[TIME] = k * ts
        sig[DANCER_POSITION] = 0.0
        sig[ENABLED] = 1.0 if k >= enable_index else 0.0
        raw = step(cstate, cparams, sig)
        # actuator: slew-rate limit (|Δu| <= rate T_s), then amplitude limits
        raw = min(max(raw, command - du_max), command + du_max)
        command = min(max(raw, u_lo), u_hi)
        out_u[k] = command
        out_flags[k] = cstate[0]
        for s in range(substeps):
            j = j0 + s
            if method == 0:
                if s > 0:
                    for i in range(n):
                        acc = 0.0
                        for q in range(n):
                            acc += ad[i, q] * x[q]
                        for q in range(m):
                            if q != ctrl:
                                acc += bd[i, q] * dist[j, q]
                        pre[i] = acc
                u_c = command + dist[j, ctrl]
                for i in range(n):
                    xn[i] = pre[i] + bd[i, ctrl] * u_c
            else:
                for i in range(m):
                    u[i] = dist[j, i]
                u[ctrl] += command
                for i in range(n):
                    acc = 0.0
                    for q in range(m):
                        acc += b[i, q] * u[q]
                    bu[i] = acc
                _affine_rate(a, x, bu, k1)
                for i in range(n):
                    xt[i] = x[i] + 0.5 * h * k1[i]
                _affine_rate(a, xt, bu, k2)
                for i in range(n):
                    xt[i] = x[i] + 0.5 * h * k2[i]
                _affine_rate(a, xt, bu, k3)
                for i in range(n):
                    xt[i] = x[i] + h * k3[i]
                _affine_rate(a, xt, bu, k4)
                for i in range(n):
                    xn[i] = x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
            for i in range(n):
                value = xn[i]
                if not (abs(value) <= limit):
                    return j, i
                x[i] = value
    return -1, -1


def simulate_loop(plant: Any, controller: ControllerLike, *, duration: float,
                  options: LoopOptions = LoopOptions()) -> LoopResult:
    """Simulate the sampled-data loop of a continuous LTI plant and a controller kernel.

    Parameters
    ----------
    plant : control.StateSpace, LinearPlant or (A, B, C, D)
        The continuous plant (SI).
    controller : ControllerKernel or controller object
        Runs at its own ``sample_period`` with zero-order hold on its command. Its state is
        copied: the object is not advanced.
    duration : float
        Simulated time, s; ``round(duration / T_s)`` samples are produced.
    options : LoopOptions
        Inputs, method, limits, noise, divergence handling.

    Returns
    -------
    LoopResult
        One row per sample.

    Raises
    ------
    SimulationDivergedError
        When a state becomes non-finite or exceeds ``options.divergence_limit`` (unless
        ``on_divergence="flag"``).

    See Also
    --------
    webtension.sim.batch.simulate_batch : many parameter sets at once.
    webtension.analysis.closed_loop.analyze_loop : the same loop in the frequency domain.
    webtension.sim.simulate : the nonlinear line.
    """
    lin = as_linear_plant(plant)
    kernel = as_controller_kernel(controller)
    ts = float(kernel.sample_period)
    n_samples = n_samples_of(duration, ts)
    substeps = int(options.substeps)
    h = ts / substeps
    ctrl = lin.input_index(options.control_input)
    meas = lin.output_index(options.measurement_output)
    times: FloatArray = np.arange(n_samples, dtype=np.float64) * ts
    plant_times: FloatArray = np.arange(n_samples * substeps, dtype=np.float64) * h
    reference = per_sample(options.reference, times, "reference")
    feedforward = per_sample(options.feedforward, times, "feedforward")
    dist = disturbance_samples(options.disturbance, plant_times, lin.n_inputs)
    if options.measurement_noise > 0:
        noise = np.random.default_rng(options.seed).normal(0.0, options.measurement_noise,
                                                           n_samples)
    else:
        noise = np.zeros(n_samples)
    x = np.zeros(lin.n_states)
    if options.x0 is not None:
        x0 = np.asarray(options.x0, dtype=np.float64).ravel()
        if x0.shape != (lin.n_states,) or not np.all(np.isfinite(x0)):
            raise ParameterError("x0", options.x0, f"{lin.n_states} finite numbers")
        x[:] = x0
    method = METHODS[options.method]
    if method == 0:
        ad, bd = zoh_discretize(lin.a, lin.b, h)
    else:
        ad, bd = np.zeros((0, 0)), np.zeros((0, 0))
    enable_index = int(math.ceil(options.enable_time / ts - 1e-9)) if options.enable_time > 0 else 0
    out_y = np.zeros((n_samples, lin.n_outputs))
    out_meas = np.zeros(n_samples)
    out_u = np.zeros(n_samples)
    out_flags = np.zeros(n_samples)
    out_x = np.zeros((n_samples if options.record_states else 1, lin.n_states))
    cstate = np.array(kernel.initial_state, dtype=np.float64, copy=True)
    cparams = np.ascontiguousarray(kernel.params, dtype=np.float64)
    run: Any = _loop_kernel
    step: Any = kernel.step
    if not (options.compiled and HAVE_NUMBA):
        run = python_function(_loop_kernel)
        step = python_function(kernel.step)
    bad_step, bad_state = run(
        step, cparams, cstate, lin.a, lin.b, lin.c, lin.d, ad, bd, method, h, substeps, x, ctrl,
        meas, reference, feedforward, noise, dist, float(options.actuator_limits[0]),
        float(options.actuator_limits[1]), float(options.actuator_rate_limit) * ts, enable_index,
        float(options.line_speed), ts,
        float(options.divergence_limit), out_y, out_meas, out_u, out_flags, out_x,
        bool(options.record_states))
    diverged_time: float | None = None
    element: str | None = None
    end = n_samples
    if bad_step >= 0:
        diverged_time = float((bad_step + 1) * h)  # end of the plant step that diverged
        element = f"plant state {lin.state_names[bad_state]}"
        message = f"state left |x| <= {options.divergence_limit:g} (or became NaN)"
        if options.on_divergence == "raise":
            raise SimulationDivergedError(message, time=diverged_time, element=element)
        if options.on_divergence == "warn":
            warnings.warn(f"t = {diverged_time:.6g} s, {element}: {message}; result truncated",
                          SimulationWarning, stacklevel=2)
        end = bad_step // substeps + 1
    return LoopResult(
        time=times[:end], outputs=out_y[:end], measurement=out_meas[:end], command=out_u[:end],
        flags=out_flags[:end].astype(np.int64),
        states=out_x[:end] if options.record_states else None,
        output_names=lin.output_names, state_names=lin.state_names,
        diverged_time=diverged_time, diverged_element=element,
        extra={"sample_period": ts, "plant_step": h, "method": options.method},
    )


# Documented (and pickled) under this public name, as numpy's set_module does.
for _obj in (LinearPlant, as_linear_plant, disturbance_samples, n_samples_of, signal_index):
    _obj.__module__ = __name__
del _obj
