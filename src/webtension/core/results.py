"""One protocol for every result: signals by name, units as metadata, pandas, xarray, plots.

Modelled on python-control's ``TimeResponseData``: a result holds a table of signals over one
independent variable (time, frequency, parameter set). Every result class of webtension
(:class:`webtension.sim.SimResult`, :class:`webtension.sim.lti.LoopResult`,
:class:`webtension.sim.batch.BatchResult`, :class:`webtension.analysis.closed_loop.LoopAnalysis`,
:class:`webtension.design.tuning.TuningResult`, :class:`webtension.sweep.runner.SweepResult`,
the spectra and fits of :mod:`webtension.analysis.spectrum`, the dancer analyses, web-break
detection, the experiments and the reproduction; ``tests/test_result_protocol.py`` finds them
all) derives from :class:`ResultProtocol` and gets

- ``result.outputs["span6.tension"]``: a signal by its name, without a unit suffix
  (:class:`NamedSignal`, an array whose columns are also indexed by name, as python-control's
  ``NamedSignal``); ``result.units["span6.tension"] == "N"``;
- ``result.to_pandas()`` (units in ``DataFrame.attrs["units"]``) and ``result.to_xarray()``
  (CF-style ``units`` and ``long_name`` attributes on every variable, which ``to_netcdf`` keeps);
- ``result.plot()`` with labelled axes (quantity and unit);
- ``result.success`` and ``result.message``: whether it did what it set out to and how it
  ended, in one line (as scipy's ``OptimizeResult``); each result class defines its own;
- a one-line ``repr`` and a small HTML table for notebooks (``_repr_html_``).

Units are UDUNITS strings (``"N"``, ``"m/s"``, ``"N m"``, ``"rad/s"``, ``"Hz"``, ``"1"`` for a
ratio or a flag), so CF tools read them. Names of CSV columns keep their unit suffixes
(``span6.tension_N``): :func:`split_unit` maps one to the other.

``on_divergence`` takes one vocabulary everywhere (:data:`ON_DIVERGENCE`): ``"raise"`` raises
:class:`~webtension.errors.SimulationDivergedError`; ``"warn"`` issues a warning and returns the
result marked as diverged; ``"flag"`` returns it marked, silently.

Examples
--------
>>> import numpy as np
>>> sig = NamedSignal(np.array([[1.0, 10.0], [2.0, 20.0]]), ("a.tension", "a.speed"),
...                   ("N", "m/s"))
>>> sig["a.speed"].tolist(), sig.units["a.tension"], sig[:, 0].tolist()
([10.0, 20.0], 'N', [1.0, 2.0])
>>> split_unit("span6.tension_N"), split_unit("master.speed_m_s"), split_unit("control.flags")
(('span6.tension', 'N'), ('master.speed', 'm/s'), ('control.flags', '1'))
"""

from __future__ import annotations

import functools
import html
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from webtension.core.types import FloatArray
from webtension.errors import ParameterError

__all__ = [
    "ON_DIVERGENCE",
    "NamedSignal",
    "ResultProtocol",
    "SignalTable",
    "axis_label",
    "check_on_divergence",
    "split_unit",
]

#: The values of every ``on_divergence`` option.
ON_DIVERGENCE: tuple[str, ...] = ("raise", "warn", "flag")

#: Column-name suffixes and the UDUNITS unit they stand for (longest first).
UNIT_SUFFIXES: tuple[tuple[str, str], ...] = (
    ("_m_s2", "m/s2"),
    ("_rad_s", "rad/s"),
    ("_m_s", "m/s"),
    ("_Nm", "N m"),
    ("_kg", "kg"),
    ("_Hz", "Hz"),
    ("_deg", "degree"),
    ("_dB", "dB"),
    ("_rad", "rad"),
    ("_percent", "%"),
    ("_N", "N"),
    ("_m", "m"),
    ("_s", "s"),
)

#: Words that name a quantity in a signal name, for axis labels.
_QUANTITIES = {"N": "tension / force", "m/s": "speed", "m": "length / position", "s": "time",
               "Hz": "frequency", "rad/s": "angular speed", "N m": "torque", "1": "value"}


