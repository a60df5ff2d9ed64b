"""Sampled-data engine: a fixed-step integrator of the nonlinear line with a ZOH controller.

The continuous plant (:func:`webtension.sim.physics.line_rhs_kernel`) is advanced by
classical Runge-Kutta 4 (or explicit Euler) with step ``dt``. The controller kernel
(:class:`webtension.control.base.ControllerKernel`) runs every ``T_s / dt`` steps inside the
same compiled loop: it reads the line's control load cell (filtered tension + seeded Gaussian
noise + quantization), and its command is held constant until the next sample (zero-order
hold). The command is the VELOCITY of the controlled active dancer (m/s) or the speed trim of
a speed-driven roller (m/s).

Divergence policy
-----------------
- *Fatal* (the run cannot continue meaningfully): a NaN/inf state or controller command
  (reported with the controlled actuator), or a span tension above the
  runaway limit (``[line] max_tension``, default 50 x the largest operating tension). With
  ``on_divergence="raise"`` (default) :class:`~webtension.errors.SimulationDivergedError` is
  raised with the time and the element; with ``"warn"`` a :class:`SimulationWarning` is
  issued and the result, truncated at that time, has ``result.diverged`` set.
- *Reported* (physical, the run continues): a slack span (tension clamped at 0) and a dancer on
  an end stop. They become ``result.events`` (first time per element), flag columns
  (``<span>.slack``, ``<dancer>.end_stop``) and one :class:`SimulationWarning`; with
  ``strict=True`` they are fatal too.

Examples
--------
>>> from webtension.sim import load_line, simulate, SimOptions
>>> result = simulate(load_line("osu"), duration=0.5, options=SimOptions(seed=1))
>>> round(float(result["span6.tension_N"][0]), 3)
36.5
"""

from __future__ import annotations

