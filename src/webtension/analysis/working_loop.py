"""The one definition of a *working loop*, shared by every verdict the project draws.

A closed loop that slackens the web, runs its dancer onto an end stop, diverges, lets the
tension leave a safe band or sits on an actuator limit is not attenuating a disturbance, however
small the FFT line at the disturbance frequency happens to be. :func:`assess_loop` decides it
once, with stated thresholds (:class:`WorkingLoopThresholds`), from what a run recorded; the
reproduction (``webtension reproduce``), the Fig. 15 sweep, sweeps, ``analyze loop`` and the
page all call it, so "working" means the same thing everywhere.

The criteria, in order (each failed one adds an event in words, e.g.
``"span11 slack at 11.78 s"``):

1. **no divergence**: the run was not ended early (NaN state, runaway tension);
2. **no slack web**: no span's tension reached zero;
3. **no end stop**: no dancer touched an end stop;
4. **tension within a safe band**: from the switch-on on, every span's tension stays within
   ``reference × (1 ± band_fraction)`` (default ±50 %: below half the reference a web wanders
   and wrinkles, above 1.5 × it is stretched beyond what a tension setpoint allows);
5. **no growing oscillation**: the peak-to-peak tension of the last quarter of the record
   (from the switch-on on) is not more than ``growth_ratio`` (2) × the smaller of the two
   quarters before it (and above 2 % of the reference, so noise cannot trigger it) — a loop on
   its way to divergence. The smaller of two, not just the previous quarter: an envelope that
   grows by 1.6× per quarter is as unstable as one that doubles, and it shows over two;
6. **actuator not pinned**: after the switch-on transient (``settle_s``, 2 s), no actuator
   signal with a known limit spends more than ``pinned_fraction`` (10 %) of the samples at
   ``limit_fraction`` (98 %) of that limit or beyond;
7. **no self-excited oscillation**: when the measured signal (the load cell the loop feeds
   back) is named and the record has an open-loop part under the same disturbance, the RMS
   deviation of that signal over the last quarter of the closed-loop record is at most
   ``excitation_ratio`` (1.76) × its RMS deviation over the second half of the open-loop part.
   Why this bound: for a linear loop in steady state, Parseval gives
   ``RMS_closed ≤ max|S| · RMS_open`` for a disturbance entering at the output, and every
   controller is tuned to ``max|S| ≤ 1.6`` (the project's standard); 1.76 = 1.1 × 1.6 leaves
   room for noise and the finite record. A loop beyond it is not the loop its design
   describes: a limit cycle, a self-tuner wandering, an actuator nonlinearity — whatever the
   FFT line at the disturbance frequency says (a bounded limit cycle away from that line is
   invisible to criteria 1-6). Runs whose disturbance changes at the switch-on (a speed ramp)
   name no measured signal and skip it.

Events of a simulator run before the switch-on (``switch_on_s``) belong to the open-loop line,
not to the loop, and are ignored by criteria 2-4; a run whose open-loop part is already slack
is reported by the experiment, not blamed on a controller.

Examples
--------
>>> import numpy as np
>>> t = np.arange(0.0, 10.0, 0.01)
>>> ok = assess_loop({"time_s": t, "span1.tension_N": 50.0 + np.sin(t)}, reference_N=50.0)
>>> ok.working, ok.events
(True, [])
>>> bad = assess_loop({"time_s": t, "span1.tension_N": 50.0 + 40.0 * np.sin(t)},
...                   reference_N=50.0, events=[("span1", "slack", 4.71)])
>>> bad.working, "span1 slack at 4.71 s" in bad.events
(False, True)
>>> bad.events[1]
'span1 tension outside 25-75 N at 0.68 s (range 10-90 N)'
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from webtension.core.events import SCHEDULED, VERDICTS
from webtension.errors import ParameterError

__all__ = [
    "DEFAULT_THRESHOLDS",
    "LoopAssessment",
    "WorkingLoopThresholds",
    "actuator_limits",
    "assess_loop",
]


@dataclass(frozen=True)
class WorkingLoopThresholds:
    """The thresholds of :func:`assess_loop` (defaults are the project's standard).

    Parameters
    ----------
    band_fraction : float
        Safe tension band: ``reference × (1 ± band_fraction)``; default 0.5.
    settle_s : float
        Switch-on transient left out of the actuator-limit test, s; default 2.
    pinned_fraction : float
        Largest fraction of the samples after the transient an actuator signal may spend at
        its limit; default 0.1.
    limit_fraction : float
        A sample is "at the limit" when ``|signal| >= limit_fraction × limit``; default 0.98.
    growth_ratio : float
        Largest ratio of the last quarter's peak-to-peak tension to the smaller of the two
        quarters before it; default 2.
    growth_floor : float
        Growth is only judged when the last quarter's peak-to-peak exceeds this fraction of
        the reference (noise is not an oscillation); default 0.02.
    excitation_ratio : float
        Largest ratio of the measured signal's RMS deviation, last quarter of the closed-loop
        record over the second half of the open-loop part; default 1.76 (1.1 × the standard's
        ``max|S| ≤ 1.6``, which bounds that ratio for a linear loop).
    """

    band_fraction: float = 0.5
    settle_s: float = 2.0
    pinned_fraction: float = 0.1
    limit_fraction: float = 0.98
    growth_ratio: float = 2.0
    growth_floor: float = 0.02
    excitation_ratio: float = 1.76

    def __post_init__(self) -> None:
        checks = (("band_fraction", self.band_fraction, 0.0, 1.0),
                  ("settle_s", self.settle_s, 0.0, math.inf),
                  ("pinned_fraction", self.pinned_fraction, 0.0, 1.0),
                  ("limit_fraction", self.limit_fraction, 0.0, 1.0),
                  ("growth_ratio", self.growth_ratio, 1.0, math.inf),
                  ("growth_floor", self.growth_floor, 0.0, 1.0),
                  ("excitation_ratio", self.excitation_ratio, 1.0, math.inf))
        for name, value, low, high in checks:
            if not (isinstance(value, int | float) and math.isfinite(value)
                    and low <= value <= high):
                raise ParameterError(name, value, f"a number in [{low:g}, {high:g}]")

    def describe(self) -> str:
        """The thresholds in one sentence (for reports)."""
        return (f"no divergence, no slack span, no end stop; every span within "
                f"±{100 * self.band_fraction:g} % of its reference tension from the switch-on "
                f"on; the last quarter's peak-to-peak tension at most {self.growth_ratio:g} × "
                f"the smaller of the two quarters before it; no actuator signal at >= "
                f"{100 * self.limit_fraction:g} % of its limit for more than "
                f"{100 * self.pinned_fraction:g} % of the time after a {self.settle_s:g} s "
                f"transient; the measured tension's RMS deviation at the end at most "
                f"{self.excitation_ratio:g} × the open loop's")


#: The standard thresholds.
DEFAULT_THRESHOLDS = WorkingLoopThresholds()


@dataclass(frozen=True)
class LoopAssessment:
    """Whether a run was a working loop, and why not.

    Parameters
    ----------
    working : bool
        True when no criterion failed.
    events : list of str
        One line per failed criterion, the gravest first (divergence, slack and end stops,
        then the tension band, growth, actuator limits), each kind in time order
        (``"span11 slack at 11.78 s"``).
    """

    working: bool
    events: list[str] = field(default_factory=list)

    def __bool__(self) -> bool:
        return self.working

    def summary(self, limit: int = 3) -> str:
        """The first ``limit`` events joined, "" for a working loop.

        Parameters
        ----------
        limit : int
            How many events to name.

        Returns
        -------
        str
        """
        text = "; ".join(self.events[:limit])
        return text + (" ..." if len(self.events) > limit else "")

    def as_dict(self) -> dict[str, Any]:
        """``{"working": bool, "events": [str, ...]}``."""
        return {"working": bool(self.working), "events": list(self.events)}


# How each event kind is worded: the table of webtension.core.events (keys compare equal to
# the kinds' strings, so events given as (element, kind, time) tuples are worded the same).
_KIND_WORDS: dict[str, str] = {str(kind): words for kind, words in VERDICTS.items()}


def actuator_limits(line: Any) -> dict[str, float]:
    """The limited actuator signals of a simulator line and their limits.

    Parameters
    ----------
    line : webtension.sim.Line
        A line; its active dancers' actuators are read (electro-mechanical: ``max_force`` on
        ``<dancer>.actuator_force_N``; electro-hydraulic: ``supply_pressure`` on
        ``<dancer>.pressure_Pa``).

    Returns
    -------
    dict
        Column name -> limit (only finite limits).
    """
    limits: dict[str, float] = {}
    for element in getattr(line, "elements", ()):
        dancer = getattr(element, "dancer", None)
        actuator = getattr(dancer, "actuator", None)
        if actuator is None:
            continue
        force = getattr(actuator, "max_force", math.inf)
        if math.isfinite(force):
            limits[f"{element.name}.actuator_force_N"] = float(force)
        pressure = getattr(actuator, "supply_pressure", math.inf)
        if math.isfinite(pressure):
            limits[f"{element.name}.pressure_Pa"] = float(pressure)
    return limits


def _traces(source: Any) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    if isinstance(source, Mapping):
        if "time_s" not in source:
            raise ParameterError("traces", sorted(source), "a mapping with a 'time_s' entry")
        time = np.asarray(source["time_s"], dtype=float)
        columns = {str(k): np.asarray(v, dtype=float) for k, v in source.items()
                   if k != "time_s"}
        return time, columns
    time = np.asarray(source.time, dtype=float)
    return time, {c: np.asarray(source[c], dtype=float) for c in source.columns}


def _recorded_events(source: Any, extra: Iterable[Any]) -> list[tuple[str, str, float]]:
    found: list[tuple[str, str, float]] = []
    for event in list(getattr(source, "events", ()) or ()) + list(extra):
        if isinstance(event, tuple):
            element, kind, when = event
        else:
            element, kind, when = event.element, event.kind, event.time
        found.append((str(element), str(kind), float(when)))
    return found


def assess_loop(source: Any, *, reference_N: float | Mapping[str, float] | None = None,
                switch_on_s: float = 0.0, limits: Mapping[str, float] | None = None,
                events: Iterable[Any] = (), measured: str | None = None,
                thresholds: WorkingLoopThresholds = DEFAULT_THRESHOLDS) -> LoopAssessment:
    """Decide whether a closed-loop run is a working loop (module docstring: the criteria).

    Parameters
    ----------
    source : SimResult or mapping
        A simulator result (:class:`webtension.sim.SimResult`: its columns, ``events`` and
        ``diverged`` are read), or traces as a mapping ``{"time_s": t, "<span>.tension_N": ...,
        "<dancer>.actuator_force_N": ...}`` (an LTI or batch run).
    reference_N : float or mapping, optional
        Reference tension of every span (a number) or per ``"<span>.tension_N"`` column;
        default each span's tension at the start of the record (the steady operating point).
    switch_on_s : float
        When the controller was switched on, s (0: on from the start).
    limits : mapping, optional
        Column -> limit of the actuator signals (:func:`actuator_limits` of the line).
    events : iterable
        More events: :class:`webtension.sim.SimEvent` objects or ``(element, kind, time_s)``
        tuples (``kind``: ``"slack"``, ``"end_stop"``, ``"nan"``, ``"runaway_tension"``).
    measured : str, optional
        The column the loop feeds back (e.g. ``"lc1.filtered_N"``), for criterion 7; None
        (default) skips it.
    thresholds : WorkingLoopThresholds
        The thresholds (default :data:`DEFAULT_THRESHOLDS`).

    Returns
    -------
    LoopAssessment

    Raises
    ------
    ParameterError
        When the traces have no time column or no tension column.
    """
    time, columns = _traces(source)
    tensions = {c: v for c, v in columns.items() if c.endswith(".tension_N")}
    if not tensions:
        raise ParameterError("traces", sorted(columns), "at least one '<span>.tension_N' column")
    found: list[tuple[int, float, str]] = []
    diverged = getattr(source, "diverged", None)
    if diverged is not None:
        found.append((0, float(diverged.time), f"{diverged.element} "
                      f"{_KIND_WORDS.get(diverged.kind, diverged.kind)} at "
                      f"{diverged.time:.2f} s"))
    for element, kind, when in _recorded_events(source, events):
        if kind in ("slack", "end_stop") and when < switch_on_s:
            continue  # the open-loop line's, not the loop's
        if kind in SCHEDULED:
            continue  # a splice the line file asked for
        found.append((0 if kind in ("nan", "runaway_tension") else 1, when,
                      f"{element} {_KIND_WORDS.get(kind, kind)} at {when:.2f} s"))
    after = time >= switch_on_s
    for column, values in tensions.items():
        span = column.removesuffix(".tension_N")
        if isinstance(reference_N, Mapping):
            ref = float(reference_N.get(column, values[0] if len(values) else math.nan))
        elif reference_N is not None:
            ref = float(reference_N)
        else:
            ref = float(values[0]) if len(values) else math.nan
        if not (math.isfinite(ref) and ref > 0.0) or not np.any(after):
            continue
        low, high = ref * (1.0 - thresholds.band_fraction), ref * (1.0 + thresholds.band_fraction)
        part, t_part = values[after], time[after]
        outside = np.flatnonzero(~((part >= low) & (part <= high)))
        if outside.size:
            when = float(t_part[outside[0]])
            found.append((2, when, f"{span} tension outside {low:.3g}-{high:.3g} N at {when:.2f} s "
                                f"(range {np.nanmin(part):.3g}-{np.nanmax(part):.3g} N)"))
        quarter = len(part) // 4
        if quarter >= 8:
            last = np.ptp(part[-quarter:])
            before = min(np.ptp(part[-2 * quarter:-quarter]),
                         np.ptp(part[-3 * quarter:-2 * quarter]))
            if (last > thresholds.growth_floor * ref
                    and last > thresholds.growth_ratio * max(before, 1e-12)):
                found.append((3, float(t_part[-quarter]),
                              f"{span} oscillation growing (peak-to-peak {before:.3g} -> "
                              f"{last:.3g} N over the last three quarters of the record)"))
    settled = time >= switch_on_s + thresholds.settle_s
    for column, limit in (limits or {}).items():
        if column not in columns or not np.any(settled) or not limit > 0.0:
            continue
        at_limit = np.abs(columns[column][settled]) >= thresholds.limit_fraction * limit
        share = float(np.mean(at_limit))
        if share > thresholds.pinned_fraction:
            first = float(time[settled][np.argmax(at_limit)])
            found.append((4, first, f"{column} pinned at its limit {limit:.4g} "
                                 f"({100 * share:.0f} % of the time after the transient)"))
    excited = _self_excitation(time, columns, measured, switch_on_s, thresholds)
    if excited is not None:
        found.append((5, *excited))
    found.sort(key=lambda item: item[:2])  # the gravest first (divergence, slack, end stop)
    messages = list(dict.fromkeys(text for _, _, text in found))
    return LoopAssessment(not messages, messages)


def _self_excitation(time: np.ndarray, columns: Mapping[str, np.ndarray], measured: str | None,
                     switch_on_s: float, thresholds: WorkingLoopThresholds
                     ) -> tuple[float, str] | None:
    """Criterion 7: ``(time, event)`` when the loop excites more than its design allows."""
    if measured is None:
        return None
    if measured not in columns:
        raise ParameterError("measured", measured, f"one of the recorded columns "
                             f"({', '.join(sorted(columns)[:6])}, ...)")
    values = columns[measured]
    open_part = values[(time >= 0.5 * switch_on_s) & (time < switch_on_s)]
    closed = values[time >= switch_on_s]
    quarter = len(closed) // 4
    if switch_on_s <= 0.0 or len(open_part) < 32 or quarter < 32:
        return None  # no open-loop reference under the same disturbance, or too short
    last = closed[-quarter:]
    if not (np.all(np.isfinite(last)) and np.all(np.isfinite(open_part))):
        return None  # a diverged run: criterion 1 already says so
    rms_open = float(np.std(open_part))
    rms_last = float(np.std(last))
    if rms_last <= thresholds.excitation_ratio * max(rms_open, 1e-12):
        return None
    start = float(time[time >= switch_on_s][-quarter])
    return start, (f"{measured.split('.')[0]} self-excited oscillation: RMS deviation "
                   f"{rms_last:.3g} N over the last quarter vs {rms_open:.3g} N open loop "
                   f"({rms_last / max(rms_open, 1e-12):.2f} x > {thresholds.excitation_ratio:g} x)")
