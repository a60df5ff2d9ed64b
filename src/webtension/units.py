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


#: Units parsed without pint (``"1.2 m"``, ``"4 ms"``, ``"56 fpm"``): spelling -> (SI unit as
#: pint spells it, the factor pint itself converts with). Loading pint costs about 0.5 s, more
#: than the rest of a short simulation; these factors are pint's own floats (``float(ureg(
#: "1 thou").to("m").magnitude)`` is 2.5399999999999997e-05), so ``value * factor`` is
#: bit-identical to pint's conversion (checked against pint by tests/test_units_params.py).
#: Anything else, and any unit spelled as its SI target, goes to pint or is taken as SI.
FAST_UNITS: dict[str, tuple[str, float]] = {
    "mil": ("m", 2.5399999999999997e-05),
    "mils": ("m", 2.5399999999999997e-05),
    "thou": ("m", 2.5399999999999997e-05),
    "in": ("m", 0.0254),
    "ft": ("m", 0.30479999999999996),
    "mm": ("m", 0.001),
    "cm": ("m", 0.01),
    "um": ("m", 1e-06),
    "ms": ("s", 0.001),
    "min": ("s", 60.0),
    "kHz": ("Hz", 1000.0),
    "g": ("kg", 0.001),
    "kN": ("N", 1000.0),
    "lbf": ("N", 4.4482216152605005),
    "kPa": ("Pa", 1000.0),
    "MPa": ("Pa", 1000000.0),
    "GPa": ("Pa", 1000000000.0),
    "bar": ("Pa", 100000.0),
    "psi": ("Pa", 6894.7572931683635),
    "deg": ("rad", 0.017453292519943295),
    "fpm": ("m/s", 0.0050799999999999994),
    "ft/min": ("m/s", 0.0050799999999999994),
    "mpm": ("m/s", 0.016666666666666666),
    "pli": ("N/m", 175.12683524647645),
    "lbf/in": ("N/m", 175.12683524647645),
    "L": ("m**3", 0.0010000000000000002),
    "L/min": ("m**3/s", 1.666666666666667e-05),
}
_NUMBER_UNIT = re.compile(r"\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(\S+)?\s*")


def _fast(text: str, target: str) -> float | None:
    """``text`` converted to ``target`` without pint, or None when pint is needed."""
    match = _NUMBER_UNIT.fullmatch(text)
    if match is None:
        return None
    number, unit = match.groups()
    if unit is None or unit.replace("^", "**") == target:
        return float(number)
    entry = FAST_UNITS.get(unit)
    if entry is None or entry[0] != target:
        return None
    return float(number) * entry[1]


def convert(text: str, unit: str) -> float:
    """The quantity ``text`` (``"30 L/min"``) in ``unit`` as pint spells it (``"m**3/s"``).

    Parameters
    ----------
    text : str
        A number with a unit.
    unit : str
        The target unit.

    Returns
    -------
    float
        The magnitude in ``unit`` (pint's exceptions propagate for bad input).

    Examples
    --------
    >>> convert("30 L/min", "m**3/s")
    0.0005000000000000001
    >>> convert("1390 kg/m^3", "kg/m**3")
    1390.0
    """
    fast = _fast(text, unit)
    if fast is not None:
        return fast
    return float(registry().Quantity(text).to(unit).magnitude)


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
        try:
            result = float(value)
        except OverflowError:  # a JSON integer such as 10**400
            raise ParameterError(field, value, "a finite number", source) from None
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
    fast = _fast(text, SI_UNITS[dimension]) if SI_UNITS[dimension] else None
    if fast is not None:
        return fast
    import tokenize

    import pint

    ureg = registry()
    # In web handling "mil" is a thousandth of an inch (film thickness), never pint's angle.
    text_si = re.sub(r"\bmils?\b", "thou", text.strip())
    try:
        quantity = ureg.Quantity(text_si)
    except (pint.errors.UndefinedUnitError, pint.errors.DefinitionSyntaxError, ValueError,
            AttributeError, TypeError, SyntaxError, AssertionError, ArithmeticError,
            tokenize.TokenError) as exc:  # ')' or '(' reach pint's tokenizer unbalanced
        raise ParameterError(field, text, f"a number or a quantity in {_hint(dimension)}"
                             f" ({exc})", source) from None
    target = SI_UNITS[dimension]
    try:
        if not isinstance(quantity, ureg.Quantity):  # a bare number in a string
            return float(quantity)
        if quantity.unitless:  # "3" with no unit: SI already
            return float(quantity.magnitude)
        return float(quantity.to(target or "dimensionless").magnitude)
    except pint.errors.DimensionalityError:
        raise ParameterError(field, text, f"a quantity in {_hint(dimension)}", source) from None
    except (OverflowError, TypeError, ValueError):  # "10**400": an integer beyond float
        raise ParameterError(field, text, "a finite number", source) from None
