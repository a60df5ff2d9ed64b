"""A plug-in repetitive controller for periodic tension disturbances (beyond the paper, 6b).

An out-of-round roller repeats its disturbance every revolution, N = C / (v T_s) samples.
A repetitive controller learns the command that cancels it, period after period, at the
fundamental and *all* its harmonics at once (an internal model z⁻ᴺ of any N-periodic signal)::

    V(k)   = V(k−1) + Kp [E(k) − E(k−1)] + Ki T_s E(k)                 base PI, velocity form
    U_r(k) = Σ_{i=−1,0,1} q_i [U_r(k−N+i) + k_r E_L(k−N+m+i)]   learning, Q = q₁z + q₀ + q₁z⁻¹
    U(k)   = V(k) + U_r(k) + feedforward

E_L = L(z) E is the error through an optional learning filter (default L = 1).
Q is a zero-phase low-pass (q₀ + 2q₁ = 1; q₁ = 0 gives Q = 1, exact rejection of every
harmonic) that stops learning where the plant is uncertain; the lead m (samples) compensates the
plant's delay. With the base loop stable, S₀ = 1/(1 + P C_base), the learning converges when

    max_ω |Q(e^{jω}) (1 − k_r L(e^{jω}) e^{jωm} P S₀(e^{jω}))| < 1          (contraction)

which :meth:`RepetitiveController.contraction` evaluates for a linear plant model. Under
saturation the learning is suspended (U_r keeps its Q-filtered memory) and V takes up the
difference, so neither memory winds up. Before switch-on both memories are zero and the output is
the feedforward (bumpless).

Examples
--------
>>> rc = RepetitiveController.from_roller(kp=0.5, ki=0.0, gain=0.5, sample_period=0.002,
...                                       circumference=0.38, line_speed=1.016)
>>> rc.period_samples
187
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

# params: common, [Kp, Ki, k_r, N, m, M (Q half-width), offset of Q's taps, L]
_KP = N_COMMON_PARAMS
_KI = N_COMMON_PARAMS + 1
_KR = N_COMMON_PARAMS + 2
_N = N_COMMON_PARAMS + 3
_M = N_COMMON_PARAMS + 4
_NQ = N_COMMON_PARAMS + 5
_OFF_Q = N_COMMON_PARAMS + 6
_L = N_COMMON_PARAMS + 7
_NBL = N_COMMON_PARAMS + 8  # learning filter L = b/a: number of b and a coefficients
_NAL = N_COMMON_PARAMS + 9
_LF = N_COMMON_PARAMS + 10  # b (nbl values) then a (nal values, a[0] = 1)
# state: common, [V(k-1), E(k-1), k], U_r ring (L), E_L ring (L), then the learning filter's
# input history (nbl) and output history (nal)
_V = N_COMMON_STATE
_E1 = N_COMMON_STATE + 1
_K = N_COMMON_STATE + 2
_RING = N_COMMON_STATE + 3


@njit_safeguarded
def _learning_filter(state: FloatArray, params: FloatArray, offset: int, error: float) -> float:
    """E_L(k) = Σ b_i E(k−i) − Σ_{i≥1} a_i E_L(k−i), histories at ``state[offset:]``."""
    nb = int(params[_NBL])
    na = int(params[_NAL])
    ob = _LF
    oa = _LF + nb
    hin = offset  # E(k), E(k−1), … (index 0 newest after the shift)
    hout = offset + nb  # E_L(k), E_L(k−1), …
    for i in range(nb - 1, 0, -1):
        state[hin + i] = state[hin + i - 1]
    state[hin] = error
    acc = 0.0
    for i in range(nb):
        acc += params[ob + i] * state[hin + i]
    for i in range(na - 1, 0, -1):
        state[hout + i] = state[hout + i - 1]
    for i in range(1, na):
        acc -= params[oa + i] * state[hout + i]
    state[hout] = acc
    return acc


@njit_safeguarded
def repetitive_step(state: FloatArray, params: FloatArray, signals: FloatArray) -> float:
    measurement = signals[MEASUREMENT]
    feedforward = signals[FEEDFORWARD]
    if not accept_measurement(state, params, measurement):
        return hold_command(state)
    size = int(params[_L])
    n = int(params[_N])
    m = int(params[_M])
    k = int(state[_K])
    ring_u = _RING
    ring_e = _RING + size
    now = k % size
    error = signals[REFERENCE] - measurement
    if signals[ENABLED] < 0.5:
        state[_V] = 0.0
        state[_E1] = error
        state[ring_u + now] = 0.0
        state[ring_e + now] = 0.0
        for i in range(int(params[_NBL]) + int(params[_NAL])):
            state[_RING + 2 * size + i] = 0.0
        state[_K] = float(k + 1)
        return track_feedforward(state, feedforward)
    watch_divergence(state, params, error)
    half = int(params[_NQ])
    oq = int(params[_OFF_Q])
    kr = params[_KR]
    memory = 0.0
    learned = 0.0
    for i in range(-half, half + 1):
        qi = params[oq + half + i]
        if qi == 0.0:
            continue
        iu = (k - n + i) % size
        ie = (k - n + m + i) % size
        memory += qi * state[ring_u + iu]
        learned += qi * kr * state[ring_e + ie]
    learning = memory + learned
    base = (state[_V] + params[_KP] * (error - state[_E1])
            + params[_KI] * params[P_TS] * error)
    raw = base + learning + feedforward
    if not math.isfinite(raw):
        mark_unstable(state)
        return hold_command(state)
    command = limit_command(state, params, raw)
    if command == raw:
        state[ring_u + now] = learning
        state[_V] = base
    else:  # suspend learning; the base takes up what is applied
        state[ring_u + now] = memory
        state[_V] = command - feedforward - memory
    state[ring_e + now] = _learning_filter(state, params, _RING + 2 * size, error)
    state[_E1] = error
    state[_K] = float(k + 1)
    return finish_sample(state, command, raw)


class RepetitiveController(KernelController):
    """Plug-in repetitive controller on a velocity-form PI base.

    Parameters
    ----------
    kp : float
        Base proportional gain Kp (command unit per N).
    ki : float
        Base integral gain Ki (command unit per N·s); 0 for a proportional base.
    gain : float
        Learning gain k_r.
    sample_period : float
        T_s, s.
    period_samples : int
        Disturbance period N in samples (≥ 3).
    lead : int
        Phase lead m in samples (0 ≤ m ≤ N − 2), about the plant's delay.
    q_side : float
        q₁ of the robustness filter Q = q₁z + (1 − 2q₁) + q₁z⁻¹, in [0, 0.25] (0: Q = 1;
        0.25: Q = cos²(ωT_s/2), zero at Nyquist).
    q_taps : sequence of float or None
        A longer zero-phase Q: 2M + 1 symmetric taps q_−M … q_M summing to 1 (overrides
        ``q_side``); :func:`lowpass_q` designs one. A sharp Q lets the learning gain be large
        below its cut-off while ignoring lightly damped resonances above it.
    learning_filter : (sequence of float, sequence of float)
        L(z) = b(z⁻¹)/a(z⁻¹) applied to the error before it is learned (stable, a[0] = 1):
        phase compensation where the lead alone cannot make Re(L z^m P S₀) > 0, e.g. a leaky
        integrator for a plant that acts as a differentiator. Default 1.
    safeguards : Safeguards
        Output and rate limits, stale-sample and divergence detectors.
    """

    #: What the law is, for the callers that ask the registry (see
    #: :mod:`webtension.control.capabilities`).
    CAPABILITIES = Capabilities(linear=True, plc_block="repetitive",
                                ranges={"kp": (0.0, 1e3), "ki": (0.0, 1e6)})

    def __init__(self, kp: float, ki: float, gain: float, sample_period: float, *,
                 period_samples: int, lead: int = 1, q_side: float = 0.25,
                 q_taps: Sequence[float] | None = None,
                 learning_filter: tuple[Sequence[float], Sequence[float]] = ((1.0,), (1.0,)),
                 safeguards: Safeguards = Safeguards()) -> None:
        self.kp = check_finite("kp", kp)
        self.ki = check_finite("ki", ki)
        self.gain = check_finite("gain", gain)
        self.sample_period = check_sample_period(sample_period)
        if not (isinstance(period_samples, int) and period_samples >= 3):
            raise ParameterError("period_samples", period_samples, "an integer >= 3")
        if not 0.0 <= q_side <= 0.25:
            raise ParameterError("q_side", q_side, "in [0, 0.25]")
        if q_taps is None:
            taps = np.array([q_side, 1.0 - 2.0 * q_side, q_side])
        else:
            taps = np.asarray(q_taps, dtype=float).ravel()
            if (taps.size % 2 == 0 or not np.all(np.isfinite(taps))
                    or not np.allclose(taps, taps[::-1], rtol=0, atol=1e-12)
                    or abs(taps.sum() - 1.0) > 1e-9):
                raise ParameterError("q_taps", q_taps, "an odd number of symmetric taps "
                                     "summing to 1 (a zero-phase FIR, e.g. lowpass_q(...))")
        half = taps.size // 2
        if not (isinstance(lead, int) and 0 <= lead <= period_samples - 1 - max(half, 1)):
            raise ParameterError("lead", lead, f"an integer in [0, "
                                 f"{period_samples - 1 - max(half, 1)}] (N − 1 − Q half-width)")
        self.q_taps = taps
        self.period_samples = period_samples
        b_l = np.asarray(learning_filter[0], dtype=float).ravel()
        a_l = np.asarray(learning_filter[1], dtype=float).ravel()
        if (b_l.size == 0 or a_l.size == 0 or a_l[0] != 1.0 or not np.all(np.isfinite(b_l))
                or not np.all(np.isfinite(a_l))
                or (a_l.size > 1 and np.any(np.abs(np.roots(a_l)) >= 1.0))):
            raise ParameterError("learning_filter", learning_filter,
                                 "(b, a) in powers of z^-1 with a[0] = 1 and a stable")
        self.learning_b, self.learning_a = b_l, a_l
        self.lead = lead
        self.q_side = float(q_side)
        self.safeguards = safeguards
        super().__init__()

    @classmethod
    def from_roller(cls, *, kp: float, ki: float, gain: float, sample_period: float,
                    circumference: float | str, line_speed: float | str, lead: int = 1,
                    q_side: float = 0.25, q_taps: Sequence[float] | None = None,
                    learning_filter: tuple[Sequence[float], Sequence[float]] = ((1.0,), (1.0,)),
                    safeguards: Safeguards = Safeguards()) -> RepetitiveController:
        """Period from an out-of-round roller: N = round(C / (v T_s)).

        Parameters
        ----------
        kp : float
            Base proportional gain.
        ki : float
            Base integral gain.
        gain : float
            Learning gain k_r.
        sample_period : float
            T_s, s.
        circumference : float or str
            Roller circumference C, m.
        line_speed : float or str
            Design web speed v, m/s (the period is fixed at this speed).
        lead : int
            Phase lead m, samples.
        q_side : float
            q₁ of the Q filter.
        q_taps : sequence of float or None
            Symmetric taps of a longer Q (overrides ``q_side``).
        learning_filter : (sequence of float, sequence of float)
            L(z) = b/a applied to the error before learning.
        safeguards : Safeguards
            Limits and detectors.
        """
        c = to_si(circumference, "length", "circumference")
        v = to_si(line_speed, "speed", "line_speed")
        ts = check_sample_period(sample_period)
        if not (c > 0 and v > 0):
            raise ParameterError("line_speed", line_speed, "> 0 m/s (with circumference > 0)")
        return cls(kp, ki, gain, ts, period_samples=round(c / (v * ts)), lead=lead,
                   q_side=q_side, q_taps=q_taps, learning_filter=learning_filter,
                   safeguards=safeguards)

    def kernel(self) -> ControllerKernel:
        half = self.q_taps.size // 2
        size = self.period_samples + half + 1
        off_q = (N_COMMON_PARAMS + 10 + self.learning_b.size + self.learning_a.size)
        own = np.concatenate([[self.kp, self.ki, self.gain, self.period_samples, self.lead,
                               half, off_q, size, self.learning_b.size,
                               self.learning_a.size], self.learning_b, self.learning_a,
                              self.q_taps])
        filter_size = self.learning_b.size + self.learning_a.size
        return self.safeguards.kernel(repetitive_step, self.sample_period, own,
                                      3 + 2 * size + filter_size)

    def frequency_response(self, freq_hz: ArrayLike) -> np.ndarray:
        """The unsaturated controller C(e^{jωT_s}) at ``freq_hz`` (complex array).

        Parameters
        ----------
        freq_hz : array_like
            Frequencies, Hz.
        """
        w = 2 * np.pi * np.asarray(freq_hz, dtype=float) * self.sample_period
        z = np.exp(1j * w)
        q = self._q_response(z)
        base = (self.kp * (1 - 1 / z) + self.ki * self.sample_period) / (1 - 1 / z)
        n, m = self.period_samples, self.lead
        learn = self.gain * self._learning_response(z) * q * z ** (m - n) / (1 - q * z ** (-n))
        result: np.ndarray = base + learn
        return result

    def transfer_coefficients(self) -> tuple[np.ndarray, np.ndarray]:
        """Numerator and denominator of the unsaturated C(z) in descending powers of z.

        C(z) = C_base(z) + k_r L(z) Q(z) z^(m−N) / (1 − Q(z) z^(−N)), multiplied through by
        z^(N+M) (M the half-width of Q) and by L's denominator; C_base = Kp (a proportional
        base, ki = 0) or ((Kp + Ki T_s) z − Kp)/(z − 1).
        """
        n, m, taps = self.period_samples, self.lead, self.q_taps
        half = taps.size // 2
        den_rc = np.zeros(n + half + 1)
        den_rc[0] = 1.0
        den_rc[-taps.size:] -= taps  # z^(N+M) − Σ q_i z^(M+i)
        num_rc = self.gain * np.concatenate([taps, np.zeros(m)])  # k_r Σ q_i z^(m+M+i)
        if self.ki == 0.0:
            base_num, base_den = np.array([self.kp]), np.array([1.0])
        else:
            base_num = np.array([self.kp + self.ki * self.sample_period, -self.kp])
            base_den = np.array([1.0, -1.0])
        size = max(self.learning_b.size, self.learning_a.size)
        b_l = np.concatenate([self.learning_b, np.zeros(size - self.learning_b.size)])
        a_l = np.concatenate([self.learning_a, np.zeros(size - self.learning_a.size)])
        num = np.polyadd(np.convolve(np.convolve(base_num, den_rc), a_l),
                         np.convolve(np.convolve(num_rc, base_den), b_l))
        den = np.convolve(np.convolve(base_den, den_rc), a_l)
        return num, den

    def transfer_function(self) -> Any:
        """The unsaturated controller as a discrete ``control.TransferFunction`` (dt = T_s)."""
        import control

        num, den = self.transfer_coefficients()
        return control.tf(num, den, self.sample_period)

    def contraction(self, plant: Any, *, points: int = 4000) -> float:
        """max_ω |Q (1 − k_r e^{jωm} P S₀)|: below 1, the learning converges.

        Parameters
        ----------
        plant : control.LTI
            Command → measurement model (continuous: sampled with a zero-order hold, or
            discrete with ``dt = sample_period``).
        points : int
            Frequency grid size between 0 and the Nyquist frequency.
        """
        p = _plant_response(plant, self.sample_period, points)
        w = np.linspace(0.0, np.pi, points)[1:]
        z = np.exp(1j * w)
        q = self._q_response(z)
        base = (self.kp * (1 - 1 / z) + self.ki * self.sample_period) / (1 - 1 / z)
        s0 = 1 / (1 + p * base)
        lz = self._learning_response(z)
        return float(np.max(np.abs(q * (1 - self.gain * lz * z ** self.lead * p * s0))))

    def _q_response(self, z: np.ndarray) -> np.ndarray:
        half = self.q_taps.size // 2
        powers = np.arange(-half, half + 1)
        result: np.ndarray = (z[..., None] ** powers * self.q_taps).sum(axis=-1)
        return result

    def _learning_response(self, z: np.ndarray) -> np.ndarray:
        zi = 1 / z
        num = np.polyval(self.learning_b[::-1], zi)
        den = np.polyval(self.learning_a[::-1], zi)
        result: np.ndarray = num / den
        return result


def lowpass_q(cutoff_hz: float, sample_period: float, *, half_width: int) -> FloatArray:
    """Taps of a zero-phase low-pass Q (windowed sinc, unit DC gain) for ``q_taps``.

    Parameters
    ----------
    cutoff_hz : float
        −6 dB frequency, Hz (below the Nyquist frequency).
    sample_period : float
        T_s, s.
    half_width : int
        M: the filter has 2M + 1 taps and looks M samples ahead and back.

    Examples
    --------
    >>> taps = lowpass_q(15.0, 0.001, half_width=50)
    >>> taps.size, round(float(taps.sum()), 12)
    (101, 1.0)
    """
    from scipy import signal

    ts = check_sample_period(sample_period)
    if not (isinstance(half_width, int) and half_width >= 1):
        raise ParameterError("half_width", half_width, "an integer >= 1")
    if not 0 < cutoff_hz < 0.5 / ts:
        raise ParameterError("cutoff_hz", cutoff_hz, f"between 0 and {0.5 / ts:g} Hz")
    taps: FloatArray = signal.firwin(2 * half_width + 1, cutoff_hz, fs=1.0 / ts)
    return taps / taps.sum()


def _plant_response(plant: Any, ts: float, points: int) -> np.ndarray:
    import control

    discrete = plant if control.isdtime(plant, strict=True) else \
        control.sample_system(plant, ts, method="zoh")
    w = np.linspace(0.0, np.pi, points)[1:]
    return np.array([complex(np.squeeze(discrete(np.exp(1j * wi)))) for wi in w])
