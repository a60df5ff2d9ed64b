"""The compiled sampled-data loop: the line's RK4/Euler steps with a ZOH controller, on named state.

:func:`run_kernel` is the one compiled loop every nonlinear run goes through
(:func:`webtension.sim.simulate`, :class:`webtension.sim.stepper.LineStepper`); it takes

- :class:`~webtension.sim.physics.LineTables`, the compiled line (``CompiledLine.tables``);
- :class:`LoopConfig`, the scalars of the run (step, rates, wiring of the control loop);
- :class:`LoopState`, the arrays the loop reads and advances (plant state, inputs, controller
  state and signals, noise, divergence status), carried from one chunk of steps to the next;
- the controller's step function and a :class:`Recording` buffer.

All are NamedTuples, which numba passes as structs. The loop is compiled once, for every
controller (the step is a first-class function of one fixed signature), and cached on disk.
The same compiled code also evaluates the right-hand side alone (:func:`evaluate_rhs`, used for
Jacobians and equilibria), so a first run compiles the line's physics once, not twice.
"""

from __future__ import annotations

import math
import time
from typing import Any, NamedTuple

import numpy as np

from webtension._jit import (
    HAVE_NUMBA,
    drop_stale_cache,
    fast_flags,
    gc_paused,
    inline_always,
    njit,
)
from webtension.core.contract import (
    DANCER_POSITION,
    ENABLED,
    FEEDFORWARD,
    LINE_SPEED,
    MEASUREMENT,
    N_SIGNALS,
    REFERENCE,
    TIME,
)
from webtension.core.log import get_logger
from webtension.core.types import FloatArray
from webtension.sim import disturbances as dist
from webtension.sim import friction as fr
from webtension.sim import physics as ph
from webtension.sim import slip as sl
from webtension.sim import splice as spl

__all__ = ["METHODS", "LoopConfig", "LoopState", "Recording", "evaluate_rhs", "hold_step",
           "new_state", "run_kernel"]

#: Integration methods by name; ``"rhs"`` evaluates the right-hand side once (no step).
METHODS = {"rk4": 0, "euler": 1}
METHOD_RHS = 2
# status codes (LoopState.status[0]); status[1] is the step, status[2] the state or span
ST_OK = 0
ST_NAN = 1
ST_RUNAWAY = 2
ST_BAD_COMMAND = 3
#: Records gathered row by row before they are copied into the column-per-signal buffer: one
#: record spread over ~100 rows of a long buffer would touch ~100 pages per step.
REC_BLOCK = 256


class LoopConfig(NamedTuple):
    """The scalars of a run (indices are -1 where the line has no such thing).

    Parameters
    ----------
    sensor_state : int
        State index of the control load cell's filtered tension.
    command_input : int
        Input index the controller's command drives.
    position_state : int
        State index of the dancer position the controller sees.
    master : int
        Element index of the master roller (its web speed is LINE_SPEED).
    switch_step : int
        First step with ENABLED = 1.
    ctrl_every : int
        Plant steps per controller sample.
    rec_every : int
        Plant steps per record.
    method : int
        METHODS value, or METHOD_RHS.
    profile_input : int
        >= 0 when a speed profile drives the speed drives' trims.
    t0 : float
        Time of step 0, s (t = t0 + step dt).
    dt : float
        Plant step, s.
    reference : float
        Reference tension, N.
    feedforward : float
        Feedforward command (unit of the command).
    noise_rms : float
        Load-cell noise, N rms.
    resolution : float
        Load-cell quantization, N (0: none).
    max_tension : float
        Runaway limit, N.
    line_speed : float
        Nominal line speed, m/s (the profile scales the trims from it).
    """

    sensor_state: int  #: state index of the control load cell's filtered tension
    command_input: int  #: input index the controller's command drives
    position_state: int  #: state index of the dancer position the controller sees
    master: int  #: element index of the master roller (its web speed is LINE_SPEED)
    switch_step: int  #: first step with ENABLED = 1
    ctrl_every: int  #: plant steps per controller sample
    rec_every: int  #: plant steps per record
    method: int  #: METHODS value, or METHOD_RHS
    profile_input: int  #: >= 0 when a speed profile drives the speed drives' trims
    t0: float  #: time of step 0, s (t = t0 + step dt)
    dt: float  #: plant step, s
    reference: float  #: reference tension, N
    feedforward: float  #: feedforward command (unit of the command)
    noise_rms: float  #: load-cell noise, N rms
    resolution: float  #: load-cell quantization, N (0: none)
    max_tension: float  #: runaway limit, N
    line_speed: float  #: nominal line speed, m/s (the profile scales the trims from it)


