"""What a tuning states and what it returns: :class:`MarginSpec`, :class:`TuningResult`.

Private; the public names are re-exported by :mod:`webtension.design.tuning`.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import dataclass
from typing import Any

import control
import numpy as np

from webtension.analysis.closed_loop import (
    LTI,
    LoopAnalysis,
    imc_transfer_function,
    pi_transfer_function,
)
from webtension.core.results import ResultProtocol, SignalTable
from webtension.errors import ParameterError


@dataclass(frozen=True)
class MarginSpec:
    """The stated stability margin of a design (every given bound must hold).

    Parameters
    ----------
    max_sensitivity : float or None
        Upper bound ``M_s`` on ``max |S|`` (> 1; 1.4–2 is usual). It implies a gain margin of
        at least ``M_s/(M_s − 1)`` and a phase margin of at least ``2 arcsin(1/(2 M_s))``.
    phase_margin_deg : float or None
        Lower bound on the phase margin, degrees (0–90).
    gain_margin_db : float or None
        Lower bound on the gain margin, dB (> 0).

    Examples
    --------
    >>> MarginSpec(max_sensitivity=2.0).implied_gain_margin_db()
    6.020599913279624
    """

    max_sensitivity: float | None = 1.6
    phase_margin_deg: float | None = None
    gain_margin_db: float | None = None

    def __post_init__(self) -> None:
        ms, pm, gm = self.max_sensitivity, self.phase_margin_deg, self.gain_margin_db
        if ms is None and pm is None and gm is None:
            raise ParameterError("margins", self, "at least one of max_sensitivity, "
                                 "phase_margin_deg, gain_margin_db")
        if ms is not None and not (math.isfinite(ms) and ms > 1.0):
            raise ParameterError("max_sensitivity", ms, "a number > 1")
        if pm is not None and not (math.isfinite(pm) and 0.0 < pm < 90.0):
            raise ParameterError("phase_margin_deg", pm, "between 0 and 90 degrees")
        if gm is not None and not (math.isfinite(gm) and gm > 0.0):
            raise ParameterError("gain_margin_db", gm, "a number > 0 dB")

    def implied_gain_margin_db(self) -> float:
        """The gain margin the ``M_s`` bound guarantees, dB (0 when there is no ``M_s``)."""
        if self.max_sensitivity is None:
            return 0.0
        ms = self.max_sensitivity
        return 20.0 * math.log10(ms / (ms - 1.0))

    def met_by(self, analysis: LoopAnalysis, *, tolerance: float = 1e-6) -> bool:
        """True when ``analysis`` is stable and meets every bound.

        Parameters
        ----------
        analysis : LoopAnalysis
            A closed-loop analysis (its margins come from ``control.stability_margins``).
        tolerance : float
            Relative slack on each bound.
        """
        if not analysis.stable:
            return False
        if self.max_sensitivity is not None and (
                analysis.peak_sensitivity > self.max_sensitivity * (1 + tolerance)):
            return False
        if self.phase_margin_deg is not None and (
                analysis.phase_margin_deg < self.phase_margin_deg * (1 - tolerance)):
            return False
        return not (self.gain_margin_db is not None
                    and analysis.gain_margin_db < self.gain_margin_db * (1 - tolerance))

    def describe(self) -> str:
        """The bounds in words (for messages)."""
        parts = []
        if self.max_sensitivity is not None:
            parts.append(f"max|S| <= {self.max_sensitivity:g}")
        if self.phase_margin_deg is not None:
            parts.append(f"phase margin >= {self.phase_margin_deg:g} deg")
        if self.gain_margin_db is not None:
            parts.append(f"gain margin >= {self.gain_margin_db:g} dB")
        return ", ".join(parts)


@dataclass(frozen=True, eq=False, repr=False)
class TuningResult(ResultProtocol):
    """Gains found by :func:`tune_pi` or :func:`tune_imc` and the loop they give.

    Follows the result protocol (:class:`webtension.core.results.ResultProtocol`): its signals
    are those of the tuned loop's :attr:`analysis` (``outputs["sensitivity"]`` over
    ``frequency``, Hz), its ``attrs`` add the gains, the margin asked for and the method.

    Attributes
    ----------
    controller : str
        ``"pi"`` or ``"imc"``.
    kp : float
        Proportional gain.
    ki : float
        Integral gain (PI; 0 for IMC).
    kimc : float
        Internal-model gain (IMC; 0 for PI).
    frequency_hz : float
        Internal-model frequency (IMC; NaN for PI).
    sample_period : float
        T_s, s.
    margins : MarginSpec
        The stated margin.
    analysis : LoopAnalysis
        The tuned loop's analysis (margins from ``control.stability_margins``).
    method : str
        How the gains were found, in words.
    """

    controller: str
    kp: float
    ki: float
    kimc: float
    frequency_hz: float
    sample_period: float
    margins: MarginSpec
    analysis: LoopAnalysis
    method: str

    @property
    def success(self) -> bool:
        """Whether the tuned loop is stable and meets the stated margin."""
        return bool(self.analysis.stable and self.margins.met_by(self.analysis))

    @property
    def message(self) -> str:
        """The margin asked for and whether the tuned loop met it."""
        verdict = "met" if self.success else "not met"
        return f"{self.margins.describe()}: {verdict} ({self.analysis.message})"

    def gains(self) -> dict[str, float]:
        """Keyword arguments of the controller class (``PaperPI`` or ``PaperIMC``)."""
        if self.controller == "pi":
            return {"kp": self.kp, "ki": self.ki, "sample_period": self.sample_period}
        return {"kp": self.kp, "kimc": self.kimc, "frequency": self.frequency_hz,
                "sample_period": self.sample_period}

    def transfer_function(self) -> control.TransferFunction:
        """The tuned controller's discrete transfer function."""
        if self.controller == "pi":
            return pi_transfer_function(self.kp, self.ki, self.sample_period)
        return imc_transfer_function(self.kp, self.kimc, self.frequency_hz, self.sample_period)

    def signal_table(self) -> SignalTable:
        """The tuned loop's table (:meth:`LoopAnalysis.signal_table`) with the gains in attrs.

        Returns
        -------
        SignalTable
        """
        table = self.analysis.signal_table()
        attrs = {**table.attrs, "controller": self.controller, **self.gains(),
                 "margins": self.margins.describe(), "method": self.method}
        return dataclasses.replace(table, attrs=attrs,
                                   title=f"{self.controller} tuned for {self.margins.describe()}")

    def _summary(self) -> list[tuple[str, Any]]:
        gains = [(k, v) for k, v in self.gains().items() if k != "sample_period"]
        return [("controller", self.controller), *gains,
                ("Ms", self.analysis.peak_sensitivity), ("stable", self.analysis.stable),
                ("margins", self.margins.describe())]

    def plot(self, ax: Any = None) -> Any:  # type: ignore[override]
        """The tuned loop's sensitivity plot (:meth:`LoopAnalysis.plot`).

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Where to draw (default: a new figure).

        Returns
        -------
        matplotlib.axes.Axes
        """
        return self.analysis.plot(ax)


def rhp_zeros_hz(plant: LTI) -> list[float]:
    """Magnitudes (Hz) of the right-half-plane zeros of a continuous plant, ascending.

    Parameters
    ----------
    plant : control.TransferFunction or control.StateSpace
        Continuous SISO plant.

    Examples
    --------
    >>> import control
    >>> rhp_zeros_hz(control.tf([-1.0, 2.0 * np.pi], [1.0, 1.0, 1.0]))
    [1.0]
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        zeros = np.asarray(control.tf(plant).zeros(), dtype=complex)
    scale = max(1.0, float(np.max(np.abs(zeros)))) if zeros.size else 1.0
    rhp = [float(abs(z)) / (2 * math.pi) for z in zeros if z.real > 1e-9 * scale]
    return sorted(rhp)
