"""Spectra of tension logs: fundamental, harmonics and the paper's percentage reduction.

The paper (Dwivedula, Zhu & Pagilla 2006, Section 5) judges a dancer by the FFT amplitude of the
measured tension at the fundamental frequency of the disturbance (an out-of-round roller) with
and without the dancer. This module computes that amplitude so that it is the *peak amplitude of
the sinusoid* in the log's unit, accurate to well under a percent for a clean tone, also when its
frequency falls between two FFT bins:

1. a Hann-windowed FFT with amplitude correction ``2 / sum(w)`` gives the single-sided amplitude
   spectrum (:func:`amplitude_spectrum`);
2. the strongest bin is interpolated with the exact two-bin ratio of the Hann kernel
   (Grandke 1983): ``delta = (2 alpha - 1) / (alpha + 1)``, ``alpha = |X[k+1]| / |X[k]|``, and the
   scalloping loss is undone with the kernel's magnitude ``sinc(delta) / (1 - delta**2)``;
3. the fundamental f0 is then refined by least squares on the samples themselves (variable
   projection): ``x(t) ≈ c0 + c1 t + sum_n a_n cos(2 pi n f0 t) + b_n sin(2 pi n f0 t)``, the
   linear coefficients solved exactly for every f0, f0 minimising the residual within ±1 bin.
   Each harmonic's amplitude is ``hypot(a_n, b_n)``.

Examples
--------
>>> import numpy as np
>>> fs = 100.0
>>> t = np.arange(2000) / fs
>>> x = 36.5 + 2.0 * np.sin(2 * np.pi * 0.7437 * t) + 0.5 * np.sin(2 * np.pi * 2 * 0.7437 * t)
>>> result = analyze(x, fs, n_harmonics=3)
>>> round(result.fundamental_hz, 4)
0.7437
>>> [round(h.amplitude, 3) for h in result.harmonics]
[2.0, 0.5, 0.0]
>>> round(reduction_percent(x, 36.5 + 0.5 * (x - 36.5), fs), 1)
50.0
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from webtension.core.results import ResultProtocol, SignalTable
from webtension.core.types import FloatArray
from webtension.errors import ParameterError

from ._spectrum_fit import Harmonic, HarmonicFit, HarmonicModel

__all__ = [
    "Spectrum",
    "Harmonic",
    "HarmonicFit",
    "SpectrumAnalysis",
    "amplitude_spectrum",
    "interpolate_peak",
    "fit_harmonics",
    "find_fundamental",
    "analyze",
    "amplitude_at",
    "reduction_percent",
    "switch_on_reduction",
]


#: Smallest number of samples an analysis accepts (a few periods are needed in any case).
MIN_SAMPLES = 16
#: Largest sample magnitude analysed: beyond it sums of squares of long records overflow.
MAX_ABS = 1e100


@dataclass(frozen=True, repr=False)
class Spectrum(ResultProtocol):
    """Single-sided amplitude spectrum of a Hann-windowed record.

    Follows the result protocol (:class:`webtension.core.results.ResultProtocol`): one signal,
    ``outputs["amplitude"]``, over ``frequency`` (Hz), in ``unit``; ``to_pandas()``,
    ``to_xarray()`` and ``plot()`` with the same name.

    Attributes
    ----------
    freq_hz : ndarray
        Bin frequencies, Hz (``k * fs / n``).
    amplitude : ndarray
        Amplitude corrected for the window's coherent gain: a sinusoid of amplitude A exactly on
        a bin reads A there (the DC bin reads the mean).
    fs : float
        Sample rate, Hz.
    n : int
        Number of samples.
    unit : str
        The signal's unit (UDUNITS; ``"1"`` when not known).
    """

    freq_hz: FloatArray
    amplitude: FloatArray
    fs: float
    n: int
    unit: str = "1"

    @property
    def success(self) -> bool:
        """Whether every bin is finite."""
        return bool(np.all(np.isfinite(self.amplitude)))

    @property
    def message(self) -> str:
        """The record and the resolution, with units."""
        return (f"{self.freq_hz.size} bins up to {self.fs / 2:.6g} Hz, resolution "
                f"{self.resolution_hz:.4g} Hz ({self.n} samples)")

    @property
    def resolution_hz(self) -> float:
        """Bin spacing fs / n, Hz."""
        return self.fs / self.n

    def signal_table(self) -> SignalTable:
        """The amplitude over frequency.

        Returns
        -------
        SignalTable
            ``amplitude`` over ``frequency`` (Hz).
        """
        return SignalTable("frequency", "Hz", self.freq_hz, ("amplitude",), (self.unit,),
                           np.asarray(self.amplitude).reshape(-1, 1),
                           attrs={"fs_hz": self.fs, "n_samples": self.n,
                                  "resolution_hz": self.resolution_hz},
                           title="amplitude spectrum (Hann window)")


@dataclass(frozen=True, repr=False)
class SpectrumAnalysis(ResultProtocol):
    """Result of :func:`analyze`: the spectrum, the fundamental and its harmonics.

    Follows the result protocol: the signals are the spectrum's (``outputs["amplitude"]``
    over ``frequency``), the harmonics are ``to_xarray()`` variables over ``order``
    (``harmonic_freq_hz``, ``harmonic_amplitude``, ``harmonic_phase``) and scalar ``attrs``
    (``fundamental_hz``, ``mean``, ``residual_rms``); ``plot()`` marks the harmonics on the
    spectrum. ``success`` says whether a fundamental with a finite amplitude was found.

    Attributes
    ----------
    spectrum : Spectrum
        Hann-windowed amplitude spectrum of the record.
    fundamental_hz : float
        Refined fundamental frequency, Hz.
    harmonics : tuple of Harmonic
        Harmonics 1..n below Nyquist.
    mean : float
        Fitted mean of the signal.
    residual_rms : float
        RMS of what the harmonic model leaves unexplained.
    """

    spectrum: Spectrum
    fundamental_hz: float
    harmonics: tuple[Harmonic, ...]
    mean: float
    residual_rms: float

    @property
    def fundamental_amplitude(self) -> float:
        """Peak amplitude of the fundamental (harmonic 1), in the signal's unit."""
        return self.harmonics[0].amplitude

    @property
    def success(self) -> bool:
        """Whether a fundamental with a finite amplitude was found."""
        return bool(self.harmonics) and math.isfinite(self.fundamental_hz) \
            and math.isfinite(self.fundamental_amplitude)

    @property
    def message(self) -> str:
        """What was found, in words (with units)."""
        if not self.success:
            return "no fundamental found"
        return (f"fundamental {self.fundamental_hz:.6g} Hz, amplitude "
                f"{self.fundamental_amplitude:.6g} {self.spectrum.unit}, "
                f"{len(self.harmonics)} harmonics")

    def signal_table(self) -> SignalTable:
        """The spectrum, with the harmonics as extra variables and the fit as attributes.

        Returns
        -------
        SignalTable
            ``amplitude`` over ``frequency`` (Hz).
        """
        table = self.spectrum.signal_table()
        unit = self.spectrum.unit
        orders = np.array([h.order for h in self.harmonics], dtype=np.float64)
        return SignalTable(
            table.index_name, table.index_unit, table.index, table.names, table.units,
            table.values,
            attrs={**table.attrs, "fundamental_hz": self.fundamental_hz, "mean": self.mean,
                   "residual_rms": self.residual_rms, "harmonic_orders": orders.tolist()},
            title=f"spectrum, fundamental {self.fundamental_hz:.4g} Hz",
            extra={"harmonic_freq_hz": (("order",), [h.freq_hz for h in self.harmonics], "Hz"),
                   "harmonic_amplitude": (("order",), [h.amplitude for h in self.harmonics],
                                          unit),
                   "harmonic_phase": (("order",), [h.phase_rad for h in self.harmonics],
                                      "rad")})

    def plot(self, signals: Iterable[str] | None = None, ax: Any = None) -> Any:
        """The amplitude spectrum with the fitted harmonics marked.

        Parameters
        ----------
        signals : iterable of str, optional
            Ignored (the spectrum has one signal, ``amplitude``).
        ax : matplotlib Axes, optional
            Where to draw (default: a new figure).

        Returns
        -------
        matplotlib.axes.Axes
        """
        ax = self.spectrum.plot(ax=ax)
        ax.plot([h.freq_hz for h in self.harmonics], [h.amplitude for h in self.harmonics],
                "o", label="fitted harmonics")
        ax.set_title(self.signal_table().title)
        ax.legend(fontsize="small")
        return ax

    def _summary(self) -> list[tuple[str, Any]]:
        return [("fundamental_hz", self.fundamental_hz),
                ("amplitude", self.fundamental_amplitude if self.harmonics else math.nan),
                ("harmonics", len(self.harmonics))]


