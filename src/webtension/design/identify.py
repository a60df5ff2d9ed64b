"""Identification of span and dancer parameters (EA, M, b, k) from a log with known excitation.

The model is the paper's simplified passive dancer (eqs 19–20): with the disturbance force
``w(t)`` applied to the dancer (known excitation: a shaker, or the measured d1 + d2), the dancer
position ``x(t)`` and the tension sum ``e(t) = t1 + t2`` deviation obey

    M x'' + b x' + (k + K) x = −w,     e = K x + w,     K = EA (1/L1 + 1/L2).

From ``w`` and ``x`` alone only M, b and k + K are identifiable; the tension ``e`` separates K
(hence EA) from k. The fit is in two stages:

1. an **equation-error** linear least squares on the samples (derivatives by central
   differences) gives starting values: ``[x'', x', x] · [M, b, k + K] = −w`` and ``e − w = K x``;
2. an **output-error** nonlinear least squares (``scipy.optimize.least_squares``) simulates the
   model for the sampled input (exact for an input linear between samples: first-order hold,
   ``scipy.signal.cont2discrete`` and ``lfilter``) and matches ``x`` (and ``e``), each
   residual scaled by its signal's RMS.

Confidence intervals come from the Jacobian at the solution: ``cov = s² (JᵀJ)⁻¹`` with
``s² = Σ r² / (n − p)``; the 95 % interval is ``±1.96 σ`` (asymptotic, white residuals).

Examples
--------
>>> import numpy as np
>>> from scipy import signal
>>> fs, L1, L2 = 500.0, 1.2, 1.0
>>> t = np.arange(4000) / fs
>>> w = np.sin(2 * np.pi * (2 + 3 * t) * t)            # a chirp, N
>>> K = 30968.0 * (1 / L1 + 1 / L2)
>>> sys = signal.lti([-1.0], [3.0, 60.0, 400.0 + K])
>>> _, x, _ = signal.lsim(sys, w, t)
>>> fit = identify_passive(t, w, x, K * x + w, L1=L1, L2=L2)
>>> {k: round(v, 1) for k, v in fit.values.items()}
{'EA': 30968.0, 'mass': 3.0, 'damping': 60.0, 'spring': 400.0}
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy import signal
from scipy.optimize import least_squares

from webtension.core.types import FloatArray
from webtension.errors import ParameterError

__all__ = ["Identification", "identify_passive"]


_NAMES = ("EA", "mass", "damping", "spring")
#: Fewest samples fitted (a few periods of the dancer's resonance at any usual rate).
MIN_SAMPLES = 50
#: Largest deviation of a sample interval from the median, relative: a uniform log.
UNIFORM_TOLERANCE = 1e-6
#: Smallest starting value of a parameter (its logarithm is fitted).
FLOOR = 1e-9
#: Two-sided 95 % quantile of the normal distribution: the confidence intervals' half-width in
#: standard deviations.
Z95 = 1.96


@dataclass(frozen=True)
class Identification:
    """Result of :func:`identify_passive`.

    Attributes
    ----------
    values : dict
        Fitted ``EA`` (N), ``mass`` (kg), ``damping`` (N·s/m), ``spring`` (N/m). Without a
        tension signal ``EA`` is not identifiable: then ``spring`` holds ``k + K`` and ``EA``
        is NaN.
    std : dict
        Standard errors, same keys.
    ci95 : dict
        95 % confidence intervals ``(low, high)``, same keys.
    residual_rms : dict
        RMS of the position (m) and tension (N) residuals.
    correlation : ndarray
        Correlation matrix of the fitted parameters (order of ``values``).
    n_samples : int
        Samples used.
    success : bool
        Whether the optimiser converged.
    """

    values: dict[str, float]
    std: dict[str, float]
    ci95: dict[str, tuple[float, float]]
    residual_rms: dict[str, float]
    correlation: FloatArray
    n_samples: int
    success: bool

    def as_dict(self) -> dict[str, object]:
        """A JSON-ready summary."""
        def num(v: float) -> float | None:
            return None if not math.isfinite(v) else float(v)

        return {"values": {k: num(v) for k, v in self.values.items()},
                "std": {k: num(v) for k, v in self.std.items()},
                "ci95": {k: [num(a), num(b)] for k, (a, b) in self.ci95.items()},
                "residual_rms": self.residual_rms, "n_samples": self.n_samples,
                "success": self.success}


def _simulate(params: FloatArray, w: FloatArray, dt: float) -> FloatArray:
    mass, damping, stiffness = params
    num, den, _ = signal.cont2discrete(([-1.0], [mass, damping, stiffness]), dt, method="foh")
    return np.asarray(signal.lfilter(np.ravel(num), den, w), dtype=np.float64)


def identify_passive(t: ArrayLike, excitation: ArrayLike, position: ArrayLike,
                     tension: ArrayLike | None = None, *, L1: float, L2: float
                     ) -> Identification:
    """Fit EA, M, b and k of the simplified passive dancer to a log.

    Parameters
    ----------
    t : array_like
        Uniform sample times, s.
    excitation : array_like
        Known disturbance force w on the dancer, N (the model's input).
    position : array_like
        Measured dancer displacement x, m (from rest at the first sample).
    tension : array_like, optional
        Measured tension-sum deviation e = t1 + t2 − 2 t_r, N; needed to separate EA from k.
    L1, L2 : float
        Span lengths, m.

    Returns
    -------
    Identification
    """
    tt, w, x, e, dt = _checked(t, excitation, position, tension, L1, L2)
    span = 1.0 / L1 + 1.0 / L2
    fit = _fit_output_error(x, w, e, dt, _starting_values(x, w, e, dt))
    return _identification(fit, x, w, e, dt, span, tt.size)


def _checked(t: ArrayLike, excitation: ArrayLike, position: ArrayLike,
             tension: ArrayLike | None, L1: float, L2: float
             ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray | None, float]:
    """The log as float arrays and its sample period, every input checked (parse)."""
    tt = np.asarray(t, dtype=np.float64)
    w = np.asarray(excitation, dtype=np.float64)
    x = np.asarray(position, dtype=np.float64)
    e = None if tension is None else np.asarray(tension, dtype=np.float64)
    n = tt.size
    for name, arr in (("excitation", w), ("position", x)) + (
            (("tension", e),) if e is not None else ()):
        assert arr is not None
        if arr.shape != tt.shape:
            raise ParameterError(name, f"{arr.size} samples", f"{n} samples, like t")
        if not np.all(np.isfinite(arr)):
            raise ParameterError(name, "non-finite samples", "finite samples")
    if n < MIN_SAMPLES:
        raise ParameterError("t", f"{n} samples", f"at least {MIN_SAMPLES} samples")
    dt_all = np.diff(tt)
    dt = float(np.median(dt_all))
    if not dt > 0 or np.max(np.abs(dt_all - dt)) > UNIFORM_TOLERANCE * dt:
        raise ParameterError("t", "non-uniform or non-increasing", "uniform sample times")
    if not (L1 > 0 and L2 > 0):
        raise ParameterError("L1/L2", (L1, L2), "> 0 m")
    if not np.any(w):
        raise ParameterError("excitation", "zero", "a non-zero known excitation")
    return tt, w, x, e, dt


def _starting_values(x: FloatArray, w: FloatArray, e: FloatArray | None,
                     dt: float) -> list[float]:
    """Stage 1, equation error (central differences): log-parameters to start the fit from."""
    n = x.size
    xd = np.gradient(x, dt)
    xdd = np.gradient(xd, dt)
    inner = slice(2, n - 2)
    a = np.column_stack([xdd[inner], xd[inner], x[inner]])
    start, *_ = np.linalg.lstsq(a, -w[inner], rcond=None)
    mass0, damping0, stiff0 = (abs(float(v)) for v in start)
    p0 = [math.log(max(mass0, FLOOR)), math.log(max(damping0, FLOOR)),
          math.log(max(stiff0, FLOOR))]
    if e is not None:
        k_web0 = float(np.dot(x, e - w) / np.dot(x, x))
        p0.append(math.log(max(abs(k_web0), FLOOR)))
    return p0


def _fit_output_error(x: FloatArray, w: FloatArray, e: FloatArray | None, dt: float,
                      p0: list[float]) -> Any:
    """Stage 2, output error: the simulated position (and tension) against the measured ones,
    each scaled by its RMS, over log-parameters (so they stay positive)."""
    sx = float(np.sqrt(np.mean(x**2))) or 1.0
    se = float(np.sqrt(np.mean(e**2))) if e is not None else 1.0

    def residuals(p: FloatArray) -> FloatArray:
        mass, damping, stiffness = math.exp(p[0]), math.exp(p[1]), math.exp(p[2])
        xm = _simulate(np.array([mass, damping, stiffness]), w, dt)
        parts = [(xm - x) / sx]
        if e is not None:
            parts.append((math.exp(p[3]) * xm + w - e) / se)
        return np.concatenate(parts)

    return least_squares(residuals, np.array(p0), method="lm", x_scale="jac")


def _identification(fit: Any, x: FloatArray, w: FloatArray, e: FloatArray | None, dt: float,
                    span: float, n: int) -> Identification:
    """The fitted parameters in natural units with their covariance propagated (the result)."""
    theta = np.exp(fit.x)
    m = fit.fun.size
    p = theta.size
    s2 = float(fit.fun @ fit.fun) / max(m - p, 1)
    # Jacobian in natural units: d r / d θ = (d r / d log θ) / θ.
    jac = fit.jac / theta
    try:
        cov = np.linalg.inv(jac.T @ jac) * s2
    except np.linalg.LinAlgError:
        cov = np.full((p, p), np.nan)
    mass, damping, stiffness = theta[:3]
    values: dict[str, float]
    std: dict[str, float]
    if e is not None:
        k_web = float(theta[3])
        # Derived: EA = K / span, k = (k + K) − K, with the covariance propagated.
        grad = np.array([[0, 0, 0, 1 / span], [1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, -1]], float)
        cov_out = grad @ cov @ grad.T
        values = {"EA": k_web / span, "mass": float(mass), "damping": float(damping),
                  "spring": float(stiffness) - k_web}
    else:
        grad = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)
        cov_out = grad @ cov @ grad.T
        cov_out[0, :] = cov_out[:, 0] = np.nan
        values = {"EA": math.nan, "mass": float(mass), "damping": float(damping),
                  "spring": float(stiffness)}
    sd = np.sqrt(np.abs(np.diag(cov_out)))
    std = dict(zip(_NAMES, (float(v) for v in sd), strict=True))
    ci = {k: (values[k] - Z95 * std[k], values[k] + Z95 * std[k]) for k in _NAMES}
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov_out / np.outer(sd, sd)
    xm = _simulate(theta[:3], w, dt)
    rms = {"position_m": float(np.sqrt(np.mean((xm - x) ** 2)))}
    if e is not None:
        rms["tension_N"] = float(np.sqrt(np.mean((theta[3] * xm + w - e) ** 2)))
    return Identification(values=values, std=std, ci95=ci, residual_rms=rms,
                          correlation=np.asarray(corr, dtype=np.float64), n_samples=n,
                          success=bool(fit.success))
