"""The active dancer's span constraint L2 < 2·L1: zeros of D_ad and a plain-words verdict.

The constant term of D_ad (eq 13) is β(2/τ2 − 1/τ1); it is negative when L2 > 2 L1, and the
transfer function from the dancer velocity U to the downstream tension T2 then has a zero in
the right half plane (non-minimum phase): the tension first moves the wrong way, which limits
how fast any controller can act. Without the paper's X terms (``x_terms=False``) the constant
term vanishes and no right-half-plane zero appears for any geometry.

Examples
--------
>>> from webtension.model.presets import osu_section
>>> ok = check_active_constraint(osu_section())
>>> ok.satisfied, ok.non_minimum_phase
(True, False)
>>> bad = check_active_constraint(osu_section().replace(L1=0.4, L2=1.0))
>>> bad.satisfied, bad.non_minimum_phase
(False, True)
>>> print(bad.explanation)  # doctest: +ELLIPSIS
L2 = 1 m is more than twice L1 = 0.4 m: ...
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from webtension.analysis.frequency import x_terms_of
from webtension.core.results import ResultProtocol, SignalTable
from webtension.model.paper_active import active_io_polynomials, active_transfer_polynomials
from webtension.model.params import DancerSection

__all__ = ["ConstraintCheck", "check_active_constraint", "dancer_velocity_zeros"]


@dataclass(frozen=True, eq=False, repr=False)
class ConstraintCheck(ResultProtocol):
    """The verdict on an active dancer's span geometry.

    Follows the result protocol (:class:`webtension.core.results.ResultProtocol`): over
    ``zero`` (their number), the signals ``real``, ``imag`` (rad/s), ``freq_hz`` (|z|/2π, Hz)
    and ``rhp`` (1 in the right half plane); ``plot()`` is the zero map; ``message`` the
    verdict.

    Attributes
    ----------
    L1, L2 : float
        Spans upstream and downstream of the dancer, m.
    satisfied : bool
        ``L2 < 2 L1`` (the paper's design rule).
    zeros : ndarray of complex
        Zeros of U→T2 (roots of D_ad, rad/s).
    non_minimum_phase : bool
        Some zero lies in the right half plane (for the chosen model).
    model : str
        ``"paper"`` or ``"physical"``.
    explanation : str
        One sentence for a line engineer.
    """

    L1: float
    L2: float
    satisfied: bool
    zeros: NDArray[np.complex128]
    non_minimum_phase: bool
    model: str
    explanation: str

    @property
    def rhp_zeros(self) -> NDArray[np.complex128]:
        """The right-half-plane zeros, rad/s."""
        return np.asarray(self.zeros[self.zeros.real > _tolerance(self.zeros)], dtype=complex)

    def zeros_as_pairs(self) -> list[list[float]]:
        """Zeros as ``[[real, imag], ...]`` in rad/s (JSON friendly)."""
        return [[float(z.real), float(z.imag)] for z in self.zeros]

    @property
    def success(self) -> bool:
        """True: the zeros were found (a non-minimum-phase verdict is a finding)."""
        return True

    @property
    def message(self) -> str:
        """The verdict for a line engineer."""
        return self.explanation

    def signal_table(self) -> SignalTable:
        """One row per zero: ``real``, ``imag`` (rad/s), ``freq_hz`` (|z|/2π), ``rhp`` (0/1).

        Returns
        -------
        SignalTable
        """
        tol = _tolerance(self.zeros)
        values = np.column_stack([self.zeros.real, self.zeros.imag,
                                  np.abs(self.zeros) / (2 * np.pi),
                                  (self.zeros.real > tol).astype(float)])
        return SignalTable("zero", "1", np.arange(self.zeros.size, dtype=float),
                           ("real", "imag", "freq_hz", "rhp"), ("rad/s", "rad/s", "Hz", "1"),
                           values, attrs={"L1_m": self.L1, "L2_m": self.L2,
                                          "satisfied": self.satisfied,
                                          "non_minimum_phase": self.non_minimum_phase,
                                          "model": self.model},
                           title=f"zeros of U→T2, L1 = {self.L1:g} m, L2 = {self.L2:g} m")

    def plot(self, signals: Iterable[str] | None = None, ax: Any = None) -> Any:
        """The zeros in the complex plane (right-half-plane ones in red).

        Parameters
        ----------
        signals : iterable of str, optional
            Ignored.
        ax : matplotlib Axes, optional
            Where to draw (default: a new figure).

        Returns
        -------
        matplotlib.axes.Axes
        """
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots(figsize=(5, 4))
        rhp = self.zeros.real > _tolerance(self.zeros)
        ax.plot(self.zeros.real[~rhp], self.zeros.imag[~rhp], "o", mfc="none", label="zeros")
        ax.plot(self.zeros.real[rhp], self.zeros.imag[rhp], "o", color="red",
                label="right half plane")
        ax.axvline(0.0, color="grey", lw=0.8)
        ax.set_xlabel("real (rad/s)")
        ax.set_ylabel("imag (rad/s)")
        ax.set_title(self.signal_table().title)
        ax.legend(fontsize="small")
        return ax


def _tolerance(zeros: NDArray[np.complex128]) -> float:
    scale = float(np.max(np.abs(zeros))) if zeros.size else 1.0
    return 1e-10 * max(scale, 1.0)


def dancer_velocity_zeros(section: DancerSection, *, model: str = "paper"
                          ) -> NDArray[np.complex128]:
    """Zeros of U→T2 in rad/s: roots of D_ad (13), or of its γ-kept numerator when the bearing
    friction is not zero (which adds a zero near −γ/β).

    Parameters
    ----------
    section : DancerSection
        The dancer section (web, rollers, spans, speed).
    model : {"paper", "physical"}
        The paper's equations as published, or without the X terms.

    Examples
    --------
    >>> from webtension.model.presets import osu_section
    >>> len(dancer_velocity_zeros(osu_section()))
    3
    """
    x_terms = x_terms_of(model)
    if section.gamma > 0.0:
        num = active_transfer_polynomials(section, x_terms=x_terms)["U_to_T2"][0]
    else:
        num = active_io_polynomials(section, x_terms=x_terms).D_ad
    num = np.trim_zeros(np.asarray(num, dtype=float), "f")
    return np.asarray(np.roots(num), dtype=complex)


def _explain(L1: float, L2: float, rhp: NDArray[np.complex128], model: str) -> str:
    if model == "physical":
        paper = "would" if L2 > 2 * L1 else "would not"
        return (f"Without the paper's X terms (spans modelled from conservation of mass) moving "
                f"the dancer has no wrong-way tension response for any spans, so L2 = {L2:.3g} m "
                f"and L1 = {L1:.3g} m do not limit the tension loop here; the paper's model "
                f"{paper} flag this geometry (its rule is L2 < 2·L1 = {2 * L1:.3g} m).")
    if rhp.size:
        z_hz = float(np.min(np.abs(rhp))) / (2 * np.pi)
        return (f"L2 = {L2:.3g} m is more than twice L1 = {L1:.3g} m: when the dancer moves, it "
                f"disturbs the short upstream span more than it corrects the long downstream "
                f"one, and the web carries that disturbance to the load cell, so the tension "
                f"first moves the wrong way (a right-half-plane zero at {z_hz:.3g} Hz) and no "
                f"controller can correct it quickly; lengthen L1 beyond {L2 / 2:.3g} m or "
                f"shorten L2 below {2 * L1:.3g} m.")
    if L2 == 2 * L1:
        return (f"L2 = {L2:.3g} m is exactly twice L1 = {L1:.3g} m, the limit of the paper's "
                f"rule: the zero sits at the origin, so a steady dancer velocity no longer "
                f"changes the downstream tension; keep L2 clearly below 2·L1.")
    return (f"L2 = {L2:.3g} m is less than twice L1 = {L1:.3g} m, so moving the dancer pushes "
            f"the downstream tension the intended way from the start and the span geometry does "
            f"not limit the tension loop (the paper's rule L1 > L2/2 = {L2 / 2:.3g} m holds).")


def check_active_constraint(section: DancerSection, *, model: str = "paper") -> ConstraintCheck:
    """Zeros of D_ad, whether any is in the right half plane, and the L2 < 2·L1 verdict.

    Parameters
    ----------
    section : DancerSection
        Spans, web, rollers, speed (bearing friction kept when non-zero).
    model : {"paper", "physical"}
        The paper's model (X terms kept) or the first-principles one.

    Examples
    --------
    >>> from webtension.model.presets import osu_section
    >>> c = check_active_constraint(osu_section().replace(L1=0.4), model="physical")
    >>> c.satisfied, c.non_minimum_phase
    (False, False)
    """
    zeros = dancer_velocity_zeros(section, model=model)
    rhp = zeros[zeros.real > _tolerance(zeros)]
    return ConstraintCheck(L1=section.L1, L2=section.L2, satisfied=section.L2 < 2 * section.L1,
                           zeros=zeros, non_minimum_phase=bool(rhp.size), model=model,
                           explanation=_explain(section.L1, section.L2, rhp, model))