def _as_signal(x: ArrayLike, fs: float, field: str = "signal") -> tuple[FloatArray, float]:
    values = np.asarray(x, dtype=np.float64)
    if values.ndim != 1:
        raise ParameterError(field, f"array of shape {values.shape}", "a 1-D array of samples")
    if values.size < MIN_SAMPLES:
        raise ParameterError(field, f"{values.size} samples", f"at least {MIN_SAMPLES} samples")
    if not np.all(np.isfinite(values)):
        bad = int(np.flatnonzero(~np.isfinite(values))[0])
        raise ParameterError(field, f"non-finite sample at index {bad}",
                             "finite samples (fill or drop NaN gaps first)")
    peak = float(np.max(np.abs(values)))
    if peak > MAX_ABS:
        raise ParameterError(field, f"a sample of magnitude {peak:.3g}",
                             f"samples of magnitude at most {MAX_ABS:g}")
    fs_value = float(fs)
    if not (np.isfinite(fs_value) and 0 < fs_value < 1e15):
        raise ParameterError("fs", fs, "> 0 Hz and below 1e15 Hz")
    return values, fs_value


def amplitude_spectrum(x: ArrayLike, fs: float, *, unit: str = "1") -> Spectrum:
    """Hann-windowed, amplitude-corrected single-sided spectrum of ``x`` sampled at ``fs`` Hz.

    The mean is removed before windowing (and restored in the DC bin), so a large static tension
    does not leak into the lowest bins.

    Parameters
    ----------
    x : array_like
        Uniformly sampled, finite signal.
    fs : float
        Sample rate, Hz.
    unit : str
        The samples' unit (UDUNITS), the spectrum's amplitude unit.

    Returns
    -------
    Spectrum
        Amplitudes at ``k fs / n``, k = 0 .. n/2.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(1000) / 100.0
    >>> s = amplitude_spectrum(3.0 * np.cos(2 * np.pi * 5.0 * t), 100.0)
    >>> float(s.freq_hz[np.argmax(s.amplitude)]), round(float(s.amplitude.max()), 6)
    (5.0, 3.0)
    """
    values, fs_value = _as_signal(x, fs)
    n = values.size
    mean = float(values.mean())
    window = np.hanning(n + 1)[:-1]  # periodic Hann
    spectrum = np.abs(np.fft.rfft((values - mean) * window)) * (2.0 / window.sum())
    spectrum[0] = abs(mean)
    freq = np.fft.rfftfreq(n, 1.0 / fs_value).astype(np.float64)
    return Spectrum(freq, spectrum.astype(np.float64), fs_value, n, unit)


