"""Dancer loading: cylinder air pressure ↔ web tension, for linear and pivoted dancers.

Statics of a dancer at rest in its working position (validation case 2 of the field notes):

- **Cylinders**: ``F_cyl = n · p · A`` with ``A = π bore² / 4`` and ``p`` the gauge pressure.
- **Pivoted arm**: moments about the pivot, with the cylinder force acting perpendicular to the
  arm at ``cylinder_arm`` and the web resultant acting perpendicular to the arm at ``roll_arm``:
  the cylinder force seen at the roll is ``F_cyl · cylinder_arm / roll_arm``. A linear dancer
  (both arms omitted) has ratio 1.
- **Web**: a web of tension T wrapping the roller by the angle θ pulls on it with the resultant
  ``2 T sin(θ / 2)`` along the bisector of the wrap (2 T for the usual 180° wrap).
- **Weight** ``W`` of the moving parts, given as the equivalent weight at the roll (N). Only its
  component along the roll's travel counts: all of it for a vertical linear dancer (and for a
  horizontal arm), ``W · cos(arm_angle)`` for an arm at ``arm_angle`` from the horizontal.

Sign convention (``weight_sense``):

- ``"adds"`` (default): the dancer hangs in a loop of web and the cylinder pulls (or pushes) the
  roll into the loop — gravity acts in the same direction as the cylinder and adds to the load,
  ``2 T sin(θ/2) = F_cyl · ratio + W_eff``;
- ``"opposes"``: the cylinder pushes the roll up against a web running over it — gravity works
  against the cylinder, ``2 T sin(θ/2) = F_cyl · ratio − W_eff``.

The inverse, :func:`pressure_for_tension`, solves the same balance for ``p``; a tension that
needs a negative gauge pressure (the weight alone loads the web more) is a
:class:`~webtension.errors.ParameterError` that says so.

Examples
--------
The OSU platform's Bellofram cylinder (bore 5.84 cm), 180° wrap, 36.5 N reference tension:

>>> loading = DancerLoading(bore="5.84 cm")
>>> round(pressure_for_tension(loading, 36.5))
27253
>>> round(tension_for_pressure(loading, "27.2526 kPa"), 2)
36.5
>>> arm = DancerLoading(bore=0.04, cylinders=2, cylinder_arm=0.1, roll_arm=0.3,
...                     wrap_angle_deg=120.0, dancer_weight=20.0, arm_angle_deg=30.0)
>>> round(tension_for_pressure(arm, "2 bar"), 2)
106.74
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

from webtension.errors import ParameterError
from webtension.model.params import PHYSICAL_RANGES, non_negative, positive
from webtension.units import to_si

__all__ = ["DancerLoading", "tension_for_pressure", "pressure_for_tension"]

WeightSense = Literal["adds", "opposes"]


def _set(obj: Any, name: str, value: Any) -> None:
    object.__setattr__(obj, name, value)


@dataclass(frozen=True)
class DancerLoading:
    """Geometry of a loaded dancer (SI; unit strings accepted and converted).

    Parameters
    ----------
    bore : float or str
        Cylinder bore (piston diameter), m.
    cylinders : int
        Number of identical cylinders acting together (default 1).
    cylinder_arm, roll_arm : float or str, optional
        Distances from the pivot to the cylinder's attachment and to the roll's axis, m. Give
        both for a pivoted dancer, neither for a linear dancer.
    wrap_angle_deg : float
        Angle by which the web wraps the dancer roll, degrees, in (0, 360] (default 180).
    dancer_weight : float or str
        Weight of the moving parts, as the equivalent weight at the roll, N (default 0).
    arm_angle_deg : float
        Pivoted arm: angle of the arm from the horizontal, degrees, in [-90, 90] (default 0);
        the weight's moment scales with its cosine. Must be 0 for a linear dancer.
    weight_sense : {"adds", "opposes"}
        Whether gravity loads the web together with the cylinder or against it (module doc).
    """

    bore: float
    cylinders: int = 1
    cylinder_arm: float | None = None
    roll_arm: float | None = None
    wrap_angle_deg: float = 180.0
    dancer_weight: float = 0.0
    arm_angle_deg: float = 0.0
    weight_sense: WeightSense = "adds"

    def __post_init__(self) -> None:
        _set(self, "bore", positive("bore", self.bore, "length"))
        if isinstance(self.cylinders, bool) or not isinstance(self.cylinders, int) \
                or self.cylinders < 1:
            raise ParameterError("cylinders", self.cylinders, "an integer >= 1")
        if (self.cylinder_arm is None) != (self.roll_arm is None):
            raise ParameterError("cylinder_arm/roll_arm", (self.cylinder_arm, self.roll_arm),
                                 "both given (pivoted dancer) or both omitted (linear dancer)")
        if self.cylinder_arm is not None:
            _set(self, "cylinder_arm", positive("cylinder_arm", self.cylinder_arm, "length"))
            _set(self, "roll_arm", positive("roll_arm", self.roll_arm, "length"))
        wrap = to_si(self.wrap_angle_deg, "dimensionless", "wrap_angle_deg")
        if not 0.0 < wrap <= 360.0:
            raise ParameterError("wrap_angle_deg", self.wrap_angle_deg, "in (0, 360] degrees")
        _set(self, "wrap_angle_deg", wrap)
        _set(self, "dancer_weight", non_negative("dancer_weight", self.dancer_weight, "force"))
        angle = to_si(self.arm_angle_deg, "dimensionless", "arm_angle_deg")
        if not -90.0 <= angle <= 90.0:
            raise ParameterError("arm_angle_deg", self.arm_angle_deg, "in [-90, 90] degrees")
        if angle != 0.0 and self.cylinder_arm is None:
            raise ParameterError("arm_angle_deg", self.arm_angle_deg,
                                 "0 for a linear dancer (an arm angle needs --cylinder-arm and "
                                 "--roll-arm)")
        _set(self, "arm_angle_deg", angle)
        if self.weight_sense not in ("adds", "opposes"):
            raise ParameterError("weight_sense", self.weight_sense, "'adds' or 'opposes'")
        if math.sin(math.radians(wrap) / 2.0) < 1e-9:
            raise ParameterError("wrap_angle_deg", self.wrap_angle_deg,
                                 "an angle whose resultant 2 sin(θ/2) is not zero")

    @property
    def piston_area(self) -> float:
        """Area of one piston, m²."""
        return math.pi * self.bore**2 / 4.0

    @property
    def lever_ratio(self) -> float:
        """cylinder_arm / roll_arm (1 for a linear dancer)."""
        if self.cylinder_arm is None or self.roll_arm is None:
            return 1.0
        return self.cylinder_arm / self.roll_arm

    @property
    def wrap_factor(self) -> float:
        """Web resultant on the roll per unit tension, 2 sin(θ/2)."""
        return 2.0 * math.sin(math.radians(self.wrap_angle_deg) / 2.0)

    @property
    def weight_at_roll(self) -> float:
        """Signed weight component along the roll's travel, N (+ loads the web)."""
        sign = 1.0 if self.weight_sense == "adds" else -1.0
        return sign * self.dancer_weight * math.cos(math.radians(self.arm_angle_deg))

    @property
    def newtons_per_pascal(self) -> float:
        """Force at the roll per pascal of gauge pressure, N/Pa (n · A · lever ratio)."""
        return self.cylinders * self.piston_area * self.lever_ratio


