"""Roll diameter calculation and the winder torque feedforward built on it.

What drive vendors ship for centre winders and unwinders:

- **v/ω**: the web speed ``v`` (line tach or master speed) and the roll's angular speed ``ω``
  give ``d = 2 v / |ω|``. At low speed the quotient is noise, so below ``min_angular_speed``
  the estimate is held;
- **thickness integration**: each revolution adds (winder) or removes (unwinder) one layer,
  ``d(n + 1) = d(n) ± 2 h``; with a continuous roll angle θ, ``d = d0 ± 2 h θ / 2π``;
- **length per revolution**: ``d = ΔL / (π Δn)`` from a web length counter;
- the estimate is **rate limited** (a roll cannot grow faster than ``2 h`` per revolution plus a
  margin) and **monotone** (a winder's roll never shrinks, an unwinder's never grows), and kept
  within ``[core, max]``; a diameter estimate that wants to move the wrong way is what
  :mod:`webtension.control.web_break` flags.

The torque feedforward of an open-loop (or load-cell trimmed) winder drive::

    τ = T r / n_g  +  J(d) a / r / n_g  +  τ_friction(ω)       r = d/2, n_g gear ratio
    J(d) = J_core + (π ρ w / 32)(d⁴ − d_core⁴)     (a solid annulus of web, density ρ, width w)
    τ_friction = τ_c sign(ω) + B ω                 (Coulomb + viscous, smoothed near ω = 0)

Examples
--------
>>> round(float(diameter_from_speed(2.0, 10.0)), 6)   # 2 v / ω
0.4
>>> d = diameter_by_thickness([0, 1, 2, 3], core_diameter=0.1, thickness=1e-4)
>>> [round(float(x), 6) for x in d]
[0.1, 0.1002, 0.1004, 0.1006]
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from webtension._jit import njit
from webtension.core.types import FloatArray
from webtension.errors import ParameterError

__all__ = [
    "DiameterOptions",
    "RollProperties",
    "diameter_by_thickness",
    "diameter_from_length",
    "diameter_from_speed",
    "estimate_diameter",
    "estimate_diameter_kernel",
    "friction_torque",
    "inertia_compensation_torque",
    "roll_inertia",
    "winder_torque",
]



def _positive(name: str, value: float) -> float:
    if not (isinstance(value, int | float | np.floating) and math.isfinite(value) and value > 0):
        raise ParameterError(name, value, "a finite number > 0")
    return float(value)


def _non_negative(name: str, value: float) -> float:
    if not (isinstance(value, int | float | np.floating) and math.isfinite(value) and value >= 0):
        raise ParameterError(name, value, "a finite number >= 0")
    return float(value)


def diameter_from_speed(line_speed: ArrayLike, angular_speed: ArrayLike, *,
                        min_angular_speed: float = 1e-6) -> FloatArray:
    """``d = 2 v / |ω|`` (m); NaN where ``|ω| < min_angular_speed``.

    Parameters
    ----------
    line_speed : array_like
        Web speed at the roll, m/s.
    angular_speed : array_like
        Roll angular speed, rad/s.
    min_angular_speed : float
        Below this ``|ω|`` (rad/s) the quotient is undefined (NaN).
    """
    v = np.asarray(line_speed, dtype=float)
    w = np.asarray(angular_speed, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        d = np.where(np.abs(w) >= min_angular_speed, 2.0 * np.abs(v) / np.abs(w), np.nan)
    return np.asarray(d, dtype=float)


def diameter_by_thickness(revolutions: ArrayLike, *, core_diameter: float, thickness: float,
                          winding: bool = True) -> FloatArray:
    """``d = d0 ± 2 h n`` after ``n`` revolutions (``n`` may be fractional: θ/2π).

    Parameters
    ----------
    revolutions : array_like
        Revolutions since the diameter was ``core_diameter`` (≥ 0).
    core_diameter : float
        Diameter at ``n = 0``, m.
    thickness : float
        Web thickness h, m.
    winding : bool
        True for a winder (grows), False for an unwinder (shrinks; then ``core_diameter`` is
        the starting full-roll diameter).
    """
    d0 = _positive("core_diameter", core_diameter)
    h = _positive("thickness", thickness)
    n = np.asarray(revolutions, dtype=float)
    if np.any(n < 0):
        raise ParameterError("revolutions", revolutions, ">= 0")
    sign = 1.0 if winding else -1.0
    return np.asarray(d0 + sign * 2.0 * h * n, dtype=float)


def diameter_from_length(length: ArrayLike, revolutions: ArrayLike) -> FloatArray:
    """``d = ΔL / (π Δn)``: web length wound per revolution (NaN where ``Δn = 0``).

    Parameters
    ----------
    length : array_like
        Web length increments, m.
    revolutions : array_like
        Revolution increments over the same intervals.
    """
    dl = np.asarray(length, dtype=float)
    dn = np.asarray(revolutions, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        d = np.where(dn != 0, dl / (math.pi * dn), np.nan)
    return np.asarray(d, dtype=float)


@dataclass(frozen=True, kw_only=True)
class DiameterOptions:
    """How :func:`estimate_diameter` filters the raw v/ω quotient.

    Parameters
    ----------
    core_diameter : float
        Smallest possible diameter (the core), m.
    max_diameter : float
        Largest possible diameter, m.
    thickness : float
        Web thickness h, m; with ``layers_per_rev_margin`` it sets the rate limit: the
        estimate moves by at most ``2 h · margin`` per revolution of the roll.
    winding : bool
        True: winder (monotone non-decreasing); False: unwinder (non-increasing).
    layers_per_rev_margin : float
        Allowed layers per revolution (≥ 1; 1.5 tolerates thickness error and slip).
    min_angular_speed : float
        Below this ``|ω|`` (rad/s) the estimate is held.
    filter_time : float
        First-order filter on the raw quotient before limiting, s (0: none).
    """

    core_diameter: float
    max_diameter: float
    thickness: float
    winding: bool = True
    layers_per_rev_margin: float = 1.5
    min_angular_speed: float = 0.5
    filter_time: float = 0.0

    def __post_init__(self) -> None:
        _positive("core_diameter", self.core_diameter)
        _positive("max_diameter", self.max_diameter)
        if not self.max_diameter > self.core_diameter:
            raise ParameterError("max_diameter", self.max_diameter,
                                 f"> core_diameter = {self.core_diameter:g} m")
        _positive("thickness", self.thickness)
        if not (math.isfinite(self.layers_per_rev_margin) and self.layers_per_rev_margin >= 1):
            raise ParameterError("layers_per_rev_margin", self.layers_per_rev_margin, ">= 1")
        _non_negative("min_angular_speed", self.min_angular_speed)
        _non_negative("filter_time", self.filter_time)

    def params(self) -> FloatArray:
        """Parameter vector of :func:`estimate_diameter_kernel`."""
        return np.array([self.core_diameter, self.max_diameter, self.thickness,
                         1.0 if self.winding else -1.0, self.layers_per_rev_margin,
                         self.min_angular_speed, self.filter_time])


@njit
def estimate_diameter_kernel(line_speed: FloatArray, angular_speed: FloatArray, dt: float,
                             initial: float, params: FloatArray) -> FloatArray:
    """Compiled loop of :func:`estimate_diameter` (``params`` from ``DiameterOptions.params``)."""
    d_core = params[0]
    d_max = params[1]
    h = params[2]
    sign = params[3]
    margin = params[4]
    w_min = params[5]
    tf = params[6]
    n = line_speed.shape[0]
    out = np.empty(n)
    d = initial
    raw_f = initial
    alpha = 0.0
    if tf > 0.0:
        alpha = math.exp(-dt / tf)
    for k in range(n):
        w = abs(angular_speed[k])
        v = abs(line_speed[k])
        if w >= w_min and w > 0.0 and math.isfinite(v) and math.isfinite(w):
            raw = 2.0 * v / w
            raw_f = alpha * raw_f + (1.0 - alpha) * raw
            # Largest change this sample: margin layers per revolution, in the allowed sense.
            step = 2.0 * h * margin * w * dt / (2.0 * math.pi)
            change = raw_f - d
            if sign * change < 0.0:
                change = 0.0  # monotone: never move the wrong way
            if change > step:
                change = step
            elif change < -step:
                change = -step
            d = d + change
            if d < d_core:
                d = d_core
            elif d > d_max:
                d = d_max
        out[k] = d
    return out


def estimate_diameter(line_speed: ArrayLike, angular_speed: ArrayLike, *, dt: float,
                      options: DiameterOptions, initial: float | None = None) -> FloatArray:
    """Rate-limited, monotone diameter from v/ω samples (one estimate per sample).

    Parameters
    ----------
    line_speed : array_like
        Web speed samples, m/s.
    angular_speed : array_like
        Roll angular speed samples, rad/s (same length).
    dt : float
        Sample period, s.
    options : DiameterOptions
        Limits and filtering.
    initial : float, optional
        Starting estimate, m (default: the core for a winder, the maximum for an unwinder).

    Returns
    -------
    ndarray
        Diameter estimate, m.
    """
    v = np.ascontiguousarray(line_speed, dtype=float)
    w = np.ascontiguousarray(angular_speed, dtype=float)
    if v.shape != w.shape or v.ndim != 1:
        raise ParameterError("angular_speed", w.shape, f"a 1-D array shaped like line_speed "
                             f"{v.shape}")
    _positive("dt", dt)
    if initial is None:
        initial = options.core_diameter if options.winding else options.max_diameter
    if not options.core_diameter <= initial <= options.max_diameter:
        raise ParameterError("initial", initial, f"within [{options.core_diameter:g}, "
                             f"{options.max_diameter:g}] m")
    return np.asarray(estimate_diameter_kernel(v, w, float(dt), float(initial),
                                               options.params()), dtype=float)


@dataclass(frozen=True, kw_only=True)
class RollProperties:
    """A roll of web on a core, for inertia and torque.

    Parameters
    ----------
    core_diameter : float
        Core outer diameter, m.
    core_inertia : float
        Inertia of core, shaft and motor seen at the roll (after the gear), kg·m².
    width : float
        Web width, m.
    density : float
        Web (wound-roll) density, kg/m³.
    gear_ratio : float
        Motor turns per roll turn (torques are returned at the motor).
    """

    core_diameter: float
    core_inertia: float
    width: float
    density: float
    gear_ratio: float = 1.0

    def __post_init__(self) -> None:
        _positive("core_diameter", self.core_diameter)
        _non_negative("core_inertia", self.core_inertia)
        _positive("width", self.width)
        _positive("density", self.density)
        _positive("gear_ratio", self.gear_ratio)


def roll_inertia(diameter: ArrayLike, roll: RollProperties) -> FloatArray:
    """``J(d) = J_core + (π ρ w / 32)(d⁴ − d_core⁴)``, kg·m² (at the roll).

    Parameters
    ----------
    diameter : array_like
        Roll diameter, m (≥ the core).
    roll : RollProperties
        Core and web data.

    Examples
    --------
    >>> r = RollProperties(core_diameter=0.1, core_inertia=0.0, width=1.0, density=1000.0)
    >>> round(float(roll_inertia(0.3, r)), 6)   # m r²/2 - m_core r_core²/2 of the annulus
    0.785398
    """
    d = np.asarray(diameter, dtype=float)
    dc = roll.core_diameter
    if np.any(d < dc * (1 - 1e-12)):
        raise ParameterError("diameter", diameter, f">= the core diameter {dc:g} m")
    return np.asarray(roll.core_inertia + math.pi * roll.density * roll.width / 32.0
                      * (d**4 - dc**4), dtype=float)


def inertia_compensation_torque(diameter: ArrayLike, line_acceleration: ArrayLike,
                                roll: RollProperties) -> FloatArray:
    """``J(d) a / r / n_g``: motor torque that accelerates the roll with the line, N·m.

    (``a/r`` is the roll's angular acceleration when the surface follows the line; the slow
    ``dJ/dt`` term of a growing roll is negligible and left out, as vendors do.)

    Parameters
    ----------
    diameter : array_like
        Roll diameter, m.
    line_acceleration : array_like
        Line acceleration, m/s².
    roll : RollProperties
        Core and web data.
    """
    d = np.asarray(diameter, dtype=float)
    a = np.asarray(line_acceleration, dtype=float)
    return np.asarray(roll_inertia(d, roll) * a / (d / 2.0) / roll.gear_ratio, dtype=float)


def friction_torque(angular_speed: ArrayLike, *, coulomb: float = 0.0, viscous: float = 0.0,
                    smoothing: float = 0.1) -> FloatArray:
    """``τ_c · tanh(ω/ω_s) + B ω``: friction compensation torque, N·m.

    The tanh (width ``smoothing`` rad/s) replaces ``sign(ω)`` so the compensation does not
    chatter at standstill.

    Parameters
    ----------
    angular_speed : array_like
        Angular speed, rad/s.
    coulomb : float
        Coulomb friction torque τ_c, N·m.
    viscous : float
        Viscous coefficient B, N·m·s.
    smoothing : float
        ω_s, rad/s (> 0).
    """
    _non_negative("coulomb", coulomb)
    _non_negative("viscous", viscous)
    _positive("smoothing", smoothing)
    w = np.asarray(angular_speed, dtype=float)
    return np.asarray(coulomb * np.tanh(w / smoothing) + viscous * w, dtype=float)


def winder_torque(tension: ArrayLike, diameter: ArrayLike, line_acceleration: ArrayLike,
                  angular_speed: ArrayLike, roll: RollProperties, *, coulomb: float = 0.0,
                  viscous: float = 0.0, unwind: bool = False) -> FloatArray:
    """Motor torque feedforward: tension ``T r / n_g`` + inertia + friction, N·m.

    For an unwinder the tension term brakes (negative) while inertia and friction keep their
    signs.

    Parameters
    ----------
    tension : array_like
        Tension set point (after taper), N.
    diameter : array_like
        Roll diameter, m.
    line_acceleration : array_like
        Line acceleration, m/s².
    angular_speed : array_like
        Roll angular speed, rad/s (for friction).
    roll : RollProperties
        Core and web data.
    coulomb, viscous : float
        Friction (at the motor).
    unwind : bool
        True for an unwinder.

    Examples
    --------
    >>> r = RollProperties(core_diameter=0.1, core_inertia=0.0, width=1.0, density=1000.0)
    >>> round(float(winder_torque(100.0, 0.3, 0.0, 0.0, r)), 6)   # T d / 2
    15.0
    """
    t = np.asarray(tension, dtype=float)
    d = np.asarray(diameter, dtype=float)
    sign = -1.0 if unwind else 1.0
    tension_part = sign * t * d / 2.0 / roll.gear_ratio
    return np.asarray(tension_part + inertia_compensation_torque(d, line_acceleration, roll)
                      + friction_torque(angular_speed, coulomb=coulomb, viscous=viscous),
                      dtype=float)
