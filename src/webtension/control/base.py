"""The controller contract (re-exported from :mod:`webtension.core.contract`) and the base class
of every controller, :class:`KernelController`.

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

from typing import ClassVar

import numpy as np

from webtension._jit import python_function
from webtension.control.capabilities import Capabilities

# The contract itself lives in the core layer (the simulators need it without the controllers);
# it is re-exported here so that a controller module finds everything it implements in one place.
from webtension.core.contract import (
    DANCER_POSITION,
    ENABLED,
    FEEDFORWARD,
    FLAG_DROPOUT,
    FLAG_SATURATED,
    FLAG_UNSTABLE,
    FLAG_WEB_BREAK,
    LINE_SPEED,
    MEASUREMENT,
    N_SIGNALS,
    REFERENCE,
    TIME,
    Controller,
    ControllerKernel,
    KernelStep,
    check_sample_period,
)
from webtension.core.types import FloatArray

__all__ = [
    "DANCER_POSITION",
    "ENABLED",
    "FEEDFORWARD",
    "FLAG_DROPOUT",
    "FLAG_SATURATED",
    "FLAG_UNSTABLE",
    "FLAG_WEB_BREAK",
    "LINE_SPEED",
    "MEASUREMENT",
    "N_SIGNALS",
    "REFERENCE",
    "TIME",
    "Controller",
    "ControllerKernel",
    "FloatArray",
    "KernelController",
    "KernelStep",
    "check_sample_period",
]


class KernelController:
    """Base class: a Python object around a :class:`ControllerKernel`.

    Subclasses implement :meth:`kernel`; ``step`` and ``reset`` come from here and call the
    kernel's pure-Python function on the object's own state.
    """

    sample_period: float

    #: What the law is (see :mod:`webtension.control.capabilities`); each class declares its
    #: own. The default: no disturbance option, no linear part, an active dancer's law,
    #: no PLC block.
    CAPABILITIES: ClassVar[Capabilities] = Capabilities()

    def __init__(self) -> None:
        self._kernel = self.kernel()
        self._step = python_function(self._kernel.step)
        self._signals = np.zeros(N_SIGNALS)
        self._state = self._kernel.initial_state.copy()
        self._time = 0.0
        self.reset()

    def kernel(self) -> ControllerKernel:  # pragma: no cover - abstract
        """The compiled step, its parameters and initial state that the simulators run.

        Returns
        -------
        ControllerKernel
            ``step(state, params, signals)`` with this controller's parameter vector.
        """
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
        **signals : float
            Optional ``line_speed`` (m/s), ``dancer_position`` (m), ``enabled`` (0 or 1,
            default 1), ``time`` (s, default advanced by the sample period).

        Returns
        -------
        float
            The command of this sample (the actuator's unit: N, m/s or m).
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
