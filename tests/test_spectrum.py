"""Spectral analysis of tension logs: amplitudes between bins, harmonics, the paper's reduction."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from webtension.analysis import spectrum as sp
from webtension.errors import ParameterError


def _tone(fs: float, n: int, parts: list[tuple[float, float, float]], *, mean: float = 36.5,
          noise: float = 0.0, seed: int = 0) -> np.ndarray:
    t = np.arange(n) / fs
    x = np.full(n, mean)
    for freq, amp, phase in parts:
        x += amp * np.cos(2 * np.pi * freq * t + phase)
    if noise:
        x += noise * np.random.default_rng(seed).standard_normal(n)
    return x


def test_spectrum_reads_the_amplitude_on_a_bin() -> None:
    fs, n = 100.0, 1000
    spec = sp.amplitude_spectrum(_tone(fs, n, [(5.0, 2.5, 0.3)]), fs)
    k = int(np.argmax(spec.amplitude[1:])) + 1
    assert spec.freq_hz[k] == pytest.approx(5.0)
    assert spec.amplitude[k] == pytest.approx(2.5, rel=1e-9)
    assert spec.amplitude[0] == pytest.approx(36.5)
    assert spec.resolution_hz == pytest.approx(0.1)


def test_half_bin_tone_plain_fft_is_off_but_interpolation_is_not() -> None:
    fs, n = 100.0, 1000
    f = 5.05  # exactly between two bins: worst-case scalloping of the Hann window (-15 %)
    spec = sp.amplitude_spectrum(_tone(fs, n, [(f, 1.0, 0.0)]), fs)
    k = int(np.argmax(spec.amplitude[1:])) + 1
    assert spec.amplitude[k] < 0.9  # the raw bin misreads the amplitude
    f_hat, a_hat = sp.interpolate_peak(spec, k)
    assert f_hat == pytest.approx(f, abs=1e-3 * spec.resolution_hz)
    assert a_hat == pytest.approx(1.0, rel=0.01)


@given(offset=st.floats(0.0, 1.0), amp=st.floats(0.05, 20.0), phase=st.floats(-3.1, 3.1),
       f_bin=st.integers(8, 200))
def test_between_bins_amplitude_within_one_percent(offset: float, amp: float, phase: float,
                                                   f_bin: int) -> None:
    fs, n = 200.0, 2000
    freq = (f_bin + offset) * fs / n
    result = sp.analyze(_tone(fs, n, [(freq, amp, phase)], noise=0.01 * amp), fs, n_harmonics=1)
    assert result.fundamental_hz == pytest.approx(freq, rel=1e-3)
    assert result.fundamental_amplitude == pytest.approx(amp, rel=0.01)


def test_harmonics_and_phases_are_recovered() -> None:
    fs, n, f0 = 250.0, 4321, 0.7437
    parts = [(f0, 2.0, 0.4), (2 * f0, 0.8, -1.0), (3 * f0, 0.3, 2.0)]
    result = sp.analyze(_tone(fs, n, parts, noise=0.05), fs, n_harmonics=4)
    assert result.fundamental_hz == pytest.approx(f0, rel=1e-4)
    amps = [h.amplitude for h in result.harmonics]
    assert amps[:3] == pytest.approx([2.0, 0.8, 0.3], rel=0.03)
    assert amps[3] < 0.02
    assert [h.order for h in result.harmonics] == [1, 2, 3, 4]
    assert result.harmonics[0].phase_rad == pytest.approx(0.4, abs=0.02)
    assert result.mean == pytest.approx(36.5, abs=0.01)
    assert result.residual_rms == pytest.approx(0.05, rel=0.1)


def test_strong_second_harmonic_does_not_steal_the_fundamental() -> None:
    fs, n, f0 = 100.0, 3000, 2.7
    result = sp.analyze(_tone(fs, n, [(f0, 0.5, 0.0), (2 * f0, 1.5, 0.0)]), fs, n_harmonics=2)
    assert result.fundamental_hz == pytest.approx(f0, rel=1e-4)
    assert [h.amplitude for h in result.harmonics] == pytest.approx([0.5, 1.5], rel=0.01)


def test_band_limits_choose_the_component() -> None:
    fs, n = 100.0, 3000
    x = _tone(fs, n, [(1.3, 2.0, 0.0), (11.7, 1.0, 0.0)])
    result = sp.analyze(x, fs, n_harmonics=1, fmin=5.0)
    assert result.fundamental_hz == pytest.approx(11.7, rel=1e-4)
    assert result.fundamental_amplitude == pytest.approx(1.0, rel=0.01)


def test_harmonics_above_nyquist_are_dropped() -> None:
    fs, n = 20.0, 2000
    result = sp.analyze(_tone(fs, n, [(4.0, 1.0, 0.0)]), fs, n_harmonics=5)
    assert max(h.freq_hz for h in result.harmonics) < fs / 2
    assert len(result.harmonics) == 2


def test_reduction_percent_matches_amplitude_ratio_and_trend_is_ignored() -> None:
    fs, n, f0 = 100.0, 2500, 5.53
    before = _tone(fs, n, [(f0, 2.0, 0.0)], noise=0.02)
    after = _tone(fs, 3100, [(f0, 0.6, 1.0)], noise=0.02, seed=3) + np.linspace(0, 1, 3100)
    assert sp.reduction_percent(before, after, fs) == pytest.approx(70.0, abs=1.0)
    assert sp.reduction_percent(after, before, fs) < -200  # an amplification is negative


def test_switch_on_reduction() -> None:
    fs, f0 = 100.0, 5.5 + 0.037
    t = np.arange(3000) / fs
    amp = np.where(t < 10.0, 1.0, 0.4)
    x = 66.7 + amp * np.sin(2 * np.pi * f0 * t)
    assert sp.switch_on_reduction(x, fs, 10.0) == pytest.approx(60.0, abs=0.5)
    assert sp.switch_on_reduction(x, fs, 10.0, settle_s=2.0) == pytest.approx(60.0, abs=0.5)
    with pytest.raises(ParameterError, match="switch_on"):
        sp.switch_on_reduction(x, fs, 29.99)


def test_amplitude_at_a_fixed_frequency_sees_nothing_elsewhere() -> None:
    fs = 100.0
    x = _tone(fs, 2000, [(3.0, 1.0, 0.0)])
    assert sp.amplitude_at(x, fs, 3.0) == pytest.approx(1.0, rel=1e-9)
    assert sp.amplitude_at(x, fs, 7.0) < 1e-4


@pytest.mark.parametrize(("x", "fs", "match"), [
    (np.ones(5), 10.0, "at least"),
    (np.r_[np.ones(50), np.nan], 10.0, "non-finite"),
    (np.ones((4, 20)), 10.0, "1-D"),
    (np.ones(50), -1.0, "fs"),
])
def test_bad_signals_are_parameter_errors(x: np.ndarray, fs: float, match: str) -> None:
    with pytest.raises(ParameterError, match=match):
        sp.amplitude_spectrum(x, fs)


def test_constant_signal_has_no_fundamental() -> None:
    with pytest.raises(ParameterError, match="periodic"):
        sp.analyze(np.full(100, 3.0), 10.0)


def test_fundamental_outside_nyquist_is_refused() -> None:
    with pytest.raises(ParameterError, match="fundamental_hz"):
        sp.fit_harmonics(np.sin(np.arange(100.0)), 10.0, 6.0)


def _reference_fit(x: np.ndarray, fs: float, f0: float, n_harmonics: int,
                   refine: bool) -> tuple[float, list[float], list[float], float, float]:
    """The explicit least-squares solve on the N×(2+2H) design matrix (the former implementation)."""
    from scipy.optimize import minimize_scalar

    t = np.arange(x.size) / fs
    bin_hz = fs / x.size

    def orders(f: float) -> int:
        return max(1, min(n_harmonics, int(np.ceil(fs / 2 / f)) - 1))

    def design(f: float) -> np.ndarray:
        cols = [np.ones_like(t), t - t.mean()]
        for order in range(1, orders(f) + 1):
            cols.extend((np.cos(2 * np.pi * order * f * t), np.sin(2 * np.pi * order * f * t)))
        return np.column_stack(cols)

    def solve(f: float) -> tuple[np.ndarray, float]:
        a = design(f)
        coef, *_ = np.linalg.lstsq(a, x, rcond=None)
        resid = x - a @ coef
        return coef, float(resid @ resid)

    if refine:
        lo, hi = max(f0 - bin_hz, 0.25 * bin_hz), min(f0 + bin_hz, fs / 2 * 0.999)
        grid = np.linspace(lo, hi, 9)
        costs = [solve(f)[1] for f in grid]
        best = int(np.argmin(costs))
        a, b = grid[max(best - 1, 0)], grid[min(best + 1, grid.size - 1)]
        opt = minimize_scalar(lambda f: solve(float(f))[1], bounds=(a, b), method="bounded",
                              options={"xatol": bin_hz * 1e-6})
        f0 = float(opt.x) if opt.fun <= costs[best] else float(grid[best])
    coef, cost = solve(f0)
    amps = [float(np.hypot(coef[2 * k], coef[2 * k + 1])) for k in range(1, orders(f0) + 1)]
    phases = [float(np.arctan2(-coef[2 * k + 1], coef[2 * k])) for k in range(1, orders(f0) + 1)]
    return f0, amps, phases, float(coef[0]), float(np.sqrt(cost / x.size))


@given(n=st.integers(200, 6000), f_bins=st.floats(3.0, 60.0), first=st.floats(0.2, 5.0),
       amps=st.lists(st.floats(0.0, 5.0), max_size=3), noise=st.sampled_from([0.0, 1e-3, 0.1, 1.0]),
    trend=st.floats(-2.0, 2.0), refine=st.booleans(), seed=st.integers(0, 10))
def test_fast_fit_agrees_with_the_explicit_least_squares_solve(
        n: int, f_bins: float, first: float, amps: list[float], noise: float, trend: float,
        refine: bool, seed: int) -> None:
    """The block-moment fit (no design matrix) gives the explicit solve's numbers.

    Stated tolerances: f0 within 1e-5 bin (the minimiser's own tolerance is 1e-6 bin),
    amplitudes, mean and residual RMS within 1e-5 of the signal's scale, phases within 1e-4 rad
    where the amplitude is not negligible. (On noise-free tones the residual's floor, 1e-16 of
    the signal energy, sets where within ~1e-7 bin either minimiser stops; with noise they agree
    far closer.) The fundamental lies 3 bins or more above 0: below that the bracket reaches
    sub-harmonics where the trend and the first harmonic are nearly collinear and any two
    minimisers stop at different points of a flat, meaningless residual.
    """
    fs = 100.0
    f0 = f_bins * fs / n
    amps = [first, *amps]
    rng = np.random.default_rng(seed)
    t = np.arange(n) / fs
    x = 36.5 + trend * t / t[-1] + noise * rng.standard_normal(n)
    for k, a in enumerate(amps, start=1):
        if k * f0 < fs / 2:
            x += a * np.cos(2 * np.pi * k * f0 * t + 0.3 * k)
    guess = f0 * (1 + 0.2 / f_bins)  # a first estimate a fraction of a bin off
    h = len(amps) + 1
    f_ref, a_ref, p_ref, m_ref, r_ref = _reference_fit(x, fs, guess, h, refine)
    f_new, harmonics, m_new, r_new = sp.fit_harmonics(x, fs, guess, n_harmonics=h, refine=refine)
    scale = 1.0 + max(amps) + noise + abs(trend)
    assert abs(f_new - f_ref) <= 1e-5 * fs / n
    assert len(harmonics) == len(a_ref)
    for harmonic, a, p in zip(harmonics, a_ref, p_ref, strict=True):
        assert abs(harmonic.amplitude - a) <= 1e-5 * scale
        if a > 1e-3 * scale:
            assert abs(np.angle(np.exp(1j * (harmonic.phase_rad - p)))) <= 1e-4
    assert abs(m_new - m_ref) <= 1e-5 * scale
    assert abs(r_new - r_ref) <= 1e-5 * scale


def test_fundamental_below_the_resolution_is_refused() -> None:
    x = _tone(10.0, 200, [(2.0, 2.0, 0.0)])  # 20 s record: resolution 0.05 Hz
    with pytest.raises(ParameterError, match="resolution"):
        sp.analyze(x, 10.0, fundamental_hz=0.01)
    with pytest.raises(ParameterError, match="resolution"):
        sp.amplitude_at(x, 10.0, 0.04)


def test_huge_values_are_refused() -> None:
    x = 2e300 + _tone(10.0, 200, [(2.0, 2.0, 0.0)])
    with pytest.raises(ParameterError, match="magnitude"):
        sp.analyze(x, 10.0)