class LoopState(NamedTuple):
    """Arrays the loop reads and advances in place, carried between chunks of steps.

    Parameters
    ----------
    x : ndarray
        Plant state.
    u : ndarray
        Plant inputs (the held command among them).
    c_state : ndarray
        Controller state (c_state[0]: its status flags).
    c_params : ndarray
        Controller parameters.
    noise : ndarray
        Standard-normal load-cell noise, one per controller sample.
    profile : ndarray
        (time s, line speed m/s) rows of the speed profile, or none.
    first_event : ndarray
        Time each span went slack, each dancer hit a stop (``n_sp + e``), a splice's front
        entered each span (``n_sp + n_el + i``), the web slipped on each roller
        (``2 n_sp + n_el + e``), or NaN.
    status : ndarray
        Int64 [code, step, index] of a fatal condition (ST_*).
    signals : ndarray
        The controller's input signals, held between samples.
    dx : ndarray
        The right-hand side after a METHOD_RHS call.
    aux : ndarray
        The auxiliary outputs after a METHOD_RHS call.
    """

    x: FloatArray  #: plant state
    u: FloatArray  #: plant inputs (the held command among them)
    c_state: FloatArray  #: controller state (c_state[0]: its status flags)
    c_params: FloatArray  #: controller parameters
    noise: FloatArray  #: standard-normal load-cell noise, one per controller sample
    profile: FloatArray  #: (time s, line speed m/s) rows of the speed profile, or none
    first_event: FloatArray  #: first slack / end stop / splice front / slip, or NaN
    status: np.ndarray  #: int64 [code, step, index] of a fatal condition (ST_*)
    signals: FloatArray  #: the controller's input signals, held between samples
    dx: FloatArray  #: the right-hand side after a METHOD_RHS call
    aux: FloatArray  #: the auxiliary outputs after a METHOD_RHS call


class Recording(NamedTuple):
    """Where records go: column ``k`` of ``rec`` is ``full[keep]`` of the k-th record.

    Parameters
    ----------
    rec : ndarray
        (len(keep), capacity); row 0 is the time when keep[0] == 0.
    keep : ndarray
        Int64 indices into full = [t, x, aux, measurement, command, flags, events].
    """

    rec: FloatArray  #: (len(keep), capacity); row 0 is the time when keep[0] == 0
    keep: np.ndarray  #: int64 indices into full = [t, x, aux, measurement, command, flags, events]


def new_state(tables: ph.LineTables, x: FloatArray, u: FloatArray, c_state: FloatArray,
              c_params: FloatArray, noise: FloatArray, profile: FloatArray) -> LoopState:
    """A :class:`LoopState` with fresh copies of ``x``, ``u`` and ``c_state``.

    Parameters
    ----------
    tables : LineTables
        The compiled line.
    x, u : ndarray
        Initial state and inputs.
    c_state, c_params : ndarray
        Controller state and parameters.
    noise : ndarray
        Load-cell noise samples.
    profile : ndarray
        ``(n, 2)`` speed profile (``(0, 2)``: none).
    """
    n_sp, n_el = tables.isp.shape[0], tables.ie.shape[0]
    nx, n_aux = x.shape[0], 2 * n_sp + 3 * n_el
    return LoopState(x=np.array(x, dtype=float), u=np.array(u, dtype=float),
                     c_state=np.array(c_state, dtype=float),
                     c_params=np.ascontiguousarray(c_params, dtype=float),
                     noise=np.ascontiguousarray(noise, dtype=float),
                     profile=np.ascontiguousarray(profile, dtype=float).reshape(-1, 2),
                     first_event=np.full(2 * n_sp + 2 * n_el, np.nan),
                     status=np.zeros(3, dtype=np.int64), signals=np.zeros(N_SIGNALS),
                     dx=np.zeros(nx), aux=np.zeros(n_aux))


@njit
def hold_step(state: FloatArray, params: FloatArray, signals: FloatArray) -> float:
    """The default 'controller': outputs the feedforward (zero command without one)."""
    state[0] = 0.0
    return signals[FEEDFORWARD]


