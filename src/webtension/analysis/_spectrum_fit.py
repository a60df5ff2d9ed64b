"""The harmonic least-squares fit of :func:`webtension.analysis.spectrum.fit_harmonics`, fast.

The model is ``x_k ≈ c0 + c1 r_k + Σ_n a_n cos(n ω t_k) + b_n sin(n ω t_k)`` with ``t_k = k/fs``
and the centred ramp ``r_k = t_k - mean(t)``. Its residual, minimised over ω, is

    J(ω) = ||x||² - bᵀ G⁻¹ b,    G = AᵀA,  b = Aᵀx,

and nothing in it needs the N×(2+2H) design matrix A:

- **G in closed form.** Every entry is a sum of a geometric series: with the Dirichlet kernel
  ``D(θ) = sin(Nθ/2) / sin(θ/2)``, ``Σ_k e^{iθk} = e^{iθ(N-1)/2} D(θ)`` and
  ``Σ_k (k - (N-1)/2) e^{iθk} = -i e^{iθ(N-1)/2} D'(θ)``; products of harmonics are sums at
  ``(n ± m) ω``.
- **b from block moments.** ``Σ_k x_k e^{-i n ω t_k}`` for every ω = ω_c + δ within a bin or
  two of the first estimate ω_c: cut the record into B blocks with centres t_b and τ the time
  from a block's centre; ``e^{-i n δ τ}`` is a short Taylor series (|n δ τ| ≤ π n / B), so the
  sum is ``Σ_b e^{-i n δ t_b} Σ_p M_bp (-i n δ)^p / p!`` with the moments
  ``M_bp = e^{-i n ω_c t_b} Σ_τ x e^{-i n ω_c τ} τ^p`` — for all harmonics and powers at once one
  real matrix product of the (B × L) record with a small (L × H P) weight matrix.

One pass over the samples replaces one least-squares solve on the whole record per trial
frequency: the minimiser (a 9-point scan, then a golden-section search to 1e-6 bin) costs
microseconds per trial. The Taylor terms are chosen so that the truncation is below 1e-16 of
``Σ|x|`` (6–8 terms with 256 blocks per harmonic), so the results agree with the explicit solve
to rounding (``tests/test_spectrum.py`` compares both).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np

from webtension.core.results import ResultProtocol, SignalTable
from webtension.core.types import ComplexArray, FloatArray

#: Blocks per harmonic fitted: the in-block phase stays below π / BLOCKS_PER_HARMONIC ...
BLOCKS_PER_HARMONIC = 256
#: ... up to this many blocks (many harmonics: more Taylor terms instead of more memory).
MAX_BLOCKS = 8192
#: Truncation of the Taylor series of the in-block phase, relative to Σ|x|.
TAYLOR_TOLERANCE = 1e-16


def _terms(phase: float) -> int:
    """Taylor terms needed for ``|phase|^P / P! < TAYLOR_TOLERANCE`` (at least 2)."""
    terms, term = 1, 1.0
    while term > TAYLOR_TOLERANCE and terms < 40:
        term *= phase / terms
        terms += 1
    return max(terms, 2)


@dataclass(frozen=True)
class Harmonic:
    """One harmonic of the fundamental.

    The sinusoid is ``amplitude * cos(2 pi freq_hz t + phase_rad)`` with t from the first sample.

    Attributes
    ----------
    order : int
        n: the harmonic is at n times the fundamental (1 is the fundamental).
    freq_hz : float
        Its frequency, Hz.
    amplitude : float
        Peak amplitude, in the signal's unit.
    phase_rad : float
        Phase, rad.
    """

    order: int
    freq_hz: float
    amplitude: float
    phase_rad: float

    def as_dict(self) -> dict[str, float | int]:
        """The JSON form: ``order``, ``freq_hz``, ``amplitude``, ``phase_rad``.

        Returns
        -------
        dict
        """
        return {"order": self.order, "freq_hz": self.freq_hz, "amplitude": self.amplitude,
                "phase_rad": self.phase_rad}


@dataclass(frozen=True, repr=False)
class HarmonicFit(ResultProtocol):
    """Result of :func:`webtension.analysis.spectrum.fit_harmonics`: the fitted harmonics.

    Follows the result protocol (:class:`webtension.core.results.ResultProtocol`): over
    ``order`` (1 = the fundamental), the signals ``frequency`` (Hz), ``amplitude`` (the
    signal's unit) and ``phase`` (rad); ``plot()`` is the line spectrum of the fit. It still
    unpacks as the four values ``fit_harmonics`` returned before:
    ``f0, harmonics, mean, residual_rms = fit_harmonics(...)``.

    Attributes
    ----------
    fundamental_hz : float
        The (refined) fundamental, Hz.
    harmonics : tuple of Harmonic
        Harmonics 1..n below Nyquist.
    mean : float
        The fitted mean.
    residual_rms : float
        RMS of what the model leaves unexplained.
    refined : bool
        Whether the fundamental was refined within ±1 bin (else read at the given frequency).
    unit : str
        The signal's unit (``"1"`` unless given).
    """

    fundamental_hz: float
    harmonics: tuple[Harmonic, ...]
    mean: float
    residual_rms: float
    refined: bool = True
    unit: str = "1"

    def __iter__(self) -> Iterator[Any]:
        # Unpacking as the former 4-tuple, as python-control's responses unpack as (t, y).
        return iter((self.fundamental_hz, self.harmonics, self.mean, self.residual_rms))

    @property
    def success(self) -> bool:
        """Whether a fundamental with a finite amplitude was fitted."""
        return bool(self.harmonics) and math.isfinite(self.fundamental_hz) and all(
            math.isfinite(h.amplitude) for h in self.harmonics)

    @property
    def message(self) -> str:
        """The fundamental and its amplitude, with units."""
        if not self.success:
            return "no finite harmonic fit"
        how = "refined within ±1 bin" if self.refined else "at the given frequency"
        return (f"fundamental {self.fundamental_hz:.6g} Hz ({how}), amplitude "
                f"{self.harmonics[0].amplitude:.6g} {self.unit}, residual rms "
                f"{self.residual_rms:.3g} {self.unit}")

    def signal_table(self) -> SignalTable:
        """The harmonics over their order.

        Returns
        -------
        SignalTable
            ``frequency`` (Hz), ``amplitude`` (the signal's unit), ``phase`` (rad) over
            ``order``.
        """
        values = np.array([[h.freq_hz, h.amplitude, h.phase_rad] for h in self.harmonics],
                          dtype=float).reshape(-1, 3)
        return SignalTable("order", "1", np.array([h.order for h in self.harmonics], dtype=float),
                           ("frequency", "amplitude", "phase"), ("Hz", self.unit, "rad"), values,
                           attrs={"fundamental_hz": self.fundamental_hz, "mean": self.mean,
                                  "residual_rms": self.residual_rms, "refined": self.refined},
                           title=f"harmonic fit, fundamental {self.fundamental_hz:.4g} Hz")

    def plot(self, signals: Iterable[str] | None = None, ax: Any = None) -> Any:
        """The fitted line spectrum: each harmonic's amplitude at its frequency.

        Parameters
        ----------
        signals : iterable of str, optional
            Ignored (the amplitudes are drawn).
        ax : matplotlib Axes, optional
            Where to draw (default: a new figure).

        Returns
        -------
        matplotlib.axes.Axes
        """
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots(figsize=(8, 4))
        ax.stem([h.freq_hz for h in self.harmonics], [h.amplitude for h in self.harmonics])
        ax.set_xlabel("frequency (Hz)")
        ax.set_ylabel(f"amplitude ({self.unit})")
        ax.set_title(self.signal_table().title)
        ax.grid(True, alpha=0.3)
        return ax

    def _summary(self) -> list[tuple[str, Any]]:
        return [("fundamental_hz", self.fundamental_hz), ("harmonics", len(self.harmonics)),
                ("residual_rms", self.residual_rms)]


class HarmonicModel:
    """The residual and coefficients of the harmonic model for any ω near ``f_centre``.

    The solver behind :func:`webtension.analysis.spectrum.fit_harmonics` (whose result is a
    :class:`HarmonicFit`).

    Parameters
    ----------
    x : ndarray
        Uniformly sampled, finite signal.
    fs : float
        Sample rate, Hz.
    f_centre : float
        Frequency around which trial fundamentals lie (within a few bins), Hz.
    max_order : int
        Highest harmonic any trial frequency fits.
    exact : bool
        Only ``f_centre`` itself is evaluated (no moments beyond the plain sum).
    """

    def __init__(self, x: FloatArray, fs: float, f_centre: float, max_order: int,
                 exact: bool = False) -> None:
        n = x.size
        self.n, self.fs, self.f_centre = n, fs, f_centre
        self.mean = float(x.mean())
        xc = x - self.mean
        self.energy = float(xc @ xc)
        self.centred_sum = float(xc.sum())
        self.ramp_dot = float(xc @ ((np.arange(n) - (n - 1) / 2.0) / fs))
        blocks = 1 if exact else min(n, BLOCKS_PER_HARMONIC * max_order, MAX_BLOCKS)
        length = -(-n // blocks)
        blocks = -(-n // length)
        terms = 1 if exact else _terms(np.pi * max_order * length / n)
        self.length, self.blocks = length, blocks
        # Block centres (s) and the scaled offsets τ/τs of the samples inside a block.
        self.t_block = ((np.arange(blocks) * length) + (length - 1) / 2.0) / fs
        self.tau_scale = max(length / 2.0, 1.0) / fs
        tau = (np.arange(length) - (length - 1) / 2.0) / fs / self.tau_scale
        powers = np.vander(tau, terms, increasing=True)  # (length, terms)
        padded = np.zeros(blocks * length)
        padded[:n] = xc
        # e^{-i n ω_c t} = e^{-i n ω_c t_b} e^{-i n ω_c τ}: the in-block factor goes into small
        # (length × terms) weight matrices, so one real matrix product per part gives all the
        # moments, without a complex pass over the record per harmonic.
        offsets = (np.arange(length) - (length - 1) / 2.0) / fs
        orders = np.arange(1, max_order + 1)
        spin = np.exp(-2j * np.pi * f_centre * offsets[:, None] * orders[None, :])
        weights = (spin[:, :, None] * powers[:, None, :]).reshape(length, max_order * terms)
        record = padded.reshape(blocks, length)
        moments = (record @ np.ascontiguousarray(weights.real)
                   + 1j * (record @ np.ascontiguousarray(weights.imag)))
        moments = moments.reshape(blocks, max_order, terms)
        outer = np.exp(-2j * np.pi * f_centre * self.t_block[:, None] * orders[None, :])
        self.moments: list[ComplexArray] = [moments[:, i, :] * outer[:, i, None]
                                            for i in range(max_order)]
        self.factorials = np.array([math.factorial(p) for p in range(terms)], dtype=float)

    def projections(self, f: float, orders: int) -> ComplexArray:
        """``Σ_k x_k e^{-i 2π n f t_k}`` for n = 1..orders (centred x)."""
        delta = f - self.f_centre
        out = np.empty(orders, dtype=np.complex128)
        terms = self.factorials.size
        for index in range(orders):
            order = index + 1
            w = -2j * np.pi * order * delta
            coeff = (w * self.tau_scale) ** np.arange(terms) / self.factorials
            # Elementwise sums, not BLAS: these are tiny and BLAS threads only add latency.
            inner = (self.moments[index] * coeff).sum(axis=1)
            out[index] = (np.exp(w * self.t_block) * inner).sum()
        return out

    def gram(self, f: float, orders: int) -> FloatArray:
        """AᵀA for the columns 1, r, cos(ω t), sin(ω t), ..., in closed form."""
        n, fs = self.n, self.fs
        theta = 2.0 * np.pi * f / fs * np.arange(1, orders + 1)
        size = 2 + 2 * orders
        g = np.zeros((size, size))
        g[0, 0] = n
        g[1, 1] = n * (n * n - 1.0) / 12.0 / fs**2
        s = _geometric(theta, n)
        r = _ramp(theta, n) / fs
        g[0, 2::2], g[0, 3::2] = s.real, s.imag
        g[1, 2::2], g[1, 3::2] = r.real, r.imag
        diff = _geometric(theta[:, None] - theta[None, :], n)
        summ = _geometric(theta[:, None] + theta[None, :], n)
        g[2::2, 2::2] = 0.5 * (diff.real + summ.real)
        g[3::2, 3::2] = 0.5 * (diff.real - summ.real)
        g[2::2, 3::2] = 0.5 * (summ.imag - diff.imag)
        g[2:, :2] = g[:2, 2:].T
        g[3::2, 2::2] = g[2::2, 3::2].T
        return g

    def solve(self, f: float, orders: int) -> tuple[FloatArray, float]:
        """Coefficients ``[c0, c1, a1, b1, ...]`` (c0 with the mean) and the residual J."""
        proj = self.projections(f, orders)
        b = np.empty(2 + 2 * orders)
        b[0], b[1] = self.centred_sum, self.ramp_dot
        b[2::2], b[3::2] = proj.real, -proj.imag
        g = self.gram(f, orders)
        scale = 1.0 / np.sqrt(np.diag(g))
        scaled = g * scale[:, None] * scale[None, :]
        coef_scaled, *_ = np.linalg.lstsq(scaled, b * scale, rcond=1e-13)
        coef = coef_scaled * scale
        cost = max(self.energy - float(b @ coef), 0.0)
        coef[0] += self.mean
        return coef, cost


def _geometric(theta: np.ndarray, n: int) -> ComplexArray:
    """``Σ_{k<n} e^{iθk}`` (elementwise), exact at θ = 0."""
    theta = np.asarray(theta, dtype=float)
    half = np.sin(theta / 2.0)
    zero = np.abs(half) < 1e-300
    kernel = np.where(zero, float(n), np.sin(n * theta / 2.0) / np.where(zero, 1.0, half))
    return np.exp(1j * theta * (n - 1) / 2.0) * kernel


def _ramp(theta: np.ndarray, n: int) -> ComplexArray:
    """``Σ_{k<n} (k - (n-1)/2) e^{iθk}`` for θ ≠ 0 mod 2π."""
    half = np.sin(theta / 2.0)
    derivative = (0.5 * n * np.cos(n * theta / 2.0) * half
                  - 0.5 * np.sin(n * theta / 2.0) * np.cos(theta / 2.0)) / half**2
    return -1j * np.exp(1j * theta * (n - 1) / 2.0) * derivative
