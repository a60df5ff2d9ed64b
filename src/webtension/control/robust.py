"""Safeguards shared by the controllers of this package: dropout, saturation, divergence.

Every controller kernel built on this module keeps a *common block* at the start of its
``state`` and ``params`` arrays and calls the helpers below, so the robustness rules of the
controller contract (:mod:`webtension.control.base`) are implemented once:

- **Dropout.** A NaN or infinite measurement, or (when ``stale_samples`` > 0) a measurement
  that stays within ``stale_tolerance`` of the first value of its run for ``stale_samples``
  samples in a row, holds the last command and sets ``FLAG_DROPOUT``; the controller's memory
  is left untouched. ``stale_tolerance = 0`` (the default) is exact repetition.
- **Saturation.** The command is rate limited (``rate_limit``, command units per second) and
  clipped to ``output_limits``. Controllers store the *applied* command in their memory
  (velocity form / actual-output feedback) or freeze their internal models while clipped, so
  no integrator or internal model winds up. ``FLAG_SATURATED`` is set while clipped.
- **Divergence.** The mean square of the error over consecutive windows of
  ``divergence_window`` seconds is compared: when it grows by more than ``divergence_ratio`` for
  ``divergence_windows`` windows in a row (above ``divergence_floor``), or when ``|error|``
  exceeds ``error_limit``, or when an internal state becomes non-finite, ``FLAG_UNSTABLE`` is
  set and latched until :meth:`reset`.

Layout of the common block (indices ``P_*`` into params, ``S_*`` into state)::

    params: [T_s, u_min, u_max, rate_limit, stale_samples, window_samples, ratio, windows,
             floor, error_limit, stale_tolerance]
    state:  [flags, last command, run anchor (measurement), repeats, window sum, window count,
             previous window mean square, growth count, unstable latch]

Examples
--------
>>> import math
>>> from webtension.control.robust import Safeguards
>>> Safeguards(output_limits=(-1.0, 1.0), rate_limit=10.0).common_params(0.01)[:4].tolist()
[0.01, -1.0, 1.0, 10.0]
"""

from __future__ import annotations

import inspect
import math
from dataclasses import dataclass

import numpy as np

from webtension._jit import njit, njit_tracking
from webtension.control.base import (
    FLAG_DROPOUT,
    FLAG_SATURATED,
    FLAG_UNSTABLE,
    ControllerKernel,
    FloatArray,
    KernelStep,
)
from webtension.errors import ParameterError

P_TS = 0
P_U_MIN = 1
P_U_MAX = 2
P_RATE = 3
P_STALE = 4
P_WINDOW = 5
P_RATIO = 6
P_WINDOWS = 7
P_FLOOR = 8
P_ERROR_LIMIT = 9
P_STALE_TOL = 10
N_COMMON_PARAMS = 11

S_FLAGS = 0
S_COMMAND = 1
S_LAST_MEASUREMENT = 2
S_REPEATS = 3
S_WINDOW_SUM = 4
S_WINDOW_COUNT = 5
S_PREVIOUS_MS = 6
S_GROWTH = 7
S_LATCH = 8
N_COMMON_STATE = 9

#: Decorator of every kernel step that calls the helpers below: numba's cached code of the
#: step holds them compiled with this module's offsets, so a change here (or in the status
#: bits of ``control.base``) must recompile the step (``webtension._jit.njit_tracking``).
SAFEGUARD_SOURCES = (__file__, inspect.getfile(ControllerKernel))
njit_safeguarded = njit_tracking(*SAFEGUARD_SOURCES)


