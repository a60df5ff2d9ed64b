"""The paper's internal-model controller (IMC), eqs. (26)–(27).

A sinusoidal disturbance d(t) = A_d sin(θt + φ) of known frequency θ (eq. 25) is rejected by
placing its model, poles at z = e^{±jϖT_s} with ϖ = θ, in the controller:

    G_c(z) = Kp + K_imc sin(ϖT_s) z⁻¹ / (1 − 2 cos(ϖT_s) z⁻¹ + z⁻²)                    (26)

    U(k) = Kp E(k) + E(k−1)[K_imc sin(ϖT_s) − 2 Kp cos(ϖT_s)] + Kp E(k−2)
           + 2 U(k−1) cos(ϖT_s) − U(k−2)                                                 (27)

The kernel runs (27) literally on U − feedforward. The past outputs in the recursion are the
*applied* (clipped, rate-limited) ones, so saturation cannot wind the resonator up; before
switch-on the error history is tracked and the output history is the feedforward, so switching
on continues from the feedforward (bumpless). With no limits and zero feedforward the kernel is
(27) exactly; :meth:`PaperIMC.transfer_function` returns (26).

Examples
--------
>>> imc = PaperIMC(kp=1.0, kimc=20.0, frequency=2.7, sample_period=0.001)
>>> [round(imc.step(0.0, 1.0), 6) for _ in range(3)]
[1.0, 1.339276, 2.01773]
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
from webtension.errors import ParameterError
from webtension.units import to_si

# params: common block, then [Kp, K_imc sin(ϖT_s), cos(ϖT_s)]
# state:  common block, then [E(k-1), E(k-2), V(k-1), V(k-2)] with V = U - feedforward (applied)
_KP = N_COMMON_PARAMS
_KS = N_COMMON_PARAMS + 1
_C = N_COMMON_PARAMS + 2
_E1 = N_COMMON_STATE
_E2 = N_COMMON_STATE + 1
_V1 = N_COMMON_STATE + 2
_V2 = N_COMMON_STATE + 3


@njit_safeguarded
def imc_step(state: FloatArray, params: FloatArray, signals: FloatArray) -> float:
    measurement = signals[MEASUREMENT]
    feedforward = signals[FEEDFORWARD]
    if not accept_measurement(state, params, measurement):
        return hold_command(state)
    error = signals[REFERENCE] - measurement
    if signals[ENABLED] < 0.5:
        state[_E2] = state[_E1]
        state[_E1] = error
        state[_V2] = 0.0
        state[_V1] = 0.0
        return track_feedforward(state, feedforward)
    watch_divergence(state, params, error)
    kp = params[_KP]
    c = params[_C]
    v = (kp * error + state[_E1] * (params[_KS] - 2.0 * kp * c) + kp * state[_E2]
         + 2.0 * c * state[_V1] - state[_V2])
    if not math.isfinite(v):
        mark_unstable(state)
        return hold_command(state)
    raw = v + feedforward
    command = limit_command(state, params, raw)
    state[_E2] = state[_E1]
    state[_E1] = error
    state[_V2] = state[_V1]
    state[_V1] = command - feedforward
    return finish_sample(state, command, raw)


class PaperIMC(KernelController):
    """Internal-model controller of eqs. (26)–(27).

    Parameters
    ----------
    kp : float
        Proportional gain Kp (command unit per N).
    kimc : float
        Gain K_imc of the internal model (command unit per N).
    frequency : float or str
        Disturbance frequency ϖ/2π to reject, Hz (or a string with a unit, ``"2.7 Hz"``).
    sample_period : float
        T_s, s; ϖT_s must lie strictly between 0 and π (below the Nyquist frequency).
    safeguards : Safeguards
        Output and rate limits, stale-sample and divergence detectors (default: none active
        except the divergence detector, which only flags).

    Raises
    ------
    ParameterError
        For a non-finite gain, a sample period that is not > 0, or a frequency outside
        (0, Nyquist).

    See Also
    --------
    webtension.control.harmonic_imc.HarmonicIMC : several harmonics, following the speed.
    webtension.design.tuning.tune_imc : gains for a stated margin.

    References
    ----------
    .. [1] Dwivedula, Zhu & Pagilla, "Characteristics of active and passive dancers: A
       comparative study", Control Eng. Practice 14 (2006) 409-423, eqs. (26)-(27).

    Examples
    --------
    The transfer function is eq. (26):

    >>> imc = PaperIMC(kp=0.5, kimc=10.0, frequency=5.0, sample_period=0.01)
    >>> num, den = imc.transfer_coefficients()
    >>> [round(x, 6) for x in den]
    [1.0, -1.902113, 1.0]
    """

    #: What the law is, for the callers that ask the registry (see
    #: :mod:`webtension.control.capabilities`).
    CAPABILITIES = Capabilities(
        disturbance="frequency", linear=True, tuning="imc", plc_block="imc",
        # K_imc takes the sign that puts the internal model's loop in phase at the tone: the
        # tuner (design.tuning.tune_imc) returns negative values for some lines.
        ranges={"kp": (0.0, 1e3), "kimc": (-1e6, 1e6), "frequency": (1e-3, 1e4)})

    def __init__(self, kp: float, kimc: float, frequency: float | str, sample_period: float, *,
                 safeguards: Safeguards = Safeguards()) -> None:
        self.kp = check_finite("kp", kp)
        self.kimc = check_finite("kimc", kimc)
        self.frequency = to_si(frequency, "frequency", "frequency")
        self.sample_period = check_sample_period(sample_period)
        omega_ts = 2.0 * math.pi * self.frequency * self.sample_period
        if not 0.0 < omega_ts < math.pi:
            raise ParameterError("frequency", frequency,
                                 f"> 0 Hz and below the Nyquist frequency "
                                 f"{0.5 / self.sample_period:g} Hz")
        self.safeguards = safeguards
        super().__init__()

    @property
    def frequency_hz(self) -> float:
        """ϖ/2π, Hz (the same as ``frequency``)."""
        return self.frequency

    @property
    def omega(self) -> float:
        """ϖ, rad/s."""
        return 2.0 * math.pi * self.frequency

    def kernel(self) -> ControllerKernel:
        omega_ts = self.omega * self.sample_period
        own = np.array([self.kp, self.kimc * math.sin(omega_ts), math.cos(omega_ts)])
        return self.safeguards.kernel(imc_step, self.sample_period, own, 4)

    def transfer_coefficients(self) -> tuple[list[float], list[float]]:
        """Numerator and denominator of eq. (26) in powers of z⁻¹ (for ``scipy.signal.lfilter``).

        G_c(z) = [Kp + (K_imc sin ϖT_s − 2Kp cos ϖT_s) z⁻¹ + Kp z⁻²] / [1 − 2cos ϖT_s z⁻¹ + z⁻²]
        """
        omega_ts = self.omega * self.sample_period
        c = math.cos(omega_ts)
        num = [self.kp, self.kimc * math.sin(omega_ts) - 2.0 * self.kp * c, self.kp]
        den = [1.0, -2.0 * c, 1.0]
        return num, den

    def transfer_function(self) -> object:
        """Eq. (26) as a discrete ``control.TransferFunction`` with ``dt = T_s``."""
        import control

        num, den = self.transfer_coefficients()
        return control.tf(num, den, self.sample_period)
