"""What an experiment hands back to the report: comparisons, figures, data, honesty records.

Every experiment of :mod:`webtension.experiments` returns one :class:`ExperimentResult`. The
orchestrator (:mod:`webtension.experiments.reproduce`) collects them, writes the CSV data and
PNGs, and builds ``summary.json`` from the :class:`Comparison` and :class:`Verdict` objects;
their ``as_dict`` methods produce exactly the keys of the public contract (``experiment``,
``quantity``, ``paper``, ``simulated``, ``unit``; ``conclusion``, ``holds``, ``evidence``).

Examples
--------
>>> from webtension.experiments.definitions import paper_number
>>> row = Comparison.against(paper_number("endless-56fpm", "passive reduction"), 26.5,
...                          model="nonlinear simulator")
>>> row.as_dict()["paper"], row.as_dict()["simulated"], row.agrees
(28.0, 26.5, True)
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from webtension.analysis.working_loop import LoopAssessment
from webtension.core.results import ResultProtocol, SignalTable
from webtension.experiments.definitions import PaperNumber, agrees

__all__ = [
    "Assumption",
    "Calibration",
    "Comparison",
    "ExperimentResult",
    "FigureOutput",
    "Verdict",
    "comparison_table",
    "plot_comparisons",
]

#: The rows of a comparison table: the paper's number, then the simulated one.
COMPARISON_ROWS: tuple[str, ...] = ("paper", "simulated")


def _clean(value: float | None, digits: int = 4) -> float | None:
    if value is None or not math.isfinite(value):
        return None
    return float(round(value, digits))


@dataclass(frozen=True)
class Comparison:
    """One row of the summary table: the paper's number beside the simulated one.

    Parameters
    ----------
    experiment : str
        Experiment key (``"endless-56fpm"``).
    quantity : str
        What is compared (``"passive reduction"``).
    paper : float or str or None
        The paper's number, range (``"30-60"``) or words; None when the paper gives none
        legibly (Fig. 15 bars).
    simulated : float or None
        The simulated value; None when the simulation could not be run (``note`` says why).
    unit : str
        Unit of both.
    agrees : bool or None
        Whether they agree by ``criterion``; None when there is nothing to compare.
    criterion : str
        How agreement was decided.
    model : str
        Which model produced ``simulated`` ("nonlinear simulator", "paper linear model"...).
    source : str
        Where in the paper.
    note : str
        Anything the reader must know (a calibration target, a missing piece).
    role : str
        ``"prediction"`` (the default), ``"calibrated"`` (a parameter was fitted to this very
        number: agreement by construction) or ``"input"`` (the number follows from the inputs
        by construction, e.g. fundamental = speed / circumference: not evidence of agreement,
        ``agrees`` is None).
    working : bool
        Whether the run behind the number was a working loop
        (:func:`webtension.analysis.working_loop.assess_loop`); for a number no loop is
        involved in (a fundamental frequency), whether its run had no event. A row with
        ``working`` false has no ``simulated`` reduction and ``agrees`` false.
    events : tuple of str
        Why it was not a working loop (``"span11 slack at 11.78 s"``); empty otherwise.
    """

    experiment: str
    quantity: str
    paper: float | str | None
    simulated: float | None
    unit: str
    agrees: bool | None = None
    criterion: str = ""
    model: str = ""
    source: str = ""
    note: str = ""
    role: str = "prediction"
    working: bool = True
    events: tuple[str, ...] = ()

    @classmethod
    def against(cls, number: PaperNumber, simulated: float | None, *, model: str,
                reference: float | None = None, note: str = "",
                assessment: LoopAssessment | None = None, role: str = "prediction"
                ) -> Comparison:
        """Compare a simulated value with a :class:`PaperNumber`.

        Parameters
        ----------
        number : PaperNumber
            The paper's number.
        simulated : float or None
            The simulated value.
        model : str
            Which model produced it.
        reference : float, optional
            Passed to :func:`~webtension.experiments.definitions.agrees` (relative criteria).
        note : str
            Extra note for the report.
        assessment : LoopAssessment, optional
            The working-loop verdict of the run; a run that is not a working loop yields no
            number (``simulated`` None) and ``agrees`` false.
        role : str
            ``"prediction"``, ``"calibrated"`` or ``"input"`` (then ``agrees`` is None).

        Returns
        -------
        Comparison
        """
        value = _clean(simulated)
        if assessment is not None and not assessment.working:
            measured = "" if value is None else f" (its FFT line alone would read {value:g})"
            return cls(number.experiment, number.quantity, number.paper, None, number.unit,
                       False, number.criterion, model, number.source,
                       f"not a working loop: {assessment.summary()}{measured}"
                       + (f"; {note}" if note else ""), role, False, tuple(assessment.events))
        verdict = None if role == "input" else agrees(number, value, reference=reference)
        return cls(number.experiment, number.quantity, number.paper, value, number.unit,
                   verdict, number.criterion, model, number.source, note, role)

    def as_dict(self) -> dict[str, Any]:
        """The row as ``summary.json`` stores it (contract keys first)."""
        return {
            "experiment": self.experiment,
            "quantity": self.quantity,
            "paper": self.paper,
            "simulated": _clean(self.simulated),
            "unit": self.unit,
            "agrees": self.agrees,
            "criterion": self.criterion,
            "model": self.model,
            "source": self.source,
            "note": self.note,
            "role": self.role,
            "working": bool(self.working),
            "events": list(self.events),
        }


@dataclass(frozen=True)
class Verdict:
    """Whether the simulation supports one of the paper's conclusions.

    Parameters
    ----------
    conclusion : str
        The conclusion as the paper draws it.
    holds : bool
        True only when the computed evidence supports it.
    evidence : str
        The numbers behind the verdict, in words.
    key : str
        Short identifier of the conclusion.
    ensemble : dict
        The study engine's keys (``verdict``, ``probability``, ``interval``, ...;
        :func:`webtension.experiments.ensemble.conclusion_fields`); empty when not run.
    """

    conclusion: str
    holds: bool
    evidence: str
    key: str = ""
    ensemble: dict[str, Any] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        """The verdict as ``summary.json`` stores it (the ensemble's keys beside the rest)."""
        return {"conclusion": self.conclusion, "holds": bool(self.holds),
                "evidence": self.evidence, "key": self.key, **self.ensemble}


@dataclass(frozen=True)
class Assumption:
    """A parameter the paper does not give, with the value used and why.

    Parameters
    ----------
    parameter : str
        Name of the parameter.
    value : str
        Value with its unit.
    reasoning : str
        Why this value.
    """

    parameter: str
    value: str
    reasoning: str


@dataclass(frozen=True)
class Calibration:
    """A parameter fitted to one of the paper's numbers, and whether the fit reached it.

    Parameters
    ----------
    parameter : str
        Name of the fitted parameter.
    value : float
        Fitted value.
    unit : str
        Its unit.
    target : float
        The paper's number it was fitted to (in ``target_unit``).
    achieved : float
        What the fitted value gives in the model used for fitting (in ``target_unit``).
    reached : bool
        ``|achieved - target| <= tolerance``; a fit that is not reached is reported as such.
    target_unit : str
        Unit of ``target`` and ``achieved``.
    tolerance : float
        The tolerance of ``reached``, in ``target_unit``.
    fitted_to : str
        The target in words, with its source in the paper.
    method : str
        How it was fitted (model, solver).
    """

    parameter: str
    value: float
    unit: str
    target: float
    achieved: float
    reached: bool
    target_unit: str
    tolerance: float
    fitted_to: str
    method: str

    @classmethod
    def fit(cls, parameter: str, value: float, unit: str, *, target: float, achieved: float,
            target_unit: str, fitted_to: str, method: str, tolerance: float = 1.0
            ) -> Calibration:
        """A calibration whose ``reached`` is decided from ``target`` and ``achieved``.

        Parameters
        ----------
        parameter, unit, target_unit, fitted_to, method : str
            As in the class.
        value, target, achieved, tolerance : float
            As in the class.

        Returns
        -------
        Calibration
        """
        reached = bool(math.isfinite(achieved) and abs(achieved - target) <= tolerance)
        return cls(parameter, float(value), unit, float(target), float(achieved), reached,
                   target_unit, float(tolerance), fitted_to, method)

    def as_dict(self) -> dict[str, Any]:
        """The entry of ``summary.json``'s ``calibrations``."""
        return {"parameter": self.parameter, "value": float(self.value), "unit": self.unit,
                "target": self.target, "achieved": _clean(self.achieved), "reached": self.reached,
                "target_unit": self.target_unit, "tolerance": self.tolerance,
                "fitted_to": self.fitted_to, "method": self.method}


@dataclass
class FigureOutput:
    """A rendered figure and the data behind it.

    Parameters
    ----------
    name : str
        File stem: ``<name>.png`` and ``<name>.csv`` are written.
    title : str
        Title in the report.
    caption : str
        What the figure shows and how it compares with the paper's.
    png : bytes
        The PNG image.
    data : pandas.DataFrame
        The numbers plotted (written as ``<name>.csv``).
    """

    name: str
    title: str
    caption: str
    png: bytes
    data: pd.DataFrame


@dataclass(repr=False)
class ExperimentResult(ResultProtocol):
    """Everything one experiment produced.

    Follows the result protocol (:class:`webtension.core.results.ResultProtocol`): its
    comparisons are the signals (:func:`comparison_table`: ``<experiment>.<quantity>`` in its
    unit, rows ``paper`` and ``simulated``); ``plot()`` draws the simulated numbers relative to
    the paper's; ``success`` is false when it failed or missed a number.

    Parameters
    ----------
    key : str
        Identifier (``"endless"``).
    title : str
        Section title in the report.
    description : str
        What was run, on which model, with which disturbance.
    comparisons : list of Comparison
        Rows of the summary table.
    figures : list of FigureOutput
        Figures with their data.
    assumptions : list of Assumption
        Parameters the paper does not give.
    calibrations : list of Calibration
        Parameters fitted to the paper's numbers.
    failed : str
        The error when the experiment raised ("" otherwise); the CLI then exits with code 1.
    missing : list of str
        Numbers that could not be computed, and why (shown prominently in the report).
    notes : list of str
        What happened in the runs that the reader should know (slack web, end stops).
    metrics : dict
        Named numbers other parts (the conclusions) read, e.g. ``"passive_56"``.
    tables : dict of str to DataFrame
        Extra tables (written as CSV, shown in the report).
    evidence : dict of str to str
        Verdict texts the conclusions quote (a study's own test, in words).
    elapsed_s : float
        Wall-clock time the experiment took, s (set by the orchestrator).
    """

    key: str
    title: str
    description: str = ""
    comparisons: list[Comparison] = field(default_factory=list)
    figures: list[FigureOutput] = field(default_factory=list)
    assumptions: list[Assumption] = field(default_factory=list)
    calibrations: list[Calibration] = field(default_factory=list)
    failed: str = ""
    missing: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    metrics: dict[str, float] = field(default_factory=dict)
    tables: dict[str, pd.DataFrame] = field(default_factory=dict)
    evidence: dict[str, str] = field(default_factory=dict)
    elapsed_s: float = 0.0

    @property
    def success(self) -> bool:
        """Whether the experiment ran and computed every number it set out to."""
        return not self.failed and not self.missing

    @property
    def message(self) -> str:
        """How it ended: the failure, the missing numbers, or how many rows agree."""
        if self.failed:
            return f"failed: {self.failed}"
        agreeing = sum(1 for c in self.comparisons if c.agrees)
        judged = sum(1 for c in self.comparisons if c.agrees is not None)
        missing = f"; {len(self.missing)} numbers missing" if self.missing else ""
        return f"{agreeing} of {judged} compared numbers agree with the paper{missing}"

    def signal_table(self) -> SignalTable:
        """The comparisons: one signal per compared quantity (see :func:`comparison_table`).

        Returns
        -------
        SignalTable
        """
        return comparison_table(self.comparisons, title=self.title,
                                attrs={"experiment": self.key, **self.metrics})

    def plot(self, signals: Iterable[str] | None = None, ax: Any = None) -> Any:
        """The simulated numbers relative to the paper's (:func:`plot_comparisons`).

        Parameters
        ----------
        signals : iterable of str, optional
            Ignored (every numeric comparison is drawn).
        ax : matplotlib Axes, optional
            Where to draw (default: a new figure).

        Returns
        -------
        matplotlib.axes.Axes
        """
        return plot_comparisons(self.comparisons, ax=ax, title=self.title)

    def _summary(self) -> list[tuple[str, Any]]:
        return [("key", self.key), ("comparisons", len(self.comparisons)),
                ("success", self.success)]


def _signal_names(comparisons: Sequence[Comparison]) -> tuple[str, ...]:
    """``<experiment>.<quantity>``, made unique with the model (and a count) where needed."""
    names: list[str] = []
    for c in comparisons:
        name = f"{c.experiment}.{c.quantity}"
        if name in names:
            name = f"{name} [{c.model}]"
        base, count = name, 2
        while name in names:
            name, count = f"{base} #{count}", count + 1
        names.append(name)
    return tuple(names)


def _number(value: float | str | None) -> float:
    """A paper number as a float (NaN for a range, words or none)."""
    return float(value) if isinstance(value, int | float) and not isinstance(value, bool) \
        else math.nan


def comparison_table(comparisons: Sequence[Comparison], *, title: str = "",
                     attrs: dict[str, Any] | None = None) -> SignalTable:
    """Comparisons as protocol signals: one per quantity, rows ``paper`` and ``simulated``.

    A quantity is a signal ``<experiment>.<quantity>`` in its own unit; the index (``source``)
    is :data:`COMPARISON_ROWS`, so ``frame.loc["simulated", name]`` is the simulated number.
    A paper number that is a range or words, and a number that could not be simulated, is NaN
    (the text stays in ``attrs["paper_text"]``).

    Parameters
    ----------
    comparisons : sequence of Comparison
        The rows of a summary table.
    title : str
        What they compare.
    attrs : dict, optional
        Further metadata.

    Returns
    -------
    SignalTable
    """
    names = _signal_names(comparisons)
    values = np.array([[_number(c.paper) for c in comparisons],
                       [math.nan if c.simulated is None else float(c.simulated)
                        for c in comparisons]], dtype=float).reshape(2, len(comparisons))
    texts = {n: c.paper for n, c in zip(names, comparisons, strict=True)
             if isinstance(c.paper, str)}
    return SignalTable("source", "1", np.array(COMPARISON_ROWS), names,
                       tuple(c.unit or "1" for c in comparisons), values,
                       attrs={**(attrs or {}), "paper_text": str(texts),
                              "agrees": [c.agrees for c in comparisons]},
                       title=title or "paper against simulation")


def plot_comparisons(comparisons: Sequence[Comparison], *, ax: Any = None,
                     title: str = "") -> Any:
    """Each simulated number as a percentage of the paper's (numbers given by both).

    Parameters
    ----------
    comparisons : sequence of Comparison
        The rows to draw.
    ax : matplotlib Axes, optional
        Where to draw (default: a new figure).
    title : str
        The axes' title.

    Returns
    -------
    matplotlib.axes.Axes
    """
    import matplotlib.pyplot as plt

    rows = [(n, c) for n, c in zip(_signal_names(comparisons), comparisons, strict=True)
            if math.isfinite(_number(c.paper)) and _number(c.paper) != 0.0
            and c.simulated is not None]
    if ax is None:
        _, ax = plt.subplots(figsize=(8, 0.6 + 0.3 * max(len(rows), 1)))
    ratios = [100.0 * (c.simulated or 0.0) / _number(c.paper) for _, c in rows]
    colours = ["tab:green" if c.agrees else "tab:red" for _, c in rows]
    ax.barh([n for n, _ in rows], ratios, color=colours)
    ax.axvline(100.0, color="grey", lw=0.8)
    ax.set_xlabel("simulated / paper (%)")
    ax.set_title(title or "paper against simulation (green: agrees)")
    ax.invert_yaxis()
    return ax