@dataclass(frozen=True, kw_only=True)
class Safeguards:
    """Limits and detectors common to every controller (all optional).

    Attributes
    ----------
    output_limits : (float, float)
        The command is clipped to ``[low, high]``; default unlimited.
    rate_limit : float
        Largest change of the command per second (command units / s); default unlimited.
    stale_samples : int
        A measurement that stays within ``stale_tolerance`` of the first value of its run
        this many times in a row counts as a dropout (frozen load-cell amplifier); 0
        (default) disables the check.
    stale_tolerance : float
        Band, in the measurement's unit (N; m for a dancer position), within which a sample
        counts as a repeat of the run's first value. 0 (default): exact repetition, as
        before the band existed, so every earlier run is unchanged. Set it *below* one LSB
        of the measurement's quantisation (a live quantised signal flickers by one LSB and
        must restart the run) and at least the peak-to-peak jitter of a dead amplifier's held
        output on the analog input (which must not restart it: the anchor is one jittered
        sample); finite and >= 0.
    divergence_window : float
        Length of the windows over which the error's mean square is compared, s.
    divergence_ratio : float
        Growth factor of the mean square between consecutive windows that counts as growth.
    divergence_windows : int
        Consecutive growing windows that flag the closed loop as unstable.
    divergence_floor : float
        Mean squares below this (N²) never count as growth (numerical noise).
    error_limit : float
        ``|error|`` above this (N) flags the loop as unstable at once; default never.
    """

    output_limits: tuple[float, float] = (-math.inf, math.inf)
    rate_limit: float = math.inf
    stale_samples: int = 0
    stale_tolerance: float = 0.0
    divergence_window: float = 1.0
    divergence_ratio: float = 4.0
    divergence_windows: int = 3
    divergence_floor: float = 1e-12
    error_limit: float = math.inf

    def __post_init__(self) -> None:
        low, high = self.output_limits
        if not (low < high) or math.isnan(low) or math.isnan(high):
            raise ParameterError("output_limits", self.output_limits,
                                 "(low, high) with low < high")
        if not self.rate_limit > 0:
            raise ParameterError("rate_limit", self.rate_limit, "> 0 command units per second")
        if not (isinstance(self.stale_samples, int) and self.stale_samples >= 0):
            raise ParameterError("stale_samples", self.stale_samples, "an integer >= 0")
        if not (isinstance(self.stale_tolerance, int | float)
                and math.isfinite(self.stale_tolerance) and self.stale_tolerance >= 0):
            raise ParameterError("stale_tolerance", self.stale_tolerance,
                                 "a finite number >= 0 (measurement units)")
        if not (math.isfinite(self.divergence_window) and self.divergence_window > 0):
            raise ParameterError("divergence_window", self.divergence_window, "> 0 s")
        if not self.divergence_ratio > 1:
            raise ParameterError("divergence_ratio", self.divergence_ratio, "> 1")
        if not (isinstance(self.divergence_windows, int) and self.divergence_windows >= 1):
            raise ParameterError("divergence_windows", self.divergence_windows, "an integer >= 1")
        if not self.divergence_floor >= 0:
            raise ParameterError("divergence_floor", self.divergence_floor, ">= 0 N^2")
        if not self.error_limit > 0:
            raise ParameterError("error_limit", self.error_limit, "> 0 N")

    def common_params(self, sample_period: float) -> FloatArray:
        """The common block of a kernel's ``params`` for sample period ``sample_period``.

        Parameters
        ----------
        sample_period : float
            Controller sample period T_s, s.
        """
        window = max(2, round(self.divergence_window / sample_period))
        return np.array([sample_period, self.output_limits[0], self.output_limits[1],
                         self.rate_limit, float(self.stale_samples), float(window),
                         self.divergence_ratio, float(self.divergence_windows),
                         self.divergence_floor, self.error_limit,
                         float(self.stale_tolerance)])


    def kernel(self, step: KernelStep, sample_period: float, own_params: FloatArray,
               n_own_state: int) -> ControllerKernel:
        """A controller's kernel with the common block in front of its own params and state.

        The one place where every safeguarded controller packs its arrays (the layout in the
        module's docstring).

        Parameters
        ----------
        step : callable
            The controller's kernel step.
        sample_period : float
            T_s, s.
        own_params : ndarray
            The controller's own parameters (after the common block).
        n_own_state : int
            Size of the controller's own state (after the common block; zero at reset).

        Returns
        -------
        ControllerKernel
        """
        params = np.concatenate([self.common_params(sample_period),
                                 np.asarray(own_params, dtype=np.float64)])
        state = np.concatenate([common_state(), np.zeros(n_own_state)])
        return ControllerKernel(step=step, params=params, initial_state=state,
                                sample_period=sample_period)


def common_state() -> FloatArray:
    """The common block of a kernel's initial ``state`` (all zero)."""
    return np.zeros(N_COMMON_STATE)


@njit
def accept_measurement(state: FloatArray, params: FloatArray, measurement: float) -> bool:
    """True when ``measurement`` is usable (finite, not stale); updates the stale counter.

    A run starts at a sample farther than ``stale_tolerance`` from the run's first value
    (the anchor, ``state[S_LAST_MEASUREMENT]``); the samples within the band count as
    repeats. With a zero tolerance ``|m - anchor| <= 0`` holds exactly when ``m == anchor``
    for finite values (IEEE subtraction of two different doubles is never zero), so the
    check is the exact comparison it was before the tolerance existed.

    Parameters
    ----------
    state : ndarray
        The kernel state; its common block is read and updated in place.
    params : ndarray
        The kernel parameters; their common block holds the safeguard settings.
    measurement : float
        This sample's measured tension, N (NaN on a load-cell dropout).
    """
    if not math.isfinite(measurement):
        return False
    stale = params[P_STALE]
    if stale > 0.0:
        if abs(measurement - state[S_LAST_MEASUREMENT]) <= params[P_STALE_TOL]:
            state[S_REPEATS] += 1.0
        else:
            state[S_REPEATS] = 0.0
            state[S_LAST_MEASUREMENT] = measurement
        if state[S_REPEATS] >= stale:
            return False
    else:
        state[S_LAST_MEASUREMENT] = measurement
    return True