import math
import time as _time
import warnings
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from webtension._jit import HAVE_NUMBA, njit
from webtension.core.contract import (
    DANCER_POSITION,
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
from webtension.core.types import FloatArray
from webtension.errors import ParameterError, SimulationDivergedError
from webtension.sim import physics as ph
from webtension.sim.actuators import drop_stale_cache
from webtension.sim.line import CompiledLine, Line
from webtension.sim.result import SimEvent, SimResult, SimulationWarning

__all__ = ["RecordSink", "SimOptions", "amplification", "check_step", "hold_step", "jacobian",
           "simulate"]

METHODS = {"rk4": 0, "euler": 1}
#: The default recording keeps at most this many samples (every 1 ms, coarser for long runs).
MAX_DEFAULT_RECORDS = 200_000

# cfg_i indices
CI_SENSOR_STATE = 0
CI_INPUT = 1
CI_POS_STATE = 2
CI_SPEED_AUX = 3
CI_SWITCH_STEP = 4
CI_CTRL_EVERY = 5
CI_REC_EVERY = 6
CI_METHOD = 7
CI_PROFILE_INPUT = 8  #: >= 0 when a speed profile drives the speed drives' trims
N_CI = 9
# cfg_f indices
CF_REFERENCE = 0
CF_FEEDFORWARD = 1
CF_NOISE = 2
CF_RESOLUTION = 3
CF_MAX_TENSION = 4
CF_DT = 5
CF_LINE_SPEED = 6  #: the line's nominal speed (the profile drives the trim from it)
N_CF = 7
# status codes
ST_OK = 0
ST_NAN = 1
ST_RUNAWAY = 2
ST_BAD_COMMAND = 3


@dataclass(frozen=True)
class SimOptions:
    """Options of :func:`simulate`.

    Parameters
    ----------
    dt : float or None
        Plant step, s (None: the line's ``[line] dt``).
    method : str
        ``"rk4"`` (default) or ``"euler"``.
    seed : int
        Seed of the load-cell noise (the run is deterministic for a seed).
    record_every : int or None
        Record one sample every this many steps (None: every 1 ms, at least every step, and
        coarser for long runs so that at most 200 000 samples are kept).
    switch_on_time : float
        Time at which the controller's ``ENABLED`` signal becomes 1, s.
    progress : bool
        Show a progress bar (rich) when the run is expected to last more than a second.
    reference : float or None
        Reference tension, N (None: the line's ``[control] reference``).
    on_divergence : str
        ``"raise"`` or ``"warn"`` (see the module's divergence policy).
    strict : bool
        Slack spans and end-stop contacts are fatal too.
    speed_profile : tuple of (float, float), optional
        ``((t0, v0), (t1, v1), ...)``: the line speed (m/s) as a piecewise-linear function of
        time (s), held before the first and after the last point; every speed drive's
        reference scales with it (the draws between drives are kept). The operating point
        is still the line's ``speed``.
    signals : tuple of str, optional
        Columns to record, by name or glob pattern (``"span*.tension_N"``), in the order
        given (None: every column; see :mod:`webtension.sim.result`). A pattern that matches
        no column is an error.
    """

    dt: float | None = None
    method: str = "rk4"
    seed: int = 0
    record_every: int | None = None
    switch_on_time: float = 0.0
    progress: bool = False
    reference: float | None = None
    on_divergence: str = "raise"
    strict: bool = False
    speed_profile: tuple[tuple[float, float], ...] | None = None
    signals: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        if self.signals is not None and (isinstance(self.signals, str) or not all(
                isinstance(p, str) and p for p in self.signals) or not self.signals):
            raise ParameterError("signals", self.signals, "a tuple of column names or glob "
                                 "patterns (e.g. ('span*.tension_N',))")
        if self.speed_profile is not None:
            points = np.asarray(self.speed_profile, dtype=float)
            if (points.ndim != 2 or points.shape[1] != 2 or points.shape[0] < 1
                    or not np.all(np.isfinite(points)) or np.any(np.diff(points[:, 0]) <= 0)
                    or np.any(points[:, 1] <= 0)):
                raise ParameterError("speed_profile", self.speed_profile,
                                     "(time s, speed m/s) pairs with increasing times and "
                                     "speeds > 0")
        if self.dt is not None and not (math.isfinite(self.dt) and self.dt > 0):
            raise ParameterError("dt", self.dt, "a finite step > 0 s")
        if self.method not in METHODS:
            raise ParameterError("method", self.method, f"one of {list(METHODS)}")
        if self.record_every is not None and (not isinstance(self.record_every, int)
                                              or self.record_every < 1):
            raise ParameterError("record_every", self.record_every, "an integer >= 1")
        if not math.isfinite(self.switch_on_time) or self.switch_on_time < 0:
            raise ParameterError("switch_on_time", self.switch_on_time, ">= 0 s")
        if self.on_divergence not in ("raise", "warn"):
            raise ParameterError("on_divergence", self.on_divergence, "'raise' or 'warn'")


@njit
def hold_step(state: FloatArray, params: FloatArray, signals: FloatArray) -> float:
    """The default 'controller': outputs the feedforward (zero command without one)."""
    state[0] = 0.0
    return signals[FEEDFORWARD]


def _compiled_loop(func: Any) -> Any:
    """Compile the loop once for every controller (cached across processes).

    The controller's step is passed as a first-class function of the fixed signature
    ``float64(float64[::1], float64[::1], float64[::1])``: the compiled loop does not depend on
    which controller runs, so numba's on-disk cache serves them all (a dispatcher-typed
    argument would recompile the loop in every new process).
    """
    if not HAVE_NUMBA:
        return func
    import numba
    from numba import types as nt

    from webtension.sim import actuators

    drop_stale_cache(func, "engine.run_kernel", (ph.__file__, actuators.__file__))

    f1 = nt.float64[::1]
    i1 = nt.int64[::1]
    f2 = nt.float64[:, ::1]
    i2 = nt.int64[:, ::1]
    step_type = nt.FunctionType(nt.float64(f1, f1, f1))
    signature = nt.int64(f1, f1, nt.int64, nt.int64, i2, f2, i2, f2, i2, f2, f1, step_type,
                         f1, f1, i1, f1, f1, f2, f2, i1, nt.int64, f1, i1)
    return numba.njit(signature, cache=True, fastmath=False, error_model="numpy")(func)


@_compiled_loop
def run_kernel(x: FloatArray, u: FloatArray, step0: int, n_steps: int,
               ie: np.ndarray, pe: np.ndarray, isp: np.ndarray, psp: np.ndarray,
               ilc: np.ndarray, plc: np.ndarray, g: FloatArray,
               ctrl_step: Any, c_state: FloatArray, c_params: FloatArray,
               cfg_i: np.ndarray, cfg_f: FloatArray, noise: FloatArray, profile: FloatArray,
               rec: FloatArray, keep: np.ndarray, k_rec0: int, first_event: FloatArray,
               status: np.ndarray) -> int:
    """Advance ``n_steps`` from step ``step0``; returns the number of records written.

    ``profile`` rows are ``(time, line speed)`` of a piecewise-linear line speed (no rows:
    constant speed); at the start of every step it sets the speed trim of every speed drive to
    scale its reference with the line speed (the draws are kept), added to the controller's
    command when the controller drives one of those trims.

    A record is ``full[keep]`` with ``full = [t, x..., aux..., measurement, command, flags,
    events...]``, written as column ``k_rec`` of ``rec`` (one row per recorded quantity, so
    that each signal is contiguous for the file writers).
    """
    nx = x.shape[0]
    n_sp = isp.shape[0]
    n_el = ie.shape[0]
    n_aux = 2 * n_sp + 3 * n_el
    dt = cfg_f[CF_DT]
    ctrl_every = cfg_i[CI_CTRL_EVERY]
    rec_every = cfg_i[CI_REC_EVERY]
    method = cfg_i[CI_METHOD]
    k_in = cfg_i[CI_INPUT]
    sensor = cfg_i[CI_SENSOR_STATE]
    max_tension = cfg_f[CF_MAX_TENSION]
    kk = np.empty(nx)  # derivative of the current stage
    acc_k = np.empty(nx)  # weighted sum of the stage derivatives
    xt = np.empty(nx)
    aux = np.empty(n_aux)
    aux_t = np.empty(n_aux)
    work = np.empty(4 * n_el)
    signals = np.zeros(N_SIGNALS)
    events = np.zeros(n_sp + n_el)
    full = np.empty(4 + nx + n_aux + n_sp + n_el)
    k_rec = k_rec0
    n_stages = 1 if method == 1 else 4
    master = cfg_i[CI_SPEED_AUX] - n_sp
    k_prof = cfg_i[CI_PROFILE_INPUT]
    held = u[k_in] if k_in >= 0 else 0.0
    for j in range(n_steps):
        step = step0 + j
        t = step * dt
        # --- controller sample (zero-order hold until the next one)
        if step % ctrl_every == 0:
            meas = np.nan
            if sensor >= 0:
                meas = x[sensor] + cfg_f[CF_NOISE] * noise[step // ctrl_every]
                res = cfg_f[CF_RESOLUTION]
                if res > 0.0:
                    meas = res * math.floor(meas / res + 0.5)
            signals[MEASUREMENT] = meas
            signals[REFERENCE] = cfg_f[CF_REFERENCE]
            signals[FEEDFORWARD] = cfg_f[CF_FEEDFORWARD]
            signals[TIME] = t
            signals[ENABLED] = 1.0 if step >= cfg_i[CI_SWITCH_STEP] else 0.0
            if cfg_i[CI_POS_STATE] >= 0:
                signals[DANCER_POSITION] = x[cfg_i[CI_POS_STATE]]
            if master >= 0:
                # web speed on the master roller at this sample
                signals[LINE_SPEED] = x[ie[master, ph.IE_OMEGA]] * pe[master, ph.PE_R]
            command = ctrl_step(c_state, c_params, signals)
            if not math.isfinite(command):
                status[0] = ST_BAD_COMMAND
                status[1] = step
                status[2] = k_in
                return k_rec
            if k_in >= 0:
                u[k_in] = command
                held = command
        # --- speed profile of the master roller (held over the step)
        if k_prof >= 0:
            n_p = profile.shape[0]
            if t <= profile[0, 0]:
                v_prof = profile[0, 1]
            elif t >= profile[n_p - 1, 0]:
                v_prof = profile[n_p - 1, 1]
            else:
                v_prof = profile[0, 1]
                for r in range(n_p - 1):
                    if profile[r, 0] <= t < profile[r + 1, 0]:
                        frac = (t - profile[r, 0]) / (profile[r + 1, 0] - profile[r, 0])
                        v_prof = profile[r, 1] + frac * (profile[r + 1, 1] - profile[r, 1])
                        break
            ratio = v_prof / cfg_f[CF_LINE_SPEED]
            for e in range(n_el):
                k_trim = ie[e, ph.IE_DRIVE_INPUT]
                if ie[e, ph.IE_DRIVE] == ph.DRIVE_SPEED and k_trim >= 0:
                    u[k_trim] = pe[e, ph.PE_VREF] * (ratio - 1.0) + (
                        held if k_in == k_trim else 0.0)
        # --- Runge-Kutta stages, one call site (the kernel is inlined once)
        for stage in range(n_stages):
            if stage == 0:
                tt = t
                for i in range(nx):
                    xt[i] = x[i]
            elif stage < 3:
                tt = t + 0.5 * dt
                for i in range(nx):
                    xt[i] = x[i] + 0.5 * dt * kk[i]
            else:
                tt = t + dt
                for i in range(nx):
                    xt[i] = x[i] + dt * kk[i]
            ph.line_rhs_kernel(tt, xt, u, ie, pe, isp, psp, ilc, plc, g, kk,
                               aux if stage == 0 else aux_t, work)
            if stage == 0:
                for i in range(nx):
                    acc_k[i] = kk[i]
            elif stage < 3:
                for i in range(nx):
                    acc_k[i] += 2.0 * kk[i]
            else:
                for i in range(nx):
                    acc_k[i] += kk[i]
        # --- checks at (t, x), with the outputs of the first stage
        acc = 0.0
        for i in range(nx):
            acc += x[i] * 0.0  # NaN as soon as one state is NaN or inf
        if acc != 0.0 or math.isnan(acc):
            for i in range(nx):
                if not math.isfinite(x[i]):
                    status[0] = ST_NAN
                    status[1] = step
                    status[2] = i
                    return k_rec
        for i in range(n_sp):
            events[i] = 0.0
            if aux[i] > max_tension:
                status[0] = ST_RUNAWAY
                status[1] = step
                status[2] = i
                return k_rec
            if x[i] <= 0.0:
                events[i] = 1.0
                if math.isnan(first_event[i]):
                    first_event[i] = t
        for e in range(n_el):
            kx = ie[e, ph.IE_X]
            events[n_sp + e] = 0.0
            if kx >= 0:
                if x[kx] > pe[e, ph.PE_XMAX]:
                    events[n_sp + e] = 1.0
                elif x[kx] < pe[e, ph.PE_XMIN]:
                    events[n_sp + e] = -1.0
                if events[n_sp + e] != 0.0 and math.isnan(first_event[n_sp + e]):
                    first_event[n_sp + e] = t
        # --- record
        if step % rec_every == 0 and k_rec < rec.shape[1]:
            full[0] = t
            for i in range(nx):
                full[1 + i] = x[i]
            for i in range(n_aux):
                full[1 + nx + i] = aux[i]
            full[1 + nx + n_aux] = signals[MEASUREMENT]
            full[2 + nx + n_aux] = u[k_in] if k_in >= 0 else 0.0
            full[3 + nx + n_aux] = c_state[0]
            for i in range(n_sp + n_el):
                full[4 + nx + n_aux + i] = events[i]
            for i in range(keep.shape[0]):
                rec[i, k_rec] = full[keep[i]]
            k_rec += 1
        # --- advance
        if n_stages == 1:
            for i in range(nx):
                x[i] += dt * acc_k[i]
        else:
            for i in range(nx):
                x[i] += dt / 6.0 * acc_k[i]
    return k_rec


def jacobian(plant: CompiledLine, x: FloatArray | None = None, u: FloatArray | None = None,
             *, t: float = 0.0) -> FloatArray:
    """Finite-difference Jacobian d(dx/dt)/dx of the line (central differences).

    Parameters
    ----------
    plant : CompiledLine
        The compiled line.
    x, u : ndarray, optional
        Where (default: the operating point).
    t : float
        Time, s.
    """
    x = plant.x0 if x is None else np.asarray(x, dtype=float)
    u = plant.u0 if u is None else np.asarray(u, dtype=float)
    n = x.shape[0]
    jac = np.zeros((n, n))
    for i in range(n):
        h = 1e-6 * max(1.0, abs(x[i]))
        xp = x.copy()
        xm = x.copy()
        xp[i] += h
        xm[i] -= h
        jac[:, i] = (plant.rhs(t, xp, u)[0] - plant.rhs(t, xm, u)[0]) / (2 * h)
    return jac


def amplification(z: complex | np.ndarray, method: str = "rk4") -> np.ndarray:
    """Stability function |R(z)| of the method for ``z = lambda dt``.

    Parameters
    ----------
    z : complex or ndarray
        Eigenvalue times step.
    method : str
        ``"rk4"`` or ``"euler"``.

    Examples
    --------
    >>> float(amplification(-1.0, "euler"))
    0.0
    >>> bool(amplification(2.0j, "rk4") < 1.0)
    True
    """
    z = np.asarray(z, dtype=complex)
    if method == "euler":
        return np.abs(1.0 + z)
    return np.abs(1.0 + z + z ** 2 / 2.0 + z ** 3 / 6.0 + z ** 4 / 24.0)


def check_step(plant: CompiledLine, dt: float, method: str = "rk4") -> float:
    """Check that every mode of the line at its operating point is stable with step ``dt``.

    A mode ``lambda`` is accepted when the method's amplification ``|R(lambda dt)|`` does not
    exceed the exact one ``|exp(lambda dt)|`` (or 1) by more than 1e-6.

    Parameters
    ----------
    plant : CompiledLine
        The compiled line.
    dt : float
        Plant step, s.
    method : str
        Integration method.

    Returns
    -------
    float
        The largest step that passes (bisection), s.
    """
    eig = np.linalg.eigvals(jacobian(plant))

    def ok(step: float) -> bool:
        z = eig * step
        bound = np.maximum(1.0, np.abs(np.exp(z))) + 1e-6
        return bool(np.all(amplification(z, method) <= bound))

    lo, hi = 0.0, 1.0
    if ok(hi):
        lo = hi
    else:
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            if ok(mid):
                lo = mid
            else:
                hi = mid
    if not ok(dt):
        z = eig * dt
        worst = int(np.argmax(amplification(z, method) - np.maximum(1.0, np.abs(np.exp(z)))))
        raise ParameterError("dt", dt, f"<= {lo:.3g} s: the line's mode at "
                             f"{abs(eig[worst]) / (2 * math.pi):.4g} Hz is unstable with "
                             f"{method} at this step")
    return lo


def simulate(line: Line, controller: ControllerLike | None = None, *, duration: float,
             options: SimOptions | None = None, sink: RecordSink | None = None) -> SimResult:
    """Simulate the line, with a controller on its ``[control]`` loop if one is given.

    Parameters
    ----------
    line : Line
        The line (:func:`webtension.sim.load_line`).
    controller : ControllerKernel or object with ``kernel()``, optional
        Outer controller (webtension.control); its command is the velocity of the line's
        controlled active dancer, or the speed trim of the controlled roller (m/s).
    duration : float
        Simulated time, s.
    options : SimOptions, optional
        Step, seed, recording, switch-on time, progress.
    sink : RecordSink, optional
        ``sink.begin(columns)``, then ``sink.write(time, data)`` for every chunk of records
        as it is computed (``time`` of shape ``(n,)``, ``data`` of shape ``(n_columns, n)``,
        valid only during the call; a :class:`~webtension.sim.result_files.ResultWriter`
        writes them to a file): memory stays bounded for runs of any length, and the returned
        result holds no records (its ``columns`` name them).

    Returns
    -------
    SimResult
        Recorded trajectories, events and timing.
    """
    opts = options or SimOptions()
    if not (isinstance(duration, int | float) and math.isfinite(duration) and duration > 0):
        raise ParameterError("duration", duration, "a finite time > 0 s")
    plant = line.compile()
    dt = opts.dt if opts.dt is not None else line.settings.dt
    check_step(plant, dt, opts.method)
    ie, pe, isp, psp, ilc, plc, g = plant.tables
    n_steps = int(round(duration / dt))
    if n_steps < 1:
        raise ParameterError("duration", duration, f">= one step ({dt:g} s)")

    kernel = _kernel_of(controller)
    cfg_i = np.full(N_CI, -1, dtype=np.int64)
    cfg_f = np.zeros(N_CF)
    spec = line.control
    if controller is not None and spec is None:
        raise ParameterError("controller", type(controller).__name__,
                             "used with a line that has a [control] table")
    sample_period = kernel.sample_period if controller is not None else (
        spec.sample_period if spec is not None else dt)
    ctrl_every = max(1, int(round(sample_period / dt)))
    if controller is not None and abs(ctrl_every * dt - sample_period) > 1e-9 * sample_period:
        raise ParameterError("sample_period", sample_period,
                             f"a whole multiple of the plant step dt = {dt:g} s")
    cfg_i[CI_CTRL_EVERY] = ctrl_every
    record_every = opts.record_every or max(1, int(round(1e-3 / dt)),
                                            -(-n_steps // MAX_DEFAULT_RECORDS))
    cfg_i[CI_REC_EVERY] = record_every
    cfg_i[CI_METHOD] = METHODS[opts.method]
    cfg_i[CI_SWITCH_STEP] = int(math.ceil(opts.switch_on_time / dt - 1e-9))
    cfg_f[CF_DT] = dt
    tensions = [line.span_tension(i) for i in range(len(line.spans))]
    max_t = line.settings.max_tension
    cfg_f[CF_MAX_TENSION] = max_t if math.isfinite(max_t) else 50.0 * max(tensions)
    master = next(i for i, e in enumerate(line.elements) if e.drive and e.drive.master)
    cfg_i[CI_SPEED_AUX] = len(line.spans) + master
    if spec is not None:
        lc = plant.load_cell_names.index(spec.sensor)
        cfg_i[CI_SENSOR_STATE] = int(ilc[lc, ph.ILC_STATE])
        cfg_f[CF_NOISE] = plc[lc, ph.PLC_NOISE]
        cfg_f[CF_RESOLUTION] = plc[lc, ph.PLC_RES]
        cfg_f[CF_REFERENCE] = spec.reference if opts.reference is None else opts.reference
        a_idx = plant.element_names.index(spec.actuator)
        elem = line.elements[a_idx]
        if elem.dancer is not None:
            cfg_i[CI_INPUT] = plant.input_index(f"{spec.actuator}.velocity_cmd_m_s")
            cfg_i[CI_POS_STATE] = plant.index(f"{spec.actuator}.position_m")
        else:
            cfg_i[CI_INPUT] = plant.input_index(f"{spec.actuator}.speed_trim_m_s")
        if spec.dancer is not None:
            cfg_i[CI_POS_STATE] = plant.index(f"{spec.dancer}.position_m")
    profile = np.zeros((0, 2))
    cfg_f[CF_LINE_SPEED] = line.settings.speed
    if opts.speed_profile is not None:
        profile = np.ascontiguousarray(opts.speed_profile, dtype=float).reshape(-1, 2)
        cfg_i[CI_PROFILE_INPUT] = plant.input_index(
            f"{line.elements[master].name}.speed_trim_m_s")
    n_samples = n_steps // ctrl_every + 2
    noise = np.random.default_rng(opts.seed).standard_normal(n_samples)

    n_sp, n_el = len(plant.span_names), len(plant.element_names)
    columns, keep_list = _select(*_columns(plant, line), opts.signals)
    keep = np.array([0, *keep_list], dtype=np.int64)
    chunk = record_every * max(1, 20000 // record_every)
    n_rec = (n_steps - 1) // record_every + 1 if sink is None else chunk // record_every
    rec = np.full((keep.shape[0], n_rec), np.nan)
    first_event = np.full(n_sp + n_el, np.nan)
    status = np.zeros(3, dtype=np.int64)
    x = plant.x0.copy()
    u = plant.u0.copy()
    c_state = np.array(kernel.initial_state, dtype=float)
    c_params = np.ascontiguousarray(kernel.params, dtype=float)
    if HAVE_NUMBA and not hasattr(kernel.step, "py_func"):
        raise ParameterError("controller", getattr(kernel.step, "__name__", kernel.step),
                             "a step function compiled with webtension._jit.njit")

    if sink is not None:
        sink.begin(columns)
    progress = _Progress(opts.progress, n_steps, duration)
    k_rec = 0
    n_written = 0
    step = 0
    t_start = _time.perf_counter()
    loop_time = 0.0
    while step < n_steps and status[0] == ST_OK:
        count = min(chunk, n_steps - step)
        t0 = _time.perf_counter()
        k_rec = run_kernel(x, u, step, count, ie, pe, isp, psp, ilc, plc, g, kernel.step,
                           c_state, c_params, cfg_i, cfg_f, noise, profile, rec, keep, k_rec,
                           first_event, status)
        loop_time += _time.perf_counter() - t0
        step += count
        if sink is not None:
            sink.write(rec[0, :k_rec], rec[1:, :k_rec])
            n_written += k_rec
            k_rec = 0
        progress.advance(count, _time.perf_counter() - t_start)
    progress.close()

    data = rec[1:, :k_rec].T  # (records, columns), each column contiguous
    times = rec[0, :k_rec]
    n_written += k_rec
    events = _events(plant, first_event)
    diverged = None
    if status[0] != ST_OK:
        t_fail = float(status[1]) * dt
        if status[0] == ST_NAN:
            who = plant.state_owner[int(status[2])]
            msg = f"state {plant.state_names[int(status[2])]} is not finite"
            diverged = SimEvent(t_fail, who, "nan", msg)
        elif status[0] == ST_BAD_COMMAND:
            who = spec.actuator if spec is not None else "controller"
            msg = "the controller's command is not finite (NaN or inf)"
            diverged = SimEvent(t_fail, who, "nan", msg)
        else:
            who = plant.span_names[int(status[2])]
            msg = (f"tension above the runaway limit {cfg_f[CF_MAX_TENSION]:g} N "
                   f"(set [line] max_tension to change it)")
            diverged = SimEvent(t_fail, who, "runaway_tension", msg)
        if opts.on_divergence == "raise":
            raise SimulationDivergedError(msg, time=t_fail, element=who)
        warnings.warn(f"t = {t_fail:.6g} s, {who}: {msg}; result truncated",
                      SimulationWarning, stacklevel=2)
    if events:
        text = "; ".join(e.message for e in events[:4])
        if opts.strict:
            first = events[0]
            raise SimulationDivergedError(first.message, time=first.time,
                                          element=first.element)
        warnings.warn(text + (" ..." if len(events) > 4 else ""), SimulationWarning,
                      stacklevel=2)
    simulated = (float(status[1]) if status[0] != ST_OK else float(n_steps)) * dt
    return SimResult(line_name=line.name, time=times, columns=columns, data=data,
                     events=tuple(events), diverged=diverged, wall_time=loop_time, dt=dt,
                     simulated_time=simulated, n_records=n_written)


def _kernel_of(controller: ControllerLike | None) -> ControllerKernel:
    if controller is None:
        return ControllerKernel(step=hold_step, params=np.zeros(1), initial_state=np.zeros(1),
                                sample_period=0.0)
    return as_controller_kernel(controller)


def _columns(plant: CompiledLine, line: Line) -> tuple[tuple[str, ...], list[int]]:
    nx, n_aux = plant.n_states, plant.n_aux
    n_sp, n_el = len(plant.span_names), len(plant.element_names)
    names: list[str] = []
    keep: list[int] = []
    moving = plant.tables[2][:, ph.IS_MOVING]
    for i, name in enumerate(plant.aux_names):
        if name.endswith(".length_m") and not moving[i - (n_sp + n_el)]:
            continue  # a span whose length never changes
        if name.endswith(".torque_Nm"):
            e = line.elements[i - (2 * n_sp + n_el)]
            if e.drive is None:
                continue
        if name.endswith(".actuator_force_N"):
            e = line.elements[i - (2 * n_sp + 2 * n_el)]
            if e.dancer is None or e.dancer.actuator is None:
                continue
        names.append(name)
        keep.append(1 + nx + i)
    for i, name in enumerate(plant.state_names):
        if name.endswith(".elastic_tension_N"):
            continue
        names.append(name)
        keep.append(1 + i)
    base = 1 + nx + n_aux
    names += ["control.measurement_N", "control.command_m_s", "control.flags"]
    keep += [base, base + 1, base + 2]
    for i, s in enumerate(plant.span_names):
        names.append(f"{s}.slack")
        keep.append(base + 3 + i)
    for e_idx in plant.dancer_elements:
        names.append(f"{plant.element_names[e_idx]}.end_stop")
        keep.append(base + 3 + n_sp + e_idx)
    return tuple(names), keep


def _select(names: tuple[str, ...], keep: list[int], patterns: tuple[str, ...] | None
            ) -> tuple[tuple[str, ...], list[int]]:
    """The columns named by ``patterns`` (names or globs), in the patterns' order."""
    if patterns is None:
        return names, keep
    from fnmatch import fnmatchcase

    chosen: list[int] = []
    for pattern in patterns:
        hits = [i for i, n in enumerate(names) if fnmatchcase(n, pattern)]
        if not hits:
            raise ParameterError("signals", pattern, f"a column name or glob pattern "
                                 f"matching one of {list(names)}")
        chosen += [i for i in hits if i not in chosen]
    return tuple(names[i] for i in chosen), [keep[i] for i in chosen]


class RecordSink(Protocol):
    """Receives a run's records chunk by chunk (see :func:`simulate`)."""

    def begin(self, columns: tuple[str, ...]) -> None:
        """Called once before the first chunk with the names of the recorded columns."""

    def write(self, time: FloatArray, data: FloatArray) -> None:
        """Take one chunk: ``time`` ``(n,)`` and ``data`` ``(n_columns, n)``."""


def _events(plant: CompiledLine, first_event: FloatArray) -> list[SimEvent]:
    n_sp = len(plant.span_names)
    events = []
    for i, s in enumerate(plant.span_names):
        if not math.isnan(first_event[i]):
            events.append(SimEvent(float(first_event[i]), s, "slack",
                                   f"t = {first_event[i]:.6g} s, {s}: web slack (tension 0)"))
    for e_idx in plant.dancer_elements:
        tf = first_event[n_sp + e_idx]
        if not math.isnan(tf):
            name = plant.element_names[e_idx]
            events.append(SimEvent(float(tf), name, "end_stop",
                                   f"t = {tf:.6g} s, {name}: dancer on its end stop"))
    return sorted(events, key=lambda e: e.time)


class _Progress:
    """A rich progress bar shown only for runs expected to last more than a second."""

    def __init__(self, enabled: bool, total: int, duration: float) -> None:
        self.enabled = enabled
        self.total = total
        self.done = 0
        self.bar: Any = None
        self.task: Any = None
        self.duration = duration

    def advance(self, count: int, elapsed: float) -> None:
        self.done += count
        if not self.enabled:
            return
        if self.bar is None:
            expected = elapsed * self.total / max(self.done, 1)
            if expected <= 1.0 or self.done >= self.total:
                return
            from rich.progress import Progress

            self.bar = Progress(transient=True)
            self.bar.start()
            self.task = self.bar.add_task(f"simulating {self.duration:g} s", total=self.total)
        self.bar.update(self.task, completed=self.done)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.stop()
