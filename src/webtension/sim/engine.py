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
  issued and the result, truncated at that time, has ``result.diverged`` set; with ``"flag"``
  the same result comes back without the warning.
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

from webtension._jit import HAVE_NUMBA
from webtension.core.contract import ControllerKernel, ControllerLike, as_controller_kernel
from webtension.core.events import EventKind
from webtension.core.interrupts import check as check_interrupt
from webtension.core.results import check_on_divergence
from webtension.core.types import FloatArray
from webtension.errors import ParameterError, SimulationDivergedError
from webtension.sim import physics as ph
from webtension.sim.guards import SpanWatch
from webtension.sim.line import CompiledLine, Line
from webtension.sim.loop import (
    METHODS,
    ST_BAD_COMMAND,
    ST_NAN,
    ST_OK,
    LoopConfig,
    LoopState,
    Recording,
    hold_step,
    new_state,
    run_kernel,
)
from webtension.sim.result import SimEvent, SimResult, SimulationWarning
from webtension.sim.stability import amplification, check_step, jacobian

__all__ = ["MAX_DEFAULT_RECORDS", "RecordSink", "SimOptions", "amplification", "check_step",
           "hold_step", "jacobian", "loop_config", "select_columns", "simulate"]

#: Runaway limit of a line without ``[line] max_tension``, as a multiple of its largest
#: operating span tension: far above any tension a working line reaches, and low enough to
#: stop a diverging run long before its numbers overflow.
RUNAWAY_FACTOR = 50.0