@njit
def hold_command(state: FloatArray) -> float:
    """Dropout: flag it and return the last command unchanged.

    Parameters
    ----------
    state : ndarray
        The kernel state; its common block is read and updated in place.
    """
    flags = FLAG_DROPOUT
    if state[S_LATCH] > 0.0:
        flags = flags | FLAG_UNSTABLE
    state[S_FLAGS] = float(flags)
    return state[S_COMMAND]


@njit
def limit_command(state: FloatArray, params: FloatArray, raw: float) -> float:
    """Rate-limit then clip ``raw``; returns the command to apply (not yet stored).

    Parameters
    ----------
    state : ndarray
        The kernel state; its common block is read and updated in place.
    params : ndarray
        The kernel parameters; their common block holds the safeguard settings.
    raw : float
        The unlimited command.
    """
    command = raw
    rate = params[P_RATE]
    if rate < math.inf:
        step = rate * params[P_TS]
        last = state[S_COMMAND]
        if command > last + step:
            command = last + step
        elif command < last - step:
            command = last - step
    if command > params[P_U_MAX]:
        command = params[P_U_MAX]
    elif command < params[P_U_MIN]:
        command = params[P_U_MIN]
    return command


@njit
def watch_divergence(state: FloatArray, params: FloatArray, error: float) -> bool:
    """Update the divergence detector with this sample's error; True once divergence is seen.

    Parameters
    ----------
    state : ndarray
        The kernel state; its common block is read and updated in place.
    params : ndarray
        The kernel parameters; their common block holds the safeguard settings.
    error : float
        This sample's control error, reference − measurement, N.
    """
    if not math.isfinite(error) or abs(error) > params[P_ERROR_LIMIT]:
        state[S_LATCH] = 1.0
        return True
    state[S_WINDOW_SUM] += error * error
    state[S_WINDOW_COUNT] += 1.0
    if state[S_WINDOW_COUNT] >= params[P_WINDOW]:
        mean_square = state[S_WINDOW_SUM] / state[S_WINDOW_COUNT]
        previous = state[S_PREVIOUS_MS]
        if mean_square > params[P_FLOOR] and mean_square > params[P_RATIO] * previous:
            state[S_GROWTH] += 1.0
        else:
            state[S_GROWTH] = 0.0
        if state[S_GROWTH] >= params[P_WINDOWS]:
            state[S_LATCH] = 1.0
        state[S_PREVIOUS_MS] = mean_square
        state[S_WINDOW_SUM] = 0.0
        state[S_WINDOW_COUNT] = 0.0
    return state[S_LATCH] > 0.0


@njit
def finish_sample(state: FloatArray, command: float, raw: float) -> float:
    """Store the applied ``command``, set the status word and return the command.

    Parameters
    ----------
    state : ndarray
        The kernel state; its common block is updated in place.
    command : float
        The command applied (after limits).
    raw : float
        The unlimited command; a difference means the output was clipped.
    """
    flags = 0
    if command != raw:
        flags = flags | FLAG_SATURATED
    if state[S_LATCH] > 0.0:
        flags = flags | FLAG_UNSTABLE
    state[S_FLAGS] = float(flags)
    state[S_COMMAND] = command
    return command


@njit
def track_feedforward(state: FloatArray, feedforward: float) -> float:
    """Before switch-on: output the feedforward (clears the status word except the latch).

    Parameters
    ----------
    state : ndarray
        The kernel state; its common block is read and updated in place.
    feedforward : float
        The feedforward command, output unchanged.
    """
    flags = 0
    if state[S_LATCH] > 0.0:
        flags = flags | FLAG_UNSTABLE
    state[S_FLAGS] = float(flags)
    state[S_COMMAND] = feedforward
    return feedforward


@njit
def mark_unstable(state: FloatArray) -> None:
    """Latch ``FLAG_UNSTABLE`` (e.g. an internal state became non-finite).

    Parameters
    ----------
    state : ndarray
        The kernel state; its common block is read and updated in place.
    """
    state[S_LATCH] = 1.0


def check_finite(name: str, value: float) -> float:
    """Validate a finite real parameter and return it as float.

    Parameters
    ----------
    name : str
        Parameter name used in the error message.
    value : float
        The value to check.
    """
    if not (isinstance(value, int | float) and math.isfinite(value)):
        raise ParameterError(name, value, "a finite number")
    return float(value)