def interpolate_peak(spectrum: Spectrum, k: int) -> tuple[float, float]:
    """Frequency (Hz) and amplitude of the sinusoid whose Hann main lobe peaks at bin ``k``.

    Uses the exact two-bin amplitude ratio of the Hann kernel and undoes its scalloping loss;
    for an isolated tone both are exact up to leakage from other components.

    Parameters
    ----------
    spectrum : Spectrum
        From :func:`amplitude_spectrum`.
    k : int
        Index of the local maximum bin.

    Returns
    -------
    freq_hz, amplitude : float
    """
    amp = spectrum.amplitude
    if not 0 < k < amp.size - 1:
        return float(spectrum.freq_hz[k]), float(amp[k])
    left, centre, right = float(amp[k - 1]), float(amp[k]), float(amp[k + 1])
    if centre <= 0.0:
        return float(spectrum.freq_hz[k]), 0.0
    if right >= left:
        alpha = right / centre
        delta = (2.0 * alpha - 1.0) / (alpha + 1.0)
    else:
        alpha = left / centre
        delta = -(2.0 * alpha - 1.0) / (alpha + 1.0)
    delta = float(np.clip(delta, -0.5, 0.5))
    kernel = np.sinc(delta) / (1.0 - delta**2)
    return float((k + delta) * spectrum.resolution_hz), centre / float(kernel)