@inline_always
def _flush(rec: FloatArray, block: FloatArray, width: int, n: int, k0: int) -> None:
    """Copy the ``n`` records of ``block`` (``width`` values each, record after record) into
    columns ``k0 ...`` of ``rec``."""
    for i in range(width):
        for r in range(n):
            rec[i, k0 + r] = block[r * width + i]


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

    drop_stale_cache(func, "loop.run_kernel", (ph.__file__, actuators.__file__, fr.__file__,
                                         dist.__file__, spl.__file__, sl.__file__))
    f1, i1 = nt.float64[::1], nt.int64[::1]
    f2, i2 = nt.float64[:, ::1], nt.int64[:, ::1]
    tables = nt.NamedTuple([i2, f2, i2, f2, i2, f2, f1], ph.LineTables)
    config = nt.NamedTuple([nt.int64] * 9 + [nt.float64] * 8, LoopConfig)
    state = nt.NamedTuple([f1, f1, f1, f1, f1, f2, f1, i1, f1, f1, f1], LoopState)
    recording = nt.NamedTuple([f2, i1], Recording)
    step_type = nt.FunctionType(nt.float64(f1, f1, f1))
    signature = nt.int64(tables, config, state, step_type, recording, nt.int64, nt.int64,
                         nt.int64)
    start = time.perf_counter()
    with gc_paused(), fast_flags():
        compiled = numba.njit(signature, cache=True, fastmath=False, error_model="numpy")(func)
    get_logger("sim").info("line kernel compiled (or loaded from numba's cache) in %.2f s",
                           time.perf_counter() - start)
    return compiled


