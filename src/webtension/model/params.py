"""Typed, immutable parameters of a web line and its dancers.

All values are SI. Every constructor accepts plain numbers (SI) or strings with units
(``"56 fpm"``, ``"8.2 lbf"``, ``"2 mil"``); they are converted once, at construction, and
validated: a non-positive length, speed, stiffness, mass or modulus is a
:class:`~webtension.errors.ParameterError` that names the field and the value.

The symbols follow Dwivedula, Zhu & Pagilla (2006); see ``docs/paper-models.md``.

Examples
--------
>>> web = Web(modulus="4 GPa", width="6 in", thickness="2 mil")
>>> round(web.ea)
30968
>>> section = DancerSection(web=Web(ea=2.8e5), roller=Roller(radius=0.05, inertia=0.01),
...                         L1=1.0, L2=1.5, speed="200 fpm", tension="8.2 lbf")
>>> round(section.tau1, 4), round(section.K2)
(0.9843, 186667)
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

from webtension.errors import ParameterError
from webtension.units import to_si

__all__ = [
    "Web",
    "Roller",
    "OperatingPoint",
    "PassiveDancer",
    "Actuator",
    "DancerSection",
    "PHYSICAL_RANGES",
    "in_range",
    "positive",
    "non_negative",
]

#: The finite range every value of a dimension must lie in, SI: wide enough for any roll-to-roll
#: line (a 1 µm film to a 10 km web path, 1 mm/s to 100 m/s ≈ 20 000 fpm, forces and EA from
#: 1 mN to 10 GN), narrow
#: enough that the models' products and quotients stay far from overflow and underflow.
#: ``(lo, hi)``: ``positive`` values must lie in ``[lo, hi]``; ``non_negative`` ones in
#: ``[0, hi]`` (a tiny spring or damping is harmless; an absent one is 0).
PHYSICAL_RANGES: dict[str, tuple[float, float]] = {
    "length": (1e-6, 1e4),
    "speed": (1e-3, 100.0),
    "force": (1e-3, 1e10),
    "tension": (1e-3, 1e10),
    "mass": (1e-4, 1e5),
    "inertia": (1e-9, 1e5),
    "stiffness": (1e-3, 1e15),  # up to a "rigid" spring (a fixed roller in the limit)
    "damping": (1e-6, 1e8),
    "rotary_damping": (1e-9, 1e6),
    "pressure": (1e-3, 1e9),
    "modulus": (1e3, 1e13),
    "area": (1e-12, 1e2),
    "frequency": (1e-4, 1e6),
    "time": (1e-7, 1e7),
    "angle": (1e-6, 10.0),
    "force_per_width": (1e-3, 1e7),
    "dimensionless": (1e-12, 1e12),
}


def _unit(dimension: str) -> str:
    from webtension.units import SI_UNITS

    return SI_UNITS.get(dimension, "") or "(no unit)"


def in_range(name: str, value: Any, dimension: str, source: str | None = None, *,
             lo: float | None = None, hi: float | None = None, zero: bool = False) -> float:
    """Convert ``value`` to SI and check it lies in a finite physical range.

    Parameters
    ----------
    name : str
        Field name for the error message.
    value : float or str
        Plain number (SI) or a string with a unit.
    dimension : str
        A key of :data:`webtension.units.SI_UNITS`; its :data:`PHYSICAL_RANGES` entry is the
        default range.
    source : str, optional
        Where the value came from (file and line).
    lo, hi : float, optional
        A narrower (or different) range for this field, SI.
    zero : bool
        Whether exactly 0 is allowed too (a spring or a damping that may be absent).

    Returns
    -------
    float
        The value in SI.

    Raises
    ------
    webtension.errors.ParameterError
        Naming the field, the value and the range with its unit.

    Examples
    --------
    >>> in_range("speed", "200 fpm", "speed")
    1.016
    >>> in_range("speed", 1e300, "speed")
    Traceback (most recent call last):
    ...
    webtension.errors.ParameterError: speed = 1e+300 is not allowed: must be in [0.001, 100] m/s
    """
    number = to_si(value, dimension, name, source)
    low, high = PHYSICAL_RANGES.get(dimension, (0.0, math.inf))
    low = low if lo is None else lo
    high = high if hi is None else hi
    if zero and number == 0:
        return 0.0
    if not low <= number <= high:
        allowed = f"in [{low:g}, {high:g}] {_unit(dimension)}"
        if zero:
            allowed = f"0 or {allowed}"
        raise ParameterError(name, value, allowed, source)
    return number


def positive(name: str, value: Any, dimension: str, source: str | None = None) -> float:
    """Convert ``value`` to SI and check that it is strictly positive.

    Parameters
    ----------
    name : str
        Field name for the error message.
    value : float or str
        Plain number (SI) or a string with a unit.
    dimension : str
        A key of :data:`webtension.units.SI_UNITS`.
    source : str, optional
        Where the value came from (file and line).

    Returns
    -------
    float
        The value in SI, also checked against :data:`PHYSICAL_RANGES`.

    Examples
    --------
    >>> positive("L1", "36 in", "length")
    0.9144
    """
    number = to_si(value, dimension, name, source)
    if not number > 0:
        raise ParameterError(name, value, f"> 0 (a {dimension} in SI or with a unit)", source)
    return in_range(name, number, dimension, source)


def non_negative(name: str, value: Any, dimension: str, source: str | None = None) -> float:
    """Convert ``value`` to SI and check that it is zero or positive.

    Parameters
    ----------
    name : str
        Field name for the error message.
    value : float or str
        Plain number (SI) or a string with a unit.
    dimension : str
        A key of :data:`webtension.units.SI_UNITS`.
    source : str, optional
        Where the value came from (file and line).

    Returns
    -------
    float
        The value in SI, 0 or within :data:`PHYSICAL_RANGES`.
    """
    number = to_si(value, dimension, name, source)
    if number < 0:
        raise ParameterError(name, value, f">= 0 (a {dimension} in SI or with a unit)", source)
    return in_range(name, number, dimension, source, lo=0.0)


def _set(obj: Any, name: str, value: float) -> None:
    object.__setattr__(obj, name, value)


@dataclass(frozen=True)
class Web:
    """The web material.

    Give either ``ea`` (N) directly, or ``modulus`` (Pa) with ``width`` and ``thickness`` (m).

    Parameters
    ----------
    ea : float, optional
        Axial stiffness E·A, N.
    modulus, width, thickness : float, optional
        Young's modulus (Pa), web width (m) and thickness (m); EA = E·width·thickness.
    viscous_damping : float
        Visco-elastic damping coefficient of the material (Pa·s, Kelvin–Voigt: stress
        σ = E ε + η_v dε/dt), default 0 (elastic web).
    """

    ea: float | None = None
    modulus: float | None = None
    width: float | None = None
    thickness: float | None = None
    viscous_damping: float = 0.0

    def __post_init__(self) -> None:
        material = (self.modulus, self.width, self.thickness)
        if self.ea is None:
            if any(v is None for v in material):
                raise ParameterError("web", None, "either ea, or all of modulus, width, thickness")
            _set(self, "modulus", positive("modulus", self.modulus, "modulus"))
            _set(self, "width", positive("width", self.width, "length"))
            _set(self, "thickness", positive("thickness", self.thickness, "length"))
            _set(self, "ea", self.modulus * self.width * self.thickness)  # type: ignore[operator]
        else:
            _set(self, "ea", positive("ea", self.ea, "force"))
            for name, dim in (("modulus", "modulus"), ("width", "length"),
                              ("thickness", "length")):
                if getattr(self, name) is not None:
                    _set(self, name, positive(name, getattr(self, name), dim))
            if all(v is not None for v in (self.modulus, self.width, self.thickness)):
                implied = self.modulus * self.width * self.thickness  # type: ignore[operator]
                if not math.isclose(implied, self.ea, rel_tol=1e-6):
                    raise ParameterError("ea", self.ea, f"equal to modulus*width*thickness "
                                         f"= {implied:.6g} N when all are given")
        _set(self, "viscous_damping",
             non_negative("viscous_damping", self.viscous_damping, "dimensionless"))

    @property
    def EA(self) -> float:  # noqa: N802 - the paper's symbol
        """Axial stiffness E·A, N."""
        assert self.ea is not None
        return self.ea

    @property
    def area(self) -> float | None:
        """Cross-section width·thickness, m², when known."""
        if self.width is None or self.thickness is None:
            return None
        return self.width * self.thickness


@dataclass(frozen=True)
class Roller:
    """A roller.

    Parameters
    ----------
    radius : float
        Radius R, m.
    inertia : float
        Polar moment of inertia J, kg·m².
    bearing_friction : float
        Viscous bearing friction B_f, N·m·s (default 0).
    """

    radius: float
    inertia: float
    bearing_friction: float = 0.0

    def __post_init__(self) -> None:
        _set(self, "radius", positive("radius", self.radius, "length"))
        _set(self, "inertia", positive("inertia", self.inertia, "inertia"))
        _set(self, "bearing_friction",
             non_negative("bearing_friction", self.bearing_friction, "rotary_damping"))

    @property
    def beta(self) -> float:
        """β = J/R², the roller inertia seen at the web, kg."""
        return self.inertia / self.radius**2

    @property
    def gamma(self) -> float:
        """γ = B_f/R², the bearing friction seen at the web, N·s/m."""
        return self.bearing_friction / self.radius**2


@dataclass(frozen=True)
class OperatingPoint:
    """The operating point of a line.

    Parameters
    ----------
    speed : float
        Reference web speed v_r, m/s.
    tension : float
        Reference tension t_r, N.
    """

    speed: float
    tension: float

    def __post_init__(self) -> None:
        _set(self, "speed", positive("speed", self.speed, "speed"))
        _set(self, "tension", positive("tension", self.tension, "tension"))


@dataclass(frozen=True)
class PassiveDancer:
    """A passive dancer.

    Parameters
    ----------
    mass : float
        Moving mass M, kg.
    spring : float
        Spring constant k, N/m (may be 0: the inertia-compensated dancer of eq. 23).
    damping : float
        Viscous damping b, N·s/m (may be 0).
    """

    mass: float
    spring: float
    damping: float

    def __post_init__(self) -> None:
        _set(self, "mass", positive("mass", self.mass, "mass"))
        _set(self, "spring", non_negative("spring", self.spring, "stiffness"))
        _set(self, "damping", non_negative("damping", self.damping, "damping"))


@dataclass(frozen=True)
class Actuator:
    """An active dancer's actuator, seen from the dancer roller.

    Parameters
    ----------
    bandwidth_hz : float
        Closed inner-loop (position) bandwidth, Hz.
    stroke : float
        Total travel, m (the dancer moves within ±stroke/2 of its centre).
    max_velocity : float
        Velocity limit, m/s.
    max_force : float
        Force limit, N.
    """

    bandwidth_hz: float
    stroke: float
    max_velocity: float = math.inf
    max_force: float = math.inf

    def __post_init__(self) -> None:
        _set(self, "bandwidth_hz", positive("bandwidth_hz", self.bandwidth_hz, "frequency"))
        _set(self, "stroke", positive("stroke", self.stroke, "length"))
        # An unlimited actuator (the default) is allowed: inf means "no limit".
        for name, dim in (("max_velocity", "speed"), ("max_force", "force")):
            value = getattr(self, name)
            if not (isinstance(value, float) and value == math.inf):
                # a limit far above any need is allowed (1e15): "practically unlimited"
                _set(self, name, in_range(name, value, dim, hi=1e15))


@dataclass(frozen=True)
class DancerSection:
    """The paper's three-roller subsystem: roller 0, dancer roller 1, roller 2; spans 1 and 2.

    Span 0 (tension T0) upstream and span 3 (tension T3) downstream are inputs. All three rollers
    are equal (``roller``).

    Parameters
    ----------
    web : Web
        The web material.
    roller : Roller
        Each of the three rollers (the paper takes them equal).
    L1, L2 : float
        Span lengths upstream and downstream of the dancer roller, m.
    speed : float
        Reference web speed v_r, m/s.
    tension : float
        Reference tension t_r, N (default 1; the linear models do not depend on it).
    dancer : PassiveDancer, optional
        The passive dancer's M, k, b, when there is one.
    actuator : Actuator, optional
        The active dancer's actuator, when there is one.

    Derived quantities use the paper's symbols: β, γ, a = EA/v_r, τ_i = L_i/v_r, η = β/a,
    K_i = EA/L_i, λ1 = 1/τ1, δ = 1/τ2 − 1/τ1.
    """

    web: Web
    roller: Roller
    L1: float
    L2: float
    speed: float
    tension: float = 1.0
    dancer: PassiveDancer | None = None
    actuator: Actuator | None = None

    def __post_init__(self) -> None:
        _set(self, "L1", positive("L1", self.L1, "length"))
        _set(self, "L2", positive("L2", self.L2, "length"))
        _set(self, "speed", positive("speed", self.speed, "speed"))
        _set(self, "tension", positive("tension", self.tension, "tension"))

    def replace(self, **changes: Any) -> DancerSection:
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    @property
    def EA(self) -> float:  # noqa: N802
        return self.web.EA

    @property
    def beta(self) -> float:
        return self.roller.beta

    @property
    def gamma(self) -> float:
        return self.roller.gamma

    @property
    def a(self) -> float:
        """a = EA / v_r, N·s/m."""
        return self.web.EA / self.speed

    @property
    def tau1(self) -> float:
        return self.L1 / self.speed

    @property
    def tau2(self) -> float:
        return self.L2 / self.speed

    @property
    def time_scale_s(self) -> float:
        """The section's time scale for the settling rule: ``max(τ1, τ2)``, s."""
        return max(self.L1, self.L2) / self.speed

    @property
    def eta(self) -> float:
        """η = β / a, s."""
        return self.beta / self.a

    @property
    def K1(self) -> float:  # noqa: N802
        return self.web.EA / self.L1

    @property
    def K2(self) -> float:  # noqa: N802
        return self.web.EA / self.L2

    @property
    def lambda1(self) -> float:
        return 1.0 / self.tau1

    @property
    def delta(self) -> float:
        return 1.0 / self.tau2 - 1.0 / self.tau1
