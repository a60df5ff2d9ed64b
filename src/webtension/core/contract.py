"""The controller contract shared by every controller and by the simulators' compiled loops.

A controller is written once, as a *kernel*: a pure function

    ``command = step(state, params, signals)``

over float64 arrays, in the subset of Python that numba compiles. ``state`` is mutated in place;
``params`` is read only; ``signals`` holds the inputs of this sample at the fixed indices below.
The simulator calls the kernel inside its compiled loop (one specialisation per kernel); the
Python object calls the very same function, so there is one implementation of each law.

This module is the whole of what a simulator needs to know about controllers: it lives in the
core layer so that :mod:`webtension.sim` runs any controller without importing
:mod:`webtension.control`. The controllers themselves and their base class
(:class:`webtension.control.base.KernelController`) live in the control layer.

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
>>> kernel = as_controller_kernel(PaperPI(kp=2.0, ki=10.0, sample_period=0.01))
>>> kernel.sample_period, kernel.params.tolist()[:3]
(0.01, [2.0, 10.0, 0.01])
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol, TypeAlias, runtime_checkable

from webtension.core.types import FloatArray
from webtension.errors import ParameterError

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
    "ControllerLike",
    "KernelStep",
    "as_controller_kernel",
    "check_sample_period",
]

#: ``step(state, params, signals) -> command``, compiled with :func:`webtension._jit.njit`.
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
    """What every controller offers: a sample period, ``reset``, ``step`` and its kernel.

    The simulators (:func:`webtension.sim.simulate`, :func:`webtension.sim.lti.simulate_loop`,
    :func:`webtension.sim.batch.simulate_batch`) accept any object of this protocol, or a bare
    :class:`ControllerKernel`; :func:`webtension.control.registry.make_controller` returns one.
    """

    sample_period: float

    def reset(self) -> None: ...

    def step(self, measurement: float, reference: float, feedforward: float = 0.0,
             **signals: float) -> float: ...

    def kernel(self) -> ControllerKernel: ...


#: What the simulators accept as a controller: an object of the protocol, or a bare kernel.
ControllerLike: TypeAlias = Controller | ControllerKernel


def as_controller_kernel(controller: ControllerLike | Any) -> ControllerKernel:
    """The :class:`ControllerKernel` of a controller object or kernel (the one coercion).

    Parameters
    ----------
    controller : ControllerKernel or Controller
        A kernel, returned unchanged, or an object whose ``kernel()`` returns one (e.g.
        :class:`webtension.control.pi.PaperPI`).

    Returns
    -------
    ControllerKernel

    Raises
    ------
    ParameterError
        When ``controller`` is neither.
    """
    if isinstance(controller, ControllerKernel):
        return controller
    if hasattr(controller, "kernel"):
        kernel = controller.kernel()
        if isinstance(kernel, ControllerKernel):
            return kernel
    raise ParameterError("controller", type(controller).__name__,
                         "a ControllerKernel or a controller with kernel() (webtension.control)")


def check_sample_period(value: float) -> float:
    """Validate a sample period.

    Parameters
    ----------
    value : float
        Sample period, s; must be finite and > 0.

    Returns
    -------
    float

    Raises
    ------
    ParameterError
        When ``value`` is not a finite number > 0.
    """
    if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
        raise ParameterError("sample_period", value, "a finite number of seconds > 0")
    return float(value)


def check_time_scale(value: float | None) -> float | None:
    """Validate a line's time scale (the settling rule's ``τ_line``); None passes.

    Parameters
    ----------
    value : float or None
        Transport time through the longest span, s; finite and > 0, or None (unknown).

    Returns
    -------
    float or None

    Raises
    ------
    ParameterError
        When ``value`` is neither None nor a finite number > 0.
    """
    if value is None:
        return None
    if not (isinstance(value, int | float) and not isinstance(value, bool)
            and math.isfinite(value) and value > 0):
        raise ParameterError("time_scale_s", value, "a finite number of seconds > 0, or None")
    return float(value)