@_compiled_loop
def run_kernel(tables: ph.LineTables, cfg: LoopConfig, s: LoopState, ctrl_step: Any,
               recording: Recording, step0: int, n_steps: int, k_rec0: int) -> int:
    """Advance ``n_steps`` from step ``step0``; returns the number of records written.

    ``s.profile`` rows are ``(time, line speed)`` of a piecewise-linear line speed (no rows:
    constant speed); at the start of every step it sets the speed trim of every speed drive to
    scale its reference with the line speed (the draws are kept), added to the controller's
    command when the controller drives one of those trims.

    A record is ``full[keep]`` with ``full = [t, x..., aux..., measurement, command, flags,
    events...]``, written as column ``k_rec`` of ``recording.rec`` (one row per recorded
    quantity, so that each signal is contiguous for the file writers).

    With ``cfg.method == METHOD_RHS`` (one step, no records) it also copies the derivative
    and the auxiliary outputs at ``(cfg.t0, x, u)`` into ``s.dx`` and ``s.aux``: the
    right-hand side by the same compiled physics as the steps (``x`` is advanced by an Euler
    step, so pass a copy).
    """
    # every array bound once: reading a NamedTuple field inside the loop costs a reference
    # count increment and decrement each time
    ie, pe, isp, psp, ilc, plc, g = tables
    x, u, c_state, c_params, noise, profile, first_event, status, signals = (
        s.x, s.u, s.c_state, s.c_params, s.noise, s.profile, s.first_event, s.status, s.signals)
    rec, keep = recording.rec, recording.keep
    nx = x.shape[0]
    n_sp = isp.shape[0]
    n_el = ie.shape[0]
    n_aux = 2 * n_sp + 3 * n_el
    dt = cfg.dt
    k_in = cfg.command_input
    sensor = cfg.sensor_state
    # separate allocations (not views of one buffer): LLVM keeps them apart, which is faster
    kk = np.empty(nx)  # derivative of the current stage
    acc_k = np.empty(nx)  # weighted sum of the stage derivatives
    xt = np.empty(nx)
    aux = np.empty(n_aux)
    aux_t = np.empty(n_aux)
    work = np.empty(ph.N_WORK * n_el)
    v_before = np.empty(2 * n_el)  # velocities under stick-slip friction, before the step
    stick_ch = np.empty(6 * n_el)  # (state, band, slot) of each, friction.py
    n_stick = 0
    if g[ph.G_STICK] > 0.5:
        n_stick = fr.stick_channels_kernel(ie, pe, ph.IE_STICK_V, ph.PE_VSTICK, ph.PE_WSTICK,
                                           stick_ch)
    stick = n_stick > 0
    spliced = g[spl.G_SPLICE] > 0.5
    slipping = g[sl.G_SLIP] > 0.5
    # a flying splice changes the roll at the first step at or after its time (splice.py)
    flying = spliced and g[spl.G_SPL_FLYING] > 0.5 and cfg.method != METHOD_RHS
    t_splice = g[spl.G_SPL_T]
    events = np.empty(n_sp + n_el)  # every entry set by the checks before a record reads it
    full = np.empty(4 + nx + n_aux + n_sp + n_el)
    # records row by row, flushed by columns; every buffer one-dimensional and np.empty:
    # np.zeros and a 2-d np.empty would compile implementations of their own (~0.3 s)
    width = keep.shape[0]
    block = np.empty(REC_BLOCK * width)
    # not the literal 0, which would compile a second _flush (Any: for mypy, numba types it)
    n_block: Any = np.int64(0)
    k_rec = k_rec0
    n_stages = 1 if cfg.method != 0 else 4
    master = cfg.master
    k_prof = cfg.profile_input
    held = u[k_in] if k_in >= 0 else 0.0
    # a fatal condition sets status and leaves the loop to the one flush after it: each
    # _flush call site is a copy of its loops for LLVM to optimize
    fatal = False
    for j in range(n_steps):
        step = step0 + j
        t = cfg.t0 + step * dt
        if flying and t_splice <= t < t_splice + dt:
            spl.flying_splice_kernel(x, g)
        # --- controller sample (zero-order hold until the next one)
        if step % cfg.ctrl_every == 0:
            meas = np.nan
            if sensor >= 0:
                meas = x[sensor] + cfg.noise_rms * noise[step // cfg.ctrl_every]
                res = cfg.resolution
                if res > 0.0:
                    meas = res * math.floor(meas / res + 0.5)
            signals[MEASUREMENT] = meas
            signals[REFERENCE] = cfg.reference
            signals[FEEDFORWARD] = cfg.feedforward
            signals[TIME] = t
            signals[ENABLED] = 1.0 if step >= cfg.switch_step else 0.0
            if cfg.position_state >= 0:
                signals[DANCER_POSITION] = x[cfg.position_state]
            if master >= 0:
                # web speed on the master roller at this sample
                signals[LINE_SPEED] = x[ie[master, ph.IE_OMEGA]] * pe[master, ph.PE_R]
            command = ctrl_step(c_state, c_params, signals)
            if not math.isfinite(command):
                status[0] = ST_BAD_COMMAND
                status[1] = step
                status[2] = k_in
                fatal = True
                break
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
            ratio = v_prof / cfg.line_speed
            for e in range(n_el):
                k_trim = ie[e, ph.IE_DRIVE_INPUT]
                if ie[e, ph.IE_DRIVE] == ph.DRIVE_SPEED and k_trim >= 0:
                    u[k_trim] = pe[e, ph.PE_VREF] * (ratio - 1.0) + (
                        held if k_in == k_trim else 0.0)
        # --- the friction's mode, held through the step (friction.py)
        if stick:
            fr.stick_start_kernel(x, stick_ch, n_stick, v_before, work, 4 * n_el)
        # --- Runge-Kutta stages, one call site (the kernel is inlined once); time enters
        # through the drives' ripple and drift and the spans' noise (disturbances.py)
        for stage in range(n_stages):
            # stage 0 reads the state itself (no copy); the kernels do not write it
            xs = x
            if stage == 0:
                ts = t
            elif stage < 3:
                ts = t + 0.5 * dt
                for i in range(nx):
                    xt[i] = x[i] + 0.5 * dt * kk[i]
                xs = xt
            else:
                ts = t + dt
                for i in range(nx):
                    xt[i] = x[i] + dt * kk[i]
                xs = xt
            # the five parts of ph.line_rhs_kernel, each inlined by LLVM (physics.py)
            out = aux if stage == 0 else aux_t
            ph.web_speed_kernel(xs, ie, pe, isp, g, kk, out, work)
            ph.span_kernel(ts, xs, ie, pe, isp, psp, g, kk, out, work)
            ph.load_cell_kernel(xs, ilc, plc, kk, out)
            ph.roller_kernel(ts, xs, u, ie, pe, isp, ilc, g, kk, out, work)
            ph.dancer_kernel(xs, u, ie, pe, isp, kk, out, work)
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
        # NaN as soon as one state is NaN or inf; four sums, not one chain of nx additions
        # that wait on each other (floating-point additions are not reordered for us)
        acc0 = acc1 = acc2 = acc3 = 0.0
        for i in range(0, nx - 3, 4):
            acc0 += x[i] * 0.0
            acc1 += x[i + 1] * 0.0
            acc2 += x[i + 2] * 0.0
            acc3 += x[i + 3] * 0.0
        for i in range(nx - nx % 4, nx):
            acc0 += x[i] * 0.0
        acc = (acc0 + acc1) + (acc2 + acc3)
        if acc != 0.0 or math.isnan(acc):
            for i in range(nx):
                if not math.isfinite(x[i]):
                    status[0] = ST_NAN
                    status[1] = step
                    status[2] = i
                    fatal = True
                    break
            if fatal:
                break
        for i in range(n_sp):
            events[i] = 0.0
            if aux[i] > cfg.max_tension:
                status[0] = ST_RUNAWAY
                status[1] = step
                status[2] = i
                fatal = True
                break
            if x[i] <= 0.0:
                events[i] = 1.0
                if math.isnan(first_event[i]):
                    first_event[i] = t
        if fatal:
            break
        if spliced:
            spl.arrival_kernel(t, x, aux, n_sp, n_el, g, g[ph.G_INV_EA], first_event,
                               n_sp + n_el)
        if slipping:
            sl.slip_events_kernel(t, ie, acc_k, first_event, 2 * n_sp + n_el)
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
        if step % cfg.rec_every == 0 and k_rec < rec.shape[1]:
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
            for i in range(width):
                block[n_block * width + i] = full[keep[i]]
            n_block += 1
            k_rec += 1
            if n_block == REC_BLOCK:
                _flush(rec, block, width, n_block, k_rec - n_block)
                n_block = 0
        # --- advance
        if n_stages == 1:
            for i in range(nx):
                x[i] += dt * acc_k[i]
        else:
            for i in range(nx):
                x[i] += dt / 6.0 * acc_k[i]
        if stick:
            # a velocity under stick-slip friction that reached zero comes to rest exactly
            fr.stick_capture_kernel(x, stick_ch, n_stick, v_before)
        if slipping:
            # a tension ratio beyond a roller's capstan limit: the web slides onto it
            sl.slip_relief_kernel(x, ie, pe, psp, g[ph.G_EA], g[ph.G_INV_EA], ph.IE_SPAN_IN,
                                  ph.IE_SPAN_OUT, ph.IE_OMEGA, ph.PE_R, ph.PS_L)
    _flush(rec, block, width, n_block, k_rec - n_block)
    if cfg.method == METHOD_RHS and not fatal:
        # one Euler stage at (t0, x): kk and aux are the rhs there;
        # element by element: a slice assignment compiles numba's shape-mismatch error
        # message (string formatting), about a third of the loop's compile time
        s_dx, s_aux = s.dx, s.aux
        for i in range(nx):
            s_dx[i] = kk[i]
        for i in range(n_aux):
            s_aux[i] = aux[i]
    return k_rec


def _rhs_config(t: float) -> LoopConfig:
    return LoopConfig(sensor_state=-1, command_input=-1, position_state=-1, master=-1,
                      switch_step=0, ctrl_every=1, rec_every=1, method=METHOD_RHS, profile_input=-1,
                      t0=float(t), dt=1.0, reference=0.0, feedforward=0.0, noise_rms=0.0,
                      resolution=0.0, max_tension=math.inf, line_speed=1.0)


_EMPTY_RECORDING = Recording(rec=np.zeros((1, 0)), keep=np.zeros(1, dtype=np.int64))


def evaluate_rhs(t: float, x: FloatArray, u: FloatArray, tables: ph.LineTables
                 ) -> tuple[FloatArray, FloatArray]:
    """``(dx/dt, aux)`` of the line at ``(t, x, u)``, by the compiled loop's own physics.

    Parameters
    ----------
    t : float
        Time, s.
    x : ndarray
        State vector.
    u : ndarray
        Input vector.
    tables : LineTables
        The compiled line.

    Returns
    -------
    dx, aux : ndarray
        The derivative and the auxiliary outputs (tensions, speeds, lengths...).
    """
    state = new_state(tables, x, u, np.zeros(1), np.zeros(1), np.zeros(1), np.zeros((0, 2)))
    run_kernel(tables, _rhs_config(t), state, hold_step, _EMPTY_RECORDING, 0, 1, 0)
    if state.status[0] != ST_OK:  # a non-finite x stops the loop before the copy
        return ph.line_rhs_python(t, np.asarray(x, dtype=float), np.asarray(u, dtype=float),
                                  tables)
    return state.dx, state.aux