#: The default recording keeps at most this many samples (every 1 ms, coarser for long runs).
MAX_DEFAULT_RECORDS = 200_000
#: Limits of a run, checked before anything is allocated: the plant step (s), the simulated
#: time (s), the number of plant steps and the memory for records and noise (bytes).
MIN_DT, MAX_DT = 1e-7, 1.0
MAX_DURATION = 1e7
MAX_STEPS = 10**10
MAX_BYTES = 4e9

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
    on_divergence : {"raise", "warn", "flag"}
        Raise, warn and return the truncated result, or return it silently (see the module's
        divergence policy; :data:`webtension.core.results.ON_DIVERGENCE`).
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
        if self.dt is not None and not (isinstance(self.dt, int | float)
                                        and MIN_DT <= self.dt <= MAX_DT):
            raise ParameterError("dt", self.dt, f"a step in [{MIN_DT:g}, {MAX_DT:g}] s")
        if self.method not in METHODS:
            raise ParameterError("method", self.method, f"one of {list(METHODS)}")
        if self.record_every is not None and (
                not isinstance(self.record_every, int) or isinstance(self.record_every, bool)
                or not 1 <= self.record_every <= MAX_STEPS):
            raise ParameterError("record_every", self.record_every,
                                 f"an integer in [1, {MAX_STEPS:.0e}]")
        if not (isinstance(self.switch_on_time, int | float)
                and 0 <= self.switch_on_time <= MAX_DURATION):
            raise ParameterError("switch_on_time", self.switch_on_time,
                                 f"in [0, {MAX_DURATION:g}] s")
        check_on_divergence(self.on_divergence)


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
    if not (isinstance(duration, int | float) and 0 < duration <= MAX_DURATION):
        raise ParameterError("duration", duration, f"a time in (0, {MAX_DURATION:g}] s")
    plant = line.compile()
    dt = opts.dt if opts.dt is not None else line.settings.dt
    try:
        check_step(plant, dt, opts.method)
    except ParameterError as exc:
        if opts.dt is not None:
            raise
        # The step came from the line file: blame its [line] dt key, not an anonymous "dt".
        raise ParameterError("dt", exc.value, exc.allowed,
                             f"{line.path or line.settings.name} [line] dt") from None
    n_steps = int(round(duration / dt))
    if n_steps < 1:
        raise ParameterError("duration", duration, f">= one step ({dt:g} s)")
    if n_steps > MAX_STEPS:
        raise ParameterError("duration", duration, f"at most {MAX_STEPS:.0e} plant steps of "
                             f"dt = {dt:g} s, i.e. <= {MAX_STEPS * dt:g} s")
    for sp in line.events:
        if sp.time >= duration:
            raise ParameterError("time", sp.time, f"a time before the run's end "
                                 f"({duration:g} s)", sp.source or line.path or line.name)
    kernel = _kernel_of(controller)
    if controller is not None and line.control is None:
        raise ParameterError("controller", type(controller).__name__,
                             "used with a line that has a [control] table")
    if HAVE_NUMBA and not hasattr(kernel.step, "py_func"):
        raise ParameterError("controller", getattr(kernel.step, "__name__", kernel.step),
                             "a step function compiled with webtension._jit.njit")
    cfg = loop_config(line, plant, opts, n_steps,
                      kernel.sample_period if controller is not None else None)
    columns, keep = select_columns(*_columns(plant, line), opts.signals)
    chunk = cfg.rec_every * max(1, 20000 // cfg.rec_every)
    # a sink takes the records chunk by chunk: room for one chunk, or for the whole run when
    # it is shorter (a 1 s run's buffer of a full chunk, ~30 MB, cost ~70 ms to fill)
    capacity = (n_steps - 1) // cfg.rec_every + 1
    if sink is not None:
        capacity = min(capacity, chunk // cfg.rec_every)
    needed = 8.0 * (n_steps // cfg.ctrl_every + 2 + capacity * (1 + len(keep)))
    if needed > MAX_BYTES:  # refuse before allocating, naming what to change
        raise ParameterError("record_every" if opts.record_every else "duration",
                             opts.record_every or duration,
                             f"a run that fits in {MAX_BYTES / 1e9:g} GB of records "
                             f"(this one needs {needed / 1e9:.3g} GB): record less often or "
                             "simulate less time")
    noise = np.random.default_rng(opts.seed).standard_normal(n_steps // cfg.ctrl_every + 2)
    profile = np.zeros((0, 2)) if opts.speed_profile is None else np.asarray(opts.speed_profile)
    state = new_state(plant.tables, plant.x0, plant.u0, kernel.initial_state, kernel.params,
                      noise, profile)
    recording = Recording(rec=np.empty((1 + len(keep), capacity)),
                          keep=np.array([0, *keep], dtype=np.int64))
    if sink is not None:
        sink.begin(columns)
    watch = SpanWatch(line, plant, recording.keep)  # spans watched at run time (guards)
    k_rec, n_records, loop_time, short = _run_chunks(
        plant, cfg, state, kernel, recording, n_steps, chunk, sink,
        _Progress(opts.progress, n_steps, duration), watch)
    diverged = (_divergence(plant, line, cfg, state.status, opts) if short is None
                else watch.event(short, opts.on_divergence))
    events = _events(plant, state.first_event)
    if events:
        text = "; ".join(e.message for e in events[:4])
        if opts.strict:
            first = events[0]
            raise SimulationDivergedError(first.message, time=first.time,
                                          element=first.element)
        warnings.warn(text + (" ..." if len(events) > 4 else ""), SimulationWarning,
                      stacklevel=2)
    status = state.status
    simulated = (float(status[1]) if status[0] != ST_OK else float(n_steps)) * cfg.dt
    if short is not None:  # stopped by the span watch: simulated up to its first short record
        simulated = short[0]
    # the splices are what the line file asked for, reported without a warning
    events = sorted(events + _splice_events(line, plant, state.first_event, simulated),
                    key=lambda e: e.time)
    return SimResult(line_name=line.name, time=recording.rec[0, :k_rec], columns=columns,
                     data=recording.rec[1:, :k_rec].T,  # (records, columns), columns contiguous
                     events=tuple(events), diverged=diverged, wall_time=loop_time, dt=cfg.dt,
                     simulated_time=simulated, n_records=n_records)


def loop_config(line: Line, plant: CompiledLine, opts: SimOptions, n_steps: int,
                sample_period: float | None = None) -> LoopConfig:
    """The :class:`~webtension.sim.loop.LoopConfig` of a run of ``n_steps`` of ``line``.

    Parameters
    ----------
    line : Line
        The line.
    plant : CompiledLine
        Its compiled form.
    opts : SimOptions
        Step, recording, switch-on time, reference, speed profile.
    n_steps : int
        Steps of the run (the default recording keeps at most ``MAX_DEFAULT_RECORDS``).
    sample_period : float, optional
        The controller's sample period, s (None: the line's ``[control] sample_period``, or
        every step without a ``[control]`` table); a whole multiple of the step.

    Returns
    -------
    LoopConfig
    """
    spec = line.control
    dt = opts.dt if opts.dt is not None else line.settings.dt
    period = sample_period if sample_period is not None else (
        spec.sample_period if spec is not None else dt)
    ctrl_every = max(1, int(round(period / dt)))
    if sample_period is not None and abs(ctrl_every * dt - period) > 1e-9 * period:
        raise ParameterError("sample_period", period,
                             f"a whole multiple of the plant step dt = {dt:g} s")
    record_every = opts.record_every or max(1, int(round(1e-3 / dt)),
                                            -(-n_steps // MAX_DEFAULT_RECORDS))
    max_t = line.settings.max_tension
    tensions = [line.span_tension(i) for i in range(len(line.spans))]
    master = next(i for i, e in enumerate(line.elements) if e.drive and e.drive.master)
    wiring = {"sensor_state": -1, "command_input": -1, "position_state": -1,
              "reference": 0.0, "noise_rms": 0.0, "resolution": 0.0}
    if spec is not None:
        lc = plant.load_cell_names.index(spec.sensor)
        wiring["sensor_state"] = int(plant.tables.ilc[lc, ph.ILC_STATE])
        wiring["noise_rms"] = float(plant.tables.plc[lc, ph.PLC_NOISE])
        wiring["resolution"] = float(plant.tables.plc[lc, ph.PLC_RES])
        wiring["reference"] = float(spec.reference if opts.reference is None
                                    else opts.reference)
        if line.element(spec.actuator).dancer is not None:
            wiring["command_input"] = plant.input_index(f"{spec.actuator}.velocity_cmd_m_s")
            wiring["position_state"] = plant.index(f"{spec.actuator}.position_m")
        else:
            wiring["command_input"] = plant.input_index(f"{spec.actuator}.speed_trim_m_s")
        if spec.dancer is not None:
            wiring["position_state"] = plant.index(f"{spec.dancer}.position_m")
    profile_input = -1 if opts.speed_profile is None else plant.input_index(
        f"{line.elements[master].name}.speed_trim_m_s")
    return LoopConfig(
        sensor_state=int(wiring["sensor_state"]), command_input=int(wiring["command_input"]),
        position_state=int(wiring["position_state"]), master=master,
        switch_step=min(n_steps + 1, int(math.ceil(opts.switch_on_time / dt - 1e-9))),
        ctrl_every=ctrl_every,
        rec_every=record_every, method=METHODS[opts.method], profile_input=profile_input,
        t0=0.0, dt=float(dt), reference=float(wiring["reference"]), feedforward=0.0,
        noise_rms=float(wiring["noise_rms"]), resolution=float(wiring["resolution"]),
        max_tension=float(max_t if math.isfinite(max_t) else RUNAWAY_FACTOR * max(tensions)),
        line_speed=float(line.settings.speed))


def _run_chunks(plant: CompiledLine, cfg: LoopConfig, state: LoopState,
                kernel: ControllerKernel, recording: Recording, n_steps: int, chunk: int,
                sink: RecordSink | None, progress: _Progress, watch: SpanWatch
                ) -> tuple[int, int, float, tuple[float, str, float, int] | None]:
    """Run the compiled loop chunk by chunk; returns (records held, records made, loop s,
    the span the watch stopped the run on or None)."""
    k_rec = n_records = 0
    step = 0
    t_start = _time.perf_counter()
    loop_time = 0.0
    short = None
    while step < n_steps and state.status[0] == ST_OK and short is None:
        check_interrupt()  # a Ctrl-C whose KeyboardInterrupt was lost: stop at a chunk
        count = min(chunk, n_steps - step)
        t0 = _time.perf_counter()
        k_first = k_rec
        k_rec = run_kernel(plant.tables, cfg, state, kernel.step, recording, step, count,
                           k_rec)
        loop_time += _time.perf_counter() - t0
        step += count
        # Per-chunk guard (sim.guards.SpanWatch): a span at or below its minimum length
        # stops the run as diverged; the records from that moment on are dropped.
        t_end = (state.status[1] if state.status[0] != ST_OK else step) * cfg.dt
        short = watch.check(state.x, recording.rec, k_first, k_rec, float(t_end))
        if short is not None:
            k_rec = short[3]
        if sink is not None:
            sink.write(recording.rec[0, :k_rec], recording.rec[1:, :k_rec])
            n_records += k_rec
            k_rec = 0
        progress.advance(count, _time.perf_counter() - t_start)
    progress.close()
    return k_rec, n_records + k_rec, loop_time, short


def _divergence(plant: CompiledLine, line: Line, cfg: LoopConfig, status: np.ndarray,
                opts: SimOptions) -> SimEvent | None:
    """The fatal event the loop stopped on (raised or warned per ``on_divergence``)."""
    if status[0] == ST_OK:
        return None
    t_fail = float(status[1]) * cfg.dt
    if status[0] == ST_NAN:
        who = plant.state_owner[int(status[2])]
        msg = f"state {plant.state_names[int(status[2])]} is not finite"
        event = SimEvent(t_fail, who, EventKind.NAN, msg)
    elif status[0] == ST_BAD_COMMAND:
        who = line.control.actuator if line.control is not None else "controller"
        msg = "the controller's command is not finite (NaN or inf)"
        event = SimEvent(t_fail, who, EventKind.NAN, msg)
    else:
        who = plant.span_names[int(status[2])]
        msg = (f"tension above the runaway limit {cfg.max_tension:g} N "
               f"(set [line] max_tension to change it)")
        event = SimEvent(t_fail, who, EventKind.RUNAWAY_TENSION, msg)
    if opts.on_divergence == "raise":
        raise SimulationDivergedError(msg, time=t_fail, element=who)
    if opts.on_divergence == "warn":
        warnings.warn(f"t = {t_fail:.6g} s, {who}: {msg}; result truncated",
                      SimulationWarning, stacklevel=3)
    return event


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
    if line.control is not None:  # no loop, no measurement: no all-NaN columns in the file
        names += ["control.measurement_N", "control.command_m_s", "control.flags"]
        keep += [base, base + 1, base + 2]
    for i, s in enumerate(plant.span_names):
        names.append(f"{s}.slack")
        keep.append(base + 3 + i)
    for e_idx in plant.dancer_elements:
        names.append(f"{plant.element_names[e_idx]}.end_stop")
        keep.append(base + 3 + n_sp + e_idx)
    return tuple(names), keep


def select_columns(names: tuple[str, ...], keep: list[int], patterns: tuple[str, ...] | None
                   ) -> tuple[tuple[str, ...], list[int]]:
    """The columns named by ``patterns`` (names or globs), in the patterns' order.

    Parameters
    ----------
    names : tuple of str
        Every column.
    keep : list of int
        What to keep of each column (returned for the chosen ones).
    patterns : tuple of str or None
        Names or :mod:`fnmatch` globs (None: every column).

    Returns
    -------
    names, keep
        The chosen columns and theirs ``keep`` entries.

    Examples
    --------
    >>> select_columns(("a.x", "b.x", "b.y"), [1, 2, 3], ("b.*",))
    (('b.x', 'b.y'), [2, 3])
    """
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
            events.append(SimEvent(float(first_event[i]), s, EventKind.SLACK,
                                   f"t = {first_event[i]:.6g} s, {s}: web slack (tension 0)"))
    for e_idx in plant.dancer_elements:
        tf = first_event[n_sp + e_idx]
        if not math.isnan(tf):
            name = plant.element_names[e_idx]
            events.append(SimEvent(float(tf), name, EventKind.END_STOP,
                                   f"t = {tf:.6g} s, {name}: dancer on its end stop"))
    n_el = len(plant.element_names)
    for e_idx, name in enumerate(plant.element_names):
        tf = first_event[2 * n_sp + n_el + e_idx]
        if not math.isnan(tf):
            events.append(SimEvent(float(tf), name, EventKind.SLIP,
                                   f"t = {tf:.6g} s, {name}: web slipping on the roller "
                                   "(capstan limit)"))
    return sorted(events, key=lambda e: e.time)


def _splice_events(line: Line, plant: CompiledLine, first_event: FloatArray,
                   simulated: float) -> list[SimEvent]:
    """The splice (at the unwind) and the arrival of its front in each span."""
    out: list[SimEvent] = []
    n_sp, n_el = len(plant.span_names), len(plant.element_names)
    for sp in line.events:
        if sp.time > simulated:
            continue
        unwind = plant.element_names[0]
        kind = "flying splice" if sp.flying else "splice"
        out.append(SimEvent(sp.time, unwind, EventKind.SPLICE,
                            f"t = {sp.time:.6g} s, {unwind}: {kind} (new web EA "
                            f"{sp.ea:.6g} N, thickness {sp.thickness:.6g} m)"))
        for i, s in enumerate(plant.span_names):
            tf = first_event[n_sp + n_el + i]
            if not math.isnan(tf):
                out.append(SimEvent(float(tf), s, EventKind.SPLICE_ARRIVAL,
                                    f"t = {tf:.6g} s, {s}: the splice enters the span"))
    return out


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