def _golden_minimum(cost: Callable[[float], float], a: float, b: float,
                    xatol: float) -> tuple[float, float]:
    """Minimum of a unimodal ``cost`` on ``[a, b]`` by golden-section search, to ``xatol``.

    (Not scipy.optimize: importing it costs more start-up than this search takes.)
    """
    ratio = (math.sqrt(5.0) - 1.0) / 2.0
    c, d = b - ratio * (b - a), a + ratio * (b - a)
    fc, fd = cost(c), cost(d)
    while b - a > xatol:
        if fc <= fd:
            b, d, fd = d, c, fc
            c = b - ratio * (b - a)
            fc = cost(c)
        else:
            a, c, fc = c, d, fd
            d = a + ratio * (b - a)
            fd = cost(d)
    return (c, fc) if fc <= fd else (d, fd)


def fit_harmonics(x: ArrayLike, fs: float, f0: float, *, n_harmonics: int = 5,
                  refine: bool = True, unit: str = "1") -> HarmonicFit:
    """Least-squares fit of a mean, a linear trend and ``n_harmonics`` harmonics of ``f0``.

    Parameters
    ----------
    x : array_like
        Uniformly sampled signal.
    fs : float
        Sample rate, Hz.
    f0 : float
        Initial estimate of the fundamental, Hz.
    n_harmonics : int
        Harmonics fitted (1 = the fundamental only). Those at or above Nyquist are dropped.
    refine : bool
        Refine ``f0`` within ±1 FFT bin (``fs / n``) by minimising the residual; with
        ``False`` the amplitudes are read exactly at ``f0`` (used to compare two logs at the
        same frequency).
    unit : str
        The signal's unit, for the result's ``units`` and plot (default ``"1"``).

    Returns
    -------
    HarmonicFit
        The fundamental (``fundamental_hz``), ``harmonics``, ``mean`` and ``residual_rms``;
        it unpacks as ``f0, harmonics, mean, residual_rms``.
    """
    values, fs_value = _as_signal(x, fs)
    if not (np.isfinite(f0) and 0 < f0 < fs_value / 2):
        raise ParameterError("fundamental_hz", f0, f"between 0 and fs/2 = {fs_value / 2:g} Hz")
    if n_harmonics < 1:
        raise ParameterError("n_harmonics", n_harmonics, ">= 1")
    bin_hz = fs_value / values.size
    if f0 < bin_hz * (1.0 - 1e-9):
        raise ParameterError("fundamental_hz", f0, f"at least the resolution 1/T = {bin_hz:g} Hz "
                             f"(one period in the {values.size / fs_value:g} s record)")

    def orders(f: float) -> int:
        return max(1, min(n_harmonics, int(np.ceil(fs_value / 2 / f)) - 1))

    lo, hi = max(f0 - bin_hz, 0.25 * bin_hz), min(f0 + bin_hz, fs_value / 2 * 0.999)
    model = HarmonicModel(values, fs_value, f0, orders(lo) if refine else orders(f0),
                        exact=not refine)

    def solve(f: float) -> tuple[FloatArray, float]:
        return model.solve(f, orders(f))

    if refine:
        # Sample the bracket first (the residual may have side minima), then polish locally.
        grid = np.linspace(lo, hi, 9)
        costs = [solve(float(f))[1] for f in grid]
        best = int(np.argmin(costs))
        a, b = grid[max(best - 1, 0)], grid[min(best + 1, grid.size - 1)]
        x_opt, f_opt = _golden_minimum(lambda f: solve(f)[1], float(a), float(b),
                                       bin_hz * 1e-6)
        f0 = x_opt if f_opt <= costs[best] else float(grid[best])
    coef, cost = solve(f0)
    if not np.all(np.isfinite(coef)) or not np.isfinite(cost):
        raise ParameterError("signal", "a fit that is not finite",
                             "samples of moderate magnitude (see MAX_ABS)")
    harmonics = []
    for order in range(1, orders(f0) + 1):
        a_n, b_n = coef[2 * order], coef[2 * order + 1]
        harmonics.append(Harmonic(order, order * f0, float(np.hypot(a_n, b_n)),
                                  float(np.arctan2(-b_n, a_n))))
    return HarmonicFit(float(f0), tuple(harmonics), float(coef[0]),
                       float(np.sqrt(cost / values.size)), refined=refine, unit=unit)


