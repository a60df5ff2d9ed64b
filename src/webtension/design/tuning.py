"""Automatic tuning of the paper's PI (eq. 24) and IMC (eq. 26) from a line's linear model.

Method
------
The loop is the sampled one of :mod:`webtension.analysis.closed_loop`: controller at ``T_s``,
ZOH, optional actuator lag and delay, continuous plant ``P(s)`` (U → T2). The design is a
constrained maximisation over a frequency grid (the MIGO idea of Åström & Hägglund, *Advanced
PID Control*, 2006, ch. 7, applied to the discrete loop):

- **PI**: maximise the integral gain ``|Ki|`` (which minimises the integrated error after a
  load disturbance) subject to the stated robustness — ``M_s = max |S(e^{jωT_s})| ≤ M_s,max``,
  phase margin ≥ φ_min, gain margin ≥ g_min, whichever are given — and to closed-loop stability
  (all poles strictly inside the unit circle, checked by eigenvalues, not by the grid);
- **IMC**: with the internal model fixed at the disturbance frequency ϖ (so ``|S(ϖ)| = 0``
  whatever the gains), maximise ``|K_imc|`` — which widens the notch of ``|S|`` around ϖ and so
  tolerates a mis-estimated frequency — subject to the same constraints, over ``Kp``.

For each ``Kp`` on a log grid (and ``Kp = 0``) the largest feasible second gain is found by a
scan followed by bisection; ``scipy.optimize.minimize_scalar`` then refines ``log Kp`` around
the best grid point. All four sign combinations of the two gains are tried (a plant whose DC
gain is negative, as the paper's U → T2 with L2 > 2 L1, needs negative gains; an IMC's
resonator may need the opposite sign of its Kp). The grid is refined around every
lightly damped pole, so the narrow peaks of undamped span resonances are not missed. The result
is checked once more with ``control.stability_margins``; gains are shrunk until that check
passes too.

When no gains meet the constraints the design is impossible, and :class:`UnstableDesignError`
says why: a right-half-plane zero (whose frequency bounds the achievable bandwidth), an unstable
plant, or constraints that are simply too tight for this actuator and sample period.

Examples
--------
>>> import control
>>> plant = control.tf([1.0], [0.5, 1.0])
>>> res = tune_pi(plant, sample_period=0.01, margins=MarginSpec(max_sensitivity=1.6))
>>> res.analysis.stable, res.analysis.peak_sensitivity <= 1.6 + 1e-9
(True, True)
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass

import control
import numpy as np
from scipy.optimize import minimize_scalar

from webtension.analysis.closed_loop import (
    LTI,
    ActuatorLag,
    LoopAnalysis,
    analyze_loop,
    closed_loop_matrix,
    closed_loop_poles,
    discretize_plant,
    frequency_grid,
    hidden_plant_modes,
    imc_transfer_function,
    loop_frequency_response,
    pi_transfer_function,
    slow_drift_modes,
    split_hidden_modes,
)
from webtension.core.contract import check_sample_period
from webtension.core.types import ComplexArray, FloatArray
from webtension.errors import ParameterError, UnstableDesignError

__all__ = [
    "MarginSpec",
    "TuningResult",
    "tune_gain_scale",
    "tune_imc",
    "tune_pi",
    "rhp_zeros_hz",
]



@dataclass(frozen=True)
class MarginSpec:
    """The stated stability margin of a design (every given bound must hold).

    Parameters
    ----------
    max_sensitivity : float or None
        Upper bound ``M_s`` on ``max |S|`` (> 1; 1.4–2 is usual). It implies a gain margin of
        at least ``M_s/(M_s − 1)`` and a phase margin of at least ``2 arcsin(1/(2 M_s))``.
    phase_margin_deg : float or None
        Lower bound on the phase margin, degrees (0–90).
    gain_margin_db : float or None
        Lower bound on the gain margin, dB (> 0).

    Examples
    --------
    >>> MarginSpec(max_sensitivity=2.0).implied_gain_margin_db()
    6.020599913279624
    """

    max_sensitivity: float | None = 1.6
    phase_margin_deg: float | None = None
    gain_margin_db: float | None = None

    def __post_init__(self) -> None:
        ms, pm, gm = self.max_sensitivity, self.phase_margin_deg, self.gain_margin_db
        if ms is None and pm is None and gm is None:
            raise ParameterError("margins", self, "at least one of max_sensitivity, "
                                 "phase_margin_deg, gain_margin_db")
        if ms is not None and not (math.isfinite(ms) and ms > 1.0):
            raise ParameterError("max_sensitivity", ms, "a number > 1")
        if pm is not None and not (math.isfinite(pm) and 0.0 < pm < 90.0):
            raise ParameterError("phase_margin_deg", pm, "between 0 and 90 degrees")
        if gm is not None and not (math.isfinite(gm) and gm > 0.0):
            raise ParameterError("gain_margin_db", gm, "a number > 0 dB")

    def implied_gain_margin_db(self) -> float:
        """The gain margin the ``M_s`` bound guarantees, dB (0 when there is no ``M_s``)."""
        if self.max_sensitivity is None:
            return 0.0
        ms = self.max_sensitivity
        return 20.0 * math.log10(ms / (ms - 1.0))

    def met_by(self, analysis: LoopAnalysis, *, tolerance: float = 1e-6) -> bool:
        """True when ``analysis`` is stable and meets every bound.

        Parameters
        ----------
        analysis : LoopAnalysis
            A closed-loop analysis (its margins come from ``control.stability_margins``).
        tolerance : float
            Relative slack on each bound.
        """
        if not analysis.stable:
            return False
        if self.max_sensitivity is not None and (
                analysis.peak_sensitivity > self.max_sensitivity * (1 + tolerance)):
            return False
        if self.phase_margin_deg is not None and (
                analysis.phase_margin_deg < self.phase_margin_deg * (1 - tolerance)):
            return False
        return not (self.gain_margin_db is not None
                    and analysis.gain_margin_db < self.gain_margin_db * (1 - tolerance))

    def describe(self) -> str:
        """The bounds in words (for messages)."""
        parts = []
        if self.max_sensitivity is not None:
            parts.append(f"max|S| <= {self.max_sensitivity:g}")
        if self.phase_margin_deg is not None:
            parts.append(f"phase margin >= {self.phase_margin_deg:g} deg")
        if self.gain_margin_db is not None:
            parts.append(f"gain margin >= {self.gain_margin_db:g} dB")
        return ", ".join(parts)


@dataclass(frozen=True, eq=False)
class TuningResult:
    """Gains found by :func:`tune_pi` or :func:`tune_imc` and the loop they give.

    Attributes
    ----------
    controller : str
        ``"pi"`` or ``"imc"``.
    kp : float
        Proportional gain.
    ki : float
        Integral gain (PI; 0 for IMC).
    kimc : float
        Internal-model gain (IMC; 0 for PI).
    frequency_hz : float
        Internal-model frequency (IMC; NaN for PI).
    sample_period : float
        T_s, s.
    margins : MarginSpec
        The stated margin.
    analysis : LoopAnalysis
        The tuned loop's analysis (margins from ``control.stability_margins``).
    method : str
        How the gains were found, in words.
    """

    controller: str
    kp: float
    ki: float
    kimc: float
    frequency_hz: float
    sample_period: float
    margins: MarginSpec
    analysis: LoopAnalysis
    method: str

    def gains(self) -> dict[str, float]:
        """Keyword arguments of the controller class (``PaperPI`` or ``PaperIMC``)."""
        if self.controller == "pi":
            return {"kp": self.kp, "ki": self.ki, "sample_period": self.sample_period}
        return {"kp": self.kp, "kimc": self.kimc, "frequency": self.frequency_hz,
                "sample_period": self.sample_period}

    def transfer_function(self) -> control.TransferFunction:
        """The tuned controller's discrete transfer function."""
        if self.controller == "pi":
            return pi_transfer_function(self.kp, self.ki, self.sample_period)
        return imc_transfer_function(self.kp, self.kimc, self.frequency_hz, self.sample_period)