def check_on_divergence(value: str, field_name: str = "on_divergence") -> str:
    """Validate an ``on_divergence`` option.

    Parameters
    ----------
    value : str
        One of :data:`ON_DIVERGENCE`.
    field_name : str
        The option's name, for the error message.

    Returns
    -------
    str

    Raises
    ------
    ParameterError
        For any other value.
    """
    if value not in ON_DIVERGENCE:
        raise ParameterError(field_name, value, "one of " + ", ".join(repr(v) for v in
                                                                     ON_DIVERGENCE))
    return value


def split_unit(column: str) -> tuple[str, str]:
    """Split a column name with a unit suffix into the signal's name and its UDUNITS unit.

    Parameters
    ----------
    column : str
        E.g. ``"span6.tension_N"``; a name without a known suffix is a ratio or a flag (``"1"``).

    Returns
    -------
    name, unit : str
    """
    for suffix, unit in UNIT_SUFFIXES:
        if column.endswith(suffix) and len(column) > len(suffix):
            return column[: -len(suffix)], unit
    return column, "1"


def axis_label(names: Sequence[str], units: Sequence[str]) -> str:
    """An axis label for signals plotted together: ``"span6.tension (N)"`` or ``"tension (N)"``.

    Parameters
    ----------
    names : sequence of str
        The signals on the axis.
    units : sequence of str
        Their units.

    Returns
    -------
    str
    """
    distinct = sorted(set(units))
    unit = ", ".join(distinct)
    if len(names) == 1:
        return f"{names[0]} ({unit})"
    tails = {n.rsplit(".", 1)[-1] for n in names}
    what = tails.pop() if len(tails) == 1 else _QUANTITIES.get(unit, "value")
    return f"{what} ({unit})"


class NamedSignal(np.ndarray):
    """A 2-D array of signals (one column each) whose columns are also selected by name.

    ``sig["span6.tension"]`` is the column of that name; every other index is numpy's (and
    returns a plain array). ``sig.units`` maps names to units.

    Parameters
    ----------
    data : array_like
        Shape ``(n_samples, n_signals)``.
    names : sequence of str
        Signal names, one per column.
    units : sequence of str, optional
        Units, one per column (default ``"1"``).
    """

    signal_names: tuple[str, ...]
    units: dict[str, str]

    def __new__(cls, data: Any, names: Sequence[str],
                units: Sequence[str] | None = None) -> NamedSignal:
        arr = np.asarray(data)
        if arr.ndim != 2 or arr.shape[1] != len(names):
            raise ParameterError("names", list(names)[:5], f"one name per column of the "
                                 f"{arr.shape} array")
        obj = arr.view(cls)
        obj.signal_names = tuple(names)
        unit_list = list(units) if units is not None else ["1"] * len(names)
        obj.units = dict(zip(obj.signal_names, unit_list, strict=True))
        return obj

    def __array_finalize__(self, obj: Any) -> None:
        self.signal_names = getattr(obj, "signal_names", ())
        self.units = getattr(obj, "units", {})

    def __array_wrap__(self, obj: Any, context: Any = None, return_scalar: bool = False) -> Any:
        # Arithmetic and reductions give plain arrays: their columns need not be the signals.
        arr = np.asarray(obj)
        return arr[()] if return_scalar else arr

    def __getitem__(self, key: Any) -> Any:
        if isinstance(key, str):
            try:
                i = self.signal_names.index(key)
            except ValueError:
                raise ParameterError("signal", key, "one of " + ", ".join(self.signal_names[:30])
                                     + (" ..." if len(self.signal_names) > 30 else "")) from None
            return np.asarray(self)[:, i]
        return np.asarray(self)[key]

    def __contains__(self, key: object) -> bool:
        return key in self.signal_names

    def keys(self) -> tuple[str, ...]:
        """The signal names, in column order.

        Returns
        -------
        tuple of str
        """
        return self.signal_names


