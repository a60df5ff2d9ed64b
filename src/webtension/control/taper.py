"""Taper tension: the winding-tension set point as a function of roll diameter.

A roll wound at constant tension crushes its inner layers (and telescopes), so winders reduce
the tension as the roll grows. The three forms drive vendors offer, with ``d0`` the core
diameter, ``T0`` the tension at the core and ``k`` the taper (0 = none, 1 = full):

- **linear**: ``T(d) = T0 [1 − k (d − d0)/(d_max − d0)]`` — at full roll the tension has
  dropped by the fraction ``k``;
- **hyperbolic**: ``T(d) = T0 [1 − k (1 − d0/d)] = T0 [1 − k (d − d0)/d]`` — with ``k = 1`` the
  tension is ``T0 d0/d`` and the winding *torque* ``T d/2`` is constant (constant-torque
  winding); smaller ``k`` blends toward constant tension;
- **profile**: a table of (diameter, tension) points, linearly interpolated and held constant
  beyond its ends.

Examples
--------
>>> spec = TaperSpec(kind="hyperbolic", reference=100.0, core_diameter=0.1, taper=1.0)
>>> [round(float(t), 6) for t in taper_tension([0.1, 0.2, 0.4], spec)]
[100.0, 50.0, 25.0]
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from webtension.core.types import FloatArray
from webtension.errors import ParameterError
from webtension.units import to_si

__all__ = ["TAPER_KINDS", "TaperSpec", "taper_tension"]

TAPER_KINDS = ("linear", "hyperbolic", "profile")


@dataclass(frozen=True, kw_only=True)
class TaperSpec:
    """A taper-tension law.

    Parameters
    ----------
    kind : str
        ``"linear"``, ``"hyperbolic"`` or ``"profile"``.
    reference : float or str
        Tension at the core T0, N (for ``"profile"``: unused, may be 0).
    core_diameter : float or str
        d0, m.
    taper : float
        k in [0, 1].
    max_diameter : float or str, optional
        Full-roll diameter, m (required for ``"linear"``).
    profile : sequence of (float, float), optional
        (diameter m, tension N) points, diameters increasing (``"profile"`` only).
    """

    kind: str
    reference: float | str = 0.0
    core_diameter: float | str = 0.0
    taper: float = 0.0
    max_diameter: float | str | None = None
    profile: Sequence[tuple[float, float]] | None = None

    def __post_init__(self) -> None:
        if self.kind not in TAPER_KINDS:
            raise ParameterError("kind", self.kind, "one of " + ", ".join(TAPER_KINDS))
        if self.kind == "profile":
            if not self.profile or len(self.profile) < 2:
                raise ParameterError("profile", self.profile,
                                     "at least two (diameter, tension) points")
            pts = np.asarray(self.profile, dtype=float)
            if pts.ndim != 2 or pts.shape[1] != 2 or not np.all(np.isfinite(pts)):
                raise ParameterError("profile", self.profile, "(diameter, tension) pairs")
            if np.any(np.diff(pts[:, 0]) <= 0) or np.any(pts[:, 0] <= 0):
                raise ParameterError("profile", self.profile,
                                     "diameters > 0 and strictly increasing")
            if np.any(pts[:, 1] < 0):
                raise ParameterError("profile", self.profile, "tensions >= 0")
            return
        object.__setattr__(self, "reference", to_si(self.reference, "tension", "reference"))
        object.__setattr__(self, "core_diameter",
                           to_si(self.core_diameter, "length", "core_diameter"))
        if not float(self.reference) > 0:
            raise ParameterError("reference", self.reference, "> 0 N")
        if not float(self.core_diameter) > 0:
            raise ParameterError("core_diameter", self.core_diameter, "> 0 m")
        if not (isinstance(self.taper, int | float) and 0.0 <= self.taper <= 1.0):
            raise ParameterError("taper", self.taper, "a fraction in [0, 1]")
        if self.kind == "linear":
            if self.max_diameter is None:
                raise ParameterError("max_diameter", None, "the full-roll diameter (linear "
                                     "taper)")
            dmax = to_si(self.max_diameter, "length", "max_diameter")
            if not dmax > float(self.core_diameter):
                raise ParameterError("max_diameter", self.max_diameter,
                                     f"> core_diameter = {self.core_diameter:g} m")
            object.__setattr__(self, "max_diameter", dmax)


def taper_tension(diameter: ArrayLike, spec: TaperSpec) -> FloatArray:
    """The tension set point at ``diameter`` (m), N.

    Diameters below the core are treated as the core (and, for ``"linear"``, above the full
    roll as the full roll).

    Parameters
    ----------
    diameter : array_like
        Roll diameter, m.
    spec : TaperSpec
        The law.

    Examples
    --------
    >>> lin = TaperSpec(kind="linear", reference=80.0, core_diameter=0.1, max_diameter=0.5,
    ...                 taper=0.25)
    >>> [round(float(t), 6) for t in taper_tension([0.1, 0.3, 0.5], lin)]
    [80.0, 70.0, 60.0]
    >>> prof = TaperSpec(kind="profile", profile=[(0.1, 50.0), (0.3, 40.0), (0.6, 40.0)])
    >>> [round(float(t), 6) for t in taper_tension([0.05, 0.2, 1.0], prof)]
    [50.0, 45.0, 40.0]
    """
    d = np.asarray(diameter, dtype=float)
    if np.any(~np.isfinite(d)) or np.any(d <= 0):
        raise ParameterError("diameter", diameter, "finite diameters > 0 m")
    if spec.kind == "profile":
        assert spec.profile is not None
        pts = np.asarray(spec.profile, dtype=float)
        return np.asarray(np.interp(d, pts[:, 0], pts[:, 1]), dtype=float)
    t0 = float(spec.reference)
    d0 = float(spec.core_diameter)
    k = float(spec.taper)
    dc = np.maximum(d, d0)
    if spec.kind == "linear":
        dmax = float(spec.max_diameter)  # type: ignore[arg-type]
        dc = np.minimum(dc, dmax)
        return np.asarray(t0 * (1.0 - k * (dc - d0) / (dmax - d0)), dtype=float)
    return np.asarray(t0 * (1.0 - k * (1.0 - d0 / dc)), dtype=float)
