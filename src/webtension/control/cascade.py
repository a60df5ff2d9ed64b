"""The paper's cascade (Fig. 6): outer tension loop, inner dancer position loop, feedforward.

The outer controller acts on the load cell and outputs the dancer velocity command U (m/s,
including the feedforward ``signals[FEEDFORWARD]``); the actuator integrates it into the position
reference of its inner loop, which acts on the measured dancer position::

    U(k)     = outer(T_ref − T_meas) + feedforward
    x_ref(k) = x_ref(k−1) + T_s U(k)          (or x_ref = U with ``integrate=False``)
    command  = inner(x_ref − x_meas) + k_v U(k)

with a velocity feedforward k_v U into the inner loop (k_v = 1 when the inner command is a
velocity). Before switch-on ``x_ref`` tracks the measured position, so switching on does not
step the position reference (bumpless, with each loop's own tracking). The status word is the OR
of both loops' flags.

Composition happens at kernel level (:func:`compose_cascade` returns one compiled kernel that
calls both step functions) and at object level (:class:`Cascade`, a controller like any other).

Examples
--------
>>> from webtension.control.industrial_pi import IndustrialPI
>>> outer = IndustrialPI(kp=0.01, ki=0.1, sample_period=0.001)
>>> inner = IndustrialPI(kp=50.0, ki=0.0, sample_period=0.001)
>>> loop = Cascade(outer, inner)
>>> round(loop.step(measurement=35.0, reference=36.5, dancer_position=0.0), 6)
0.015908
"""

from __future__ import annotations

import inspect

import numpy as np

from webtension._jit import njit_tracking, python_function
from webtension.control.base import (
    DANCER_POSITION,
    ENABLED,
    FEEDFORWARD,
    MEASUREMENT,
    N_SIGNALS,
    REFERENCE,
    ControllerKernel,
    FloatArray,
    KernelController,
    KernelStep,
)
from webtension.control.robust import SAFEGUARD_SOURCES
from webtension.errors import ParameterError

# params: [T_s, k_v, integrate, outer params..., inner params...]
# state:  [flags, x_ref, outer state..., inner state..., scratch signals (N_SIGNALS)]
_HEAD_PARAMS = 3
_HEAD_STATE = 2

_STEPS: dict[tuple[object, ...], KernelStep] = {}


def _cascade_step(step_outer: KernelStep, step_inner: KernelStep, n_os: int, n_is: int,
                  n_op: int, n_ip: int) -> KernelStep:
    """The compiled composite step for these two kernels and sizes (built once per process:
    the simulator compiles its loop once per distinct step function)."""
    key = (step_outer, step_inner, n_os, n_is, n_op, n_ip)
    cached = _STEPS.get(key)
    if cached is not None:
        return cached
    o_os = _HEAD_STATE
    o_is = o_os + n_os
    o_sig = o_is + n_is
    o_op = _HEAD_PARAMS
    o_ip = o_op + n_op

    # the composite's cached code holds both steps and the safeguards they call
    sources = (*SAFEGUARD_SOURCES, inspect.getfile(python_function(step_outer)),
               inspect.getfile(python_function(step_inner)))

    @njit_tracking(*sources)
    def cascade_step(state: FloatArray, params: FloatArray, signals: FloatArray) -> float:
        velocity = step_outer(state[o_os:o_is], params[o_op:o_ip], signals)
        enabled = signals[ENABLED] >= 0.5
        if not enabled:
            state[1] = signals[DANCER_POSITION]
        elif params[2] > 0.5:
            state[1] += params[0] * velocity
        else:
            state[1] = velocity
        inner_signals = state[o_sig:o_sig + N_SIGNALS]
        for i in range(N_SIGNALS):
            inner_signals[i] = signals[i]
        inner_signals[MEASUREMENT] = signals[DANCER_POSITION]
        inner_signals[REFERENCE] = state[1]
        inner_signals[FEEDFORWARD] = params[1] * velocity
        command = step_inner(state[o_is:o_sig], params[o_ip:o_ip + n_ip], inner_signals)
        state[0] = float(int(state[o_os]) | int(state[o_is]))
        return command

    step: KernelStep = cascade_step
    _STEPS[key] = step
    return step


def compose_cascade(outer: ControllerKernel, inner: ControllerKernel, *, integrate: bool = True,
                    velocity_feedforward: float = 1.0) -> ControllerKernel:
    """One kernel running ``outer`` then ``inner`` as in Fig. 6.

    Parameters
    ----------
    outer : ControllerKernel
        Tension controller (measurement: load cell; output: velocity command U).
    inner : ControllerKernel
        Position controller (measurement: dancer position; reference: x_ref).
    integrate : bool
        True: x_ref is the integral of U; False: U is used as the position reference itself.
    velocity_feedforward : float
        k_v: U times this is the inner loop's feedforward.
    """
    if outer.sample_period != inner.sample_period:
        raise ParameterError("inner.sample_period", inner.sample_period,
                             f"equal to the outer loop's {outer.sample_period} s")
    sizes = (outer.initial_state.size, inner.initial_state.size, outer.params.size,
             inner.params.size)
    step = _cascade_step(outer.step, inner.step, *sizes)
    params = np.concatenate([np.array([outer.sample_period, velocity_feedforward,
                                       1.0 if integrate else 0.0]), outer.params, inner.params])
    state = np.concatenate([np.zeros(_HEAD_STATE), outer.initial_state, inner.initial_state,
                            np.zeros(N_SIGNALS)])
    return ControllerKernel(step=step, params=params, initial_state=state,
                            sample_period=outer.sample_period)


class Cascade(KernelController):
    """Outer tension controller and inner position controller in cascade (Fig. 6).

    Parameters
    ----------
    outer : KernelController
        Tension controller (any controller of this package).
    inner : KernelController
        Dancer position controller.
    integrate : bool
        Integrate the outer velocity command into the position reference (default).
    velocity_feedforward : float
        k_v: the inner loop's feedforward is k_v U.

    Examples
    --------
    Before switch-on the position reference follows the measured position:

    >>> from webtension.control.pi import PaperPI
    >>> loop = Cascade(PaperPI(kp=0.01, ki=0.1, sample_period=0.01),
    ...                PaperPI(kp=20.0, ki=0.0, sample_period=0.01))
    >>> loop.step(36.0, 36.5, dancer_position=0.002, enabled=0.0), loop.position_reference
    (0.0, 0.002)
    """

    def __init__(self, outer: KernelController, inner: KernelController, *,
                 integrate: bool = True, velocity_feedforward: float = 1.0) -> None:
        self.outer = outer
        self.inner = inner
        self.integrate = bool(integrate)
        self.velocity_feedforward = float(velocity_feedforward)
        if not np.isfinite(self.velocity_feedforward):
            raise ParameterError("velocity_feedforward", velocity_feedforward, "a finite number")
        self.sample_period = outer.sample_period
        super().__init__()

    def kernel(self) -> ControllerKernel:
        return compose_cascade(self.outer.kernel(), self.inner.kernel(),
                               integrate=self.integrate,
                               velocity_feedforward=self.velocity_feedforward)

    @property
    def position_reference(self) -> float:
        """The inner loop's current position reference x_ref, m."""
        return float(self._state[1])
