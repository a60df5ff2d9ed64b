"""The constrained search behind :func:`webtension.design.tuning.tune_pi` and ``tune_imc``.

Private to :mod:`webtension.design`; the method is described in :mod:`webtension.design.tuning`.
"""

from __future__ import annotations

import copy
import hashlib
import math
import warnings

import control
import numpy as np
from scipy.optimize import minimize_scalar

from webtension.analysis.closed_loop import (
    LTI,
    UNIT_CIRCLE_MARGIN,
    ActuatorLag,
    LoopAnalysis,
    analyze_loop,
    controller_tf,
    discretize_plant,
    frequency_grid,
    grid_sensitivity,
    hidden_plant_modes,
    imc_transfer_function,
    loop_frequency_response,
    loop_settling,
    loop_stability,
    matrix_settling,
    pi_transfer_function,
)
from webtension.core.contract import check_sample_period
from webtension.core.types import ComplexArray, FloatArray
from webtension.design._tuning_spec import MarginSpec, TuningResult, rhp_zeros_hz
from webtension.errors import UnstableDesignError


class TuningProblem:
    """The discretised plant on a grid, and fast feasibility tests for candidate gains."""

    def __init__(self, plant: LTI, ts: float, actuator: ActuatorLag | None, delay: int,
                 margins: MarginSpec, kind: str, frequency_hz: float, n_grid: int,
                 time_scale_s: float | None = None) -> None:
        self.ts = ts
        self.time_scale_s = time_scale_s
        self.margins = margins
        self.kind = kind
        self.frequency_hz = frequency_hz
        self.plant = plant
        self.plant_d = discretize_plant(plant, ts, actuator=actuator, delay_samples=delay)
        self.pm = tuple(np.asarray(m, dtype=float) for m in (
            self.plant_d.A, self.plant_d.B, self.plant_d.C, self.plant_d.D))
        self.open_poles = hidden_plant_modes(self.plant_d)
        # Every eigenvalue of the plant, for the drift test (the same plant for every gain).
        self.plant_eigs = (np.linalg.eigvals(self.pm[0]) if self.pm[0].size
                           else np.zeros(0, dtype=complex))
        self.radii, self.settles = _verdicts(self.pm, kind, frequency_hz, ts)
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

    def loosened(self) -> TuningProblem:
        """The same problem judged by the unit circle alone (no settling rule).

        It shares this problem's grid, plant response and radius cache.
        """
        loose = copy.copy(self)
        loose.time_scale_s = None
        return loose

    def stable(self, kp: float, k2: float) -> bool:
        """:func:`loop_stability`'s verdict, with the plant's hidden modes computed once."""
        key = (kp, k2)
        if key in self.radii:
            inside = self.radii[key] < 1.0 - UNIT_CIRCLE_MARGIN
            if self.time_scale_s is None or not inside:
                return inside  # the unit circle decides first
            if (kp, k2, self.time_scale_s) in self.settles:
                return self.settles[(kp, k2, self.time_scale_s)]
        verdict, _ = matrix_settling(self.plant_d, self.ctrl_matrices(kp, k2),
                                     time_scale_s=self.time_scale_s,
                                     plant_hidden=self.open_poles, plant=self.pm,
                                     open_poles=self.plant_eigs, verdict_only=True)
        # settling() decides the unit circle on this radius before any time-scale test (a
        # refusal with verdict_only gives a lower bound of it: outside the circle either way).
        self.radii[key] = verdict.radius
        if self.time_scale_s is not None:
            self.settles[(kp, k2, self.time_scale_s)] = verdict.stable
        return verdict.stable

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
            gm_db, pm_deg = grid_margins(lg)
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
        # When max|S| is the only grid bound, the batch above has checked it already (the same
        # arithmetic as meets_grid): only stability is left.
        m = self.margins
        grid_done = (m.max_sensitivity is not None and m.phase_margin_deg is None
                     and m.gain_margin_db is None)
        check = self.stable if grid_done else self.feasible
        i = -1
        for j in passing[::-1]:
            if check(kp, float(ks[j])):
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


#: Per discrete plant and controller form (its matrices' bytes, PI or IMC, the IMC frequency,
#: T_s): the spectral radius of the moved closed-loop poles by ``(kp, k2)``, and the settling
#: verdict by ``(kp, k2, time scale)``. Both are pure functions of their keys; the radius does
#: not depend on the margins or the time scale, so a ladder of bounds (the page's tune) and
#: the search without the settling rule (why_unsettled) reuse what an earlier search found.
_VERDICTS: dict[bytes, tuple[dict[tuple[float, float], float],
                             dict[tuple[float, float, float], bool]]] = {}

