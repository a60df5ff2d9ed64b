"""The paper's PI controller, eq. (24), with optional output limits.

    U(k) = Kp E(k) + Ki T_s Σ_{j=1..k} E(j),   E = reference − measurement

With the default infinite limits this is eq. (24) exactly. With finite limits the integral is
frozen while the output is clipped and the error would drive it further (conditional
integration), so saturation never winds the integrator up.
"""

from __future__ import annotations

import math

import numpy as np

from webtension._jit import njit
from webtension.control.base import (
    ENABLED,
    FEEDFORWARD,
    FLAG_DROPOUT,
    FLAG_SATURATED,
    MEASUREMENT,
    REFERENCE,
    ControllerKernel,
    FloatArray,
    KernelController,
    check_sample_period,
)
from webtension.control.capabilities import Capabilities
from webtension.errors import ParameterError

# state: [flags, integral term Ki*Ts*ΣE, last command]
# params: [kp, ki, sample_period, u_min, u_max]


@njit
def pi_step(state: FloatArray, params: FloatArray, signals: FloatArray) -> float:
    kp = params[0]
    ki = params[1]
    ts = params[2]
    u_min = params[3]
    u_max = params[4]
    measurement = signals[MEASUREMENT]
    feedforward = signals[FEEDFORWARD]
    if math.isnan(measurement):
        state[0] = FLAG_DROPOUT
        return state[2]
    error = signals[REFERENCE] - measurement
    if signals[ENABLED] < 0.5:
        # Track: the integral term takes the value that makes the output equal the
        # feedforward, so the first enabled sample continues from it (bumpless).
        state[1] = -kp * error - ki * ts * error
        state[0] = 0.0
        state[2] = feedforward
        return feedforward
    integral = state[1] + ki * ts * error
    command = kp * error + integral + feedforward
    flags = 0.0
    if command > u_max:
        flags = FLAG_SATURATED
        if ki * error > 0.0:
            integral = state[1]
        command = u_max
    elif command < u_min:
        flags = FLAG_SATURATED
        if ki * error < 0.0:
            integral = state[1]
        command = u_min
    state[1] = integral
    state[2] = command
    state[0] = flags
    return command


class PaperPI(KernelController):
    """PI controller of eq. (24).

    Parameters
    ----------
    kp : float
        Proportional gain Kp (command unit per N).
    ki : float
        Integral gain Ki (command unit per N·s).
    sample_period : float
        T_s, s.
    output_limits : (float, float)
        Command clipped to this range; default unlimited (eq. 24 exactly).

    See Also
    --------
    webtension.control.industrial_pi.IndustrialPI : velocity form, rate limits, detectors.
    webtension.analysis.closed_loop.pi_transfer_function : the law as C(z).

    References
    ----------
    .. [1] Dwivedula, Zhu & Pagilla, "Characteristics of active and passive dancers: A
       comparative study", Control Eng. Practice 14 (2006) 409-423, eq. (24).

    Examples
    --------
    Integral action: a constant error of 1 N grows the output by Ki·T_s each sample.

    >>> pi = PaperPI(kp=0.0, ki=5.0, sample_period=0.1)
    >>> [round(pi.step(0.0, 1.0), 6) for _ in range(4)]
    [0.5, 1.0, 1.5, 2.0]
    """

    #: What the law is, for the callers that ask the registry (see
    #: :mod:`webtension.control.capabilities`).
    CAPABILITIES = Capabilities(
        linear=True, tuning="pi", plc_block="pi", ranges={"kp": (0.0, 1e3), "ki": (0.0, 1e6)})

    def __init__(self, kp: float, ki: float, sample_period: float,
                 output_limits: tuple[float, float] = (-math.inf, math.inf)) -> None:
        for name, value in (("kp", kp), ("ki", ki)):
            if not math.isfinite(value):
                raise ParameterError(name, value, "a finite number")
        if not output_limits[0] < output_limits[1]:
            raise ParameterError("output_limits", output_limits, "(low, high) with low < high")
        self.kp = float(kp)
        self.ki = float(ki)
        self.sample_period = check_sample_period(sample_period)
        self.output_limits = (float(output_limits[0]), float(output_limits[1]))
        super().__init__()

    def kernel(self) -> ControllerKernel:
        params = np.array([self.kp, self.ki, self.sample_period, *self.output_limits])
        return ControllerKernel(step=pi_step, params=params, initial_state=np.zeros(3),
                                sample_period=self.sample_period)

    def transfer_coefficients(self) -> tuple[list[float], list[float]]:
        """Eq. (24) in powers of z⁻¹: ``(Kp + Ki T_s − Kp z⁻¹) / (1 − z⁻¹)``.

        Eq. (24) sums the error up to and including the current sample, so the integral term is
        ``Ki T_s E(z)/(1 − z⁻¹)``. Output limits are not part of the linear law.

        Returns
        -------
        num, den : list of float
            Coefficients for ``scipy.signal.lfilter``.

        References
        ----------
        .. [1] Dwivedula, Zhu & Pagilla, "Characteristics of active and passive dancers: A
           comparative study", Control Eng. Practice 14 (2006) 409-423, eq. (24).

        Examples
        --------
        >>> PaperPI(kp=2.0, ki=10.0, sample_period=0.01).transfer_coefficients()
        ([2.1, -2.0], [1.0, -1.0])
        """
        return [self.kp + self.ki * self.sample_period, -self.kp], [1.0, -1.0]

    def transfer_function(self) -> object:
        """Eq. (24) as a discrete ``control.TransferFunction`` with ``dt = T_s``.

        Returns
        -------
        control.TransferFunction

        See Also
        --------
        webtension.analysis.closed_loop.controller_tf : uses it for loop analysis.
        """
        import control

        num, den = self.transfer_coefficients()
        return control.tf(num, den, self.sample_period)