@dataclass(frozen=True)
class SignalTable:
    """What a result exposes through the protocol: signals over one independent variable.

    Attributes
    ----------
    index_name : str
        The independent variable (``"time"``, ``"frequency"``, ``"set"``).
    index_unit : str
        Its unit (``"s"``, ``"Hz"``, ``"1"``).
    index : ndarray
        Its values.
    names : tuple of str
        Signal names (no unit suffix).
    units : tuple of str
        One unit per signal.
    values : ndarray
        Shape ``(len(index), len(names))`` (a view where possible).
    attrs : dict
        Scalar metadata (settings, margins, gains); kept in ``DataFrame.attrs`` and as
        dataset attributes.
    title : str
        What the result is, for plots and ``repr``.
    extra : dict
        Further ``xarray`` variables: name -> (dims, values, unit).
    """

    index_name: str
    index_unit: str
    index: FloatArray
    names: tuple[str, ...]
    units: tuple[str, ...]
    values: Any
    attrs: dict[str, Any] = field(default_factory=dict)
    title: str = ""
    extra: dict[str, tuple[tuple[str, ...], Any, str]] = field(default_factory=dict)


def _netcdf_attr(value: Any) -> Any:
    """An attribute value NetCDF can store (numbers, strings, number arrays)."""
    if isinstance(value, bool | np.bool_):
        return int(value)
    if isinstance(value, int | float | str | np.integer | np.floating):
        return value
    if value is None:
        return ""
    if isinstance(value, list | tuple) and all(isinstance(v, int | float) and
                                               not isinstance(v, bool) for v in value):
        return np.asarray(value, dtype=float)
    return str(value)


def _format(value: Any) -> str:
    if isinstance(value, float | np.floating):
        return "nan" if math.isnan(value) else f"{float(value):.4g}"
    return str(value)


