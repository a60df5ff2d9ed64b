"""The result of a simulation: arrays with names and units, pandas, plots, files.

Columns of :meth:`SimResult.to_pandas` (index ``time_s``):

- ``<span>.tension_N`` and ``<span>.length_m`` for every span;
- ``<element>.speed_m_s`` (web speed on it) for every element;
- ``<element>.torque_Nm`` for driven rollers, unwinds and rewinds;
- ``<dancer>.actuator_force_N`` for active dancers;
- every state, by its name (``<dancer>.position_m``, ``<roller>.omega_rad_s``,
  ``<load cell>.filtered_N``, ...), except span elastic tensions (the tension column says it);
- when the line has a ``[control]`` table: ``control.measurement_N`` (the sampled, noisy,
  quantized load-cell reading the controller saw), ``control.command_m_s`` (its output:
  dancer velocity or speed trim, m/s), ``control.flags`` (its status word);
- ``<span>.slack`` (1 while the span is slack) and ``<dancer>.end_stop`` (+1/-1 while on
  the upper/lower stop, else 0).

The same signals are available without the unit suffix, with the unit as metadata, through the
result protocol (:mod:`webtension.core.results`): ``result.outputs["span6.tension"]``,
``result.units["span6.tension"] == "N"``, ``result.to_xarray()`` (CF ``units`` attributes).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from webtension.core.results import ResultProtocol, SignalTable, axis_label, split_unit
from webtension.core.types import FloatArray
from webtension.errors import ParameterError

__all__ = ["SimEvent", "SimResult", "SimulationWarning"]


class SimulationWarning(UserWarning):
    """A simulation met a reported condition (slack web, dancer on an end stop, divergence)."""


@dataclass(frozen=True)
class SimEvent:
    """Something that happened during a run.

    Parameters
    ----------
    time : float
        When it first happened, s.
    element : str
        Span, element or state it concerns.
    kind : str
        An :class:`webtension.core.events.EventKind` (a string: ``"slack"``, ``"end_stop"``,
        ``"nan"``, ``"runaway_tension"`` or ``"short_span"``); ``MESSAGES[kind]`` there says
        what it means.
    message : str
        One line for a person.
    """

    time: float
    element: str
    kind: str
    message: str


@dataclass(frozen=True, repr=False)
class SimResult(ResultProtocol):
    """Recorded trajectories of a simulation.

    Follows the result protocol (:class:`webtension.core.results.ResultProtocol`):
    ``outputs["span6.tension"]`` by name, ``units``, ``to_pandas()``, ``to_xarray()``,
    ``plot()``.

    Parameters
    ----------
    line_name : str
        Name of the simulated line.
    time : ndarray
        Record times, s.
    columns : tuple of str
        Column names (with units), in the order of ``data``'s columns.
    data : ndarray
        ``(len(time), len(columns))`` recorded values.
    events : tuple of SimEvent
        Reported conditions, in time order.
    diverged : SimEvent or None
        The fatal event that ended the run early, if any.
    wall_time : float
        Seconds the compiled loop took (the first run of a new process includes numba's
        compilation or cache load).
    dt : float
        Plant step, s.
    simulated_time : float
        Simulated time, s (NaN: from ``time``).
    n_records : int
        Records the run produced (-1: ``len(time)``); more than ``len(time)`` when they were
        streamed to a sink (``simulate(..., sink=...)``) instead of kept.
    """

    line_name: str
    time: FloatArray
    columns: tuple[str, ...]
    data: FloatArray
    events: tuple[SimEvent, ...] = ()
    diverged: SimEvent | None = None
    wall_time: float = 0.0
    dt: float = 0.0
    simulated_time: float = float("nan")
    n_records: int = -1
    _index: dict[str, int] = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self) -> None:
        self._index.update({c: i for i, c in enumerate(self.columns)})

    def __getitem__(self, column: str) -> FloatArray:
        """The recorded values of ``column``.

        Parameters
        ----------
        column : str
            A name of :attr:`columns`.
        """
        try:
            return self.data[:, self._index[column]]
        except KeyError:
            raise ParameterError("column", column, f"one of {list(self.columns)}") from None

    @property
    def realtime_factor(self) -> float:
        """Simulated time per wall-clock second of the loop."""
        span = self.simulated_time
        if math.isnan(span):
            span = float(self.time[-1] - self.time[0]) + self.dt if len(self.time) else 0.0
        return span / self.wall_time if self.wall_time > 0 else float("inf")

    def signal_table(self) -> SignalTable:
        """The recorded columns as named signals with units (names without unit suffixes).

        Returns
        -------
        SignalTable
        """
        names, units = zip(*(split_unit(c) for c in self.columns), strict=True) \
            if self.columns else ((), ())
        values = self.data if self.data.shape == (len(self.time), len(self.columns)) \
            else self.data.T
        attrs: dict[str, Any] = {"line": self.line_name, "dt_s": self.dt,
                                 "wall_time_s": self.wall_time,
                                 "diverged": self.diverged.message if self.diverged else "",
                                 "events": len(self.events)}
        return SignalTable("time", "s", self.time, tuple(names), tuple(units), values,
                           attrs=attrs, title=f"{self.line_name} line")

    def _summary(self) -> list[tuple[str, Any]]:
        n = len(self.time)
        span = f"{self.time[0]:.4g}–{self.time[-1]:.4g} s" if n else "empty"
        return [("line", self.line_name), ("time", f"{n} samples, {span}"),
                ("signals", len(self.columns)), ("events", len(self.events)),
                ("diverged", self.diverged.message if self.diverged else "no")]

    @property
    def success(self) -> bool:
        """Whether the run reached its end without diverging."""
        return self.diverged is None

    @property
    def message(self) -> str:
        """``""``, or the divergence event's message."""
        return "" if self.diverged is None else self.diverged.message

    def to_pandas(self, columns: str = "signals") -> Any:
        """A :class:`pandas.DataFrame` with index ``time_s``, one column per signal.

        By default the columns have the protocol's names, as :attr:`outputs` and :attr:`units`
        (``span6.tension``: ``frame[result.outputs.signal_names[0]]`` works); ``columns="csv"``
        gives the names of the result files instead (``span6.tension_N``, the unit as a
        suffix: the files' public contract). ``attrs["units"]`` maps each column to its unit.

        Parameters
        ----------
        columns : {"signals", "csv"}
            How the columns are named.

        Returns
        -------
        pandas.DataFrame
            One row per recorded sample.
        """
        import pandas as pd

        if columns not in ("signals", "csv"):
            raise ParameterError("columns", columns, "'signals' or 'csv'")
        split = [split_unit(c) for c in self.columns]
        names = list(self.columns) if columns == "csv" else [n for n, _ in split]
        frame = pd.DataFrame(self.data, columns=names)
        frame.index = pd.Index(self.time, name="time_s")
        frame.attrs["units"] = {name: unit for name, (_, unit) in zip(names, split, strict=True)}
        return frame

    def summary(self) -> dict[str, float]:
        """Mean, standard deviation and peak-to-peak of every span tension (N).

        Returns
        -------
        dict
            ``"<span>.tension_N mean"``, ``"... std"``, ``"... p2p"``.
        """
        out: dict[str, float] = {}
        for c in self.columns:
            if c.endswith(".tension_N"):
                v = self[c]
                out[f"{c} mean"] = float(np.mean(v))
                out[f"{c} std"] = float(np.std(v))
                out[f"{c} p2p"] = float(np.ptp(v))
        return out

    def plot(self, columns: Any = None, ax: Any = None) -> Any:
        """Plot columns against time (default: every span tension); returns the axes.

        Parameters
        ----------
        columns : list of str, optional
            Columns to plot, by CSV name (``"span6.tension_N"``) or signal name
            (``"span6.tension"``); default: every span tension.
        ax : matplotlib Axes, optional
            Where to draw (default: a new figure).

        Returns
        -------
        matplotlib.axes.Axes
            With the time axis and the quantity and unit labelled.
        """
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots(figsize=(8, 4))
        by_signal = {split_unit(c)[0]: c for c in self.columns}
        names = ([by_signal.get(c, c) for c in columns] if columns is not None
                 else [c for c in self.columns if c.endswith(".tension_N")])
        for c in names:
            ax.plot(self.time, self[c], label=c)
        ax.set_xlabel("time (s)")
        if names:
            split = [split_unit(c) for c in names]
            ax.set_ylabel(axis_label([n for n, _ in split], [u for _, u in split]))
        ax.set_title(self.line_name)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="small")
        return ax

    def save(self, path: str | Path) -> Path:
        """Write the result as CSV (``.csv``) or Parquet (``.parquet``), atomically.

        Parameters
        ----------
        path : str or Path
            Target file; its suffix chooses the format.

        Returns
        -------
        Path
            The written file.
        """
        from webtension.sim.result_files import ResultWriter

        with ResultWriter(path, self.columns) as writer:
            writer.write(self.time, self.data.T)
        return Path(path)
