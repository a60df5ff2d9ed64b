"""Physical guards: spans stay longer than :data:`MIN_SPAN_LENGTH_M` over the whole travel of
every dancer -- checked when a line is loaded (:func:`check_dancer_strokes`) and watched while
it runs (:class:`SpanWatch`).

A dancer at position ``x`` lengthens each adjacent span by ``w x`` (``w`` its wrap factor, see
:class:`~webtension.sim.elements.Dancer`). The kernel divides by the span length, so a stroke
that would shorten a span to zero or below is refused here, with the file and line of the
stroke key and of the span, instead of a division by zero (or a silent wrong answer) in the
middle of a run.

Rules (one standard for every line):

* a dancer with a finite stroke: each adjacent span's length is evaluated at both ends of the
  stroke (``stroke_min`` and ``stroke_max``; a span between two dancers takes the worst
  combination) and must exceed :data:`MIN_SPAN_LENGTH_M`;
* a dancer with an infinite (undefined) stroke end has no travel to check: the spans are checked
  at its initial position only, and the largest travel towards that end that keeps them longer
  than the minimum is part of the error text of a line that fails.

>>> from webtension.sim import load_line
>>> line = load_line("fife")
>>> check_dancer_strokes(line) is line
True
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

from webtension.core.events import EventKind
from webtension.errors import ParameterError
from webtension.model.params import PHYSICAL_RANGES

if TYPE_CHECKING:
    import numpy as np

    from webtension.sim.line import CompiledLine, Line
    from webtension.sim.result import SimEvent

__all__ = ["MIN_SPAN_LENGTH_M", "SpanWatch", "check_dancer_strokes"]

#: Shortest span length a dancer may leave, m: the smallest length the schema accepts for a
#: span (:data:`webtension.model.params.PHYSICAL_RANGES` ``"length"``).
MIN_SPAN_LENGTH_M: float = float(PHYSICAL_RANGES["length"][0])


def _where(line: Line, table: tuple[object, ...], key: str | None, label: str) -> str:
    """``"file:line [label] key"`` of ``key`` in the line's TOML (the schema's format)."""
    filename = Path(line.path).name if line.path else "<line>"
    number = None
    if line.source:
        from webtension.sim.schema import SourceMap

        number = SourceMap(line.source).line(table, key)
    loc = f"{filename}:{number}" if number is not None else filename
    return f"{loc} [{label}]" + (f" {key}" if key else "")


def check_dancer_strokes(line: Line, *, minimum: float = MIN_SPAN_LENGTH_M) -> Line:
    """Refuse a line on which a dancer's travel would shorten a span to ``minimum`` or less.

    Parameters
    ----------
    line : Line
        The line (its ``source`` and ``path``, when read from a file, locate the keys).
    minimum : float
        Shortest allowed span length, m (default :data:`MIN_SPAN_LENGTH_M`).

    Returns
    -------
    Line
        ``line`` itself, when it passes.

    Raises
    ------
    ParameterError
        One line naming the dancer's stroke key (``stroke``, or ``stroke_min`` /
        ``stroke_max``) with its file and line, the span, its length and the length the
        stroke end would leave.

    Notes
    -----
    Span ``i`` runs from element ``i`` to element ``i + 1`` (endless lines: the last span
    returns to the first element). Its length at dancer positions ``x_up``, ``x_dn`` of its end
    rollers is ``L + w_up x_up + w_dn x_dn`` (the kernel's moving-length law). The runout of an
    out-of-round roller and the compliance of the end stops (a few mm past the stroke end at
    most) are not part of this check.

    Examples
    --------
    >>> import dataclasses
    >>> from webtension.sim import load_line
    >>> line = load_line("osu")
    >>> spans = list(line.spans)
    >>> spans[2] = dataclasses.replace(spans[2], length=0.01)
    >>> check_dancer_strokes(dataclasses.replace(line, spans=tuple(spans)))
    Traceback (most recent call last):
    ...
    webtension.errors.ParameterError: osu.toml:70 [element 'passive'.dancer] stroke: ...
    """
    elements = line.elements
    n_el = len(elements)
    for s_idx, span in enumerate(line.spans):
        ends = (s_idx, (s_idx + 1) % n_el)
        lo = span.length  # shortest length over the travel of its end dancers
        worst: list[tuple[int, str, float]] = []  # (element, stroke end, its contribution)
        for e_idx in ends:
            dancer = elements[e_idx].dancer
            if dancer is None:
                continue
            ext = []
            for key, x in (("stroke_min", dancer.stroke_min), ("stroke_max", dancer.stroke_max)):
                if math.isfinite(x):
                    ext.append((key, dancer.wrap * x))
                else:  # no end on this side: the stated check is at the initial position
                    ext.append((key + "@initial_position", dancer.wrap * dancer.initial_position))
            key, low = min(ext, key=lambda kv: kv[1])
            lo += low
            worst.append((e_idx, key, low))
        if not worst or lo > minimum:
            continue
        e_idx, key, _ = min(worst, key=lambda t: t[2])
        el = elements[e_idx]
        dancer = el.dancer
        assert dancer is not None
        at_initial = key.endswith("@initial_position")
        key = "initial_position" if at_initial else key
        x_end = dancer.initial_position if at_initial else float(getattr(dancer, key))
        table = ("element", e_idx, "dancer")
        label = f"element '{el.name}'.dancer"
        value: float | str = x_end
        if not at_initial and line.source:  # the file names `stroke` or `stroke_min`/`_max`
            from webtension.sim.schema import SourceMap

            if SourceMap(line.source).line(table, "stroke") != SourceMap(line.source).line(table):
                key = "stroke"
                value = f"{100 * (dancer.stroke_max - dancer.stroke_min):g} cm"
        span_at = _where(line, ("span", s_idx), "length", f"span '{span.name}'")
        end = ("its initial position (no stroke end on that side)" if at_initial
               else "the stroke end")
        raise ParameterError(
            key, value,
            f"a travel that keeps span '{span.name}' ({span_at}, {span.length:g} m) longer than "
            f"{minimum:g} m: at {end} x = {x_end:g} m (wrap factor {dancer.wrap:g}) it is "
            f"{lo:g} m", _where(line, table, key, label))
    return line


class SpanWatch:
    """The run-time half of the span guard: a span that gets :data:`MIN_SPAN_LENGTH_M` long
    or shorter during a run stops it as diverged.

    The load-time check covers every dancer's stroke; what it cannot see is a dancer with no
    stroke end on a side (checked at its initial position only) travelling on, or one pressed
    past its end stop. The engine calls :meth:`check` after every chunk of steps (the
    compiled loop itself is not changed): from the recorded span lengths when they are
    recorded (the first record at or below the minimum: its time), else from the dancer
    positions at the end of the chunk (``L + w_up x_up + w_dn x_dn``, the runout left out).

    Parameters
    ----------
    line : Line
        The line.
    plant : CompiledLine
        Its compiled form.
    keep : ndarray
        The recording's indices into the full record row (``[t, x, aux, ...]``).
    minimum : float
        Shortest allowed span length, m.
    """

    def __init__(self, line: Line, plant: CompiledLine, keep: np.ndarray, *,
                 minimum: float = MIN_SPAN_LENGTH_M) -> None:
        self.minimum = minimum
        n_el, n_sp = len(line.elements), len(line.spans)
        o_len = 1 + plant.n_states + n_sp + n_el  # the span lengths in the full record row
        rows = {int(k): r for r, k in enumerate(keep)}
        #: (span name, record row of its length or -1, base length, [(state, wrap)...])
        self.spans: list[tuple[str, int, float, list[tuple[int, float]]]] = []
        for s_idx, span in enumerate(line.spans):
            ends = []
            for e_idx in (s_idx, (s_idx + 1) % n_el):
                dancer = line.elements[e_idx].dancer
                if dancer is not None:
                    name = f"{line.elements[e_idx].name}.position_m"
                    ends.append((plant.index(name), float(dancer.wrap)))
            if ends:
                self.spans.append((span.name, rows.get(o_len + s_idx, -1), float(span.length),
                                   ends))

    def check(self, x: np.ndarray, rec: np.ndarray, first: int, last: int,
              t_end: float) -> tuple[float, str, float, int] | None:
        """The first span too short in this chunk: (time, span, length, record index).

        Parameters
        ----------
        x : ndarray
            The plant state at the end of the chunk.
        rec : ndarray
            The recording (row 0: time).
        first, last : int
            The chunk's records are ``rec[:, first:last]``.
        t_end : float
            Time at the end of the chunk, s.

        Returns
        -------
        tuple or None
            ``(time s, span name, length m, index of the first record to drop)``; None when
            every span is longer than the minimum.
        """
        import numpy as np

        found: tuple[float, str, float, int] | None = None
        for name, row, base, ends in self.spans:
            if row >= 0 and last > first:
                lengths = rec[row, first:last]
                short = np.flatnonzero(lengths <= self.minimum)
                if short.size:
                    k = first + int(short[0])
                    hit = (float(rec[0, k]), name, float(rec[row, k]), k)
                    found = hit if found is None or hit[0] < found[0] else found
                continue
            length = base + sum(w * float(x[i]) for i, w in ends)
            if length <= self.minimum and (found is None or t_end < found[0]):
                found = (t_end, name, length, last)
        return found

    def event(self, hit: tuple[float, str, float, int], on_divergence: str) -> SimEvent:
        """The divergence event of ``hit`` (:meth:`check`), raised or warned as the others.

        Parameters
        ----------
        hit : tuple
            What :meth:`check` returned.
        on_divergence : str
            ``"raise"``, ``"warn"`` or ``"ignore"`` (:class:`~webtension.sim.SimOptions`).

        Returns
        -------
        SimEvent
            Kind ``"short_span"``, naming the span and the time.

        Raises
        ------
        SimulationDivergedError
            When ``on_divergence`` is ``"raise"``.
        """
        import warnings

        from webtension.errors import SimulationDivergedError
        from webtension.sim.result import SimEvent, SimulationWarning

        t_fail, span, length, _ = hit
        msg = (f"span length {length:.3g} m, at or below the minimum {self.minimum:g} m "
               "(the dancers moved its rollers together)")
        if on_divergence == "raise":
            raise SimulationDivergedError(msg, time=t_fail, element=span)
        if on_divergence == "warn":
            warnings.warn(f"t = {t_fail:.6g} s, {span}: {msg}; result truncated",
                          SimulationWarning, stacklevel=4)
        return SimEvent(t_fail, span, EventKind.SHORT_SPAN, msg)
