"""Harmonic IMC whose internal models follow the measured line speed (beyond the paper, 6a).

An out-of-round roller of circumference C turning with the web at speed v(t) disturbs the
tension at the harmonics of its angle θ_r(t) = 2π ∫ v dt / C, i.e. at the time-varying
frequencies ω_h = 2π h v / C. The paper's IMC (eq. 26) fixes ϖ at design; this controller keeps
one internal model per harmonic h and moves it with the speed, sample by sample.

Each internal model is realised as a quadrature oscillator whose phase is the integrated roller
angle (adaptive feedforward cancellation; Bodson, Sacks & Khosla 1994 show it is an internal
model)::

    u_h(k) = a_h(k) cos θ_h(k) + b_h(k) sin θ_h(k),          θ_h = h θ_r
    a_h(k+1) = (1 − ℓ) a_h(k) + (g_h / |T(f_h)|) E(k) cos(θ_h(k) + ∠T(f_h))
    b_h(k+1) = (1 − ℓ) b_h(k) + (g_h / |T(f_h)|) E(k) sin(θ_h(k) + ∠T(f_h))
    θ_r(k+1) = θ_r(k) + 2π v(k) T_s / C
    U(k) = V_p(k) + Σ_h u_h(k) + feedforward,      V_p(k) = V_p(k−1) + Kp [E(k) − E(k−1)]

T is the response from the command to the measured tension with the proportional loop closed,
T = P / (1 + Kp P), given as a table over frequency (:meth:`HarmonicIMC.from_plant` builds it
from a linear model); its phase makes each update a descent direction, its magnitude makes the
convergence rate g_h per sample independent of the frequency. The oscillator amplitude (a, b)
is held constant when the speed changes, so the realisation stays stable for any speed profile
(no time-varying resonator coefficients). At constant speed, with ℓ = 0, harmonic h is the
linear internal model

    C_h(z) = g_h/|T| · (z cos(Ω − φ) − cos φ) / (z² − 2z cos Ω + 1),   Ω = ω_h T_s, φ = ∠T,

whose poles sit at e^{±jΩ} as in eq. (26); :meth:`HarmonicIMC.transfer_function` returns it.

Adaptation is frozen while the output is clipped (anti-windup), outside the frequency table
and above the Nyquist frequency; before switch-on the models are zero and the roller angle is
tracked, so switching on is bumpless (the proportional path, in velocity form, keeps the
bias −Kp E at switch-on: it acts on changes of the error from then on). On a dropout the
command is held and only the angle moves.

Examples
--------
>>> ctrl = HarmonicIMC(kp=0.0, circumference=0.38, harmonics=(1, 2), gains=(0.01, 0.01),
...                    sample_period=0.002, table_freq=[0.1, 50.0], table_phase=[0.0, 0.0],
...                    table_gain=[1.0, 1.0])
>>> round(ctrl.frequencies(1.016)[0], 4)
2.6737
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from webtension.control.base import (
    ENABLED,
    FEEDFORWARD,
    LINE_SPEED,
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
    P_TS,
    Safeguards,
    accept_measurement,
    check_finite,
    finish_sample,
    hold_command,
    limit_command,
    mark_unstable,
    njit_safeguarded,
    track_feedforward,
    watch_divergence,
)
from webtension.errors import ParameterError
from webtension.units import to_si

# params: common, [Kp, circumference, n_harmonics, leakage, n_table], harmonics, gains,
#         table_freq, table_phase, table_gain
_KP = N_COMMON_PARAMS
_CIRC = N_COMMON_PARAMS + 1
_NH = N_COMMON_PARAMS + 2
_LEAK = N_COMMON_PARAMS + 3
_NG = N_COMMON_PARAMS + 4
_ARR = N_COMMON_PARAMS + 5
# state: common, [roller angle], then a_h, b_h for each harmonic
_ANGLE = N_COMMON_STATE
_VP = N_COMMON_STATE + 1  # proportional path, velocity form: V_p(k) = V_p(k−1) + Kp ΔE
_E1 = N_COMMON_STATE + 2
_AB = N_COMMON_STATE + 3

_TWO_PI = 2.0 * math.pi


@njit_safeguarded
def _interp(params: FloatArray, offset_x: int, offset_y: int, n: int, x: float) -> float:
    if x <= params[offset_x]:
        return params[offset_y]
    if x >= params[offset_x + n - 1]:
        return params[offset_y + n - 1]
    lo = 0
    hi = n - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if params[offset_x + mid] <= x:
            lo = mid
        else:
            hi = mid
    x0 = params[offset_x + lo]
    x1 = params[offset_x + hi]
    w = (x - x0) / (x1 - x0)
    return params[offset_y + lo] * (1.0 - w) + params[offset_y + hi] * w


@njit_safeguarded
def _advance_angle(state: FloatArray, params: FloatArray, speed: float) -> None:
    angle = state[_ANGLE] + _TWO_PI * speed * params[P_TS] / params[_CIRC]
    state[_ANGLE] = angle - _TWO_PI * math.floor(angle / _TWO_PI)


@njit_safeguarded
def harmonic_imc_step(state: FloatArray, params: FloatArray, signals: FloatArray) -> float:
    measurement = signals[MEASUREMENT]
    feedforward = signals[FEEDFORWARD]
    speed = signals[LINE_SPEED]
    if not math.isfinite(speed):
        speed = 0.0
    if not accept_measurement(state, params, measurement):
        _advance_angle(state, params, speed)
        return hold_command(state)
    nh = int(params[_NH])
    if signals[ENABLED] < 0.5:
        for i in range(2 * nh):
            state[_AB + i] = 0.0
        state[_VP] = 0.0
        state[_E1] = signals[REFERENCE] - measurement
        _advance_angle(state, params, speed)
        return track_feedforward(state, feedforward)
    error = signals[REFERENCE] - measurement
    watch_divergence(state, params, error)
    ng = int(params[_NG])
    off_h = _ARR
    off_g = _ARR + nh
    off_f = _ARR + 2 * nh
    off_p = off_f + ng
    off_m = off_p + ng
    angle = state[_ANGLE]
    proportional = state[_VP] + params[_KP] * (error - state[_E1])
    state[_VP] = proportional
    state[_E1] = error
    v = proportional
    for i in range(nh):
        theta = params[off_h + i] * angle
        v += state[_AB + 2 * i] * math.cos(theta) + state[_AB + 2 * i + 1] * math.sin(theta)
    if not math.isfinite(v):
        mark_unstable(state)
        _advance_angle(state, params, speed)
        return hold_command(state)
    raw = v + feedforward
    command = limit_command(state, params, raw)
    if command == raw:  # adapt only while unclipped (anti-windup)
        ts = params[P_TS]
        nyquist = 0.5 / ts
        keep = 1.0 - params[_LEAK]
        for i in range(nh):
            freq = params[off_h + i] * abs(speed) / params[_CIRC]
            if freq < params[off_f] or freq > params[off_f + ng - 1] or freq >= nyquist:
                continue
            phase = _interp(params, off_f, off_p, ng, freq)
            gain = params[off_g + i] / _interp(params, off_f, off_m, ng, freq)
            theta = params[off_h + i] * angle + phase
            state[_AB + 2 * i] = keep * state[_AB + 2 * i] + gain * error * math.cos(theta)
            state[_AB + 2 * i + 1] = keep * state[_AB + 2 * i + 1] + gain * error * math.sin(theta)
    _advance_angle(state, params, speed)
    return finish_sample(state, command, raw)


def _vector(name: str, value: ArrayLike, size: int | None = None) -> np.ndarray:
    arr = np.asarray(value, dtype=float).ravel()
    if arr.size == 0 or not np.all(np.isfinite(arr)) or (size is not None and arr.size != size):
        allowed = "finite values" + (f", {size} of them" if size is not None else "")
        raise ParameterError(name, value, allowed)
    return arr


class HarmonicIMC(KernelController):
    """Speed-following multi-harmonic internal-model controller.

    Parameters
    ----------
    kp : float
        Proportional gain Kp (command unit per N).
    circumference : float or str
        Circumference C of the out-of-round roller, m (``"0.38 m"``).
    harmonics : sequence of int
        Harmonic numbers h (1 = once per revolution).
    gains : sequence of float
        Adaptation gain g_h per harmonic (per sample; 0.001–0.05 is typical).
    sample_period : float
        T_s, s.
    table_freq : sequence of float
        Increasing frequencies of the response table, Hz; adaptation runs inside this range.
    table_phase : sequence of float
        Phase ∠T at ``table_freq``, rad (unwrapped).
    table_gain : sequence of float
        Magnitude |T| at ``table_freq`` (> 0).
    leakage : float
        ℓ in [0, 1): forgetting of the harmonic amplitudes per sample (0 = pure internal model).
    safeguards : Safeguards
        Output and rate limits, stale-sample and divergence detectors.
    """

    #: What the law is, for the callers that ask the registry (see
    #: :mod:`webtension.control.capabilities`).
    CAPABILITIES = Capabilities(
        disturbance="circumference", linear=True, tuning="harmonic", plc_block="harmonic-imc",
        ranges={"kp": (0.0, 1e3)})

    def __init__(self, kp: float, circumference: float | str, harmonics: Sequence[int],
                 gains: Sequence[float], sample_period: float, *, table_freq: ArrayLike,
                 table_phase: ArrayLike, table_gain: ArrayLike,
                 leakage: float = 0.0, safeguards: Safeguards = Safeguards()) -> None:
        self.kp = check_finite("kp", kp)
        self.circumference = to_si(circumference, "length", "circumference")
        if not self.circumference > 0:
            raise ParameterError("circumference", circumference, "> 0 m")
        self.harmonics = tuple(harmonics)
        if not self.harmonics or not all(isinstance(h, int) and h >= 1 for h in self.harmonics):
            raise ParameterError("harmonics", harmonics, "a non-empty sequence of integers >= 1")
        self.gains = _vector("gains", gains, len(self.harmonics))
        if np.any(self.gains < 0):
            raise ParameterError("gains", gains, ">= 0")
        self.sample_period = check_sample_period(sample_period)
        self.table_freq = _vector("table_freq", table_freq)
        if self.table_freq.size < 2 or np.any(np.diff(self.table_freq) <= 0) \
                or self.table_freq[0] < 0:
            raise ParameterError("table_freq", table_freq, "at least 2 increasing values >= 0 Hz")
        self.table_phase = _vector("table_phase", table_phase, self.table_freq.size)
        self.table_gain = _vector("table_gain", table_gain, self.table_freq.size)
        if np.any(self.table_gain <= 0):
            raise ParameterError("table_gain", table_gain, "> 0")
        if not 0.0 <= leakage < 1.0:
            raise ParameterError("leakage", leakage, "in [0, 1)")
        self.leakage = float(leakage)
        self.safeguards = safeguards
        super().__init__()

    @classmethod
    def from_plant(cls, plant: Any, *, kp: float, circumference: float | str,
                   harmonics: Sequence[int], gains: Sequence[float], sample_period: float,
                   freq_range: tuple[float, float], points: int = 2000, leakage: float = 0.0,
                   safeguards: Safeguards = Safeguards()) -> HarmonicIMC:
        """Build the response table from a linear model of command → measured tension.

        Parameters
        ----------
        plant : control.LTI
            Command → measurement model, continuous (sampled here with a zero-order hold)
            or discrete with ``dt = sample_period``.
        kp : float
            Proportional gain; the table holds T = P / (1 + Kp P).
        circumference : float or str
            Out-of-round roller circumference, m.
        harmonics : sequence of int
            Harmonic numbers.
        gains : sequence of float
            Adaptation gains per harmonic.
        sample_period : float
            T_s, s.
        freq_range : (float, float)
            Lowest and highest frequency of the table, Hz (the speed range times the harmonics).
        points : int
            Table size (evenly spaced; the phase is interpolated linearly, so keep the spacing
            well below the width of any lightly damped resonance near the harmonics).
        leakage : float
            Leakage ℓ.
        safeguards : Safeguards
            Limits and detectors.
        """
        import control

        ts = check_sample_period(sample_period)
        low, high = freq_range
        if not 0 <= low < high < 0.5 / ts:
            raise ParameterError("freq_range", freq_range,
                                 f"0 <= low < high < Nyquist = {0.5 / ts:g} Hz")
        discrete = plant if control.isdtime(plant, strict=True) else \
            control.sample_system(plant, ts, method="zoh")
        freq = np.linspace(low, high, points)
        z = np.exp(1j * 2 * np.pi * freq * ts)
        p = np.asarray(np.squeeze(discrete(z)), dtype=complex).reshape(freq.shape)
        t = p / (1 + kp * p)
        if np.any(np.abs(t) == 0) or not np.all(np.isfinite(t)):
            raise ParameterError("plant", plant, "a model with a finite, non-zero response "
                                 "over freq_range")
        return cls(kp, circumference, harmonics, gains, ts, table_freq=freq,
                   table_phase=np.unwrap(np.angle(t)), table_gain=np.abs(t), leakage=leakage,
                   safeguards=safeguards)

    def frequencies(self, line_speed: float) -> list[float]:
        """Frequencies of the harmonics at ``line_speed`` (m/s), Hz.

        Parameters
        ----------
        line_speed : float
            Web speed, m/s.
        """
        return [h * line_speed / self.circumference for h in self.harmonics]

    def kernel(self) -> ControllerKernel:
        own = np.array([self.kp, self.circumference, len(self.harmonics), self.leakage,
                        self.table_freq.size])
        params = np.concatenate([own, np.array(self.harmonics, dtype=float), self.gains,
                                 self.table_freq, self.table_phase, self.table_gain])
        return self.safeguards.kernel(harmonic_imc_step, self.sample_period, params,
                                      3 + 2 * len(self.harmonics))

    def transfer_function(self, line_speed: float) -> Any:
        """The equivalent linear controller at a constant ``line_speed`` (no leakage, unclipped).

        Parameters
        ----------
        line_speed : float
            Web speed, m/s.
        """
        import control

        ts = self.sample_period
        total = control.tf([self.kp], [1.0], ts)
        for g, f in zip(self.gains, self.frequencies(line_speed), strict=True):
            if not (self.table_freq[0] <= f <= self.table_freq[-1] and f < 0.5 / ts):
                continue
            phase = float(np.interp(f, self.table_freq, self.table_phase))
            mu = g / float(np.interp(f, self.table_freq, self.table_gain))
            omega = 2 * np.pi * f * ts
            total = total + control.tf([mu * math.cos(omega - phase), -mu * math.cos(phase)],
                                       [1.0, -2 * math.cos(omega), 1.0], ts)
        return total