def rhp_zeros_hz(plant: LTI) -> list[float]:
    """Magnitudes (Hz) of the right-half-plane zeros of a continuous plant, ascending.

    Parameters
    ----------
    plant : control.TransferFunction or control.StateSpace
        Continuous SISO plant.

    Examples
    --------
    >>> import control
    >>> rhp_zeros_hz(control.tf([-1.0, 2.0 * np.pi], [1.0, 1.0, 1.0]))
    [1.0]
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        zeros = np.asarray(control.tf(plant).zeros(), dtype=complex)
    scale = max(1.0, float(np.max(np.abs(zeros)))) if zeros.size else 1.0
    rhp = [float(abs(z)) / (2 * math.pi) for z in zeros if z.real > 1e-9 * scale]
    return sorted(rhp)


# --------------------------------------------------------------------------------------------


class _Problem:
    """The discretised plant on a grid, and fast feasibility tests for candidate gains."""

    def __init__(self, plant: LTI, ts: float, actuator: ActuatorLag | None, delay: int,
                 margins: MarginSpec, kind: str, frequency_hz: float, n_grid: int) -> None:
        self.ts = ts
        self.margins = margins
        self.kind = kind
        self.frequency_hz = frequency_hz
        self.plant = plant
        self.plant_d = discretize_plant(plant, ts, actuator=actuator, delay_samples=delay)
        self.pm = tuple(np.asarray(m, dtype=float) for m in (
            self.plant_d.A, self.plant_d.B, self.plant_d.C, self.plant_d.D))
        self.open_poles = hidden_plant_modes(self.plant_d)
        if kind == "pi":
            probe = pi_transfer_function(1.0, 1.0, ts)
        else:
            probe = imc_transfer_function(1.0, 1.0, frequency_hz, ts)
        self.grid = frequency_grid(probe, self.plant_d, n_grid=n_grid)
        if kind == "imc":
            # Leave out the internal-model frequency itself (|S| = 0 there).
            self.grid = self.grid[np.abs(self.grid - frequency_hz) > 1e-9 * frequency_hz]
        self.p = loop_frequency_response(self.plant_d, self.grid)
        z = np.exp(2j * math.pi * self.grid * ts)
        if kind == "pi":
            self.q = ts * z / (z - 1.0)  # integral part per unit Ki
        else:
            wt = 2 * math.pi * frequency_hz * ts
            self.c, self.s = math.cos(wt), math.sin(wt)
            self.q = self.s * z / (z * z - 2.0 * self.c * z + 1.0)  # per unit K_imc
        finite = np.isfinite(self.p) & np.isfinite(self.q)
        self.grid, self.p, self.q = self.grid[finite], self.p[finite], self.q[finite]
        mags = np.abs(self.p)
        self.g0 = 1.0 / float(np.median(mags[mags > 0])) if np.any(mags > 0) else 1.0

    def ctrl_matrices(self, kp: float, k2: float) -> tuple[FloatArray, ...]:
        if self.kind == "pi":
            ts = self.ts
            return (np.array([[1.0]]), np.array([[1.0]]), np.array([[k2 * ts]]),
                    np.array([[kp + k2 * ts]]))
        return (np.array([[2.0 * self.c, -1.0], [1.0, 0.0]]), np.array([[1.0], [0.0]]),
                np.array([[k2 * self.s, 0.0]]), np.array([[kp]]))

    def stable(self, kp: float, k2: float) -> bool:
        acl = closed_loop_matrix(self.pm, self.ctrl_matrices(kp, k2))
        if not np.all(np.isfinite(acl)):
            return False
        moved, _ = split_hidden_modes(np.linalg.eigvals(acl), self.open_poles)
        moved, _ = slow_drift_modes(moved, self.plant_d)
        return bool(moved.size == 0 or np.max(np.abs(moved)) < 1.0 - 1e-9)

    def loop(self, kp: float, k2: float) -> ComplexArray:
        return np.asarray((kp + k2 * self.q) * self.p, dtype=complex)

    def meets_grid(self, kp: float, k2: float, shrink: float = 1.0) -> bool:
        """The frequency-domain bounds on the grid (``shrink`` < 1 tightens them)."""
        lg = self.loop(kp, k2)
        m = self.margins
        if m.max_sensitivity is not None:
            if np.max(np.abs(1.0 / (1.0 + lg))) > m.max_sensitivity * shrink:
                return False
        if m.phase_margin_deg is not None or m.gain_margin_db is not None:
            gm_db, pm_deg = _grid_margins(lg)
            if m.phase_margin_deg is not None and pm_deg < m.phase_margin_deg / shrink:
                return False
            if m.gain_margin_db is not None and gm_db < m.gain_margin_db / shrink:
                return False
        return True

    def feasible(self, kp: float, k2: float, shrink: float = 1.0) -> bool:
        return self.meets_grid(kp, k2, shrink) and self.stable(kp, k2)

    def best_k2(self, kp: float, sign: float, k2_grid: FloatArray) -> float:
        """Largest ``|k2|`` (with ``sign``) feasible for this ``kp``; 0 when none is.

        The ``M_s`` bound is checked for the whole grid at once; candidates passing it are
        tried from the largest down until one is also stable, then the boundary is bisected.
        """
        ks = sign * np.asarray(k2_grid, dtype=float)
        if self.margins.max_sensitivity is not None:
            lg = (kp + ks[:, None] * self.q[None, :]) * self.p[None, :]
            ms = np.max(np.abs(1.0 / (1.0 + lg)), axis=1)
            passing = np.nonzero(ms <= self.margins.max_sensitivity)[0]
        else:
            passing = np.arange(ks.size)
        i = -1
        for j in passing[::-1]:
            if self.feasible(kp, float(ks[j])):
                i = int(j)
                break
        if i < 0:
            return 0.0
        lo = float(k2_grid[i])
        if i + 1 >= len(k2_grid):
            return sign * lo
        hi = float(k2_grid[i + 1])
        for _ in range(30):
            mid = math.sqrt(lo * hi)
            if self.feasible(kp, sign * mid):
                lo = mid
            else:
                hi = mid
            if hi / lo < 1.0 + 1e-4:
                break
        return sign * lo


def _grid_margins(lg: ComplexArray) -> tuple[float, float]:
    mag = np.abs(lg)
    gm_db = math.inf
    im, re = lg.imag, lg.real
    cross = np.nonzero((im[:-1] * im[1:] <= 0) & (re[:-1] + re[1:] < 0))[0]
    for i in cross:
        # Linear interpolation of the real-axis crossing.
        t = im[i] / (im[i] - im[i + 1]) if im[i] != im[i + 1] else 0.5
        x = re[i] + t * (re[i + 1] - re[i])
        if x < 0:
            gm_db = min(gm_db, -20.0 * math.log10(-x) if x != 0 else math.inf)
    pm = math.inf
    up = np.nonzero((mag[:-1] - 1.0) * (mag[1:] - 1.0) <= 0)[0]
    for i in up:
        t = (1.0 - mag[i]) / (mag[i + 1] - mag[i]) if mag[i + 1] != mag[i] else 0.5
        point = lg[i] + t * (lg[i + 1] - lg[i])
        pm = min(pm, math.degrees(math.pi - abs(float(np.angle(point)))))
    return gm_db, pm


def _tune(plant: LTI, *, kind: str, sample_period: float, frequency_hz: float,
          margins: MarginSpec, actuator: ActuatorLag | None, delay_samples: int,
          kp: float | None, n_grid: int, min_bandwidth_hz: float | None) -> TuningResult:
    ts = check_sample_period(sample_period)
    prob = _Problem(plant, ts, actuator, delay_samples, margins, kind, frequency_hz, n_grid)
    g0 = prob.g0
    nyq = 0.5 / ts
    if kind == "pi":
        # Ki Ts z/(z-1) ~ Ki/(jw): Ki of order g0 * w over the band of interest.
        k2_grid = g0 * 2 * math.pi * np.geomspace(1e-7, 10 * nyq, 81)
    else:
        # K_imc s z/(z^2 - 2cz + 1) has gain ~ K_imc / (2 |w - w0| T_s) near w0.
        k2_grid = g0 * np.geomspace(1e-9, 1e2, 81)
    kp_grid = g0 * np.geomspace(1e-4, 1e2, 25)
    best: tuple[float, float] | None = None
    for sign_kp, sign in ((1.0, 1.0), (-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0)):
        candidates = [0.0] if kp is None else [kp]
        if kp is None:
            candidates += list(sign_kp * kp_grid)
        elif kp != 0.0 and math.copysign(1.0, kp) != sign_kp:
            continue
        sign_best: tuple[float, float] | None = None
        for kp_c in candidates:
            k2 = prob.best_k2(kp_c, sign, k2_grid)
            if k2 != 0.0 and (sign_best is None or abs(k2) > abs(sign_best[1])):
                sign_best = (kp_c, k2)
        if sign_best is None:
            continue
        if kp is None and sign_best[0] != 0.0:
            # Refine log|Kp| around the best grid point.
            centre = math.log(abs(sign_best[0]))
            step = math.log(kp_grid[1] / kp_grid[0])

            def objective(log_kp: float, sign: float = sign, sign_kp: float = sign_kp) -> float:
                return -abs(prob.best_k2(sign_kp * math.exp(log_kp), sign, k2_grid))

            opt = minimize_scalar(objective, bounds=(centre - step, centre + step),
                                  method="bounded", options={"xatol": 1e-3, "maxiter": 25})
            kp_opt = sign_kp * math.exp(float(opt.x))
            k2_opt = prob.best_k2(kp_opt, sign, k2_grid)
            if abs(k2_opt) > abs(sign_best[1]):
                sign_best = (kp_opt, k2_opt)
        if best is None or abs(sign_best[1]) > abs(best[1]):
            best = sign_best
    if best is None:
        raise UnstableDesignError(_why_impossible(plant, kind, margins, ts, actuator,
                                                  frequency_hz))
    kp_best, k2_best = best
    # Independent check with control.stability_margins; shrink the gains until it passes.
    for _ in range(60):
        result = _result(kind, kp_best, k2_best, frequency_hz, ts, margins, plant, actuator,
                         delay_samples)
        if margins.met_by(result.analysis, tolerance=1e-6):
            break
        k2_best *= 0.97
        kp_best *= 0.99
    else:  # pragma: no cover - defensive
        raise UnstableDesignError(
            f"the {kind.upper()} gains found on the frequency grid fail the independent margin "
            f"check ({margins.describe()})")
    if min_bandwidth_hz is not None:
        bw = _sensitivity_bandwidth_hz(result.analysis)
        if bw < min_bandwidth_hz:
            zeros = rhp_zeros_hz(plant)
            why = (f"; the plant has a right-half-plane zero at {zeros[0]:.3g} Hz, which bounds "
                   f"the achievable bandwidth" if zeros else "")
            raise UnstableDesignError(
                f"the best {kind.upper()} design meeting {margins.describe()} attenuates only "
                f"below {bw:.3g} Hz, less than the required {min_bandwidth_hz:g} Hz{why}")
    return result


def _result(kind: str, kp: float, k2: float, frequency_hz: float, ts: float,
            margins: MarginSpec, plant: LTI, actuator: ActuatorLag | None,
            delay_samples: int) -> TuningResult:
    if kind == "pi":
        ctf = pi_transfer_function(kp, k2, ts)
        method = (f"maximise |Ki| subject to {margins.describe()} and closed-loop stability, "
                  f"over a frequency grid (scan, bisection, scipy bounded refinement of Kp)")
    else:
        ctf = imc_transfer_function(kp, k2, frequency_hz, ts)
        method = (f"maximise |K_imc| at {frequency_hz:g} Hz subject to {margins.describe()} "
                  f"and closed-loop stability, over a frequency grid")
    analysis = analyze_loop(ctf, plant, freq_hz=[frequency_hz] if kind == "imc" else None,
                            actuator=actuator, delay_samples=delay_samples)
    return TuningResult(controller=kind, kp=float(kp), ki=float(k2) if kind == "pi" else 0.0,
                        kimc=float(k2) if kind == "imc" else 0.0,
                        frequency_hz=frequency_hz if kind == "imc" else math.nan,
                        sample_period=ts, margins=margins, analysis=analysis, method=method)


def _sensitivity_bandwidth_hz(analysis: LoopAnalysis) -> float:
    """Lowest frequency where ``|S|`` rises above 1/√2 (0 when it never is below)."""
    f, s = analysis.grid_hz, analysis.grid_sensitivity
    above = np.nonzero(s >= 1.0 / math.sqrt(2.0))[0]
    if above.size == 0:
        return float(f[-1])
    return float(f[above[0]]) if above[0] > 0 else 0.0


def _why_impossible(plant: LTI, kind: str, margins: MarginSpec, ts: float,
                    actuator: ActuatorLag | None, frequency_hz: float) -> str:
    reasons = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        num = np.asarray(control.tf(plant).num[0][0], dtype=float)
    if kind == "pi" and num.size and abs(num[-1]) <= 1e-12 * float(np.max(np.abs(num))):
        reasons.append("the plant has a zero at s = 0 (the tension does not depend on the "
                       "command at steady state, e.g. the physical model without the paper's X "
                       "terms): the PI integrator cancels it and leaves a marginally stable mode "
                       "(the dancer drifts); use P or IMC, or close a dancer-position loop")
    zeros = rhp_zeros_hz(plant)
    if zeros:
        reasons.append(f"the plant has a right-half-plane zero at {zeros[0]:.3g} Hz (in the "
                       f"paper's model: L2 > 2 L1), which limits any controller's bandwidth")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        poles = np.asarray(control.ss(plant).poles() if not isinstance(plant, control.StateSpace)
                           else plant.poles(), dtype=complex)
    if np.any(poles.real > 0):
        reasons.append("the plant is unstable")
    if kind == "imc":
        reasons.append(f"no sign of K_imc moves the internal-model poles at {frequency_hz:g} Hz "
                       f"inside the unit circle without breaking the margin")
    act = f", actuator {actuator.bandwidth_hz:g} Hz" if actuator is not None else ""
    if not reasons:
        reasons.append(f"the stated margin is too tight for this plant at T_s = {ts:g} s{act}")
    return (f"no {kind.upper()} gains give a stable loop with {margins.describe()}: "
            + "; ".join(reasons))


def tune_pi(plant: LTI, *, sample_period: float, margins: MarginSpec = MarginSpec(),
            actuator: ActuatorLag | None = None, delay_samples: int = 0,
            n_grid: int = 600, min_bandwidth_hz: float | None = None) -> TuningResult:
    """PI gains of eq. (24) with the largest ``|Ki|`` that meets ``margins``.

    Parameters
    ----------
    plant : control.TransferFunction or control.StateSpace
        Continuous SISO plant from the controller's command to the measured tension (e.g.
        ``active_transfer_functions(section)["U_to_T2"]``).
    sample_period : float
        Controller sample period T_s, s.
    margins : MarginSpec
        Stated stability margin (default ``max|S| <= 1.6``).
    actuator : ActuatorLag, optional
        Actuator lag in front of the plant.
    delay_samples : int
        Computation/measurement delay, samples.
    n_grid : int
        Points of the base frequency grid.
    min_bandwidth_hz : float, optional
        Reject designs whose disturbance-attenuation band (``|S| < 1/√2``) ends below this.

    Returns
    -------
    TuningResult

    Raises
    ------
    UnstableDesignError
        When no gains meet the margins (the message names the reason, e.g. a right-half-plane
        zero), or the attenuation band is narrower than ``min_bandwidth_hz``.
    """
    return _tune(plant, kind="pi", sample_period=sample_period, frequency_hz=math.nan,
                 margins=margins, actuator=actuator, delay_samples=delay_samples, kp=None,
                 n_grid=n_grid, min_bandwidth_hz=min_bandwidth_hz)


def tune_imc(plant: LTI, *, sample_period: float, frequency_hz: float,
             margins: MarginSpec = MarginSpec(), kp: float | None = None,
             actuator: ActuatorLag | None = None, delay_samples: int = 0,
             n_grid: int = 600) -> TuningResult:
    """IMC gains of eq. (26) at ``frequency_hz`` with the largest ``|K_imc|`` meeting ``margins``.

    Parameters
    ----------
    plant : control.TransferFunction or control.StateSpace
        Continuous SISO plant (U → T2).
    sample_period : float
        T_s, s.
    frequency_hz : float
        Disturbance frequency ϖ/2π of the internal model, Hz.
    margins : MarginSpec
        Stated stability margin.
    kp : float, optional
        Fix ``Kp`` (default: tuned too).
    actuator : ActuatorLag, optional
        Actuator lag in front of the plant.
    delay_samples : int
        Delay, samples.
    n_grid : int
        Points of the base frequency grid.

    Returns
    -------
    TuningResult

    Raises
    ------
    UnstableDesignError
        When no gains meet the margins; the message says why.
    """
    ts = check_sample_period(sample_period)
    if not (isinstance(frequency_hz, int | float) and 0 < frequency_hz < 0.5 / ts):
        raise ParameterError("frequency_hz", frequency_hz,
                             f"between 0 and the Nyquist frequency {0.5 / ts:g} Hz")
    if kp is not None and not math.isfinite(kp):
        raise ParameterError("kp", kp, "a finite number")
    return _tune(plant, kind="imc", sample_period=ts, frequency_hz=float(frequency_hz),
                 margins=margins, actuator=actuator, delay_samples=delay_samples, kp=kp,
                 n_grid=n_grid, min_bandwidth_hz=None)


def tune_gain_scale(build: Callable[[float], control.TransferFunction], plant: LTI, *,
                    sample_period: float, margins: MarginSpec = MarginSpec(),
                    actuator: ActuatorLag | None = None, delay_samples: int = 0,
                    bounds: tuple[float, float] = (1e-9, 1e3), n_grid: int = 600
                    ) -> tuple[float, LoopAnalysis]:
    """The largest scale ``g`` of a controller family ``build(g)`` that meets ``margins``.

    For controllers with one overall gain (a repetitive controller's learning gain, the
    harmonic IMC's adaptation gains): ``g`` is scanned on a log grid over ``bounds`` and refined
    by bisection; each candidate must be stable (eigenvalues) and meet the bounds on the grid of
    :func:`~webtension.analysis.closed_loop.frequency_grid`.

    Parameters
    ----------
    build : callable
        ``build(g) -> control.TransferFunction``: the discrete controller with gain scale ``g``
        (``dt = sample_period``).
    plant : control.TransferFunction or control.StateSpace
        Continuous SISO plant.
    sample_period : float
        T_s, s.
    margins : MarginSpec
        Stated stability margin.
    actuator : ActuatorLag, optional
        Actuator lag.
    delay_samples : int
        Delay, samples.
    bounds : (float, float)
        Range of ``g`` searched (both > 0).
    n_grid : int
        Points of the base frequency grid.

    Returns
    -------
    (float, LoopAnalysis)
        The scale and the analysis of its loop.

    Raises
    ------
    UnstableDesignError
        When no scale in ``bounds`` meets the margins.

    Examples
    --------
    >>> import control
    >>> g, loop = tune_gain_scale(lambda g: control.tf([g], [1.0], dt=0.01),
    ...                           control.tf([1.0], [1.0, 1.0]), sample_period=0.01)
    >>> loop.stable and loop.peak_sensitivity <= 1.6 + 1e-9
    True
    """
    ts = check_sample_period(sample_period)
    lo_b, hi_b = bounds
    if not (0 < lo_b < hi_b and math.isfinite(hi_b)):
        raise ParameterError("bounds", bounds, "(low, high) with 0 < low < high")
    plant_d = discretize_plant(plant, ts, actuator=actuator, delay_samples=delay_samples)
    grid = frequency_grid(build(1.0), plant_d, n_grid=n_grid)
    p = loop_frequency_response(plant_d, grid)
    open_poles = hidden_plant_modes(plant_d)

    def feasible(g: float) -> bool:
        ctf = build(g)
        with np.errstate(all="ignore"):
            lg = loop_frequency_response(ctf, grid) * p
        lg = lg[np.isfinite(lg)]
        if margins.max_sensitivity is not None and (
                np.max(np.abs(1.0 / (1.0 + lg))) > margins.max_sensitivity):
            return False
        if margins.phase_margin_deg is not None or margins.gain_margin_db is not None:
            gm_db, pm_deg = _grid_margins(lg)
            if margins.phase_margin_deg is not None and pm_deg < margins.phase_margin_deg:
                return False
            if margins.gain_margin_db is not None and gm_db < margins.gain_margin_db:
                return False
        moved, _ = split_hidden_modes(closed_loop_poles(ctf, plant_d), open_poles)
        moved, _ = slow_drift_modes(moved, plant_d)
        return bool(moved.size == 0 or np.max(np.abs(moved)) < 1.0 - 1e-9)

    scan = np.geomspace(lo_b, hi_b, 61)
    ok = [feasible(float(g)) for g in scan]
    idx = [i for i, good in enumerate(ok) if good]
    if not idx:
        raise UnstableDesignError(
            f"no gain scale in [{lo_b:g}, {hi_b:g}] gives a stable loop with "
            f"{margins.describe()}")
    i = idx[-1]
    lo = float(scan[i])
    if i + 1 < len(scan):
        hi = float(scan[i + 1])
        for _ in range(30):
            mid = math.sqrt(lo * hi)
            if feasible(mid):
                lo = mid
            else:
                hi = mid
            if hi / lo < 1.0 + 1e-4:
                break
    g = lo
    for _ in range(60):
        analysis = analyze_loop(build(g), plant, actuator=actuator, delay_samples=delay_samples)
        if margins.met_by(analysis):
            return g, analysis
        g *= 0.97
    raise UnstableDesignError(  # pragma: no cover - defensive
        f"the gain scale found on the grid fails the independent check ({margins.describe()})")
