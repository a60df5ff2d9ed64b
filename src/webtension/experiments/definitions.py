"""The paper's experiments and the numbers it reports, as data, each with its source.

Everything here comes from Section 5 and Section 6 of Dwivedula, Zhu & Pagilla (2006); the
clean restatement is ``/work/shared/paper-notes.md`` ("Experiments", "Conclusions the paper
draws"). Nothing in this module is simulated: it is what a reviewer holds next to the report.

A :class:`PaperNumber` is either a number (``value``), a range (``low``/``high``), or a
qualitative statement (``statement``) with the criterion this project uses to decide whether a
simulated number agrees with it (``criterion``, stated in words, applied in code by
:func:`agrees`).

Examples
--------
>>> number = paper_number("endless-56fpm", "passive reduction")
>>> number.value, number.unit, number.source
(28.0, '%', 'Section 5.1, Fig. 11')
>>> agrees(number, 27.0), agrees(number, 60.0)
(True, False)
>>> agrees(paper_number("fife-300fpm-15lbf", "PI reduction"), 45.0)
True
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from webtension.errors import ParameterError
from webtension.units import to_si

__all__ = [
    "CONCLUSIONS",
    "ENDLESS_RUNS",
    "FIFE_CONTROLLERS",
    "FIFE_RUNS",
    "FIG15_FREQUENCIES_HZ",
    "FIG15_TENSIONS_N",
    "OSU_REFERENCE_TENSION_N",
    "PAPER",
    "PAPER_NUMBERS",
    "EndlessRun",
    "FifeRun",
    "PaperConclusion",
    "PaperNumber",
    "agrees",
    "paper_number",
]

#: The citation every number below comes from.
PAPER = ("R.V. Dwivedula, Y. Zhu, P.R. Pagilla, Characteristics of active and passive dancers: "
         "A comparative study, Control Engineering Practice 14 (2006) 409-423")

#: Reference tension of every endless-platform run, N (8.2 lbf; Section 5.1).
OSU_REFERENCE_TENSION_N = to_si("8.2 lbf", "force", "tension")

#: Frequencies of the Fig. 15 summary, Hz.
FIG15_FREQUENCIES_HZ: tuple[float, ...] = (3.5, 5.5, 7.5, 13.5, 15.5)

#: Reference tensions of the Fife line (15 lbf and 20 lbf), N.
FIG15_TENSIONS_N: tuple[float, ...] = (to_si("15 lbf", "force", "tension"),
                                       to_si("20 lbf", "force", "tension"))

#: The controllers of Section 4 used on the Fife line, in the paper's order.
FIFE_CONTROLLERS: tuple[str, ...] = ("pi", "imc", "stc")


@dataclass(frozen=True)
class EndlessRun:
    """One speed of the OSU endless-platform experiment (Figs. 11 and 12).

    Parameters
    ----------
    key : str
        Identifier used in file names and in ``summary.json`` (``"endless-56fpm"``).
    speed_fpm : float
        Web speed as the paper states it, ft/min.
    speed : float
        The same speed, m/s (the paper's own metric figure).
    fundamental_hz : float
        Fundamental frequency of the tension disturbance the paper reports, Hz.
    figure : str
        The paper's figure for this run.
    """

    key: str
    speed_fpm: float
    speed: float
    fundamental_hz: float
    figure: str


@dataclass(frozen=True)
class FifeRun:
    """One speed/tension of the Fife unwind/rewind experiment (Figs. 13 and 14).

    Parameters
    ----------
    key : str
        Identifier (``"fife-300fpm-15lbf"``).
    speed_fpm : float
        Web speed as the paper states it, ft/min.
    speed : float
        The same speed, m/s.
    tension_lbf : float
        Reference tension as the paper states it, lbf.
    tension : float
        The same tension, N.
    fundamental_hz : float
        Fundamental frequency of the disturbance the paper reports, Hz.
    figure : str
        The paper's figure for this run.
    switch_on_s : float
        Time at which the active dancer is switched on, s ("around 10 s").
    """

    key: str
    speed_fpm: float
    speed: float
    tension_lbf: float
    tension: float
    fundamental_hz: float
    figure: str
    switch_on_s: float = 10.0


#: The endless-platform runs: 56 fpm (Fig. 11) and 200 fpm (Fig. 12).
ENDLESS_RUNS: tuple[EndlessRun, ...] = (
    EndlessRun("endless-56fpm", 56.0, 0.284, 0.74, "Fig. 11"),
    EndlessRun("endless-200fpm", 200.0, 1.016, 2.7, "Fig. 12"),
)

#: The Fife runs: the two the paper shows (15 lbf at 300 and 700 fpm, Figs. 13 and 14) and the
#: same speeds at 20 lbf, which the paper summarizes with them ("30-60 %", Fig. 15).
FIFE_RUNS: tuple[FifeRun, ...] = (
    FifeRun("fife-300fpm-15lbf", 300.0, 1.52, 15.0, FIG15_TENSIONS_N[0], 5.5, "Fig. 13"),
    FifeRun("fife-700fpm-15lbf", 700.0, 3.5, 15.0, FIG15_TENSIONS_N[0], 7.5, "Fig. 14"),
    FifeRun("fife-300fpm-20lbf", 300.0, 1.52, 20.0, FIG15_TENSIONS_N[1], 5.5, "Fig. 15"),
    FifeRun("fife-700fpm-20lbf", 700.0, 3.5, 20.0, FIG15_TENSIONS_N[1], 7.5, "Fig. 15"),
)


@dataclass(frozen=True)
class PaperNumber:
    """A number (or a qualitative result) the paper reports.

    Parameters
    ----------
    experiment : str
        Key of the experiment (``"endless-56fpm"``, ``"fife-300fpm-15lbf"``).
    quantity : str
        What is measured (``"passive reduction"``).
    unit : str
        Unit of the number (``"%"``, ``"Hz"``).
    source : str
        Where in the paper (section and figure).
    value : float, optional
        The number, when the paper gives one ("around 28 %").
    low, high : float, optional
        A range the paper gives ("30-60 %").
    statement : str, optional
        The paper's words, for a qualitative result.
    tolerance : float
        For a single number: the absolute difference still counted as agreement (the paper's
        "around"), in ``unit``.
    criterion : str
        How agreement is decided, in words (shown in the report).
    """

    experiment: str
    quantity: str
    unit: str
    source: str
    value: float | None = None
    low: float | None = None
    high: float | None = None
    statement: str | None = None
    tolerance: float = 0.0
    criterion: str = ""

    @property
    def paper(self) -> float | str:
        """What ``summary.json`` shows in ``paper``: the number, ``"low-high"`` or the words."""
        if self.value is not None:
            return self.value
        if self.low is not None and self.high is not None:
            return f"{self.low:g}-{self.high:g}"
        return self.statement or ""


def _criterion_number(value: float, tolerance: float, unit: str) -> str:
    spread = f"{tolerance:g} points" if unit == "%" else f"{tolerance:g} {unit}"
    return f"within ±{spread} of {value:g} {unit} (the paper says 'around')"


def _n(experiment: str, quantity: str, value: float, unit: str, source: str,
       tolerance: float) -> PaperNumber:
    return PaperNumber(experiment, quantity, unit, source, value=value, tolerance=tolerance,
                       criterion=_criterion_number(value, tolerance, unit))


_FIFE_RANGE = "between 20 % and 70 % (the paper's 'around 30-60 %', widened by 10 points)"

#: Every number the paper reports, in the order of the paper.
PAPER_NUMBERS: tuple[PaperNumber, ...] = (
    _n("endless-56fpm", "fundamental frequency", 0.74, "Hz", "Section 5.1, Fig. 11", 0.05),
    _n("endless-56fpm", "passive reduction", 28.0, "%", "Section 5.1, Fig. 11", 10.0),
    _n("endless-56fpm", "active reduction", 75.0, "%", "Section 5.1, Fig. 11", 10.0),
    _n("endless-200fpm", "fundamental frequency", 2.7, "Hz", "Section 5.1, Fig. 12", 0.15),
    PaperNumber("endless-200fpm", "passive reduction", "%", "Section 5.1, Fig. 12",
                statement="not much attenuation", high=10.0,
                criterion="below 10 % ('not much tension disturbance attenuation')"),
    PaperNumber("endless-200fpm", "active reduction", "%", "Section 5.1, Fig. 12",
                statement="much less than at 0.74 Hz",
                criterion="below two thirds of the simulated active reduction at 56 fpm "
                          "('similar performance was not seen')"),
    *(
        PaperNumber(run.key, f"{controller.upper()} reduction", "%",
                    f"Section 5.2, {run.figure}", low=30.0, high=60.0, criterion=_FIFE_RANGE)
        for run in FIFE_RUNS for controller in FIFE_CONTROLLERS
    ),
    *(
        PaperNumber(run.key, "fundamental frequency", "Hz", f"Section 5.2, {run.figure}",
                    value=run.fundamental_hz, tolerance=0.3,
                    criterion=_criterion_number(run.fundamental_hz, 0.3, "Hz"))
        for run in FIFE_RUNS if run.figure in ("Fig. 13", "Fig. 14")
    ),
)


def paper_number(experiment: str, quantity: str) -> PaperNumber:
    """The paper's number for ``experiment`` and ``quantity``.

    Parameters
    ----------
    experiment : str
        Experiment key, e.g. ``"endless-56fpm"``.
    quantity : str
        Quantity, e.g. ``"passive reduction"``.

    Returns
    -------
    PaperNumber

    Raises
    ------
    ParameterError
        When the paper reports no such number.
    """
    for number in PAPER_NUMBERS:
        if number.experiment == experiment and number.quantity == quantity:
            return number
    known = sorted({f"{n.experiment}/{n.quantity}" for n in PAPER_NUMBERS})
    raise ParameterError("experiment/quantity", f"{experiment}/{quantity}",
                         f"one of {', '.join(known)}")


def agrees(number: PaperNumber, simulated: float | None, *,
           reference: float | None = None) -> bool | None:
    """Whether a simulated value agrees with the paper's, by the number's stated criterion.

    Parameters
    ----------
    number : PaperNumber
        The paper's number.
    simulated : float or None
        The simulated value (None or NaN: not simulated, the answer is None).
    reference : float, optional
        For the relative criterion of the 200 fpm active run: the simulated active reduction at
        56 fpm.

    Returns
    -------
    bool or None
        None when there is nothing to compare.
    """
    if simulated is None or not math.isfinite(simulated):
        return None
    if number.value is not None:
        return abs(simulated - number.value) <= number.tolerance
    if number.low is not None and number.high is not None:
        return number.low - 10.0 <= simulated <= number.high + 10.0
    if number.high is not None:
        return simulated < number.high
    if reference is None or not math.isfinite(reference):
        return None
    return simulated < (2.0 / 3.0) * reference


@dataclass(frozen=True)
class PaperConclusion:
    """One conclusion of the paper (Section 6) and how this project tests it.

    Parameters
    ----------
    key : str
        Short identifier (``"passive-low-frequency"``).
    text : str
        The conclusion, as the paper draws it.
    test : str
        What the simulation must show for the conclusion to hold.
    """

    key: str
    text: str
    test: str


#: The five conclusions of Section 6 (paper-notes.md, last section).
CONCLUSIONS: tuple[PaperConclusion, ...] = (
    PaperConclusion(
        "passive-low-frequency",
        "1. A passive dancer attenuates only low-frequency disturbances; near and above its "
        "resonance it does nothing or amplifies.",
        "holds if the simulated passive reduction at 0.74 Hz exceeds that at 2.7 Hz by >= 10 "
        "points, the 2.7 Hz reduction is < 10 %, r(ω) of the calibrated dancer is >= 0.9 from "
        "its resonance up, and both runs are working loops"),
    PaperConclusion(
        "active-wider-band",
        "2. An active dancer attenuates over a wider band, up to its actuator bandwidth, and "
        "admits advanced control on the same mechanics.",
        "holds if on the Fife line, at every Fig. 15 frequency, the best working active "
        "controller (PI, IMC, STC retuned per point to Ms <= 1.6; failed loops 0 %) beats a "
        "passive dancer simulated on the same line by >= 10 points, and the mean of "
        "max(IMC, STC) - PI over the points exceeds 5 points"),
    PaperConclusion(
        "span-constraint",
        "3. Active dancers require L1 > L2/2.",
        "holds if in the nonlinear simulator, the PI retuned at every L2/L1 (Ms <= 1.6), the "
        "mean reduction over L2/L1 > 2 is below half of that over L2/L1 < 2 (a ratio where "
        "nothing works is NaN, reported, and counts as 0 % above 2)"),
    PaperConclusion(
        "actuator-bandwidth",
        "4. Higher actuator bandwidth and load capacity buy tighter tension tolerance at "
        "higher cost.",
        "holds if, controllers retuned per actuator, the best working controller's "
        "peak-to-peak tension is >= 20 % tighter with the fastest than with the slowest "
        "actuator (and never looser by > 5 % from one bandwidth to the next) in at least half "
        "of the disturbances, and the larger force capacity is never looser by > 5 % and is "
        ">= 20 % tighter somewhere"),
    PaperConclusion(
        "load-cell",
        "5. Load-cell response time, location and bandwidth matter (left for future work).",
        "holds if, the PI retuned per load cell, the reduction changes by > 5 points or the "
        "peak-to-peak tension by > 20 % between the fastest and slowest load cell or the two "
        "locations, at 56 or 200 fpm"),
)