def find_fundamental(spectrum: Spectrum, *, fmin: float | None = None,
                     fmax: float | None = None, subharmonic_ratio: float = 0.2) -> float:
    """Estimate the fundamental frequency (Hz) from an amplitude spectrum.

    The strongest peak in ``[fmin, fmax]`` (default: above the first two bins, below Nyquist)
    is interpolated; when a peak at one of its sub-multiples f/2 … f/5 reaches
    ``subharmonic_ratio`` of its amplitude, the lowest such is the fundamental (a strong second
    harmonic is common for an out-of-round roller).

    Parameters
    ----------
    spectrum : Spectrum
        From :func:`amplitude_spectrum`.
    fmin, fmax : float, optional
        Band searched, Hz.
    subharmonic_ratio : float
        Relative amplitude a sub-multiple peak needs to be taken as the fundamental.
    """
    freq, amp = spectrum.freq_hz, spectrum.amplitude
    lo = 2.0 * spectrum.resolution_hz if fmin is None else float(fmin)
    hi = spectrum.fs / 2 if fmax is None else float(fmax)
    band = np.flatnonzero((freq >= lo) & (freq <= hi))
    band = band[(band > 0) & (band < freq.size - 1)]
    if band.size == 0:
        raise ParameterError("frequency band", f"[{lo:g}, {hi:g}] Hz",
                             "a band containing FFT bins (record longer or band wider)")
    k = int(band[np.argmax(amp[band])])
    f_peak, a_peak = interpolate_peak(spectrum, k)
    if a_peak <= 0:
        raise ParameterError("signal", "constant", "a signal with a periodic component")
    for divisor in (5, 4, 3, 2):
        f_sub = f_peak / divisor
        if f_sub < lo:
            continue
        k_sub = int(round(f_sub / spectrum.resolution_hz))
        window = slice(max(k_sub - 1, 1), min(k_sub + 2, amp.size - 1))
        if window.start >= window.stop:
            continue
        k_best = window.start + int(np.argmax(amp[window]))
        f_cand, a_cand = interpolate_peak(spectrum, k_best)
        if a_cand >= subharmonic_ratio * a_peak and abs(f_cand * divisor - f_peak) < \
                max(2.0 * spectrum.resolution_hz, 0.02 * f_peak):
            return f_cand
    return f_peak


