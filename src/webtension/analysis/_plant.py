"""The plant of the sampled loop: actuator lag, exact ZOH discretisation, delay.

Private; the public names are re-exported by :mod:`webtension.analysis.closed_loop`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import control
import numpy as np

from webtension.core.discretize import zoh_discretize
from webtension.errors import ParameterError

if TYPE_CHECKING:  # pragma: no cover
    pass

from webtension.analysis._common import LTI, as_ss, sample_period_of


@dataclass(frozen=True)
class ActuatorLag:
    """The actuator between the velocity command and the dancer velocity, seen as a lag.

    Parameters
    ----------
    bandwidth_hz : float
        -3 dB bandwidth of the first-order lag ``ω_B/(s + ω_B)``, or the natural frequency of
        the second-order lag ``ω_B²/(s² + 2ζω_B s + ω_B²)``, Hz.
    order : int
        1 or 2.
    damping : float
        ζ of the second-order lag (ignored for order 1).

    Examples
    --------
    >>> import numpy as np
    >>> lag = ActuatorLag(bandwidth_hz=7.0)
    >>> round(float(abs(lag.transfer_function()(2j * np.pi * 7.0))), 4)  # -3 dB at the bandwidth
    0.7071
    """

    bandwidth_hz: float
    order: int = 1
    damping: float = 0.7

    def __post_init__(self) -> None:
        if not (math.isfinite(self.bandwidth_hz) and self.bandwidth_hz > 0):
            raise ParameterError("actuator bandwidth_hz", self.bandwidth_hz, "a number > 0 Hz")
        if self.order not in (1, 2):
            raise ParameterError("actuator order", self.order, "1 or 2")
        if not (math.isfinite(self.damping) and self.damping > 0):
            raise ParameterError("actuator damping", self.damping, "a number > 0")

    def transfer_function(self) -> control.TransferFunction:
        """The continuous lag as a transfer function (unit DC gain)."""
        w = 2.0 * math.pi * self.bandwidth_hz
        if self.order == 1:
            return control.tf([w], [1.0, w])
        return control.tf([w * w], [1.0, 2.0 * self.damping * w, w * w])


def discretize_plant(plant: LTI, sample_period: float, *, actuator: ActuatorLag | None = None,
                     delay_samples: int = 0) -> control.StateSpace:
    """ZOH-equivalent of ``actuator · plant`` at ``sample_period``, with an optional delay.

    The product is formed as a state space (balanced, to keep stiff span models accurate) and
    sampled exactly; ``delay_samples`` appends ``z^-n_d``.

    Parameters
    ----------
    plant : control.TransferFunction or control.StateSpace
        Continuous SISO plant (``dt = 0``), e.g. the paper's U → T2, or already discrete with
        ``dt == sample_period`` (then ``actuator`` must be None).
    sample_period : float
        T_s, s.
    actuator : ActuatorLag, optional
        Lag placed in front of the plant.
    delay_samples : int
        Pure delay in samples (≥ 0).

    Returns
    -------
    control.StateSpace
        Discrete plant with ``dt = sample_period``.

    See Also
    --------
    webtension.core.discretize.zoh_discretize : the exact ZOH used.
    """
    ts = sample_period_of(sample_period)
    if not isinstance(delay_samples, int | np.integer) or delay_samples < 0:
        raise ParameterError("delay_samples", delay_samples, "an integer >= 0")
    sys = as_ss(plant, "plant")
    if sys.ninputs != 1 or sys.noutputs != 1:
        raise ParameterError("plant", plant, "a single-input single-output system")
    if sys.isdtime(strict=True):
        if not math.isclose(float(sys.dt), ts, rel_tol=1e-9):
            raise ParameterError("plant dt", sys.dt, f"equal to the sample period {ts:g} s")
        if actuator is not None:
            raise ParameterError("actuator", actuator, "None for an already discrete plant")
        disc = sys
    else:
        if actuator is not None:
            sys = control.series(control.ss(actuator.transfer_function()), sys)
        disc = _c2d_zoh(sys, ts)
    if delay_samples:
        delay = control.ss(control.tf([1.0], [1.0] + [0.0] * int(delay_samples), dt=ts))
        disc = control.series(delay, disc)
    return disc


def _c2d_zoh(sys: control.StateSpace, ts: float) -> control.StateSpace:
    """Exact ZOH sampling (:func:`webtension.core.discretize.zoh_discretize`)."""
    a, b, c, d = (np.asarray(m, dtype=float) for m in (sys.A, sys.B, sys.C, sys.D))
    if a.shape[0] == 0:
        return control.ss([], [], [], d, dt=ts)
    ad, bd = zoh_discretize(a, b, ts)
    return control.ss(ad, bd, c, d, dt=ts)
