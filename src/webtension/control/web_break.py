"""Web-break detection from the signals a dancer-controlled line already has.

When the web breaks, the dancer loses its load and runs to an end stop; the roll's v/ω
diameter estimate moves the wrong way (the winder's line-speed reference no longer matches a
roll that now spins freely, so 2v/ω *drops* on a winder and *rises* on an unwinder); a load cell
reads near zero. Each condition must persist for ``hold_time`` before it is reported, so a
splice or a bump does not trip the line. The bits of the result (OR-ed per sample):

- ``END_STOP`` (1): the dancer within ``stop_margin`` of either end of its stroke;
- ``DIAMETER_WRONG_WAY`` (2): the diameter is more than ``diameter_tolerance`` below the largest
  value seen (winder) or above the smallest (unwinder);
- ``LOW_TENSION`` (4): the tension below ``min_tension``.

Any bit means a break; controllers report it as
:data:`webtension.control.base.FLAG_WEB_BREAK`.

Examples
--------
>>> import numpy as np
>>> x = np.r_[np.zeros(50), np.full(50, 0.024)]          # dancer hits its +25 mm stop
>>> res = detect_web_break(0.01, dancer_position=x,
...                        options=WebBreakOptions(stroke=0.05, hold_time=0.1))
>>> res.detected, round(res.first_time, 2), res.reason
(True, 0.6, 'dancer on its end stop')
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from webtension._jit import njit
from webtension.core.results import ResultProtocol, SignalTable
from webtension.core.types import FloatArray
from webtension.errors import ParameterError

__all__ = [
    "DIAMETER_WRONG_WAY",
    "END_STOP",
    "LOW_TENSION",
    "WebBreakDetector",
    "WebBreakOptions",
    "WebBreakResult",
    "detect_web_break",
    "web_break_kernel",
]

IntArray = NDArray[np.int64]

END_STOP = 1
DIAMETER_WRONG_WAY = 2
LOW_TENSION = 4
_REASONS = {END_STOP: "dancer on its end stop",
            DIAMETER_WRONG_WAY: "diameter changing the wrong way",
            LOW_TENSION: "tension below its minimum"}


@dataclass(frozen=True, kw_only=True)
class WebBreakOptions:
    """Thresholds of :func:`detect_web_break`.

    Parameters
    ----------
    centre : float
        Dancer centre position, m.
    stroke : float
        Total dancer travel, m (end stops at ``centre ± stroke/2``); ``inf`` disables the check.
    stop_margin : float
        Distance from an end stop that counts as "on the stop", m.
    winding : bool
        True: the diameter belongs to a winder (should grow); False: an unwinder.
    diameter_tolerance : float
        Wrong-way diameter change that counts, m (above the estimate's noise).
    min_tension : float
        Tension below which the web counts as broken, N (``-inf`` disables).
    hold_time : float
        How long a condition must persist, s.
    """

    centre: float = 0.0
    stroke: float = math.inf
    stop_margin: float = 0.002
    winding: bool = True
    diameter_tolerance: float = 0.002
    min_tension: float = -math.inf
    hold_time: float = 0.2

    def __post_init__(self) -> None:
        if not math.isfinite(self.centre):
            raise ParameterError("centre", self.centre, "a finite position, m")
        if not self.stroke > 0:
            raise ParameterError("stroke", self.stroke, "> 0 m")
        if not (math.isfinite(self.stop_margin) and self.stop_margin >= 0):
            raise ParameterError("stop_margin", self.stop_margin, ">= 0 m")
        if math.isfinite(self.stroke) and not self.stop_margin < self.stroke / 2:
            raise ParameterError("stop_margin", self.stop_margin,
                                 f"< half the stroke ({self.stroke / 2:g} m)")
        if not (math.isfinite(self.diameter_tolerance) and self.diameter_tolerance > 0):
            raise ParameterError("diameter_tolerance", self.diameter_tolerance, "> 0 m")
        if math.isnan(self.min_tension):
            raise ParameterError("min_tension", self.min_tension, "a number (or -inf)")
        if not (math.isfinite(self.hold_time) and self.hold_time >= 0):
            raise ParameterError("hold_time", self.hold_time, ">= 0 s")

    def params(self, dt: float) -> FloatArray:
        """Parameter vector of the kernel for sample period ``dt``.

        Parameters
        ----------
        dt : float
            Sample period, s.
        """
        half = self.stroke / 2 if math.isfinite(self.stroke) else 1e300
        return np.array([self.centre, half, self.stop_margin, 1.0 if self.winding else -1.0,
                         self.diameter_tolerance, self.min_tension,
                         float(math.ceil(self.hold_time / dt - 1e-9))])


# state: [end-stop count, diameter count, tension count, extreme diameter (nan: none yet)]
@njit
def web_break_sample(state: FloatArray, params: FloatArray, x: float, d: float,
                     tension: float) -> int:
    """One sample of the detector; returns the flags that have persisted long enough.

    Parameters
    ----------
    state : ndarray
        ``[end-stop count, diameter count, tension count, extreme diameter]`` (mutated).
    params : ndarray
        From :meth:`WebBreakOptions.params`.
    x, d, tension : float
        Dancer position (m), diameter (m), tension (N); NaN when not measured.
    """
    hold = params[6]
    flags = 0
    # Dancer on an end stop.
    if math.isfinite(x) and abs(x - params[0]) >= params[1] - params[2]:
        state[0] += 1.0
    else:
        state[0] = 0.0
    if state[0] > hold:
        flags |= 1
    # Diameter moving the wrong way relative to the extreme seen so far.
    wrong = False
    if math.isfinite(d):
        sign = params[3]
        if math.isnan(state[3]) or sign * (d - state[3]) > 0.0:
            state[3] = d
        wrong = sign * (state[3] - d) > params[4]
    if wrong:
        state[1] += 1.0
    else:
        state[1] = 0.0
    if state[1] > hold:
        flags |= 2
    if math.isfinite(tension) and tension < params[5]:
        state[2] += 1.0
    else:
        state[2] = 0.0
    if state[2] > hold:
        flags |= 4
    return flags


@njit
def web_break_kernel(x: FloatArray, d: FloatArray, tension: FloatArray,
                     params: FloatArray) -> IntArray:
    """Compiled loop of :func:`detect_web_break` over whole arrays.

    Parameters
    ----------
    x, d, tension : ndarray
        Dancer position, diameter, tension samples (NaN where not measured).
    params : ndarray
        From :meth:`WebBreakOptions.params`.
    """
    n = x.shape[0]
    out = np.zeros(n, dtype=np.int64)
    state = np.zeros(4)
    state[3] = np.nan
    for k in range(n):
        out[k] = web_break_sample(state, params, x[k], d[k], tension[k])
    return out


#: Signal names of :class:`WebBreakResult` for each flag bit.
_BIT_SIGNALS = {END_STOP: "end_stop", DIAMETER_WRONG_WAY: "diameter_wrong_way",
                LOW_TENSION: "low_tension"}


@dataclass(frozen=True, eq=False, repr=False)
class WebBreakResult(ResultProtocol):
    """Per-sample flags and the first detection.

    Follows the result protocol (:class:`webtension.core.results.ResultProtocol`): over
    ``time`` (s), the signals ``flags`` (the OR-ed bits) and ``end_stop``,
    ``diameter_wrong_way``, ``low_tension`` (0 or 1 each); ``plot()`` draws the three
    conditions and marks the first detection. ``success`` is True (the detector ran on valid
    signals); ``message`` says what it found.

    Attributes
    ----------
    flags : ndarray of int
        OR of ``END_STOP``, ``DIAMETER_WRONG_WAY``, ``LOW_TENSION`` per sample.
    detected : bool
        Any flag at any sample.
    first_index : int
        First flagged sample (−1 when none).
    first_time : float
        Its time, s (NaN when none).
    reason : str
        The conditions at the first detection, in words ("" when none).
    dt : float
        Sample period, s.
    t0 : float
        Time of the first sample, s.
    """

    flags: IntArray
    detected: bool
    first_index: int
    first_time: float
    reason: str
    dt: float = 1.0
    t0: float = 0.0

    @property
    def success(self) -> bool:
        """True: the detector ran on valid signals (a break found is a finding)."""
        return True

    @property
    def message(self) -> str:
        """The first detection in words, or that there was none."""
        if not self.detected:
            return f"no web break in {self.flags.size} samples"
        return f"web break at {self.first_time:.6g} s: {self.reason}"

    def signal_table(self) -> SignalTable:
        """The flag word and one 0/1 signal per condition over time.

        Returns
        -------
        SignalTable
        """
        bits = [(self.flags & bit) != 0 for bit in _BIT_SIGNALS]
        values = np.column_stack([self.flags, *bits]).astype(np.float64)
        time = self.t0 + self.dt * np.arange(self.flags.size)
        return SignalTable("time", "s", time, ("flags", *_BIT_SIGNALS.values()),
                           ("1",) * (1 + len(_BIT_SIGNALS)), values,
                           attrs={"detected": self.detected, "first_time_s": self.first_time,
                                  "reason": self.reason},
                           title="web-break detection")

    def plot(self, signals: Iterable[str] | None = None, ax: Any = None) -> Any:
        """The three conditions over time (stacked), the first detection marked.

        Parameters
        ----------
        signals : iterable of str, optional
            Conditions to draw (default: ``end_stop``, ``diameter_wrong_way``,
            ``low_tension``).
        ax : matplotlib Axes, optional
            Where to draw (default: a new figure).

        Returns
        -------
        matplotlib.axes.Axes
        """
        import matplotlib.pyplot as plt

        table = self.signal_table()
        names = list(signals) if signals is not None else list(_BIT_SIGNALS.values())
        if ax is None:
            _, ax = plt.subplots(figsize=(8, 3))
        for row, name in enumerate(names):
            column = np.asarray(table.values)[:, table.names.index(name)]
            ax.step(table.index, 1.1 * row + column, where="post", label=name)
        if self.detected:
            ax.axvline(self.first_time, color="red", lw=0.8, label="first detection")
        ax.set_xlabel("time (s)")
        ax.set_ylabel("condition (1 = set)")
        ax.set_title(self.message)
        ax.legend(fontsize="small")
        return ax

    def _summary(self) -> list[tuple[str, Any]]:
        return [("samples", self.flags.size), ("detected", self.detected),
                ("first_time_s", self.first_time)]


def _column(values: ArrayLike | None, n: int, name: str) -> FloatArray:
    if values is None:
        return np.full(n, np.nan)
    arr = np.ascontiguousarray(values, dtype=float)
    if arr.shape != (n,):
        raise ParameterError(name, arr.shape, f"a 1-D array of {n} samples")
    return arr


def detect_web_break(dt: float, *, dancer_position: ArrayLike | None = None,
                     diameter: ArrayLike | None = None, tension: ArrayLike | None = None,
                     options: WebBreakOptions = WebBreakOptions(), t0: float = 0.0
                     ) -> WebBreakResult:
    """Flag a web break in sampled signals (any of them may be left out).

    Parameters
    ----------
    dt : float
        Sample period, s.
    dancer_position : array_like, optional
        Dancer position, m.
    diameter : array_like, optional
        Roll diameter estimate, m.
    tension : array_like, optional
        Load-cell tension, N.
    options : WebBreakOptions
        Thresholds.
    t0 : float
        Time of the first sample, s.

    Returns
    -------
    WebBreakResult
    """
    if not (math.isfinite(dt) and dt > 0):
        raise ParameterError("dt", dt, "> 0 s")
    given = [np.asarray(v) for v in (dancer_position, diameter, tension) if v is not None]
    if not given:
        raise ParameterError("signals", None, "at least one of dancer_position, diameter, "
                             "tension")
    n = int(np.ravel(given[0]).size)
    x = _column(dancer_position, n, "dancer_position")
    d = _column(diameter, n, "diameter")
    t = _column(tension, n, "tension")
    flags = np.asarray(web_break_kernel(x, d, t, options.params(dt)), dtype=np.int64)
    hit = np.nonzero(flags)[0]
    if hit.size == 0:
        return WebBreakResult(flags=flags, detected=False, first_index=-1, first_time=math.nan,
                              reason="", dt=dt, t0=t0)
    i = int(hit[0])
    reason = ", ".join(text for bit, text in _REASONS.items() if flags[i] & bit)
    return WebBreakResult(flags=flags, detected=True, first_index=i, first_time=t0 + i * dt,
                          reason=reason, dt=dt, t0=t0)


class WebBreakDetector:
    """Sample-by-sample form of :func:`detect_web_break` (same kernel).

    Parameters
    ----------
    dt : float
        Sample period, s.
    options : WebBreakOptions
        Thresholds.

    Examples
    --------
    >>> det = WebBreakDetector(0.01, WebBreakOptions(min_tension=5.0, hold_time=0.02))
    >>> [det.update(tension=t) for t in (20.0, 1.0, 1.0, 1.0)]
    [0, 0, 0, 4]
    """

    def __init__(self, dt: float, options: WebBreakOptions = WebBreakOptions()) -> None:
        if not (math.isfinite(dt) and dt > 0):
            raise ParameterError("dt", dt, "> 0 s")
        self.dt = float(dt)
        self.options = options
        self._params = options.params(self.dt)
        self.reset()

    def reset(self) -> None:
        """Forget the history (counters and the extreme diameter)."""
        self._state = np.zeros(4)
        self._state[3] = np.nan

    def update(self, *, dancer_position: float = math.nan, diameter: float = math.nan,
               tension: float = math.nan) -> int:
        """Feed one sample; returns the flags (0: no break).

        Parameters
        ----------
        dancer_position : float
            Dancer position, m (NaN: not measured).
        diameter : float
            Diameter estimate, m (NaN: not measured).
        tension : float
            Tension, N (NaN: not measured).
        """
        from webtension._jit import python_function

        step = python_function(web_break_sample)
        return int(step(self._state, self._params, float(dancer_position), float(diameter),
                        float(tension)))