def analyze(x: ArrayLike, fs: float, *, n_harmonics: int = 5, fundamental_hz: float | None = None,
            fmin: float | None = None, fmax: float | None = None,
            unit: str = "1") -> SpectrumAnalysis:
    """Spectrum, fundamental and harmonic amplitudes of a uniformly sampled log.

    Parameters
    ----------
    x : array_like
        Samples (finite; fill NaN gaps first, see :mod:`webtension.io.logs`).
    fs : float
        Sample rate, Hz.
    n_harmonics : int
        Number of harmonics reported, the fundamental included (those above Nyquist dropped).
    fundamental_hz : float, optional
        A known or approximate fundamental; it is refined within ±1 bin. Default: found.
    fmin, fmax : float, optional
        Band searched for the fundamental, Hz.
    unit : str
        The samples' unit (UDUNITS), carried by the result's signals.

    Returns
    -------
    SpectrumAnalysis
        The spectrum, the refined fundamental and its harmonics.
    """
    spectrum = amplitude_spectrum(x, fs, unit=unit)
    f0 = fundamental_hz if fundamental_hz is not None else find_fundamental(
        spectrum, fmin=fmin, fmax=fmax)
    f0, harmonics, mean, rms = fit_harmonics(x, fs, float(f0), n_harmonics=n_harmonics)
    return SpectrumAnalysis(spectrum, f0, harmonics, mean, rms)


def amplitude_at(x: ArrayLike, fs: float, freq_hz: float, *, n_harmonics: int = 1) -> float:
    """Peak amplitude of the sinusoid at exactly ``freq_hz`` in ``x`` (least squares, no search).

    Parameters
    ----------
    x : array_like
        Uniformly sampled signal.
    fs : float
        Sample rate, Hz.
    freq_hz : float
        Frequency read, Hz.
    n_harmonics : int
        Harmonics of ``freq_hz`` fitted together with it (default 1).
    """
    _, harmonics, _, _ = fit_harmonics(x, fs, freq_hz, n_harmonics=n_harmonics, refine=False)
    return harmonics[0].amplitude


def reduction_percent(before: ArrayLike, after: ArrayLike, fs: float,
                      fs_after: float | None = None, *, fundamental_hz: float | None = None
                      ) -> float:
    """The paper's figure of merit: ``100 (1 - A_after / A_before)`` at the fundamental.

    The fundamental is found (and refined) in ``before`` — the log without the dancer, or before
    it is switched on — and both amplitudes are read at that same frequency. Positive is a
    reduction, negative an amplification.

    Parameters
    ----------
    before : array_like
        Log without the dancer (or before switch-on).
    after : array_like
        Log with the dancer.
    fs : float
        Sample rate of ``before``, Hz.
    fs_after : float, optional
        Sample rate of ``after`` (default ``fs``).
    fundamental_hz : float, optional
        Known fundamental (refined within one bin); default: found in ``before``.
    """
    first = analyze(before, fs, n_harmonics=1, fundamental_hz=fundamental_hz)
    a_after = amplitude_at(after, fs if fs_after is None else fs_after, first.fundamental_hz)
    if first.fundamental_amplitude <= 0:
        raise ParameterError("before", "no disturbance", "a log with a periodic disturbance")
    return 100.0 * (1.0 - a_after / first.fundamental_amplitude)


def switch_on_reduction(x: ArrayLike, fs: float, switch_on_s: float, *, settle_s: float = 0.0,
                        t0: float = 0.0, fundamental_hz: float | None = None) -> float:
    """Reduction (%) between the part of one log before ``switch_on_s`` and the part after it.

    ``t0`` is the time of the first sample; samples in ``[switch_on_s, switch_on_s + settle_s)``
    (the switch-on transient) are left out.

    Parameters
    ----------
    x : array_like
        One log spanning the switch-on.
    fs : float
        Sample rate, Hz.
    switch_on_s : float
        Time the dancer is switched on, s.
    settle_s : float
        Transient left out after the switch-on, s.
    t0 : float
        Time of the first sample, s.
    fundamental_hz : float, optional
        Known fundamental, Hz.
    """
    values, fs_value = _as_signal(x, fs)
    t = t0 + np.arange(values.size) / fs_value
    before = values[t < switch_on_s]
    after = values[t >= switch_on_s + settle_s]
    for name, part in (("before", before), ("after", after)):
        if part.size < MIN_SAMPLES:
            raise ParameterError("switch_on", switch_on_s,
                                 f"a time leaving at least {MIN_SAMPLES} samples {name} it "
                                 f"(log spans {t[0]:g} to {t[-1]:g} s)")
    return reduction_percent(before, after, fs_value, fundamental_hz=fundamental_hz)
