"""An industrial PI controller: velocity (incremental) form with output and rate limits.

    ΔV(k) = Kp [E(k) − E(k−1)] + Ki T_s E(k),      V(k) = V_applied(k−1) + ΔV(k)
    U(k)  = clip_rate,limits( V(k) + feedforward(k) ),   V_applied(k) = U(k) − feedforward(k)

Unclipped, this is the PI of eq. (24) (its first difference). The controller's only memory is
the *applied* output, so a clipped output never winds up an integrator: when the limit
releases, the output moves away from it at once (no overshoot from stored integral). Before
switch-on the output is the feedforward and the error history is tracked, so the first enabled
sample adds only Kp ΔE + Ki T_s E to the feedforward (bumpless).

Examples
--------
>>> from webtension.control.robust import Safeguards
>>> pi = IndustrialPI(kp=1.0, ki=10.0, sample_period=0.1,
...                   safeguards=Safeguards(output_limits=(-2.0, 2.0)))
>>> [round(pi.step(0.0, 1.0), 6) for _ in range(4)]
[2.0, 2.0, 2.0, 2.0]
>>> round(pi.step(2.0, 1.0), 6)  # error reverses: leaves the limit at once
-1.0
"""

from __future__ import annotations

import math

import numpy as np

from webtension.control.base import (
    ENABLED,
    FEEDFORWARD,
    MEASUREMENT,
    REFERENCE,
    ControllerKernel,
    FloatArray,
    KernelController,
    check_sample_period,
)
from webtension.control.capabilities import Capabilities
from webtension.control.robust import (
    N_COMMON_PARAMS,
    N_COMMON_STATE,
    P_TS,
    Safeguards,
    accept_measurement,
    check_finite,
    finish_sample,
    hold_command,
    limit_command,
    mark_unstable,
    njit_safeguarded,
    track_feedforward,
    watch_divergence,
)

# params: common block, then [Kp, Ki]
# state:  common block, then [E(k-1), V_applied(k-1)]
_KP = N_COMMON_PARAMS
_KI = N_COMMON_PARAMS + 1
_E1 = N_COMMON_STATE
_V1 = N_COMMON_STATE + 1


@njit_safeguarded
def industrial_pi_step(state: FloatArray, params: FloatArray, signals: FloatArray) -> float:
    measurement = signals[MEASUREMENT]
    feedforward = signals[FEEDFORWARD]
    if not accept_measurement(state, params, measurement):
        return hold_command(state)
    error = signals[REFERENCE] - measurement
    if signals[ENABLED] < 0.5:
        state[_E1] = error
        state[_V1] = 0.0
        return track_feedforward(state, feedforward)
    watch_divergence(state, params, error)
    v = state[_V1] + params[_KP] * (error - state[_E1]) + params[_KI] * params[P_TS] * error
    if not math.isfinite(v):
        mark_unstable(state)
        return hold_command(state)
    raw = v + feedforward
    command = limit_command(state, params, raw)
    state[_E1] = error
    state[_V1] = command - feedforward
    return finish_sample(state, command, raw)


class IndustrialPI(KernelController):
    """Velocity-form PI with output and rate limits (anti-windup by construction).

    Parameters
    ----------
    kp : float
        Proportional gain Kp (command unit per N).
    ki : float
        Integral gain Ki (command unit per N·s).
    sample_period : float
        T_s, s.
    safeguards : Safeguards
        Output limits, rate limit (command units per second), stale-sample and divergence
        detectors.

    Examples
    --------
    Unlimited, the output equals eq. (24)'s U(k) = Kp E(k) + Ki T_s ΣE:

    >>> pi = IndustrialPI(kp=2.0, ki=10.0, sample_period=0.01)
    >>> [round(pi.step(0.0, 1.0), 6) for _ in range(3)]
    [2.1, 2.2, 2.3]
    """

    #: What the law is, for the callers that ask the registry (see
    #: :mod:`webtension.control.capabilities`).
    CAPABILITIES = Capabilities(linear=True, tuning="pi", plc_block="pi-industrial",
                                ranges={"kp": (0.0, 1e3), "ki": (0.0, 1e6)})

    def __init__(self, kp: float, ki: float, sample_period: float, *,
                 safeguards: Safeguards = Safeguards()) -> None:
        self.kp = check_finite("kp", kp)
        self.ki = check_finite("ki", ki)
        self.sample_period = check_sample_period(sample_period)
        self.safeguards = safeguards
        super().__init__()

    def kernel(self) -> ControllerKernel:
        return self.safeguards.kernel(industrial_pi_step, self.sample_period,
                                      np.array([self.kp, self.ki]), 2)

    def transfer_coefficients(self) -> tuple[list[float], list[float]]:
        """Unsaturated law in powers of z⁻¹: (Kp + Ki T_s − Kp z⁻¹) / (1 − z⁻¹)."""
        return [self.kp + self.ki * self.sample_period, -self.kp], [1.0, -1.0]

    def transfer_function(self) -> object:
        """The unsaturated law as a discrete ``control.TransferFunction`` (dt = T_s)."""
        import control

        num, den = self.transfer_coefficients()
        return control.tf(num, den, self.sample_period)