def tension_for_pressure(loading: DancerLoading, pressure: Any) -> float:
    """Web tension (N) held by the dancer at the gauge ``pressure`` (Pa or a unit string).

    Parameters
    ----------
    loading : DancerLoading
        The dancer's geometry.
    pressure : float or str
        Gauge pressure, Pa (``"2 bar"``, ``"40 psi"`` accepted), >= 0.

    Returns
    -------
    float
        ``(n p A · cylinder_arm / roll_arm ± W_eff) / (2 sin(θ/2))``.
    """
    p = non_negative("pressure", pressure, "pressure")
    load = p * loading.newtons_per_pascal + loading.weight_at_roll
    if load <= 0:
        raise ParameterError("pressure", pressure,
                             f"a pressure whose cylinder force exceeds the opposing weight "
                             f"({-loading.weight_at_roll:.4g} N at the roll), i.e. > "
                             f"{-loading.weight_at_roll / loading.newtons_per_pascal:.6g} Pa")
    return load / loading.wrap_factor


def pressure_for_tension(loading: DancerLoading, tension: Any) -> float:
    """Gauge pressure (Pa) that holds the web at ``tension`` (N or a unit string).

    Parameters
    ----------
    loading : DancerLoading
        The dancer's geometry.
    tension : float or str
        Reference web tension, N (``"8.2 lbf"`` accepted), > 0.

    Returns
    -------
    float
        ``(2 T sin(θ/2) ∓ W_eff) / (n A · cylinder_arm / roll_arm)``.
    """
    t = positive("tension", tension, "tension")
    p = (t * loading.wrap_factor - loading.weight_at_roll) / loading.newtons_per_pascal
    if p < 0:
        raise ParameterError("tension", tension,
                             f">= {loading.weight_at_roll / loading.wrap_factor:.6g} N: below "
                             f"that the dancer's weight alone over-loads the web (a counter-"
                             f"weight or the 'opposes' arrangement is needed)")
    p_max = PHYSICAL_RANGES["pressure"][1]
    if p > p_max:
        # The inverse (tension_for_pressure) refuses such a pressure: so must this direction.
        t_max = (p_max * loading.newtons_per_pascal + loading.weight_at_roll) / \
            loading.wrap_factor
        raise ParameterError("tension", tension,
                             f"<= {t_max:.6g} N for this dancer: above that it needs more than "
                             f"{p_max:g} Pa (a larger bore, more cylinders or a longer "
                             f"cylinder arm)")
    return p
