"""The nonlinear line advanced in chunks, with its state kept and its setpoints changeable.

:func:`webtension.sim.simulate` runs a line over a whole duration. A live server (an OPC UA
line, a hardware-in-the-loop rig) needs the same line advanced a few milliseconds at a time,
with the line speed, the tension reference, the controller's enable, its gains or an external
command changed between chunks. :class:`LineStepper` does that with the very same compiled
loop (:func:`webtension.sim.loop.run_kernel`): the plant state, the inputs, the controller
state and the first-event times are arrays that persist between calls, and each call starts a
fresh local step count at 0 (the plant's right-hand side does not depend on absolute time, and
every chunk is a whole number of controller samples, so the sampling phase is kept). The
load-cell noise is drawn chunk by chunk from one seeded generator, so a chunked run without
setpoint changes reproduces :func:`~webtension.sim.simulate` with the same seed exactly.

Line-speed changes ramp at a stated acceleration through the engine's speed-profile input
(every speed drive scales with the line speed, the draws are kept), as a line's drives do.

Examples
--------
>>> from webtension.sim import load_line
>>> from webtension.sim.stepper import LineStepper
>>> stepper = LineStepper(load_line("osu"))
>>> stepper.advance(0.05)
>>> round(stepper.time, 3)
0.05
>>> round(stepper.value("span6.tension_N"), 1)
36.5
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from webtension.core.contract import ControllerKernel, as_controller_kernel
from webtension.core.types import FloatArray
from webtension.errors import ParameterError, SimulationDivergedError
from webtension.sim import engine as en
from webtension.sim.line import Line
from webtension.sim.loop import (
    METHODS,
    ST_BAD_COMMAND,
    ST_NAN,
    ST_OK,
    Recording,
    new_state,
    run_kernel,
)

__all__ = ["LineStepper", "StepperOptions"]

#: Switch-on step that is never reached: the controller stays disabled (tracking).
_NEVER = np.iinfo(np.int64).max // 4


@dataclass(frozen=True)
class StepperOptions:
    """Options of :class:`LineStepper`.

    Parameters
    ----------
    dt : float or None
        Plant step, s (None: the line's ``[line] dt``).
    method : str
        ``"rk4"`` or ``"euler"``.
    seed : int
        Seed of the load-cell noise.
    acceleration : float
        Rate at which a new line-speed setpoint is approached, m/s².
    enabled : bool
        Whether the controller starts enabled.
    external : bool
        The controlled actuator takes :attr:`LineStepper.external_command` instead of the
        built-in controller's output.
    """

    dt: float | None = None
    method: str = "rk4"
    seed: int = 0
    acceleration: float = 0.25
    enabled: bool = True
    external: bool = False

    def __post_init__(self) -> None:
        if self.dt is not None and not (math.isfinite(self.dt) and self.dt > 0):
            raise ParameterError("dt", self.dt, "a finite step > 0 s")
        if self.method not in METHODS:
            raise ParameterError("method", self.method, f"one of {list(METHODS)}")
        if not (math.isfinite(self.acceleration) and self.acceleration > 0):
            raise ParameterError("acceleration", self.acceleration, "a finite rate > 0 m/s^2")


class LineStepper:
    """A line that advances chunk by chunk (see the module's description).

    Parameters
    ----------
    line : Line
        The line.
    controller : ControllerKernel or object with ``kernel()``, optional
        Outer controller on the line's ``[control]`` loop.
    options : StepperOptions, optional
        Step, seed, acceleration, enable, external mode.

    Raises
    ------
    SimulationDivergedError
        From :meth:`advance` when the line diverges (NaN state, runaway tension); the
        stepper's :attr:`diverged` is set and it refuses to advance further.
    """

    def __init__(self, line: Line, controller: Any = None, *,
                 options: StepperOptions | None = None) -> None:
        opts = options or StepperOptions()
        self.line = line
        self.options = opts
        if line.events:  # each chunk runs on its own clock from 0: a splice has no time here
            raise ParameterError("event", line.events[0].source or line.name,
                                 "a line without [[event]] splices (the stepper does not "
                                 "model them; use simulate)")
        self.plant = plant = line.compile()
        self.dt = dt = opts.dt if opts.dt is not None else line.settings.dt
        en.check_step(plant, dt, opts.method)
        spec = line.control
        if controller is not None and spec is None:
            raise ParameterError("controller", type(controller).__name__,
                                 "used with a line that has a [control] table")
        if opts.external and spec is None:
            raise ParameterError("external", True, "used with a line that has a [control] table")
        if controller is None or opts.external:  # the engine's hold step: the feedforward
            kernel = ControllerKernel(step=en.hold_step, params=np.zeros(1),
                                      initial_state=np.zeros(1), sample_period=0.0)
        else:
            kernel = as_controller_kernel(controller)
        period = kernel.sample_period if kernel.sample_period > 0 else (
            spec.sample_period if spec is not None else dt)
        self.ctrl_every = max(1, int(round(period / dt)))
        if controller is not None and abs(self.ctrl_every * dt - period) > 1e-9 * period:
            raise ParameterError("sample_period", period,
                                 f"a whole multiple of the plant step dt = {dt:g} s")
        self.kernel = kernel
        if en.HAVE_NUMBA and not hasattr(kernel.step, "py_func"):
            raise ParameterError("controller", getattr(kernel.step, "__name__", kernel.step),
                                 "a step function compiled with webtension._jit.njit")
        master = next(i for i, e in enumerate(line.elements) if e.drive and e.drive.master)
        cfg = en.loop_config(line, plant, en.SimOptions(dt=dt, method=opts.method), 1)
        self._cfg = cfg._replace(
            ctrl_every=self.ctrl_every, rec_every=1, switch_step=0 if opts.enabled else _NEVER,
            profile_input=plant.input_index(f"{line.elements[master].name}.speed_trim_m_s"))
        self.command_input = self._cfg.command_input
        self._rng = np.random.default_rng(opts.seed)
        self._state = new_state(plant.tables, plant.x0, plant.u0, kernel.initial_state,
                                kernel.params, np.zeros(1), np.zeros((1, 2)))
        self.x, self.u = self._state.x, self._state.u
        self.c_state, self.c_params = self._state.c_state, self._state.c_params
        self.first_event = self._state.first_event
        self._recording = Recording(rec=np.zeros((1, 0)), keep=np.zeros(1, dtype=np.int64))
        self.steps = 0
        #: line-speed ramp: (t_start, v_start, t_end, v_end), line time s and m/s
        v0 = line.settings.speed
        self._ramp = (0.0, v0, 0.0, v0)
        self.external_command = 0.0
        self.diverged: str | None = None
        self._aux: FloatArray | None = None
        self._aux_index = {n: i for i, n in enumerate(plant.aux_names)}
        self._state_index = {n: i for i, n in enumerate(plant.state_names)}

    # ------------------------------------------------------------------ setpoints
    @property
    def time(self) -> float:
        """Simulated line time, s."""
        return self.steps * self.dt

    @property
    def runaway_tension(self) -> float:
        """The line's runaway limit, N: a span above it stops the line (``[line]
        max_tension``, else ``webtension.sim.engine.RUNAWAY_FACTOR`` x the largest operating
        tension)."""
        return self._cfg.max_tension

    @property
    def reference(self) -> float:
        """Tension reference of the controller, N."""
        return self._cfg.reference

    @reference.setter
    def reference(self, value: float) -> None:
        self._cfg = self._cfg._replace(reference=float(value))

    @property
    def enabled(self) -> bool:
        """Whether the controller is switched on (switching on is bumpless)."""
        return self._cfg.switch_step == 0

    @enabled.setter
    def enabled(self, value: bool) -> None:
        self._cfg = self._cfg._replace(switch_step=0 if value else _NEVER)

    def line_speed_at(self, t: float) -> float:
        """Line-speed setpoint (after the ramp) at line time ``t``, m/s.

        Parameters
        ----------
        t : float
            Line time, s.
        """
        t0, v0, t1, v1 = self._ramp
        if t <= t0:
            return v0
        if t >= t1:
            return v1
        return v0 + (t - t0) / (t1 - t0) * (v1 - v0)

    @property
    def speed_target(self) -> float:
        """The line-speed setpoint being approached, m/s."""
        return self._ramp[3]

    def set_line_speed(self, speed: float, *, at: float | None = None,
                       acceleration: float | None = None) -> None:
        """Ramp the line speed to ``speed`` (m/s) from line time ``at`` (default: now).

        Parameters
        ----------
        speed : float
            New line speed, m/s (> 0).
        at : float, optional
            Line time at which the ramp starts, s (default: :attr:`time`).
        acceleration : float, optional
            Ramp rate, m/s² (default: the options' acceleration).
        """
        if not (math.isfinite(speed) and speed > 0):
            raise ParameterError("line speed", speed, "a finite speed > 0 m/s")
        start = self.time if at is None else float(at)
        rate = self.options.acceleration if acceleration is None else acceleration
        v_start = self.line_speed_at(start)
        self._ramp = (start, v_start, start + abs(speed - v_start) / rate, float(speed))

    def set_controller_params(self, params: FloatArray) -> None:
        """Replace the controller's parameters (same layout; its state is kept).

        Parameters
        ----------
        params : ndarray
            New parameter vector of the controller kernel.
        """
        new = np.asarray(params, dtype=float)
        if new.shape != self.c_params.shape:
            raise ParameterError("params", new.shape, f"shape {self.c_params.shape}")
        self.c_params[:] = new

    # ------------------------------------------------------------------ running
    def advance(self, duration: float) -> None:
        """Advance the line by ``duration`` seconds (rounded to whole controller samples).

        Parameters
        ----------
        duration : float
            Line time to advance, s (>= 0).
        """
        if self.diverged is not None:
            raise SimulationDivergedError(self.diverged, time=self.time, element="line")
        if not (math.isfinite(duration) and duration >= 0):
            raise ParameterError("duration", duration, "a finite time >= 0 s")
        samples = int(round(duration / (self.dt * self.ctrl_every)))
        if samples == 0:
            return
        count = samples * self.ctrl_every
        t_now = self.time
        t0, v0, t1, v1 = self._ramp
        if t1 > t_now and t1 > t0:
            profile = np.array([[t0 - t_now, v0], [t1 - t_now, v1]])
        else:
            profile = np.array([[0.0, v1]])
        cfg = self._cfg._replace(feedforward=self.external_command if self.options.external
                                 and self.enabled else 0.0)
        state = self._state._replace(noise=self._rng.standard_normal(samples), profile=profile)
        status = state.status
        unseen = np.isnan(self.first_event)
        run_kernel(self.plant.tables, cfg, state, self.kernel.step, self._recording, 0, count, 0)
        self._aux = None
        self.first_event[unseen] += t_now  # the kernel wrote local times
        if status[0] != ST_OK:
            at = t_now + float(status[1]) * self.dt
            self.steps += int(status[1])
            if status[0] == ST_NAN:
                msg = f"state {self.plant.state_names[int(status[2])]} is not finite"
            elif status[0] == ST_BAD_COMMAND:
                msg = "the controller's command is not finite (NaN or inf)"
            else:
                msg = f"{self.plant.span_names[int(status[2])]}: tension above the runaway limit"
            self.diverged = f"t = {at:.6g} s: {msg}"
            raise SimulationDivergedError(self.diverged, time=at, element="line")
        self.steps += count

    def snapshot(self) -> dict[str, FloatArray]:
        """Copies of the plant state, the inputs, the controller state and the first events.

        Returns
        -------
        dict of ndarray
            ``x``, ``u``, ``c_state``, ``first_event``; :meth:`restore` puts them back.
        """
        return {"x": self.x.copy(), "u": self.u.copy(), "c_state": self.c_state.copy(),
                "first_event": self.first_event.copy()}

    def restore(self, snapshot: dict[str, FloatArray]) -> None:
        """Put a :meth:`snapshot` back and clear a divergence (the line time runs on).

        Parameters
        ----------
        snapshot : dict of ndarray
            What :meth:`snapshot` returned (of this stepper).
        """
        for name in ("x", "u", "c_state", "first_event"):
            getattr(self, name)[:] = snapshot[name]
        self._state.status[:] = ST_OK
        self.diverged = None
        self._aux = None

    # ------------------------------------------------------------------ reading
    @property
    def aux(self) -> FloatArray:
        """The line's outputs (tensions, speeds, ... as ``plant.aux_names``) now."""
        if self._aux is None:
            self._aux = self.plant.rhs(self.time, self.x, self.u)[1]
        return self._aux

    @property
    def command(self) -> float:
        """The command held on the controlled actuator (m/s), 0 without a control loop."""
        return float(self.u[self.command_input]) if self.command_input >= 0 else 0.0

    @property
    def flags(self) -> int:
        """The controller's status word (``FLAG_*`` bits of :mod:`webtension.control.base`)."""
        return int(self.c_state[0])

    def value(self, name: str) -> float:
        """The present value of an output (``plant.aux_names``) or a state by name.

        Parameters
        ----------
        name : str
            ``"<span>.tension_N"``, ``"<element>.speed_m_s"``, ``"<dancer>.position_m"``,
            ``"<load cell>.filtered_N"``, ...
        """
        if name in self._aux_index:
            return float(self.aux[self._aux_index[name]])
        if name in self._state_index:
            return float(self.x[self._state_index[name]])
        raise ParameterError("name", name, "an output or state name of the line")

    def events(self) -> list[tuple[float, str]]:
        """``(first time, span or element)`` of every slack span, end-stop contact and
        slipping roller so far."""
        spans, elements = list(self.plant.span_names), list(self.plant.element_names)
        names = spans + elements + spans + elements  # slack, end stop, (splice), slip
        return [(float(t), names[i]) for i, t in enumerate(self.first_event) if not np.isnan(t)]
