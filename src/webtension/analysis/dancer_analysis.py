"""The paper's passive and active dancer analyses as results: ``analyze passive/active``.

:func:`analyze_passive` and :func:`analyze_active` compute what ``webtension analyze passive``
and ``webtension analyze active`` show; the CLI only prints or serialises the result
(``as_dict()`` is the ``--json`` object, whose keys are the public contract in
``docs/paper-models.md``). Both follow the result protocol
(:class:`webtension.core.results.ResultProtocol`): the magnitudes are signals over
``frequency`` (Hz), ``to_pandas()``/``to_xarray()`` use the same names, ``plot()`` draws the
magnitude plots of the CLI's ``--plot``.

Examples
--------
>>> import numpy as np
>>> from webtension.model.presets import osu_section
>>> passive = analyze_passive(osu_section(), np.array([0.74, 2.7]))
>>> passive.to_pandas().columns.tolist()
['simplified_attenuation', 'full_T2_over_T0', 'full_T2_over_T3']
>>> round(passive.resonance_hz, 2), passive.success
(21.97, True)
>>> active = analyze_active(osu_section(), np.array([1.0]))
>>> active.non_minimum_phase, active.units["U_to_T2"]
(False, 'N s/m')
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from webtension.core.results import ResultProtocol, SignalTable
from webtension.core.types import FloatArray

if TYPE_CHECKING:
    from webtension.model.params import DancerSection

__all__ = ["ActiveAnalysis", "PassiveAnalysis", "analyze_active", "analyze_passive"]

#: UDUNITS of the gains: tension per tension, tension per dancer speed.
RATIO_UNIT = "1"
TENSION_PER_SPEED_UNIT = "N s/m"


def _finite(values: Iterable[float]) -> list[float | None]:
    """JSON numbers: a non-finite value (an infinite gain) is ``null``."""
    return [float(v) if math.isfinite(float(v)) else None for v in values]


@dataclass(frozen=True, eq=False, repr=False)
class PassiveAnalysis(ResultProtocol):
    """The passive dancer's attenuation (eq 22) and full responses (eq 18) on a grid.

    Attributes
    ----------
    freq_hz : ndarray
        Frequencies, Hz.
    simplified_attenuation : ndarray
        r(ω) of the simplified model, eq (22).
    full_T2_over_T0, full_T2_over_T3 : ndarray
        |T2/T0| and |T2/T3| of the full model, eq (18).
    low_frequency_ratio : float
        k/(k + K1 + K2).
    resonance_hz : float
        √((k + K1 + K2)/M)/2π, Hz.
    equilibrium_tension_sum : float
        t1 + t2 that gravity alone gives at rest (eq 21), N.
    required_mass : float
        The M for which eq (21) gives 2 t_r with this spring, kg.
    tension : float
        The reference tension t_r, N.
    model : str
        ``"paper"`` or ``"physical"``.
    mass : float
        The dancer's moving mass, kg (for the plot's title).
    """

    freq_hz: FloatArray
    simplified_attenuation: FloatArray
    full_T2_over_T0: FloatArray  # noqa: N815 - the paper's symbols
    full_T2_over_T3: FloatArray  # noqa: N815
    low_frequency_ratio: float
    resonance_hz: float
    equilibrium_tension_sum: float
    required_mass: float
    tension: float
    model: str
    mass: float

    @property
    def success(self) -> bool:
        """Whether the attenuation is finite at every frequency."""
        return bool(np.all(np.isfinite(self.simplified_attenuation)))

    @property
    def message(self) -> str:
        """The characteristic numbers, with units."""
        return (f"resonance {self.resonance_hz:.4g} Hz, low-frequency ratio "
                f"{self.low_frequency_ratio:.4g} ({self.model} model)")

    def signal_table(self) -> SignalTable:
        """The three magnitudes over frequency.

        Returns
        -------
        SignalTable
        """
        names = ("simplified_attenuation", "full_T2_over_T0", "full_T2_over_T3")
        values = np.column_stack([self.simplified_attenuation, self.full_T2_over_T0,
                                  self.full_T2_over_T3])
        return SignalTable("frequency", "Hz", self.freq_hz, names, (RATIO_UNIT,) * 3, values,
                           attrs={"low_frequency_ratio": self.low_frequency_ratio,
                                  "resonance_hz": self.resonance_hz,
                                  "equilibrium_tension_sum_N": self.equilibrium_tension_sum,
                                  "required_mass_kg": self.required_mass,
                                  "model": self.model},
                           title=f"Passive dancer (M = {self.mass:g} kg, resonance "
                                 f"{self.resonance_hz:.3g} Hz, {self.model} model)")

    def as_dict(self) -> dict[str, Any]:
        """The ``analyze passive --json`` object (non-finite gains as ``null``).

        Returns
        -------
        dict
            ``freq_hz``, ``simplified_attenuation``, ``low_frequency_ratio``,
            ``resonance_hz``, ``full_T2_over_T0``, ``full_T2_over_T3``.
        """
        return {
            "freq_hz": [float(f) for f in self.freq_hz],
            "simplified_attenuation": _finite(self.simplified_attenuation),
            "low_frequency_ratio": float(self.low_frequency_ratio),
            "resonance_hz": float(self.resonance_hz),
            "full_T2_over_T0": _finite(self.full_T2_over_T0),
            "full_T2_over_T3": _finite(self.full_T2_over_T3),
        }

    def plot(self, signals: Iterable[str] | None = None, ax: Any = None) -> Any:
        """The magnitudes on log-log axes, the resonance marked.

        Parameters
        ----------
        signals : iterable of str, optional
            Ignored: the three magnitudes are drawn.
        ax : matplotlib Axes, optional
            Where to draw (default: a new figure).

        Returns
        -------
        matplotlib.axes.Axes
        """
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots(figsize=(7.5, 4.5))
        f = self.freq_hz
        ax.loglog(f, self.simplified_attenuation, label="r(ω) simplified, eq (22)")
        ax.loglog(f, self.full_T2_over_T0, "--", label="|T2/T0| full, eq (18)")
        ax.loglog(f, self.full_T2_over_T3, ":", label="|T2/T3| full, eq (18)")
        ax.axvline(self.resonance_hz, color="grey", lw=0.8)
        ax.axhline(1.0, color="grey", lw=0.5)
        ax.set_xlabel("frequency (Hz)")
        ax.set_ylabel("magnitude (N/N)")
        ax.set_title(self.signal_table().title)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
        return ax


@dataclass(frozen=True, eq=False, repr=False)
class ActiveAnalysis(ResultProtocol):
    """The active dancer's responses (eq 9), the zeros of D_ad and the L2 < 2·L1 verdict.

    Attributes
    ----------
    freq_hz : ndarray
        Frequencies, Hz.
    U_to_T2 : ndarray
        |T2/U|, N per m/s.
    T0_to_T2, T3_to_T2 : ndarray
        |T2/T0|, |T2/T3|.
    zeros : list of [float, float]
        Zeros of U→T2 as ``[real, imag]``, rad/s.
    non_minimum_phase : bool
        Some zero in the right half plane.
    explanation : str
        The verdict for a line engineer, in one sentence.
    model : str
        ``"paper"`` or ``"physical"``.
    L1, L2 : float
        The spans, m (for the plot's title).
    """

    freq_hz: FloatArray
    U_to_T2: FloatArray  # noqa: N815 - the paper's symbols
    T0_to_T2: FloatArray  # noqa: N815
    T3_to_T2: FloatArray  # noqa: N815
    zeros: list[list[float]]
    non_minimum_phase: bool
    explanation: str
    model: str
    L1: float  # noqa: N815
    L2: float  # noqa: N815

    @property
    def success(self) -> bool:
        """Whether every response is finite (a minimum-phase verdict is a finding, not a
        failure)."""
        return bool(np.all(np.isfinite(np.column_stack([self.U_to_T2, self.T0_to_T2,
                                                        self.T3_to_T2]))))

    @property
    def message(self) -> str:
        """The verdict: minimum phase or not, and why."""
        verdict = "non-minimum phase" if self.non_minimum_phase else "minimum phase"
        return f"U → T2 is {verdict}. {self.explanation}"

    def signal_table(self) -> SignalTable:
        """The three magnitudes over frequency.

        Returns
        -------
        SignalTable
        """
        names = ("U_to_T2", "T0_to_T2", "T3_to_T2")
        values = np.column_stack([self.U_to_T2, self.T0_to_T2, self.T3_to_T2])
        return SignalTable("frequency", "Hz", self.freq_hz, names,
                           (TENSION_PER_SPEED_UNIT, RATIO_UNIT, RATIO_UNIT), values,
                           attrs={"non_minimum_phase": self.non_minimum_phase,
                                  "zeros_rad_s": [c for z in self.zeros for c in z],
                                  "model": self.model},
                           title=f"Active dancer, L1 = {self.L1:g} m, L2 = {self.L2:g} m "
                                 f"({self.model} model)")

    def as_dict(self) -> dict[str, Any]:
        """The ``analyze active --json`` object (non-finite gains as ``null``).

        Returns
        -------
        dict
            ``freq_hz``, ``zeros``, ``non_minimum_phase``, ``U_to_T2``, ``T0_to_T2``,
            ``T3_to_T2``.
        """
        return {
            "freq_hz": [float(f) for f in self.freq_hz],
            "zeros": self.zeros,
            "non_minimum_phase": bool(self.non_minimum_phase),
            "U_to_T2": _finite(self.U_to_T2),
            "T0_to_T2": _finite(self.T0_to_T2),
            "T3_to_T2": _finite(self.T3_to_T2),
        }

    def plot(self, signals: Iterable[str] | None = None, ax: Any = None) -> Any:
        """|T2/U| above, |T2/T0| and |T2/T3| below, on log-log axes.

        Parameters
        ----------
        signals : iterable of str, optional
            Ignored: the three magnitudes are drawn.
        ax : sequence of two matplotlib Axes, optional
            Where to draw (default: a new figure with two rows).

        Returns
        -------
        numpy.ndarray of matplotlib.axes.Axes
            The two axes.
        """
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots(2, 1, figsize=(7.5, 6.0), sharex=True)
        top, bottom = ax
        f = self.freq_hz
        top.loglog(f, self.U_to_T2)
        top.set_ylabel("|T2/U| (N per m/s)")
        top.set_title(self.signal_table().title)
        bottom.loglog(f, self.T0_to_T2, label="|T2/T0|")
        bottom.loglog(f, self.T3_to_T2, "--", label="|T2/T3|")
        bottom.set_ylabel("magnitude (N/N)")
        bottom.set_xlabel("frequency (Hz)")
        for axis in (top, bottom):
            axis.grid(True, which="both", alpha=0.3)
        bottom.legend()
        return np.asarray([top, bottom], dtype=object)


def analyze_passive(section: DancerSection, freq_hz: Sequence[float] | FloatArray, *,
                    model: str = "paper") -> PassiveAnalysis:
    """The passive dancer's attenuation ratio (eq 22), resonance and full responses (eq 18).

    Parameters
    ----------
    section : DancerSection
        The section, with its passive dancer.
    freq_hz : array_like
        Frequencies, Hz.
    model : {"paper", "physical"}
        The paper's equations as published, or without the X terms.

    Returns
    -------
    PassiveAnalysis

    See Also
    --------
    webtension.analysis.attenuation.passive_attenuation : r(ω) alone.
    webtension.analysis.frequency.passive_responses : the full responses.

    Examples
    --------
    >>> from webtension.model.presets import osu_section
    >>> sorted(analyze_passive(osu_section(), [1.0]).as_dict())  # doctest: +NORMALIZE_WHITESPACE
    ['freq_hz', 'full_T2_over_T0', 'full_T2_over_T3', 'low_frequency_ratio', 'resonance_hz',
     'simplified_attenuation']
    """
    from webtension.analysis.attenuation import passive_attenuation
    from webtension.analysis.frequency import passive_responses

    f = np.asarray(freq_hz, dtype=float)
    full = passive_responses(section, f, model=model)
    att = passive_attenuation(section, f)
    mass = section.dancer.mass if section.dancer is not None else math.nan
    return PassiveAnalysis(f, np.asarray(att.ratio, dtype=float), full["T0_to_T2"].magnitude,
                           full["T3_to_T2"].magnitude, float(att.low_frequency_ratio),
                           float(att.resonance_hz), float(att.equilibrium_tension_sum),
                           float(att.required_mass), float(section.tension), model,
                           float(mass))


def analyze_active(section: DancerSection, freq_hz: Sequence[float] | FloatArray, *,
                   model: str = "paper") -> ActiveAnalysis:
    """The active dancer's U→T2, T0→T2, T3→T2 (eq 9), the zeros of D_ad and the verdict.

    Parameters
    ----------
    section : DancerSection
        The section.
    freq_hz : array_like
        Frequencies, Hz.
    model : {"paper", "physical"}
        The paper's equations as published, or without the X terms.

    Returns
    -------
    ActiveAnalysis

    See Also
    --------
    webtension.analysis.constraint.check_active_constraint : the zeros and the verdict.
    webtension.analysis.frequency.active_responses : the responses alone.

    Examples
    --------
    >>> from webtension.model.presets import osu_section
    >>> r = analyze_active(osu_section(), [1.0])
    >>> r.as_dict()["non_minimum_phase"], len(r.zeros)
    (False, 3)
    """
    from webtension.analysis.constraint import check_active_constraint
    from webtension.analysis.frequency import active_responses

    f = np.asarray(freq_hz, dtype=float)
    resp = active_responses(section, f, model=model)
    check = check_active_constraint(section, model=model)
    return ActiveAnalysis(f, resp["U_to_T2"].magnitude, resp["T0_to_T2"].magnitude,
                          resp["T3_to_T2"].magnitude, check.zeros_as_pairs(),
                          bool(check.non_minimum_phase), check.explanation, model,
                          float(section.L1), float(section.L2))
