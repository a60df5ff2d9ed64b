"""Units at the edges: accept ``"56 fpm"``, ``"8.2 lbf"``, ``"2 mil"``, ``"40 psi"``, return SI.

Internally everything is SI. A plain number is taken as SI already. A string is parsed by pint
and converted to the SI unit of the expected dimension; a string with a wrong dimension is a
:class:`~webtension.errors.ParameterError` naming the field.
"""

from __future__ import annotations

import math
import re
from functools import lru_cache
from typing import Any

from webtension.errors import ParameterError

#: SI unit of each dimension a parameter can have, as pint spells it.
SI_UNITS: dict[str, str] = {
    "length": "m",
    "speed": "m/s",
    "force": "N",
    "tension": "N",
    "mass": "kg",
    "inertia": "kg*m**2",
    "stiffness": "N/m",
    "damping": "N*s/m",
    "rotary_damping": "N*m*s",
    "pressure": "Pa",
    "modulus": "Pa",
    "area": "m**2",
    "frequency": "Hz",
    "time": "s",
    "angle": "rad",
    "force_per_width": "N/m",
    "dimensionless": "",
}


@lru_cache(maxsize=1)
def registry() -> Any:
    """The shared pint registry, with the web-handling units ``fpm`` and ``pli`` added."""
    import pint

    ureg: Any = pint.UnitRegistry()
    ureg.define("fpm = foot / minute")
    ureg.define("mpm = meter / minute")
    ureg.define("pli = pound_force / inch")
    return ureg


def to_si(value: Any, dimension: str, field: str, source: str | None = None) -> float:
    """Convert ``value`` to a float in the SI unit of ``dimension``.

    Parameters
    ----------
    value : float, int or str
        A plain number (already SI) or a string with a unit such as ``"56 fpm"``.
    dimension : str
        A key of :data:`SI_UNITS`.
    field : str
        The parameter's name, used in error messages.
    source : str, optional
        Where the value came from (file and line), used in error messages.

    Returns
    -------
    float
        The value in SI units.

    Examples
    --------
    >>> round(to_si("56 fpm", "speed", "speed"), 4)
    0.2845
    >>> round(to_si("8.2 lbf", "force", "tension"), 3)
    36.475
    >>> to_si("2 mil", "length", "thickness")
    5.08e-05
    >>> to_si(3, "length", "L1")
    3.0
    """
    if dimension not in SI_UNITS:
        raise ValueError(f"unknown dimension {dimension!r}")
    if isinstance(value, bool):
        raise ParameterError(field, value, f"a number or a quantity in {_hint(dimension)}", source)
    if isinstance(value, int | float):
        result = float(value)
    elif isinstance(value, str):
        result = _parse(value, dimension, field, source)
    else:
        raise ParameterError(field, value, f"a number or a quantity in {_hint(dimension)}", source)
    if not math.isfinite(result):
        raise ParameterError(field, value, "a finite number", source)
    return result


def _hint(dimension: str) -> str:
    unit = SI_UNITS[dimension]
    return f"{dimension} (SI unit {unit or '1'})"


def _parse(text: str, dimension: str, field: str, source: str | None) -> float:
    import pint

    ureg = registry()
    # In web handling "mil" is a thousandth of an inch (film thickness), never pint's angle.
    text_si = re.sub(r"\bmils?\b", "thou", text.strip())
    try:
        quantity = ureg.Quantity(text_si)
    except (pint.errors.UndefinedUnitError, pint.errors.DefinitionSyntaxError, ValueError,
            AttributeError, TypeError, SyntaxError, AssertionError) as exc:
        raise ParameterError(field, text, f"a number or a quantity in {_hint(dimension)}"
                             f" ({exc})", source) from None
    target = SI_UNITS[dimension]
    if not isinstance(quantity, ureg.Quantity):  # a bare number in a string
        return float(quantity)
    if quantity.unitless:  # "3" with no unit: SI already
        return float(quantity.magnitude)
    try:
        return float(quantity.to(target or "dimensionless").magnitude)
    except pint.errors.DimensionalityError:
        raise ParameterError(field, text, f"a quantity in {_hint(dimension)}", source) from None
