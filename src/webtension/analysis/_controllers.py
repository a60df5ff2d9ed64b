"""Controllers as discrete transfer functions: the paper's PI (eq. 24) and IMC (eq. 26).

Private; the public names are re-exported by :mod:`webtension.analysis.closed_loop`.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import control
import numpy as np

from webtension.core.types import FloatArray
from webtension.errors import ParameterError

if TYPE_CHECKING:  # pragma: no cover
    pass

from webtension.analysis._common import finite, sample_period_of


def pi_transfer_function(kp: float, ki: float, sample_period: float) -> control.TransferFunction:
    """The paper's PI, eq. (24), as ``C(z) = Kp + Ki T_s z/(z − 1)``.

    Eq. (24) sums the error up to and including the current sample, so the integral term is
    ``Ki T_s E(z)/(1 − z⁻¹)``.

    Parameters
    ----------
    kp, ki : float
        Proportional and integral gains of eq. (24).
    sample_period : float
        T_s, s.

    Raises
    ------
    ParameterError
        For a non-finite gain or a sample period that is not > 0.

    See Also
    --------
    webtension.control.pi.PaperPI : the controller, with the same law.
    controller_tf : any controller's linear part.

    References
    ----------
    .. [1] Dwivedula, Zhu & Pagilla, "Characteristics of active and passive dancers: A
       comparative study", Control Eng. Practice 14 (2006) 409-423, eq. (24).

    Examples
    --------
    >>> c = pi_transfer_function(2.0, 10.0, 0.01)
    >>> [round(float(x), 6) for x in c.num[0][0]], [round(float(x), 6) for x in c.den[0][0]]
    ([2.1, -2.0], [1.0, -1.0])
    """
    ts = sample_period_of(sample_period)
    kp, ki = finite("kp", kp), finite("ki", ki)
    return control.tf([kp + ki * ts, -kp], [1.0, -1.0], dt=ts)


def imc_transfer_function(kp: float, kimc: float, frequency_hz: float,
                          sample_period: float) -> control.TransferFunction:
    """The paper's IMC, eq. (26): ``Kp + K_imc sin(ϖT_s) z⁻¹ / (1 − 2 cos(ϖT_s) z⁻¹ + z⁻²)``.

    ``ϖ = 2π·frequency_hz``; the denominator vanishes at ``z = exp(±jϖT_s)``, so the loop has
    infinite gain (and ``S = 0``) at the disturbance frequency.

    Parameters
    ----------
    kp, kimc : float
        Proportional gain and internal-model gain K_imc of eq. (26).
    frequency_hz : float
        ϖ/2π, Hz (below the Nyquist frequency).
    sample_period : float
        T_s, s.

    Raises
    ------
    ParameterError
        For a non-finite gain, or a frequency outside (0, Nyquist).

    See Also
    --------
    webtension.control.imc.PaperIMC : the controller, with the same law.

    References
    ----------
    .. [1] Dwivedula, Zhu & Pagilla, "Characteristics of active and passive dancers: A
       comparative study", Control Eng. Practice 14 (2006) 409-423, eqs. (26)-(27).

    Examples
    --------
    >>> import numpy as np
    >>> c = imc_transfer_function(0.0, 1.0, 5.0, 0.01)
    >>> np.round(c.den[0][0], 6)
    array([ 1.      , -1.902113,  1.      ])
    """
    ts = sample_period_of(sample_period)
    kp, kimc = finite("kp", kp), finite("kimc", kimc)
    f = finite("frequency_hz", frequency_hz)
    if not 0.0 < f < 0.5 / ts:
        raise ParameterError("frequency_hz", frequency_hz,
                             f"between 0 and the Nyquist frequency {0.5 / ts:g} Hz")
    wt = 2.0 * math.pi * f * ts
    c, s = math.cos(wt), math.sin(wt)
    # Kp (z² − 2c z + 1) + K s z, over z² − 2c z + 1.
    num = [kp, -2.0 * c * kp + kimc * s, kp]
    return control.tf(num, [1.0, -2.0 * c, 1.0], dt=ts)


def pi_matrices(kp: float, ki: float, sample_period: float) -> tuple[FloatArray, ...]:
    """``(A, B, C, D)`` of :func:`pi_transfer_function` (a P gain when ``ki`` is 0).

    A gain search asks for the closed loop hundreds of times; building the realization with
    numpy skips python-control's conversion (the poles are the same).

    Parameters
    ----------
    kp, ki : float
        Gains of eq. (24).
    sample_period : float
        T_s, s.

    Returns
    -------
    tuple of ndarray
        ``C(z) = D + C (zI − A)⁻¹ B = Kp + Ki T_s z / (z − 1)``; no state when ``ki == 0``.

    See Also
    --------
    pi_transfer_function : the same controller as a transfer function.

    Examples
    --------
    >>> [round(float(m[0, 0]), 12) for m in pi_matrices(2.0, 10.0, 0.01)]
    [1.0, 1.0, 0.1, 2.1]
    """
    if ki == 0.0:  # no integrator: a cancelled pole at z = 1 would count as a slow mode
        return (np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.array([[kp]]))
    ts = float(sample_period)
    return (np.array([[1.0]]), np.array([[1.0]]), np.array([[ki * ts]]),
            np.array([[kp + ki * ts]]))


def imc_matrices(kp: float, kimc: float, frequency_hz: float, sample_period: float
                 ) -> tuple[FloatArray, ...]:
    """``(A, B, C, D)`` of :func:`imc_transfer_function` (controllable canonical form).

    Parameters
    ----------
    kp, kimc : float
        Proportional and internal-model gains of eq. (26).
    frequency_hz : float
        Internal-model frequency, Hz.
    sample_period : float
        T_s, s.

    Returns
    -------
    tuple of ndarray
        ``Kp + K_imc sin(ϖT) z / (z² − 2 cos(ϖT) z + 1)``.

    See Also
    --------
    imc_transfer_function : the same controller as a transfer function.

    Examples
    --------
    >>> a, b, c, d = imc_matrices(0.0, 1.0, 5.0, 0.01)
    >>> round(float(a[0, 0]), 6), float(a[0, 1])
    (1.902113, -1.0)
    """
    wt = 2.0 * math.pi * float(frequency_hz) * float(sample_period)
    return (np.array([[2.0 * math.cos(wt), -1.0], [1.0, 0.0]]), np.array([[1.0], [0.0]]),
            np.array([[kimc * math.sin(wt), 0.0]]), np.array([[kp]]))


def controller_tf(controller: Any, *, line_speed: float | None = None
                  ) -> control.TransferFunction:
    """The linear part of a discrete controller as a ``control.TransferFunction`` with ``dt``.

    Accepted, in this order:

    - a discrete ``control.TransferFunction`` or ``StateSpace`` (``dt`` > 0), returned as a
      transfer function;
    - any object with a ``transfer_function()`` method (controllers that know their own
      linear part: the paper's PI and IMC, repetitive, harmonic IMC);
    - an object with ``kp``, ``kimc`` (or ``k_imc``), a frequency (``frequency_hz`` or
      ``imc_freq_hz``) and ``sample_period``: the IMC of eq. (26).

    Output limits and anti-windup are not part of the linear part (they act only when the
    output saturates).

    Parameters
    ----------
    controller : object
        The controller or its transfer function.
    line_speed : float, optional
        Web speed, m/s, for controllers whose linear part depends on it (the speed-following
        harmonic IMC: ``transfer_function(line_speed)``).

    Returns
    -------
    control.TransferFunction
        Discrete, with ``dt`` equal to the controller's sample period.

    Raises
    ------
    ParameterError
        For anything else, or a continuous-time system.

    See Also
    --------
    analyze_loop : the loop analysis that uses it.
    """
    if isinstance(controller, control.StateSpace | control.TransferFunction):
        dt = controller.dt
        if dt is None or dt is True or not dt or dt <= 0:
            raise ParameterError("controller", controller,
                                 "a discrete-time system with a numeric dt > 0 (the controller's "
                                 "sample period)")
        tf = control.tf(controller) if isinstance(controller, control.StateSpace) else controller
        if tf.ninputs != 1 or tf.noutputs != 1:
            raise ParameterError("controller", controller, "a single-input single-output system")
        return tf
    method = getattr(controller, "transfer_function", None)
    if callable(method):
        import inspect

        try:
            needs_speed = "line_speed" in inspect.signature(method).parameters
        except (TypeError, ValueError):  # pragma: no cover - builtins
            needs_speed = False
        if needs_speed:
            if line_speed is None:
                raise ParameterError("line_speed", None, f"a web speed (m/s): the linear part "
                                     f"of {type(controller).__name__} depends on it")
            return controller_tf(method(line_speed=line_speed))
        return controller_tf(method())
    kimc = getattr(controller, "kimc", getattr(controller, "k_imc", None))
    freq = getattr(controller, "frequency_hz", getattr(controller, "imc_freq_hz", None))
    if kimc is not None and freq is not None and hasattr(controller, "kp"):
        return imc_transfer_function(controller.kp, kimc, freq, controller.sample_period)
    raise ParameterError("controller", type(controller).__name__,
                         "a discrete control.TransferFunction, an object with "
                         "transfer_function(), or an IMC with kp/kimc/frequency_hz")
