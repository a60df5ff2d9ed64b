"""The passive dancer's disturbance attenuation (eqs 20–23) and the mass a tension needs (21).

Examples
--------
>>> from webtension.model.presets import osu_section
>>> res = passive_attenuation(osu_section(), [0.74, 2.7])
>>> round(res.resonance_hz, 2), round(res.low_frequency_ratio, 4)
(21.97, 0.007)
>>> res.to_pandas().columns.tolist()
['attenuation_ratio', 'reduction_percent']
>>> round(required_mass(osu_section()), 2)  # eq (21) for t_r = 36.5 N
7.5
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from webtension.analysis.frequency import check_frequencies
from webtension.core.results import ResultProtocol, SignalTable
from webtension.errors import ParameterError
from webtension.model.paper_passive import require_dancer
from webtension.model.params import DancerSection
from webtension.model.simplified_passive import (
    GRAVITY,
    attenuation_ratio,
    equilibrium_tension_sum,
    low_frequency_ratio,
    resonance_hz,
    span_stiffness,
)

__all__ = [
    "PassiveAttenuation",
    "passive_attenuation",
    "required_mass",
    "required_spring",
    "attenuation_ratio",
    "low_frequency_ratio",
    "resonance_hz",
]


@dataclass(frozen=True, eq=False, repr=False)
class PassiveAttenuation(ResultProtocol):
    """r(ω) of the simplified passive dancer on a grid, with its characteristic numbers.

    Follows the result protocol (:class:`webtension.core.results.ResultProtocol`): over
    ``frequency`` (Hz), the signals ``attenuation_ratio`` and ``reduction_percent`` (%); the
    characteristic numbers are ``attrs``.

    Attributes
    ----------
    freq_hz, ratio : ndarray
        Frequencies (Hz) and r = |G_passive(j2πf)| (eq 22); 1 − r is the fraction removed.
    low_frequency_ratio : float
        k/(k + K1 + K2).
    resonance_hz : float
        √((k + K1 + K2)/M)/2π.
    equilibrium_tension_sum : float
        (K1 + K2) M g/(k + K1 + K2), N (eq 21; the line needs it to equal 2 t_r).
    required_mass : float
        The M that makes eq (21) hold for the section's reference tension, kg.
    """

    freq_hz: NDArray[np.float64]
    ratio: NDArray[np.float64]
    low_frequency_ratio: float
    resonance_hz: float
    equilibrium_tension_sum: float
    required_mass: float

    @property
    def reduction_percent(self) -> NDArray[np.float64]:
        """100 (1 − r): positive where the dancer removes disturbance, negative where it
        amplifies."""
        return np.asarray(100.0 * (1.0 - self.ratio), dtype=float)

    @property
    def success(self) -> bool:
        """Whether r is finite at every frequency."""
        return bool(np.all(np.isfinite(self.ratio)))

    @property
    def message(self) -> str:
        """The characteristic numbers, with units."""
        return (f"resonance {self.resonance_hz:.4g} Hz, low-frequency ratio "
                f"{self.low_frequency_ratio:.4g}, eq (21) needs M = {self.required_mass:.4g} kg")

    def signal_table(self) -> SignalTable:
        """r(ω) and the reduction over frequency.

        Returns
        -------
        SignalTable
        """
        return SignalTable("frequency", "Hz", self.freq_hz,
                           ("attenuation_ratio", "reduction_percent"), ("1", "%"),
                           np.column_stack([self.ratio, self.reduction_percent]),
                           attrs={"low_frequency_ratio": self.low_frequency_ratio,
                                  "resonance_hz": self.resonance_hz,
                                  "equilibrium_tension_sum_N": self.equilibrium_tension_sum,
                                  "required_mass_kg": self.required_mass},
                           title=f"passive attenuation r(ω), resonance {self.resonance_hz:.3g} Hz")


def passive_attenuation(section: DancerSection, freq_hz: ArrayLike | None = None
                        ) -> PassiveAttenuation:
    """Attenuation ratio and characteristic numbers of the section's passive dancer.

    Parameters
    ----------
    section : DancerSection
        Must have ``dancer``.
    freq_hz : array_like, optional
        Frequencies, Hz (default :func:`~webtension.analysis.frequency.default_frequency_grid`).
    """
    f = check_frequencies(freq_hz)
    return PassiveAttenuation(freq_hz=f, ratio=attenuation_ratio(f, section),
                              low_frequency_ratio=low_frequency_ratio(section),
                              resonance_hz=resonance_hz(section),
                              equilibrium_tension_sum=equilibrium_tension_sum(section),
                              required_mass=required_mass(section))


def required_mass(section: DancerSection, *, tension: float | None = None) -> float:
    """The dancer mass M for which eq (21) gives 2 t_r: M = 2 t_r (k + K1 + K2)/((K1 + K2) g).

    Parameters
    ----------
    section : DancerSection
        Its dancer's spring k and the spans' K1 + K2 are used.
    tension : float, optional
        Reference tension t_r, N (default: the section's).

    Examples
    --------
    >>> from webtension.model.presets import osu_section
    >>> s = osu_section()
    >>> m = required_mass(s)
    >>> from webtension.model.params import PassiveDancer
    >>> heavy = s.replace(dancer=PassiveDancer(mass=m, spring=400.0, damping=60.0))
    >>> round(equilibrium_tension_sum(heavy), 6) == round(2 * s.tension, 6)
    True
    """
    dancer = require_dancer(section)
    t_r = section.tension if tension is None else float(tension)
    if not t_r > 0:
        raise ParameterError("tension", tension, "> 0 N")
    K = span_stiffness(section)
    return 2.0 * t_r * (dancer.spring + K) / (K * GRAVITY)


def required_spring(section: DancerSection, *, tension: float | None = None) -> float:
    """The spring k for which eq (21) gives 2 t_r with the section's mass: k = K(Mg/(2t_r) − 1).

    A dancer lighter than 2 t_r / g cannot hold the tension with any spring (eq 21 says the
    mass "cannot be arbitrarily small"); that is a :class:`ParameterError` on ``mass``.

    Parameters
    ----------
    section : DancerSection
        The dancer section (web, rollers, spans, speed, with its passive dancer).
    tension : float, optional
        Reference tension t_r, N (default: the section's).

    Examples
    --------
    >>> from webtension.model.presets import osu_section
    >>> from webtension.model.params import PassiveDancer
    >>> s = osu_section().replace(dancer=PassiveDancer(mass=8.0, spring=0.0, damping=60.0))
    >>> round(required_spring(s), 1)
    4241.1
    """
    dancer = require_dancer(section)
    t_r = section.tension if tension is None else float(tension)
    if not t_r > 0:
        raise ParameterError("tension", tension, "> 0 N")
    minimum = 2.0 * t_r / GRAVITY
    if dancer.mass < minimum:
        raise ParameterError("mass", dancer.mass, f">= 2 t_r / g = {minimum:.4g} kg to hold "
                             f"t_r = {t_r:.4g} N (eq 21), whatever the spring")
    return span_stiffness(section) * (dancer.mass * GRAVITY / (2.0 * t_r) - 1.0)