#: Plants remembered at once (the cache is emptied past it; entries hold floats only).
_VERDICT_PLANTS = 32


def _verdicts(pm: tuple[FloatArray, ...], kind: str, frequency_hz: float, ts: float
              ) -> tuple[dict[tuple[float, float], float], dict[tuple[float, float, float], bool]]:
    digest = hashlib.sha256(repr((kind, float(frequency_hz), float(ts),
                                  [m.shape for m in pm])).encode())
    for m in pm:
        digest.update(np.ascontiguousarray(m, dtype=float).tobytes())
    key = digest.digest()
    if key not in _VERDICTS:
        if len(_VERDICTS) >= _VERDICT_PLANTS:
            _VERDICTS.clear()
        _VERDICTS[key] = ({}, {})
    return _VERDICTS[key]


def grid_margins(lg: ComplexArray) -> tuple[float, float]:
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


def tune(plant: LTI, *, kind: str, sample_period: float, frequency_hz: float,
          margins: MarginSpec, actuator: ActuatorLag | None, delay_samples: int,
          kp: float | None, n_grid: int, min_bandwidth_hz: float | None,
          time_scale_s: float | None = None) -> TuningResult:
    ts = check_sample_period(sample_period)
    prob = TuningProblem(plant, ts, actuator, delay_samples, margins, kind, frequency_hz, n_grid,
                         time_scale_s)
    return search(prob, kp=kp, min_bandwidth_hz=min_bandwidth_hz, n_grid=n_grid,
                  actuator=actuator, delay_samples=delay_samples)


def search(prob: TuningProblem, *, kp: float | None, min_bandwidth_hz: float | None,
           n_grid: int, actuator: ActuatorLag | None, delay_samples: int) -> TuningResult:
    """:func:`tune` on a problem already set up (its caches included)."""
    plant, kind, ts, margins = prob.plant, prob.kind, prob.ts, prob.margins
    frequency_hz, time_scale_s = prob.frequency_hz, prob.time_scale_s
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
        if time_scale_s is not None:
            raise UnstableDesignError(why_unsettled(prob, actuator=actuator,
                                                    delay_samples=delay_samples, kp=kp,
                                                    n_grid=n_grid))
        raise UnstableDesignError(why_impossible(plant, kind, margins, ts, actuator,
                                                  frequency_hz))
    kp_best, k2_best = best
    # Independent check with control.stability_margins; shrink the gains until it passes.
    # The full check costs ~0.1 s (python-control's margins); a gain set that fails the
    # stability or max|S| part of it, decided exactly as analyze_loop decides them but with the
    # plant evaluated once, is skipped without it.
    precheck = ShrinkPrecheck(prob.plant_d, margins, time_scale_s)
    for _ in range(60):
        if precheck.may_pass(kind, kp_best, k2_best, frequency_hz):
            result = tuning_result(kind, kp_best, k2_best, frequency_hz, ts, margins, plant,
                                   actuator, delay_samples, time_scale_s)
            if margins.met_by(result.analysis, tolerance=1e-6):
                break
        k2_best *= 0.97
        kp_best *= 0.99
    else:  # pragma: no cover - defensive
        raise UnstableDesignError(
            f"the {kind.upper()} gains found on the frequency grid fail the independent margin "
            f"check ({margins.describe()})")
    if min_bandwidth_hz is not None:
        bw = sensitivity_bandwidth_hz(result.analysis)
        if bw < min_bandwidth_hz:
            zeros = rhp_zeros_hz(plant)
            why = (f"; the plant has a right-half-plane zero at {zeros[0]:.3g} Hz, which bounds "
                   f"the achievable bandwidth" if zeros else "")
            raise UnstableDesignError(
                f"the best {kind.upper()} design meeting {margins.describe()} attenuates only "
                f"below {bw:.3g} Hz, less than the required {min_bandwidth_hz:g} Hz{why}")
    return result


