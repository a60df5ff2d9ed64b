"""The stick-slip friction keys of a line file (``[element]`` bearings, ``[element.dancer]``
guide, ``[element.actuator]`` seals and gearing); see ``docs/line-schema.md``.

Each friction has a kinetic level (``coulomb`` / ``coulomb_torque``, the old key's meaning),
an optional static level (``coulomb_static`` / ``coulomb_torque_static``, default: the kinetic
level, never below it), an optional ``stribeck_velocity`` and the ``stick_band`` tolerance of
:mod:`webtension.sim.friction` (default 1 µm/s, at most 1 mm/s: it is not a smoothing width).
"""

from __future__ import annotations

from typing import NamedTuple

from webtension.sim._schema_table import Table

__all__ = ["MAX_STICK_BAND", "DEFAULT_STICK_BAND", "FrictionKeys", "parse_friction"]

#: Default stick-band tolerance, m/s.
DEFAULT_STICK_BAND = 1.0e-6
#: Largest stick band accepted, m/s (a wider band would hold parts that should creep).
MAX_STICK_BAND = 1.0e-3


class FrictionKeys(NamedTuple):
    """Friction levels read from one table (SI).

    Parameters
    ----------
    kinetic : float
        Kinetic level (N or N·m).
    static : float or None
        Static level, None when not given.
    stribeck_velocity : float
        Stribeck velocity, m/s (0: none).
    stick_band : float
        Stick-band tolerance, m/s.
    """

    kinetic: float
    static: float | None
    stribeck_velocity: float
    stick_band: float


def parse_friction(t: Table, kinetic_key: str, *, torque: bool,
                   base: FrictionKeys | None = None) -> FrictionKeys:
    """Read ``<kinetic_key>``, ``<kinetic_key>_static``, ``stribeck_velocity`` and
    ``stick_band`` from ``t``, checked (file, line and key in every error).

    Parameters
    ----------
    t : Table
        The table.
    kinetic_key : str
        ``"coulomb"`` (a force, N) or ``"coulomb_torque"`` (N·m).
    torque : bool
        The levels are torques.
    base : FrictionKeys, optional
        Levels this table adds to (an actuator's seals on top of the dancer's guide).

    Returns
    -------
    FrictionKeys
        The levels; with ``base``, the sums (static levels default to the kinetic ones).

    Examples
    --------
    >>> from webtension.sim._schema_table import SourceMap
    >>> text = 'coulomb = "2 N"\\ncoulomb_static = "1 N"\\n'
    >>> t = Table({"coulomb": "2 N", "coulomb_static": "1 N"}, (), "dancer", "a.toml",
    ...           SourceMap(text))
    >>> try:
    ...     parse_friction(t, "coulomb", torque=False)
    ... except Exception as exc:
    ...     print(str(exc)[:60])
    a.toml:2 [dancer] coulomb_static: coulomb_static = '1 N' is
    """
    static_key = f"{kinetic_key}_static"
    unit = "N·m" if torque else "N"
    if torque:
        kinetic = t.unit_quantity(kinetic_key, "N*m", 0.0, minimum=0.0)
        static = (t.unit_quantity(static_key, "N*m", minimum=0.0) if t.has(static_key)
                  else None)
    else:
        kinetic = t.quantity(kinetic_key, "force", 0.0, minimum=0.0)
        static = t.optional_quantity(static_key, "force", minimum=0.0)
    if static is not None and static < kinetic:
        raise t.error(static_key, t.data[static_key], f">= {kinetic_key} = {kinetic:g} {unit} "
                      "(the static level is not below the kinetic one)")
    stribeck = t.quantity("stribeck_velocity", "speed", 0.0, minimum=0.0)
    if stribeck > 0.0 and (static is None or static == kinetic):
        raise t.error("stribeck_velocity", t.data["stribeck_velocity"],
                      f"given only with {static_key} > {kinetic_key} (the Stribeck curve "
                      "falls from the static to the kinetic level)")
    band = t.quantity("stick_band", "speed", DEFAULT_STICK_BAND, minimum=0.0, strict=True)
    if band > MAX_STICK_BAND:
        raise t.error("stick_band", t.data["stick_band"], f"<= {MAX_STICK_BAND * 1e3:g} mm/s "
                      "(a tolerance of the stick-slip model, not a smoothing width)")
    if base is None:
        return FrictionKeys(kinetic, static, stribeck, band)
    base_static = base.kinetic if base.static is None else base.static
    own_static = kinetic if static is None else static
    total_static = None if (base.static is None and static is None) else (base_static
                                                                          + own_static)
    return FrictionKeys(base.kinetic + kinetic, total_static,
                        stribeck if t.has("stribeck_velocity") else base.stribeck_velocity,
                        band if t.has("stick_band") else base.stick_band)
