"""Industrial dancer control as drive vendors ship it: speed trims of a driven roller.

Two controllers share one kernel. Both output the **speed command of the driven roller next to
the dancer** (m/s): the feedforward (the line-speed reference of that roller, ``signals
[FEEDFORWARD]``) plus a *trim*:

- :class:`DancerPositionTrim` — the dancer-position PID trim (Siemens/Rockwell/ABB "dancer
  control"; the *hybrid dancer* of Kang, Lee & Shin, IEEE Trans. Ind. Appl., 2011, where the
  dancer stores web and the adjacent roller's speed keeps it centred). Measurement: the dancer
  position ``signals[DANCER_POSITION]``; reference: the centre ``centre`` (a parameter, since
  ``signals[REFERENCE]`` is the tension reference);
- :class:`LoadCellTensionPI` — the load-cell tension PI trimming the same roller's speed.
  Measurement: ``signals[MEASUREMENT]`` (N); reference ``signals[REFERENCE]`` (N).

The law, per sample (``e`` the error in the sense ``direction · (reference − measurement)``)::

    p(k) = p_applied(k−1) + Kp (e(k) − e(k−1)) + Ki T_s e(k)             velocity-form PI
    d(k) = α d(k−1) − direction · Kd (1 − α) (y(k) − y(k−1)) / T_s       filtered D on y
    trim = s (p + d),   s = v_line if ``speed_proportional`` else 1
    trim clipped to ±trim_limit·s;  command = feedforward + trim, then the common safeguards

with ``α = T_f/(T_f + T_s)``. The PI state stores the *applied* trim (back-calculated after
clipping), so limits never wind it up; the derivative acts on the measurement, so a change of
the centre does not kick. Speed-proportional trim (``s = v_line``) makes the trim a fraction
of line speed, as vendors specify it ("±10 % trim"), and keeps the loop gain in m of dancer
travel per metre of web constant as the line speeds up. Before switch-on the output is the
feedforward and the error history tracks (bumpless); a NaN measurement holds the command.

Examples
--------
A dancer 5 mm below its centre, P-only, trim as a fraction of 2 m/s line speed:

>>> trim = DancerPositionTrim(kp=2.0, ki=0.0, kd=0.0, sample_period=0.01,
...                           speed_proportional=True)
>>> round(trim.step(float("nan"), 0.0, feedforward=2.0, dancer_position=-0.005,
...                 line_speed=2.0), 6)
2.02
"""

from __future__ import annotations

import math

import numpy as np