class ShrinkPrecheck:
    """The stability and ``max|S|`` parts of :meth:`MarginSpec.met_by`, with a cached plant.

    Necessary conditions only: a gain set that passes still gets the full
    :func:`analyze_loop` check, so the shrink search returns what it returned without this.
    """

    def __init__(self, plant_d: control.StateSpace, margins: MarginSpec,
                 time_scale_s: float | None = None) -> None:
        self.time_scale_s = time_scale_s
        self.plant_d = plant_d  # the search's own discretisation (plant, actuator, delay)
        self.margins = margins
        self.ts = float(plant_d.dt)
        self.cache: dict[bytes, ComplexArray] = {}

    def may_pass(self, kind: str, kp: float, k2: float, frequency_hz: float) -> bool:
        ctf = controller_tf(pi_transfer_function(kp, k2, self.ts) if kind == "pi" else
                            imc_transfer_function(kp, k2, frequency_hz, self.ts))
        stable, _, _ = loop_stability(ctf, self.plant_d, time_scale_s=self.time_scale_s)
        if not stable:
            return False
        if self.margins.max_sensitivity is None:
            return True
        _, _, s_grid = grid_sensitivity(ctf, self.plant_d, plant_response=self.cache)
        return not float(np.max(s_grid)) > self.margins.max_sensitivity * (1 + 1e-6)


def tuning_result(kind: str, kp: float, k2: float, frequency_hz: float, ts: float,
            margins: MarginSpec, plant: LTI, actuator: ActuatorLag | None,
            delay_samples: int, time_scale_s: float | None = None) -> TuningResult:
    settle = ("" if time_scale_s is None else
              f" (settled within 100 x {time_scale_s:.3g} s, the line's transport time)")
    if kind == "pi":
        ctf = pi_transfer_function(kp, k2, ts)
        method = (f"maximise |Ki| subject to {margins.describe()} and closed-loop "
                  f"stability{settle}, over a frequency grid (scan, bisection, scipy bounded "
                  f"refinement of Kp)")
    else:
        ctf = imc_transfer_function(kp, k2, frequency_hz, ts)
        method = (f"maximise |K_imc| at {frequency_hz:g} Hz subject to {margins.describe()} "
                  f"and closed-loop stability{settle}, over a frequency grid")
    analysis = analyze_loop(ctf, plant, freq_hz=[frequency_hz] if kind == "imc" else None,
                            actuator=actuator, delay_samples=delay_samples,
                            time_scale_s=time_scale_s)
    return TuningResult(controller=kind, kp=float(kp), ki=float(k2) if kind == "pi" else 0.0,
                        kimc=float(k2) if kind == "imc" else 0.0,
                        frequency_hz=frequency_hz if kind == "imc" else math.nan,
                        sample_period=ts, margins=margins, analysis=analysis, method=method)


def why_unsettled(prob: TuningProblem, *, actuator: ActuatorLag | None, delay_samples: int,
                  kp: float | None, n_grid: int) -> str:
    """Why no gains settle: the best design of the unit circle alone, and what it leaves."""
    kind, margins, time_scale_s = prob.kind, prob.margins, prob.time_scale_s
    assert time_scale_s is not None
    head = (f"no {kind.upper()} gains meet {margins.describe()} and settle on the line's time "
            f"scale (the settling rule)")
    try:
        loose = search(prob.loosened(), kp=kp, min_bandwidth_hz=None, n_grid=n_grid,
                       actuator=actuator, delay_samples=delay_samples)
    except UnstableDesignError as exc:
        return f"{head}; {exc}"
    verdict, _ = loop_settling(loose.transfer_function(), prob.plant_d,
                               time_scale_s=time_scale_s)
    gains = {k: v for k, v in loose.gains().items() if k in ("kp", "ki", "kimc")}
    return (f"{head}: the best design with its poles merely inside the unit circle "
            f"({', '.join(f'{k} = {v:.3g}' for k, v in gains.items())}) "
            f"{verdict.reason or 'settles only at the edge of the rule'}")


def sensitivity_bandwidth_hz(analysis: LoopAnalysis) -> float:
    """Lowest frequency where ``|S|`` rises above 1/√2 (0 when it never is below)."""
    f, s = analysis.grid_hz, analysis.grid_sensitivity
    above = np.nonzero(s >= 1.0 / math.sqrt(2.0))[0]
    if above.size == 0:
        return float(f[-1])
    return float(f[above[0]]) if above[0] > 0 else 0.0


def why_impossible(plant: LTI, kind: str, margins: MarginSpec, ts: float,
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
