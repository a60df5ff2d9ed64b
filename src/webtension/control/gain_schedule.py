"""Gain scheduling with roll diameter and inertia (the vendors' "Kp adaptation").

A winder loop whose gains are fixed is tuned at one diameter: it is sluggish at the core and
oscillates at full roll, or the reverse. The usual cures, all a *scale* ``s(d)`` applied to
gains tuned at a reference diameter ``d_ref``:

- ``"linear"``: the scale goes linearly from ``scale_core`` at the core to ``scale_full`` at the
  full roll (Siemens/ABB "adaptation between two diameters");
- ``"inertia"``: ``s = J(d)/J(d_ref)`` — for a loop on the roll's angular speed, the plant is
  ``1/(J s)`` and this keeps the crossover frequency constant;
- ``"inertia_per_radius"``: ``s = (J(d)/r) / (J(d_ref)/r_ref)`` — for a loop on the *web*
  speed ``v = r ω`` (torque → web speed ``r/(J s)``), the same idea;
- ``"table"``: (diameter, scale) points, linearly interpolated.

Examples
--------
>>> from webtension.control.diameter import RollProperties
>>> roll = RollProperties(core_diameter=0.1, core_inertia=0.01, width=1.0, density=1000.0)
>>> sched = GainSchedule(kind="inertia", roll=roll, reference_diameter=0.1)
>>> round(float(sched.scale(0.1)), 6)
1.0
>>> sched.gains({"kp": 2.0, "ki": 1.0}, 0.1)
{'kp': 2.0, 'ki': 1.0}
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from webtension.control.diameter import RollProperties, roll_inertia
from webtension.core.types import FloatArray
from webtension.errors import ParameterError

__all__ = ["SCHEDULE_KINDS", "GainSchedule"]

SCHEDULE_KINDS = ("linear", "inertia", "inertia_per_radius", "table")


@dataclass(frozen=True, kw_only=True)
class GainSchedule:
    """A gain scale as a function of roll diameter.

    Parameters
    ----------
    kind : str
        ``"linear"``, ``"inertia"``, ``"inertia_per_radius"`` or ``"table"``.
    roll : RollProperties, optional
        Roll data (``"inertia"`` kinds; also gives the core for ``"linear"``).
    reference_diameter : float, optional
        Diameter at which the gains were tuned, m (``"inertia"`` kinds).
    max_diameter : float, optional
        Full-roll diameter, m (``"linear"``).
    scale_core, scale_full : float
        Scales at the core and at the full roll (``"linear"``).
    table : sequence of (float, float), optional
        (diameter m, scale) points with increasing diameters (``"table"``).
    """

    kind: str
    roll: RollProperties | None = None
    reference_diameter: float | None = None
    max_diameter: float | None = None
    scale_core: float = 1.0
    scale_full: float = 1.0
    table: Sequence[tuple[float, float]] | None = None

    def __post_init__(self) -> None:
        if self.kind not in SCHEDULE_KINDS:
            raise ParameterError("kind", self.kind, "one of " + ", ".join(SCHEDULE_KINDS))
        if self.kind in ("inertia", "inertia_per_radius"):
            if self.roll is None:
                raise ParameterError("roll", None, f"RollProperties ({self.kind} schedule)")
            ref = self.reference_diameter
            if ref is None or not (math.isfinite(ref) and ref >= self.roll.core_diameter):
                raise ParameterError("reference_diameter", ref,
                                     f">= the core diameter {self.roll.core_diameter:g} m")
        elif self.kind == "linear":
            if self.roll is None or self.max_diameter is None:
                raise ParameterError("roll/max_diameter", (self.roll, self.max_diameter),
                                     "both given (linear schedule between core and full roll)")
            if not self.max_diameter > self.roll.core_diameter:
                raise ParameterError("max_diameter", self.max_diameter,
                                     f"> core diameter {self.roll.core_diameter:g} m")
            for name in ("scale_core", "scale_full"):
                value = getattr(self, name)
                if not (math.isfinite(value) and value > 0):
                    raise ParameterError(name, value, "> 0")
        else:
            pts = np.asarray(self.table if self.table is not None else [], dtype=float)
            if pts.ndim != 2 or pts.shape[0] < 2 or pts.shape[1] != 2:
                raise ParameterError("table", self.table, "at least two (diameter, scale) points")
            if np.any(np.diff(pts[:, 0]) <= 0) or np.any(pts[:, 1] <= 0) \
                    or not np.all(np.isfinite(pts)):
                raise ParameterError("table", self.table,
                                     "increasing diameters and finite scales > 0")

    def scale(self, diameter: ArrayLike) -> FloatArray:
        """The gain scale at ``diameter`` (m).

        Parameters
        ----------
        diameter : array_like
            Roll diameter, m.
        """
        d = np.asarray(diameter, dtype=float)
        if np.any(~np.isfinite(d)) or np.any(d <= 0):
            raise ParameterError("diameter", diameter, "finite diameters > 0 m")
        if self.kind == "table":
            pts = np.asarray(self.table, dtype=float)
            return np.asarray(np.interp(d, pts[:, 0], pts[:, 1]), dtype=float)
        assert self.roll is not None
        core = self.roll.core_diameter
        dc = np.maximum(d, core)
        if self.kind == "linear":
            assert self.max_diameter is not None
            frac = np.clip((dc - core) / (self.max_diameter - core), 0.0, 1.0)
            return np.asarray(self.scale_core + frac * (self.scale_full - self.scale_core),
                              dtype=float)
        ref = float(self.reference_diameter)  # type: ignore[arg-type]
        ratio = roll_inertia(dc, self.roll) / float(roll_inertia(ref, self.roll))
        if self.kind == "inertia_per_radius":
            ratio = ratio * ref / dc
        return np.asarray(ratio, dtype=float)

    def gains(self, base: Mapping[str, float], diameter: float) -> dict[str, float]:
        """``base`` gains multiplied by the scale at ``diameter``.

        Parameters
        ----------
        base : mapping of str to float
            Gains tuned at the reference diameter (e.g. ``{"kp": .., "ki": ..}``).
        diameter : float
            Current diameter, m.
        """
        s = float(self.scale(diameter))
        return {name: float(value) * s for name, value in base.items()}
