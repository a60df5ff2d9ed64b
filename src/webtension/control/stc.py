"""The direct self-tuning regulator (STR) of Åström & Wittenmark (1995, ch. 3), eqs. (28)–(32).

Process and reference model, in the backward shift operator q⁻¹ (delay d ≥ 1)::

    A(q⁻¹) y(k) = q⁻ᵈ B(q⁻¹) u(k),        A_m(q⁻¹) y_m(k) = q⁻ᵈ B_m(q⁻¹) u_c(k)

with deg A = n, deg B = m, b₀ ≠ 0 and B stable (its zeros are cancelled). The controller
R u = T u_c − S y with R = R₁ B, T = A_o B_m and A R₁ + q⁻ᵈ S = A_o A_m (R₁ monic of degree
d − 1, S of degree n − 1) gives the closed loop A_m y = q⁻ᵈ B_m u_c. Multiplying the process
by R₁ re-parametrizes it in the controller's own coefficients::

    A_o A_m y(k) = R u(k−d) + S y(k−d)     ⇔     y(k) = φᵀ(k−d) θ + ε(k)

with θ = [r₀ … r_{d+m−1}, s₀ … s_{n−1}] and φ the regressors filtered by 1/(A_o A_m)
(u_f = u/(A_o A_m), y_f = y/(A_o A_m)). Each sample the kernel

1. updates θ by recursive least squares with forgetting factor λ, the covariance's trace
   bounded by ``covariance_limit`` (scaled down when exceeded) and reset to its initial value
   (with ``FLAG_UNSTABLE``) if it or θ stops being finite;
2. computes u(k) from R u(k) = T u_c(k) − S y(k), with r₀ kept away from zero (at least
   ``r0_min`` with the sign of ``b0``).

Disturbance models (A&W: a fixed factor of R). With ``fixed_factor`` X the controller is
R = R'' X: the identity becomes A_o A_m y(k) = R'' (X u)(k−d) + S y(k−d) with
A X R₁ + q⁻ᵈ S = A_o A_m, so the same RLS estimates R'' and S from the X-filtered input, and
u = w / X with R'' w = T u_c − S y. X = 1 − q⁻¹ gives integral action; a resonator
1 − 2cos(ϖT_s)q⁻¹ + q⁻² rejects a sinusoid at ϖ exactly (the IMC's internal model, eq. 26,
inside the self-tuner): :func:`disturbance_factor` builds X.

Safe start-up: θ starts at ``theta0`` (default r₀ = ``b0``, the rest 0), estimation begins
when the regressor history is full, and for ``warmup`` samples after switch-on the control
action is limited to ± ``startup_limit`` around the feedforward. With ``estimate_offset`` a
constant is estimated as well (a tension line works about a non-zero operating point).
The memory of past inputs holds the *applied* command minus the feedforward, so the estimator
sees what the process really received (saturation does not corrupt the estimates).

Examples
--------
>>> stc = DirectSTR(am=[1.0, -0.5], bm=[0.5], sample_period=0.01, na=1, nb=0, delay=1, b0=1.0)
>>> stc.n_theta, stc.theta.tolist()
(2, [1.0, 0.0])
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from webtension.control.base import (
    ENABLED,
    FEEDFORWARD,
    MEASUREMENT,
    REFERENCE,
    ControllerKernel,
    FloatArray,
    KernelController,
    check_sample_period,
)
from webtension.control.capabilities import Capabilities
from webtension.control.robust import (
    N_COMMON_PARAMS,
    N_COMMON_STATE,
    Safeguards,
    accept_measurement,
    common_state,
    finish_sample,
    hold_command,
    limit_command,
    mark_unstable,
    njit_safeguarded,
    track_feedforward,
    watch_divergence,
)
from webtension.errors import ParameterError

# params: common block, then this header, then the arrays p (filter A_o A_m without its leading
# 1), t (T = A_o B_m), theta0.
_H = N_COMMON_PARAMS
_NR = _H + 0  # number of R coefficients, d + m
_NS = _H + 1  # number of S coefficients, n
_D = _H + 2  # delay d
_NF = _H + 3  # degree of A_o A_m
_NT = _H + 4  # number of T coefficients
_LAMBDA = _H + 5  # forgetting factor
_TRACE_MAX = _H + 6  # covariance trace bound
_P0 = _H + 7  # initial covariance (times identity)
_WARMUP = _H + 8  # samples of limited action after switch-on
_STARTUP_LIMIT = _H + 9  # |action| bound during warm-up
_R0_MIN = _H + 10  # smallest |r0| used in the control law
_R0_SIGN = _H + 11  # sign of b0
_OFFSET = _H + 12  # 1.0 when a constant is estimated
_NTHETA = _H + 13
_MIN_SAMPLES = _H + 14  # samples of history needed before estimating
_OFF_PF = _H + 15  # offsets of the arrays in params
_OFF_T = _H + 16
_OFF_THETA0 = _H + 17
_OFF_THETA = _H + 18  # offsets of the blocks in state
_OFF_COV = _H + 19
_OFF_U = _H + 20
_L_U = _H + 21
_OFF_Y = _H + 22
_L_Y = _H + 23
_OFF_UF = _H + 24
_L_UF = _H + 25
_OFF_YF = _H + 26
_L_YF = _H + 27
_OFF_UC = _H + 28
_L_UC = _H + 29
_OFF_PHI = _H + 30
_OFF_PPHI = _H + 31
_NX = _H + 32  # degree of the fixed factor X of R (R = R'' X)
_OFF_X = _H + 33  # X's coefficients without its leading 1 (params)
_OFF_UR = _H + 34  # raw input history for u = w / X (state)
_L_UR = _H + 35
_HEADER = 36

_COUNT = N_COMMON_STATE  # samples since switch-on (state)
_HISTORY = N_COMMON_STATE + 1  # samples of history collected (state)


@njit_safeguarded
def _push(state: FloatArray, offset: int, length: int, value: float) -> None:
    for i in range(length - 1, 0, -1):
        state[offset + i] = state[offset + i - 1]
    state[offset] = value


@njit_safeguarded
def _reset_estimator(state: FloatArray, params: FloatArray) -> None:
    n = int(params[_NTHETA])
    ot = int(params[_OFF_THETA])
    oc = int(params[_OFF_COV])
    o0 = int(params[_OFF_THETA0])
    for i in range(n):
        state[ot + i] = params[o0 + i]
        for j in range(n):
            state[oc + i * n + j] = params[_P0] if i == j else 0.0


@njit_safeguarded
def _rls_update(state: FloatArray, params: FloatArray, target: float) -> bool:
    """One RLS step on the regressor stored in state; False if the estimator blew up."""
    n = int(params[_NTHETA])
    ot = int(params[_OFF_THETA])
    oc = int(params[_OFF_COV])
    ophi = int(params[_OFF_PHI])
    opp = int(params[_OFF_PPHI])
    lam = params[_LAMBDA]
    prediction = 0.0
    for i in range(n):
        prediction += state[ophi + i] * state[ot + i]
    eps = target - prediction
    denom = lam
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += state[oc + i * n + j] * state[ophi + j]
        state[opp + i] = acc
        denom += state[ophi + i] * acc
    if not (denom > 0.0 and math.isfinite(denom)):
        return False
    trace = 0.0
    ok = True
    for i in range(n):
        gain = state[opp + i] / denom
        state[ot + i] += gain * eps
        if not math.isfinite(state[ot + i]):
            ok = False
    for i in range(n):
        for j in range(n):
            value = (state[oc + i * n + j] - state[opp + i] * state[opp + j] / denom) / lam
            state[oc + i * n + j] = value
            if not math.isfinite(value):
                ok = False
        trace += state[oc + i * n + i]
    if ok and trace > params[_TRACE_MAX]:
        scale = params[_TRACE_MAX] / trace
        for i in range(n * n):
            state[oc + i] *= scale
    return ok


@njit_safeguarded
def stc_step(state: FloatArray, params: FloatArray, signals: FloatArray) -> float:
    measurement = signals[MEASUREMENT]
    feedforward = signals[FEEDFORWARD]
    if not accept_measurement(state, params, measurement):
        return hold_command(state)
    y = measurement
    uc = signals[REFERENCE]
    nr = int(params[_NR])
    ns = int(params[_NS])
    d = int(params[_D])
    nf = int(params[_NF])
    nt = int(params[_NT])
    ntheta = int(params[_NTHETA])
    opf = int(params[_OFF_PF])
    o_t = int(params[_OFF_T])
    ot = int(params[_OFF_THETA])
    ou = int(params[_OFF_U])
    oy = int(params[_OFF_Y])
    ouf = int(params[_OFF_UF])
    oyf = int(params[_OFF_YF])
    ouc = int(params[_OFF_UC])
    ophi = int(params[_OFF_PHI])
    # filtered output y_f(k) = y(k) / (A_o A_m)
    yf = y
    for i in range(nf):
        yf -= params[opf + i] * state[oyf + i]
    enabled = signals[ENABLED] >= 0.5
    if enabled:
        watch_divergence(state, params, uc - y)
        if state[_HISTORY] >= params[_MIN_SAMPLES]:
            # regressor φ(k−d): u_f(k−d) … , y_f(k−d) … (history index j holds lag j + 1)
            for j in range(nr):
                state[ophi + j] = state[ouf + d - 1 + j]
            for j in range(ns):
                state[ophi + nr + j] = state[oyf + d - 1 + j]
            if params[_OFFSET] > 0.0:
                state[ophi + ntheta - 1] = 1.0
            if not _rls_update(state, params, y):
                _reset_estimator(state, params)
                mark_unstable(state)
        state[_COUNT] += 1.0
        # control law R u = T u_c − S y (− offset)
        r0 = state[ot]
        r0_min = params[_R0_MIN]
        if r0 * params[_R0_SIGN] < r0_min:
            r0 = params[_R0_SIGN] * r0_min
        acc = params[o_t] * uc
        for j in range(1, nt):
            acc += params[o_t + j] * state[ouc + j - 1]
        acc -= state[ot + nr] * y
        for j in range(1, ns):
            acc -= state[ot + nr + j] * state[oy + j - 1]
        for j in range(1, nr):
            acc -= state[ot + j] * state[ou + j - 1]
        if params[_OFFSET] > 0.0:
            gain_pf = 1.0
            for i in range(nf):
                gain_pf += params[opf + i]
            acc -= state[ot + ntheta - 1] * gain_pf
        nx = int(params[_NX])
        oxp = int(params[_OFF_X])
        our = int(params[_OFF_UR])
        memory_x = 0.0  # Σ x_i u(k−i): u = w / X
        for i in range(nx):
            memory_x += params[oxp + i] * state[our + i]
        v = acc / r0 - memory_x
        if not math.isfinite(v):
            mark_unstable(state)
            v = 0.0
        if state[_COUNT] <= params[_WARMUP]:
            limit = params[_STARTUP_LIMIT]
            if v > limit:
                v = limit
            elif v < -limit:
                v = -limit
        raw = acc / r0 - memory_x + feedforward
        if not math.isfinite(raw):
            raw = feedforward
        command = limit_command(state, params, v + feedforward)
        applied = command - feedforward
        result = finish_sample(state, command, raw)
    else:
        applied = 0.0
        result = track_feedforward(state, feedforward)
    # histories (index 0 = newest); w = X u is what R'' acts on
    nx = int(params[_NX])
    oxp = int(params[_OFF_X])
    our = int(params[_OFF_UR])
    w = applied
    for i in range(nx):
        w += params[oxp + i] * state[our + i]
    uf = w
    for i in range(nf):
        uf -= params[opf + i] * state[ouf + i]
    if nx > 0:
        _push(state, our, int(params[_L_UR]), applied)
    _push(state, ou, int(params[_L_U]), w)
    _push(state, oy, int(params[_L_Y]), y)
    _push(state, ouf, int(params[_L_UF]), uf)
    _push(state, oyf, int(params[_L_YF]), yf)
    _push(state, ouc, int(params[_L_UC]), uc)
    state[_HISTORY] += 1.0
    return result


def disturbance_factor(*, frequencies_hz: Sequence[float] = (), sample_period: float,
                       integral: bool = False) -> FloatArray:
    """X(q⁻¹) = (1 − q⁻¹)^[integral] Π (1 − 2cos(2πfT_s) q⁻¹ + q⁻²): internal models for R.

    Parameters
    ----------
    frequencies_hz : sequence of float
        Disturbance frequencies to reject exactly, Hz (below the Nyquist frequency).
    sample_period : float
        T_s, s.
    integral : bool
        Include integral action (rejects constant disturbances, removes offsets).

    Examples
    --------
    >>> disturbance_factor(frequencies_hz=[25.0], sample_period=0.01, integral=True).tolist()
    [1.0, -1.0, 1.0, -1.0]
    """
    ts = check_sample_period(sample_period)
    factor = np.array([1.0])
    if integral:
        factor = np.convolve(factor, [1.0, -1.0])
    for f in frequencies_hz:
        if not 0 < f < 0.5 / ts:
            raise ParameterError("frequencies_hz", f, f"between 0 and {0.5 / ts:g} Hz")
        factor = np.convolve(factor, [1.0, -2.0 * math.cos(2 * math.pi * f * ts), 1.0])
    return np.where(np.abs(factor) < 1e-15, 0.0, factor)


def _poly(name: str, value: Sequence[float], *, monic: bool = False) -> np.ndarray:
    arr = np.asarray(value, dtype=float).ravel()
    if arr.size == 0 or not np.all(np.isfinite(arr)):
        raise ParameterError(name, value, "a non-empty sequence of finite coefficients")
    if monic and arr[0] != 1.0:
        raise ParameterError(name, value, "coefficients in powers of q^-1 starting with 1.0")
    return arr


class DirectSTR(KernelController):
    """Direct self-tuning regulator (Åström & Wittenmark 1995, ch. 3) with RLS.

    Parameters
    ----------
    am : sequence of float
        A_m(q⁻¹) = 1 + a_m1 q⁻¹ + …: the desired closed-loop poles (monic, stable).
    bm : sequence of float
        B_m(q⁻¹): desired numerator after the delay; ``bm = [sum(am)]`` gives unit static gain.
    sample_period : float
        T_s, s.
    na : int
        Process order n = deg A (S has n coefficients).
    nb : int
        deg B = m (R has d + m coefficients).
    delay : int
        Process delay d ≥ 1 in samples (the pole excess).
    ao : sequence of float
        Observer polynomial A_o(q⁻¹) (monic, stable); default 1. Requires
        deg A_o + deg A_m ≤ n + d − 1.
    forgetting : float
        RLS forgetting factor λ in (0, 1].
    initial_covariance : float
        P(0) = ``initial_covariance`` · I, also the value a reset returns to.
    covariance_limit : float
        Bound on trace P; the covariance is scaled down when it is exceeded.
    b0 : float
        Initial guess of r₀ = b₀ (its sign is trusted throughout).
    r0_min : float or None
        Smallest |r₀| used in the control law; default ``0.1 · |b0|``.
    warmup : int
        Samples after switch-on during which the action is limited to ± ``startup_limit``.
    startup_limit : float
        Bound on |command − feedforward| during warm-up.
    estimate_offset : bool
        Also estimate a constant in the model (operating point not at zero).
    theta0 : sequence of float or None
        Initial θ (``n_theta`` values); default [b0, 0, …, 0].
    fixed_factor : sequence of float
        A fixed, monic factor X(q⁻¹) of R (R = R'' X): an internal model of the disturbance,
        e.g. ``disturbance_factor(frequencies_hz=[2.7], sample_period=T_s, integral=True)``
        for integral action and a resonator at 2.7 Hz. Default 1 (none). S then has
        na + deg X coefficients.
    safeguards : Safeguards
        Output and rate limits, stale-sample and divergence detectors.
    """

    #: What the law is, for the callers that ask the registry (see
    #: :mod:`webtension.control.capabilities`).
    CAPABILITIES = Capabilities()

    def __init__(self, am: Sequence[float], bm: Sequence[float], sample_period: float, *,
                 na: int, nb: int, delay: int = 1, ao: Sequence[float] = (1.0,),
                 forgetting: float = 0.99, initial_covariance: float = 100.0,
                 covariance_limit: float = 1e4, b0: float = 1.0, r0_min: float | None = None,
                 warmup: int = 0, startup_limit: float = math.inf,
                 estimate_offset: bool = False, theta0: Sequence[float] | None = None,
                 fixed_factor: Sequence[float] = (1.0,),
                 safeguards: Safeguards = Safeguards()) -> None:
        self.am = _poly("am", am, monic=True)
        self.bm = _poly("bm", bm)
        self.ao = _poly("ao", ao, monic=True)
        self.sample_period = check_sample_period(sample_period)
        for name, value, low in (("na", na, 1), ("nb", nb, 0), ("delay", delay, 1),
                                 ("warmup", warmup, 0)):
            if not (isinstance(value, int) and value >= low):
                raise ParameterError(name, value, f"an integer >= {low}")
        self.na, self.nb, self.delay, self.warmup = na, nb, delay, warmup
        filt = np.convolve(self.ao, self.am)
        self.fixed_factor = _poly("fixed_factor", fixed_factor, monic=True)
        nx = self.fixed_factor.size - 1
        if filt.size - 1 > na + nx + delay - 1:
            raise ParameterError("am", am, f"deg A_o + deg A_m <= na + deg X + delay - 1 = "
                                 f"{na + nx + delay - 1}")
        if np.any(np.abs(np.roots(filt)) >= 1.0) if filt.size > 1 else False:
            raise ParameterError("am", am, "A_o A_m with all roots inside the unit circle")
        if not 0.0 < forgetting <= 1.0:
            raise ParameterError("forgetting", forgetting, "in (0, 1]")
        if not (math.isfinite(initial_covariance) and initial_covariance > 0):
            raise ParameterError("initial_covariance", initial_covariance, "> 0")
        if not covariance_limit >= initial_covariance:
            raise ParameterError("covariance_limit", covariance_limit,
                                 ">= initial_covariance")
        if not (math.isfinite(b0) and b0 != 0.0):
            raise ParameterError("b0", b0, "a finite non-zero guess of the process gain b0")
        self.r0_min = 0.1 * abs(b0) if r0_min is None else float(r0_min)
        if not (math.isfinite(self.r0_min) and self.r0_min > 0):
            raise ParameterError("r0_min", r0_min, "> 0")
        if not startup_limit > 0:
            raise ParameterError("startup_limit", startup_limit, "> 0")
        self.forgetting = float(forgetting)
        self.initial_covariance = float(initial_covariance)
        self.covariance_limit = float(covariance_limit)
        self.b0 = float(b0)
        self.startup_limit = float(startup_limit)
        self.estimate_offset = bool(estimate_offset)
        self.n_r = delay + nb
        self.n_s = na + nx
        self.n_theta = self.n_r + self.n_s + (1 if self.estimate_offset else 0)
        if theta0 is None:
            start = np.zeros(self.n_theta)
            start[0] = self.b0
        else:
            start = _poly("theta0", theta0)
            if start.size != self.n_theta:
                raise ParameterError("theta0", theta0, f"{self.n_theta} values")
        self.theta0 = start
        self.filter = filt
        self.t_poly = np.convolve(self.ao, self.bm)
        self.safeguards = safeguards
        super().__init__()

    def kernel(self) -> ControllerKernel:
        nr, ns, d, n = self.n_r, self.n_s, self.delay, self.n_theta
        nf = self.filter.size - 1
        nt = self.t_poly.size
        nx = self.fixed_factor.size - 1
        lengths = {"ur": max(nx, 1), "u": max(nr - 1, 1), "y": max(ns - 1, 1),
                   "uf": max(d + nr - 1, nf, 1), "yf": max(d + ns - 1, nf, 1), "uc": max(nt - 1, 1)}
        base = N_COMMON_STATE + 2
        offsets: dict[str, int] = {"theta": base, "cov": base + n}
        cursor = base + n + n * n
        for key in ("ur", "u", "y", "uf", "yf", "uc"):
            offsets[key] = cursor
            cursor += lengths[key]
        offsets["phi"], offsets["pphi"] = cursor, cursor + n
        state_size = cursor + 2 * n
        common = self.safeguards.common_params(self.sample_period)
        off_pf = N_COMMON_PARAMS + _HEADER
        header = [nr, ns, d, nf, nt, self.forgetting, self.covariance_limit,
                  self.initial_covariance, self.warmup, self.startup_limit, self.r0_min,
                  math.copysign(1.0, self.b0), 1.0 if self.estimate_offset else 0.0, n,
                  d + max(nr, ns) + nf, off_pf, off_pf + nf, off_pf + nf + nt,
                  offsets["theta"], offsets["cov"], offsets["u"], lengths["u"],
                  offsets["y"], lengths["y"], offsets["uf"], lengths["uf"], offsets["yf"],
                  lengths["yf"], offsets["uc"], lengths["uc"], offsets["phi"], offsets["pphi"],
                  nx, off_pf + nf + nt + n, offsets["ur"], lengths["ur"]]
        params = np.concatenate([common, np.array(header, dtype=float), self.filter[1:],
                                 self.t_poly, self.theta0, self.fixed_factor[1:]])
        state = np.zeros(state_size)
        state[:N_COMMON_STATE] = common_state()
        state[offsets["theta"]:offsets["theta"] + n] = self.theta0
        state[offsets["cov"]:offsets["cov"] + n * n] = (
            self.initial_covariance * np.eye(n)).ravel()
        self._theta_slice = slice(offsets["theta"], offsets["theta"] + n)
        self._cov_slice = slice(offsets["cov"], offsets["cov"] + n * n)
        return ControllerKernel(step=stc_step, params=params, initial_state=state,
                                sample_period=self.sample_period)

    @property
    def theta(self) -> FloatArray:
        """Current estimate θ = [r₀ … , s₀ … (, offset)]."""
        return self._state[self._theta_slice].copy()

    @property
    def covariance(self) -> FloatArray:
        """Current RLS covariance P (n_theta × n_theta)."""
        return self._state[self._cov_slice].reshape(self.n_theta, self.n_theta).copy()

    def controller_polynomials(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(R, S, T) of the current estimate, in powers of q⁻¹ (R u = T u_c − S y).

        R includes the fixed factor: R = R'' X with R'' the estimated coefficients.
        """
        theta = self.theta
        r = np.convolve(theta[:self.n_r], self.fixed_factor)
        return r, theta[self.n_r:self.n_r + self.n_s].copy(), self.t_poly.copy()

    def transfer_function(self) -> Any:
        """Feedback part S/R of the current estimate, ``control.TransferFunction`` (dt = T_s).

        The control law R u = T u_c − S y acts on the measurement through −S/R; for disturbance
        rejection and margins this is the loop's controller (frozen at the current θ).
        """
        import control

        r, s, _ = self.controller_polynomials()
        size = max(r.size, s.size)
        num = np.concatenate([s, np.zeros(size - s.size)])  # powers of q^-1 -> z, same length
        den = np.concatenate([r, np.zeros(size - r.size)])
        return control.tf(num, den, self.sample_period)
