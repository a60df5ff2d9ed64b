"""Stick-slip (Karnopp) friction of dancer guides, cylinder seals, actuator gearing and bearings.

Coulomb friction used to be smoothed as ``F_c tanh(v / 1 mm/s)``: a dancer moving at 0.3 mm/s
then felt a viscous damper of ``F_c / (1 mm/s)`` and never stuck, and the result depended on
the smoothing constant. Here the friction is Karnopp's stick-slip model, made exact for a
fixed-step integrator (derivation in ``docs/physics.md``, "Friction"):

- **stuck** (``|v| <= v_stick`` and the other forces ``|F_o| <= F_s``): the friction is
  ``-F_o``, taken from the force balance, so the acceleration is exactly zero;
- **breakaway** (``|v| <= v_stick`` and ``|F_o| > F_s``): ``-level(v) sign(F_o)``;
- **slip**: ``-level(v) sign(v)``, ``level(v) = F_k + (F_s - F_k) exp(-(v / v_S)^2)``
  (Stribeck; ``v_S = 0``: no Stribeck, ``level = F_k``).

In the fixed-step loop the friction's mode is decided once per step, at its start
(:func:`stick_start_kernel`, over the list of :func:`stick_channels_kernel`): a part slipping
at the start of a step keeps the direction of its friction through every Runge-Kutta stage
(a stage that crossed ``v = 0`` would otherwise flip the friction inside the step and pump the
velocity instead of stopping it), and after the step
:func:`stick_capture_kernel` sets to exactly zero a velocity that crossed zero or fell into the
stick band; the next step then decides from the force balance whether the part sticks or
breaks away. So a part comes to rest when its velocity reaches zero, whatever ``v_stick`` is:
the band is only a tolerance (default 1 µm/s; tests show the OSU dancer's response move by less
than 1 % over ×10 and ÷10 and over dt = 1 ms → 0.1 ms), not a smoothing width. Evaluated on its
own (Jacobians, ``solve_ivp``), the right-hand side takes each part's direction from its own
velocity (:func:`slip_direction_kernel`): plain Karnopp.

All three functions are plain scalar/array arithmetic (numba subset, inlined by LLVM into the
physics kernel and the compiled loop).
"""

from __future__ import annotations

import math

import numpy as np

from webtension._jit import inline_always
from webtension.core.types import FloatArray

__all__ = ["karnopp_friction", "slip_direction_kernel", "stick_capture_kernel",
           "stick_channels_kernel", "stick_start_kernel"]


@inline_always
def karnopp_friction(f_other: float, vel: float, direction: float, f_kin: float,
                     f_stat: float, v_strib: float, v_stick: float) -> float:
    """Friction force (or torque) on a part moving at ``vel`` under the other forces ``f_other``.

    Parameters
    ----------
    f_other : float
        Sum of every other force on the part, N (or N·m).
    vel : float
        Its velocity, m/s (or rad/s).
    direction : float
        +1 or -1: the part slips that way through the whole step; 0: it was inside the stick
        band at the step's start (stuck, or breaking away: decided here).
    f_kin, f_stat : float
        Kinetic and static friction levels, ``f_stat >= f_kin >= 0``.
    v_strib : float
        Stribeck velocity (0: none).
    v_stick : float
        Half-width of the stick band (a tolerance: see the module notes).

    Returns
    -------
    float
        The friction, to be added to ``f_other``; exactly ``-f_other`` while stuck.

    Examples
    --------
    >>> karnopp_friction(1.5, 0.0, 0.0, 1.0, 2.0, 0.0, 1e-6)   # held: the balance
    -1.5
    >>> karnopp_friction(2.5, 0.0, 0.0, 1.0, 2.0, 0.0, 1e-6)   # breaks away, kinetic level
    -1.0
    >>> karnopp_friction(0.0, -0.1, -1.0, 1.0, 2.0, 0.0, 1e-6)  # slips
    1.0
    """
    if direction == 0.0:
        if abs(vel) <= v_stick:
            if abs(f_other) <= f_stat:
                return -f_other
            level = f_stat if v_strib > 0.0 else f_kin
            return -level if f_other > 0.0 else level
        direction = 1.0 if vel > 0.0 else -1.0
    level = f_kin
    if v_strib > 0.0:
        r = vel / v_strib
        level += (f_stat - f_kin) * math.exp(-r * r)
    return -level * direction


@inline_always
def slip_direction_kernel(x: FloatArray, ie: np.ndarray, pe: np.ndarray, ie_col: int,
                          band_v_col: int, band_w_col: int, out: FloatArray, o: int) -> None:
    """Friction direction of every part under stick-slip friction, from its velocity.

    ``out[o + 2 e + j]`` (j = 0: the translation whose state index is ``ie[e, ie_col]``,
    j = 1: the rotation ``ie[e, ie_col + 1]``; -1: none) is +1 or -1 when the velocity lies
    outside the stick band (``pe[e, band_v_col]``, ``pe[e, band_w_col]``), else 0.
    """
    for e in range(ie.shape[0]):
        for j in range(2):
            k = ie[e, ie_col + j]
            if k < 0:
                continue
            band = pe[e, band_v_col] if j == 0 else pe[e, band_w_col]
            v = x[k]
            d = 0.0
            if v > band:
                d = 1.0
            elif v < -band:
                d = -1.0
            out[o + 2 * e + j] = d


@inline_always
def stick_channels_kernel(ie: np.ndarray, pe: np.ndarray, ie_col: int, band_v_col: int,
                          band_w_col: int, ch: FloatArray) -> int:
    """The parts under stick-slip friction as a compact list, once per run: ``ch[3 c]`` the
    velocity's state index, ``ch[3 c + 1]`` its stick band, ``ch[3 c + 2]`` its slot ``2 e +
    j`` (see :func:`slip_direction_kernel`); returns their number. (Floats: a second array
    type would compile array routines of its own into the loop.)"""
    n = 0
    for e in range(ie.shape[0]):
        for j in range(2):
            k = ie[e, ie_col + j]
            if k >= 0:
                ch[3 * n] = k
                ch[3 * n + 1] = pe[e, band_v_col] if j == 0 else pe[e, band_w_col]
                ch[3 * n + 2] = 2 * e + j
                n += 1
    return n


@inline_always
def stick_start_kernel(x: FloatArray, ch: FloatArray, n: int, before: FloatArray,
                       out: FloatArray, o: int) -> None:
    """At the start of a step: the velocities of the ``n`` parts listed in ``ch``
    (:func:`stick_channels_kernel`) into ``before[c]``, their friction directions (+1, -1,
    or 0 inside the stick band) into ``out[o + slot]``."""
    for c in range(n):
        v = x[int(ch[3 * c])]
        band = ch[3 * c + 1]
        before[c] = v
        d = 0.0
        if v > band:
            d = 1.0
        elif v < -band:
            d = -1.0
        out[o + int(ch[3 * c + 2])] = d


@inline_always
def stick_capture_kernel(x: FloatArray, ch: FloatArray, n: int, before: FloatArray) -> None:
    """After a step: a part that slipped and whose velocity crossed zero or fell into the stick
    band comes to rest (velocity exactly 0), and so does one that stayed stuck inside the band
    (its velocity unchanged, a = 0) with a velocity other than 0."""
    for c in range(n):
        k = int(ch[3 * c])
        band = ch[3 * c + 1]
        v0 = before[c]
        v1 = x[k]
        if abs(v0) > band:
            if v0 * v1 <= 0.0 or abs(v1) <= band:
                x[k] = 0.0
        elif v1 == v0:
            x[k] = 0.0
