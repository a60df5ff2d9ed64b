"""The controller contract shared by every controller and by the simulator's compiled loop.

A controller is written once, as a *kernel*: a pure function

    ``command = step(state, params, signals)``

over float64 arrays, in the subset of Python that numba compiles. ``state`` is mutated in place;
``params`` is read only; ``signals`` holds the inputs of this sample at the fixed indices below.
The simulator calls the kernel inside its compiled loop (one specialisation per kernel); the
Python object calls the very same function, so there is one implementation of each law.

Conventions
-----------
- ``state[0]`` is the status word: a bitwise OR of the ``FLAG_*`` values, set by the kernel at
  each sample (cleared when the condition ends). The simulator logs it as a column.
- ``error = reference - measurement``.
- A NaN measurement (load-cell dropout) must hold the last command and set ``FLAG_DROPOUT``.
- Before ``signals[ENABLED]`` becomes 1.0 the controller outputs ``signals[FEEDFORWARD]`` and
  tracks so that switching on is bumpless.

Examples
--------
>>> from webtension.control.pi import PaperPI
>>> pi = PaperPI(kp=2.0, ki=10.0, sample_period=0.01)
>>> [round(pi.step(measurement=0.0, reference=1.0), 3) for _ in range(3)]
[2.1, 2.2, 2.3]
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from webtension._jit import python_function

FloatArray = NDArray[np.float64]
KernelStep = Callable[[FloatArray, FloatArray, FloatArray], float]

# Indices into ``signals``.
MEASUREMENT = 0  #: measured tension (load cell), N; NaN on dropout
REFERENCE = 1  #: reference tension, N
FEEDFORWARD = 2  #: feedforward command added to the output (same unit as the command)
LINE_SPEED = 3  #: measured line speed, m/s
TIME = 4  #: time of this sample, s
DANCER_POSITION = 5  #: measured dancer position, m
ENABLED = 6  #: 1.0 when the controller is switched on, 0.0 before
N_SIGNALS = 7

# Bits of the status word ``state[0]``.
FLAG_DROPOUT = 1  #: the measurement was NaN or stale; the last command is held
FLAG_SATURATED = 2  #: the output was clipped at a limit
FLAG_UNSTABLE = 4  #: the controller detected divergence (e.g. an RLS blow-up)
FLAG_WEB_BREAK = 8  #: a web-break condition was detected


@dataclass(frozen=True)
class ControllerKernel:
    """What the simulator's compiled loop runs for one controller.

    Attributes
    ----------
    step : callable
        ``step(state, params, signals) -> command``; compiled with :func:`webtension._jit.njit`.
    params : ndarray
        Read-only parameters (gains, limits, sample period...).
    initial_state : ndarray
        State at reset; ``initial_state[0]`` is the status word (0.0).
    sample_period : float
        Controller sample period T_s, s.
    """

    step: KernelStep
    params: FloatArray
    initial_state: FloatArray
    sample_period: float


@runtime_checkable
class Controller(Protocol):
    """What every controller offers."""

    sample_period: float

    def reset(self) -> None: ...

    def step(self, measurement: float, reference: float, feedforward: float = 0.0,
             **signals: float) -> float: ...

    def kernel(self) -> ControllerKernel: ...


class KernelController:
    """Base class: a Python object around a :class:`ControllerKernel`.

    Subclasses implement :meth:`kernel`; ``step`` and ``reset`` come from here and call the
    kernel's pure-Python function on the object's own state.
    """

    sample_period: float

    def __init__(self) -> None:
        self._kernel = self.kernel()
        self._step = python_function(self._kernel.step)
        self._signals = np.zeros(N_SIGNALS)
        self._state = self._kernel.initial_state.copy()
        self._time = 0.0
        self.reset()

    def kernel(self) -> ControllerKernel:  # pragma: no cover - abstract
        raise TypeError(f"{type(self).__name__} must implement kernel()")

    def reset(self) -> None:
        """Return to the initial state (integrators zero, time zero)."""
        self._state[:] = self._kernel.initial_state
        self._time = 0.0

    @property
    def state(self) -> FloatArray:
        """A copy of the kernel state (``state[0]`` is the status word)."""
        return self._state.copy()

    @property
    def flags(self) -> int:
        """The status word of the last sample (``FLAG_*`` bits)."""
        return int(self._state[0])

    def step(self, measurement: float, reference: float, feedforward: float = 0.0,
             **signals: float) -> float:
        """Advance one sample and return the command.

        Parameters
        ----------
        measurement, reference : float
            Measured and reference tension, N (``measurement`` may be NaN: dropout).
        feedforward : float
            Added to the output.
        **signals
            Optional ``line_speed`` (m/s), ``dancer_position`` (m), ``enabled`` (0 or 1,
            default 1), ``time`` (s, default advanced by the sample period).
        """
        sig = self._signals
        sig[MEASUREMENT] = measurement
        sig[REFERENCE] = reference
        sig[FEEDFORWARD] = feedforward
        sig[LINE_SPEED] = signals.pop("line_speed", 0.0)
        sig[DANCER_POSITION] = signals.pop("dancer_position", 0.0)
        sig[ENABLED] = signals.pop("enabled", 1.0)
        sig[TIME] = signals.pop("time", self._time)
        if signals:
            raise TypeError(f"unknown signals: {sorted(signals)}")
        command = float(self._step(self._state, self._kernel.params, sig))
        self._time = sig[TIME] + self.sample_period
        return command


def check_sample_period(value: float) -> float:
    """Validate a sample period.

    Parameters
    ----------
    value : float
        Sample period, s; must be finite and > 0.
    """
    from webtension.errors import ParameterError

    if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
        raise ParameterError("sample_period", value, "a finite number of seconds > 0")
    return float(value)
