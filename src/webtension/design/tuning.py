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
  (all poles strictly inside the unit circle, checked by eigenvalues, not by the grid, and,
  given ``time_scale_s``, settled on the line's time scale: the settling rule);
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
from collections.abc import Callable

import control
import numpy as np

from webtension.analysis.closed_loop import (
    LTI,
    ActuatorLag,
    LoopAnalysis,
    analyze_loop,
    discretize_plant,
    frequency_grid,
    loop_frequency_response,
    loop_stability,
)
from webtension.core.contract import check_sample_period, check_time_scale
from webtension.design._tuning_search import grid_margins, tune
from webtension.design._tuning_spec import MarginSpec, TuningResult, rhp_zeros_hz
from webtension.errors import ParameterError, UnstableDesignError

__all__ = [
    "MarginSpec",
    "TuningResult",
    "geometric_bisection",
    "tune_gain_scale",
    "tune_imc",
    "tune_pi",
    "rhp_zeros_hz",
]


def geometric_bisection(lo: float, hi: float, ok: Callable[[float], bool], *, steps: int,
                        rtol: float = 0.0) -> float:
    """The largest gain found between ``lo`` (``ok``) and ``hi`` (not ``ok``), geometrically.

    Parameters
    ----------
    lo, hi : float
        A gain that meets the test and a larger one that does not (both > 0).
    ok : callable
        ``ok(gain) -> bool``.
    steps : int
        Bisection steps at most.
    rtol : float
        Stop once ``hi / lo < 1 + rtol``.

    Returns
    -------
    float
        The last gain that met the test.

    Examples
    --------
    >>> round(geometric_bisection(1.0, 100.0, lambda g: g <= 10.0, steps=40, rtol=1e-9), 6)
    10.0
    """
    for _ in range(steps):
        mid = math.sqrt(lo * hi)
        if ok(mid):
            lo = mid
        else:
            hi = mid
        if hi / lo < 1.0 + rtol:
            break
    return lo


def tune_pi(plant: LTI, *, sample_period: float, margins: MarginSpec = MarginSpec(),
            actuator: ActuatorLag | None = None, delay_samples: int = 0,
            n_grid: int = 600, min_bandwidth_hz: float | None = None,
            time_scale_s: float | None = None) -> TuningResult:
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
    time_scale_s : float, optional
        The line's transport time through its longest span, s (``LinePlant.time_scale_s``):
        candidates must settle within 100 of them (the settling rule of
        :func:`~webtension.analysis.closed_loop.settling`). None: the unit circle alone.

    Returns
    -------
    TuningResult

    Raises
    ------
    UnstableDesignError
        When no gains meet the margins (the message names the reason, e.g. a right-half-plane
        zero), or the attenuation band is narrower than ``min_bandwidth_hz``.

    See Also
    --------
    tune_imc : the same for the paper's IMC.
    webtension.analysis.closed_loop.analyze_loop : the analysis of the tuned loop.

    References
    ----------
    .. [1] Dwivedula, Zhu & Pagilla, "Characteristics of active and passive dancers: A
       comparative study", Control Eng. Practice 14 (2006) 409-423, eq. (24).
    .. [2] K. J. Åström and T. Hägglund, *Advanced PID Control*, ISA, 2006, ch. 7 (MIGO).
    """
    return tune(plant, kind="pi", sample_period=sample_period, frequency_hz=math.nan,
                 margins=margins, actuator=actuator, delay_samples=delay_samples, kp=None,
                 n_grid=n_grid, min_bandwidth_hz=min_bandwidth_hz,
                 time_scale_s=check_time_scale(time_scale_s))


def tune_imc(plant: LTI, *, sample_period: float, frequency_hz: float,
             margins: MarginSpec = MarginSpec(), kp: float | None = None,
             actuator: ActuatorLag | None = None, delay_samples: int = 0,
             n_grid: int = 600, time_scale_s: float | None = None) -> TuningResult:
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
    time_scale_s : float, optional
        The line's transport time through its longest span, s (``LinePlant.time_scale_s``):
        candidates must settle within 100 of them (the settling rule of
        :func:`~webtension.analysis.closed_loop.settling`). None: the unit circle alone.

    Returns
    -------
    TuningResult

    Raises
    ------
    UnstableDesignError
        When no gains meet the margins; the message says why.

    See Also
    --------
    tune_pi : the same for the paper's PI.

    References
    ----------
    .. [1] Dwivedula, Zhu & Pagilla, "Characteristics of active and passive dancers: A
       comparative study", Control Eng. Practice 14 (2006) 409-423, eqs. (26)-(27).
    """
    ts = check_sample_period(sample_period)
    if not (isinstance(frequency_hz, int | float) and 0 < frequency_hz < 0.5 / ts):
        raise ParameterError("frequency_hz", frequency_hz,
                             f"between 0 and the Nyquist frequency {0.5 / ts:g} Hz")
    if kp is not None and not math.isfinite(kp):
        raise ParameterError("kp", kp, "a finite number")
    return tune(plant, kind="imc", sample_period=ts, frequency_hz=float(frequency_hz),
                 margins=margins, actuator=actuator, delay_samples=delay_samples, kp=kp,
                 n_grid=n_grid, min_bandwidth_hz=None,
                 time_scale_s=check_time_scale(time_scale_s))


def tune_gain_scale(build: Callable[[float], control.TransferFunction], plant: LTI, *,
                    sample_period: float, margins: MarginSpec = MarginSpec(),
                    actuator: ActuatorLag | None = None, delay_samples: int = 0,
                    bounds: tuple[float, float] = (1e-9, 1e3), n_grid: int = 600,
                    time_scale_s: float | None = None) -> tuple[float, LoopAnalysis]:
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
    time_scale_s : float, optional
        The line's transport time through its longest span, s (``LinePlant.time_scale_s``):
        candidates must settle within 100 of them (the settling rule of
        :func:`~webtension.analysis.closed_loop.settling`). None: the unit circle alone.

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
    time_scale_s = check_time_scale(time_scale_s)
    plant_d = discretize_plant(plant, ts, actuator=actuator, delay_samples=delay_samples)
    grid = frequency_grid(build(1.0), plant_d, n_grid=n_grid)
    p = loop_frequency_response(plant_d, grid)

    def feasible(g: float) -> bool:
        ctf = build(g)
        with np.errstate(all="ignore"):
            lg = loop_frequency_response(ctf, grid) * p
        lg = lg[np.isfinite(lg)]
        if margins.max_sensitivity is not None and (
                np.max(np.abs(1.0 / (1.0 + lg))) > margins.max_sensitivity):
            return False
        if margins.phase_margin_deg is not None or margins.gain_margin_db is not None:
            gm_db, pm_deg = grid_margins(lg)
            if margins.phase_margin_deg is not None and pm_deg < margins.phase_margin_deg:
                return False
            if margins.gain_margin_db is not None and gm_db < margins.gain_margin_db:
                return False
        return loop_stability(ctf, plant_d, time_scale_s=time_scale_s)[0]

    scan = np.geomspace(lo_b, hi_b, 61)
    ok = [feasible(float(g)) for g in scan]
    idx = [i for i, good in enumerate(ok) if good]
    if not idx:
        raise UnstableDesignError(
            f"no gain scale in [{lo_b:g}, {hi_b:g}] gives a stable loop with "
            f"{margins.describe()}")
    i = idx[-1]
    g = (geometric_bisection(float(scan[i]), float(scan[i + 1]), feasible, steps=30, rtol=1e-4)
         if i + 1 < len(scan) else float(scan[i]))
    for _ in range(60):
        analysis = analyze_loop(build(g), plant, actuator=actuator, delay_samples=delay_samples,
                                time_scale_s=time_scale_s)
        if margins.met_by(analysis):
            return g, analysis
        g *= 0.97
    raise UnstableDesignError(  # pragma: no cover - defensive
        f"the gain scale found on the grid fails the independent check ({margins.describe()})")


# The objects are documented (and pickled) under this public name, as numpy's set_module does.
for _obj in (MarginSpec, TuningResult, rhp_zeros_hz):
    _obj.__module__ = __name__
del _obj