class ResultProtocol:
    """Mixin of every result class: signals by name, units, pandas, xarray, plot, repr.

    A subclass implements ``signal_table()``; it may override ``_summary()`` (the key facts of
    its ``repr``) and ``to_pandas``/``plot`` where it had its own layout before.
    """

    def signal_table(self) -> SignalTable:  # pragma: no cover - implemented by each result
        """The signals of this result (implemented by each result class).

        Returns
        -------
        SignalTable
        """
        raise NotImplementedError

    def _summary(self) -> list[tuple[str, Any]]:
        table = self.signal_table()
        n = len(table.index)
        span = (f"{_format(table.index[0])}–{_format(table.index[-1])} {table.index_unit}"
                if n else "empty")
        return [(table.index_name, f"{n} samples, {span}"), ("signals", len(table.names))]

    # -- signals by name -------------------------------------------------------------------

    @property
    def signals(self) -> NamedSignal:
        """Every signal as a :class:`NamedSignal` (``result.signals["span6.tension"]``)."""
        table = self.signal_table()
        return NamedSignal(table.values, table.names, table.units)

    # A non-data descriptor: a result class may hold its own ``outputs`` field instead (the LTI
    # loop's plant outputs), which then takes precedence.
    @functools.cached_property
    def outputs(self) -> NamedSignal:
        """The result's outputs by name (``result.outputs["span6.tension"]``)."""
        return self.signals

    @property
    def units(self) -> dict[str, str]:
        """Signal name -> UDUNITS unit."""
        table = self.signal_table()
        return dict(zip(table.names, table.units, strict=True))

    @property
    def success(self) -> bool:
        """Whether the computation did what it set out to (True unless the result says otherwise:
        a diverged simulation, a spectrum without a fundamental)."""
        return True

    @property
    def message(self) -> str:
        """One line on how it ended (``""`` when there is nothing to say)."""
        return ""

    # -- conversions ----------------------------------------------------------------------

    def to_pandas(self) -> Any:
        """A :class:`pandas.DataFrame` indexed by the independent variable, one column per
        signal; ``attrs["units"]`` holds the units, the other ``attrs`` the metadata.

        Returns
        -------
        pandas.DataFrame
        """
        import pandas as pd

        table = self.signal_table()
        frame = pd.DataFrame(np.asarray(table.values), columns=list(table.names),
                             index=pd.Index(table.index, name=table.index_name))
        frame.attrs.update(table.attrs)
        frame.attrs["units"] = dict(zip(table.names, table.units, strict=True))
        return frame

    def to_xarray(self) -> Any:
        """An :class:`xarray.Dataset`: one variable per signal with CF ``units`` and
        ``long_name`` attributes, the independent variable as coordinate.

        ``dataset.to_netcdf(path)`` keeps the units (NetCDF attributes).

        Returns
        -------
        xarray.Dataset
        """
        import xarray as xr

        table = self.signal_table()
        values = np.asarray(table.values)
        data_vars: dict[str, Any] = {
            name: xr.Variable((table.index_name,), values[:, i],
                              attrs={"units": unit, "long_name": name})
            for i, (name, unit) in enumerate(zip(table.names, table.units, strict=True))
        }
        for name, (dims, arr, unit) in table.extra.items():
            data_vars[name] = xr.Variable(dims, np.asarray(arr),
                                          attrs={"units": unit, "long_name": name})
        coords = {table.index_name: xr.Variable((table.index_name,), np.asarray(table.index),
                                                attrs={"units": table.index_unit,
                                                       "long_name": table.index_name})}
        attrs = {k: _netcdf_attr(v) for k, v in table.attrs.items()}
        if table.title:
            attrs["title"] = table.title
        attrs["Conventions"] = "CF-1.8"
        return xr.Dataset(data_vars, coords=coords, attrs=attrs)

    # -- display --------------------------------------------------------------------------

    def plot(self, signals: Iterable[str] | None = None, ax: Any = None) -> Any:
        """Plot signals against the independent variable with labelled axes.

        Parameters
        ----------
        signals : iterable of str, optional
            Signal names (default: the first eight).
        ax : matplotlib Axes, optional
            Where to draw (default: a new figure).

        Returns
        -------
        matplotlib.axes.Axes
        """
        import matplotlib.pyplot as plt

        table = self.signal_table()
        names = list(signals) if signals is not None else list(table.names[:8])
        sig = NamedSignal(table.values, table.names, table.units)
        if ax is None:
            _, ax = plt.subplots(figsize=(8, 4))
        for name in names:
            ax.plot(table.index, sig[name], label=name)
        ax.set_xlabel(f"{table.index_name} ({table.index_unit})")
        ax.set_ylabel(axis_label(names, [sig.units[n] for n in names]))
        if table.title:
            ax.set_title(table.title)
        ax.grid(True, alpha=0.3)
        if len(names) > 1:
            ax.legend(fontsize="small")
        return ax

    def __repr__(self) -> str:
        facts = ", ".join(f"{k}={_format(v)}" for k, v in self._summary())
        return f"<{type(self).__name__} {facts}>"

    def _repr_html_(self) -> str:
        table = self.signal_table()
        rows = "".join(f"<tr><th style='text-align:left'>{html.escape(str(k))}</th>"
                       f"<td>{html.escape(_format(v))}</td></tr>" for k, v in self._summary())
        values = np.asarray(table.values)
        sig_rows = []
        for i, (name, unit) in enumerate(zip(table.names[:20], table.units[:20], strict=False)):
            col = values[:, i] if values.size else np.zeros(0)
            finite = col[np.isfinite(col)] if col.size else col
            lo = _format(float(np.min(finite))) if finite.size else "–"
            hi = _format(float(np.max(finite))) if finite.size else "–"
            sig_rows.append(f"<tr><td>{html.escape(name)}</td><td>{html.escape(unit)}</td>"
                            f"<td>{lo}</td><td>{hi}</td></tr>")
        more = (f"<tr><td colspan='4'>… {len(table.names) - 20} more</td></tr>"
                if len(table.names) > 20 else "")
        title = html.escape(table.title or type(self).__name__)
        return (f"<div><strong>{html.escape(type(self).__name__)}</strong>: {title}"
                f"<table>{rows}</table>"
                f"<table><tr><th>signal</th><th>unit</th><th>min</th><th>max</th></tr>"
                f"{''.join(sig_rows)}{more}</table></div>")


def mapping_units(units: Mapping[str, str], names: Sequence[str]) -> tuple[str, ...]:
    """The units of ``names`` from a mapping (``"1"`` where missing).

    Parameters
    ----------
    units : mapping
        Name -> unit.
    names : sequence of str
        The signals.

    Returns
    -------
    tuple of str
    """
    return tuple(units.get(n, "1") for n in names)