from webtension.control.base import (
    DANCER_POSITION,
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

__all__ = ["DancerPositionTrim", "LoadCellTensionPI", "trim_step"]

# params: common block, then
#   [kp, ki, kd, alpha, direction, speed_proportional, trim_limit, source, centre]
_KP = N_COMMON_PARAMS
_KI = N_COMMON_PARAMS + 1
_KD = N_COMMON_PARAMS + 2
_ALPHA = N_COMMON_PARAMS + 3
_DIR = N_COMMON_PARAMS + 4
_PROP = N_COMMON_PARAMS + 5
_LIMIT = N_COMMON_PARAMS + 6
_SOURCE = N_COMMON_PARAMS + 7  # 0: MEASUREMENT vs REFERENCE; 1: DANCER_POSITION vs centre
_CENTRE = N_COMMON_PARAMS + 8
# state: common block, then [e(k-1), y(k-1), p (applied PI part), d (filtered D), started]
_E1 = N_COMMON_STATE
_Y1 = N_COMMON_STATE + 1
_P = N_COMMON_STATE + 2
_D = N_COMMON_STATE + 3
_STARTED = N_COMMON_STATE + 4


@njit_safeguarded
def trim_step(state: FloatArray, params: FloatArray, signals: FloatArray) -> float:
    """One sample of the speed-trim law (see the module docstring)."""
    if params[_SOURCE] > 0.5:
        y = signals[DANCER_POSITION]
        reference = params[_CENTRE]
    else:
        y = signals[MEASUREMENT]
        reference = signals[REFERENCE]
    feedforward = signals[FEEDFORWARD]
    if not accept_measurement(state, params, y):
        return hold_command(state)
    direction = params[_DIR]
    error = direction * (reference - y)
    if state[_STARTED] < 0.5:
        # First usable sample: no derivative kick from the zero initial state.
        state[_Y1] = y
        state[_STARTED] = 1.0
    if signals[ENABLED] < 0.5:
        state[_E1] = error
        state[_Y1] = y
        state[_P] = 0.0
        state[_D] = 0.0
        return track_feedforward(state, feedforward)
    watch_divergence(state, params, error)
    ts = params[P_TS]
    p = state[_P] + params[_KP] * (error - state[_E1]) + params[_KI] * ts * error
    alpha = params[_ALPHA]
    d = alpha * state[_D] - direction * params[_KD] * (1.0 - alpha) * (y - state[_Y1]) / ts
    scale = 1.0
    if params[_PROP] > 0.5:
        scale = signals[LINE_SPEED]
    trim = scale * (p + d)
    limit = params[_LIMIT] * abs(scale)
    if trim > limit:
        trim = limit
    elif trim < -limit:
        trim = -limit
    raw = feedforward + scale * (p + d)
    command = limit_command(state, params, feedforward + trim)
    if not (math.isfinite(p) and math.isfinite(d)):
        mark_unstable(state)
        return hold_command(state)
    # Back-calculate the applied PI part so clipping never winds it up.
    if scale != 0.0:
        p = (command - feedforward) / scale - d
    state[_E1] = error
    state[_Y1] = y
    state[_P] = p
    state[_D] = d
    return finish_sample(state, command, raw)


class _SpeedTrim(KernelController):
    _source = 0.0

    def __init__(self, kp: float, ki: float, kd: float, sample_period: float, *,
                 derivative_filter: float, direction: int, speed_proportional: bool,
                 trim_limit: float, centre: float, safeguards: Safeguards) -> None:
        self.kp = check_finite("kp", kp)
        self.ki = check_finite("ki", ki)
        self.kd = check_finite("kd", kd)
        self.sample_period = check_sample_period(sample_period)
        tf = check_finite("derivative_filter", derivative_filter)
        if tf < 0:
            raise ParameterError("derivative_filter", derivative_filter, ">= 0 s")
        self.derivative_filter = tf
        if direction not in (1, -1):
            raise ParameterError("direction", direction, "+1 or -1")
        self.direction = int(direction)
        self.speed_proportional = bool(speed_proportional)
        if not trim_limit > 0:
            raise ParameterError("trim_limit", trim_limit, "> 0 (m/s, or a fraction of line "
                                 "speed when speed_proportional)")
        self.trim_limit = float(trim_limit)
        self.centre = check_finite("centre", centre)
        self.safeguards = safeguards
        super().__init__()

    def kernel(self) -> ControllerKernel:
        ts = self.sample_period
        alpha = self.derivative_filter / (self.derivative_filter + ts)
        limit = self.trim_limit if math.isfinite(self.trim_limit) else 1e300
        own = np.array([self.kp, self.ki, self.kd, alpha, float(self.direction),
                        1.0 if self.speed_proportional else 0.0, limit, self._source,
                        self.centre])
        return self.safeguards.kernel(trim_step, ts, own, 5)


class DancerPositionTrim(_SpeedTrim):
    """Dancer-position PID trim of the adjacent driven roller's speed.

    Parameters
    ----------
    kp : float
        Proportional gain: trim (m/s, or fraction of line speed) per metre of dancer error.
    ki : float
        Integral gain, per metre·second.
    kd : float
        Derivative gain (on the dancer position), per metre/second.
    sample_period : float
        T_s, s.
    centre : float
        Dancer position to hold, m (the middle of its stroke).
    derivative_filter : float
        Time constant T_f of the derivative's first-order filter, s.
    direction : int
        +1 when a faster driven roller *raises* the dancer position (the roller is upstream of
        the dancer and feeds it), −1 when it lowers it (the roller pulls web out).
    speed_proportional : bool
        Trim as a fraction of the line speed ``signals[LINE_SPEED]`` (vendor convention).
    trim_limit : float
        Largest |trim|: m/s, or a fraction of line speed when ``speed_proportional``.
    safeguards : Safeguards
        Output and rate limits on the speed command, stale-sample and divergence detectors.

    Examples
    --------
    >>> t = DancerPositionTrim(kp=1.0, ki=0.0, kd=0.0, sample_period=0.01, centre=0.02)
    >>> round(t.step(float("nan"), 0.0, feedforward=1.0, dancer_position=0.01), 6)
    1.01
    """

    _source = 1.0

    #: What the law is, for the callers that ask the registry (see
    #: :mod:`webtension.control.capabilities`).
    CAPABILITIES = Capabilities(actuator="roller", plc_block="dancer-trim")

    def __init__(self, kp: float, ki: float, kd: float, sample_period: float, *,
                 centre: float = 0.0, derivative_filter: float = 0.0, direction: int = 1,
                 speed_proportional: bool = False, trim_limit: float = math.inf,
                 safeguards: Safeguards = Safeguards()) -> None:
        super().__init__(kp, ki, kd, sample_period, derivative_filter=derivative_filter,
                         direction=direction, speed_proportional=speed_proportional,
                         trim_limit=trim_limit, centre=centre, safeguards=safeguards)


class LoadCellTensionPI(_SpeedTrim):
    """Load-cell tension PI trimming the driven roller's speed.

    With ``direction = +1`` a tension below the reference *raises* the roller speed (the roller
    is downstream of the load cell and pulls the web); use −1 for a roller upstream.

    Parameters
    ----------
    kp : float
        Proportional gain: trim (m/s, or fraction of line speed) per newton.
    ki : float
        Integral gain, per newton·second.
    sample_period : float
        T_s, s.
    direction : int
        +1 or −1 (see above).
    speed_proportional : bool
        Trim as a fraction of the line speed.
    trim_limit : float
        Largest |trim|.
    safeguards : Safeguards
        Output and rate limits, stale-sample and divergence detectors.

    Examples
    --------
    >>> pi = LoadCellTensionPI(kp=0.01, ki=0.1, sample_period=0.1)
    >>> [round(pi.step(90.0, 100.0, feedforward=1.0), 6) for _ in range(2)]
    [1.2, 1.3]
    """

    _source = 0.0

    #: What the law is, for the callers that ask the registry (see
    #: :mod:`webtension.control.capabilities`).
    CAPABILITIES = Capabilities(actuator="roller", plc_block="load-cell-pi")

    def __init__(self, kp: float, ki: float, sample_period: float, *, direction: int = 1,
                 speed_proportional: bool = False, trim_limit: float = math.inf,
                 safeguards: Safeguards = Safeguards()) -> None:
        super().__init__(kp, ki, 0.0, sample_period, derivative_filter=0.0, direction=direction,
                         speed_proportional=speed_proportional, trim_limit=trim_limit,
                         centre=0.0, safeguards=safeguards)

    def transfer_function(self) -> object:
        """The unsaturated law (trim per error) as a discrete ``control.TransferFunction``."""
        import control

        ts = self.sample_period
        sign = float(self.direction)
        return control.tf([sign * (self.kp + self.ki * ts), -sign * self.kp], [1.0, -1.0], ts)
