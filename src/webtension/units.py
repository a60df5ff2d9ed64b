"""Units at the edges: accept ``"56 fpm"``, ``"8.2 lbf"``, ``"2 mil"``, ``"40 psi"``, return SI.

Internally everything is SI. A plain number is taken as SI already. A string is split by
:func:`parse_number` into a decimal number and a unit made of unit names, ``*``, ``/`` and small
integer powers (:func:`unit_terms`); pint only looks up those names and converts, it never sees
the text, so nothing a user types is evaluated (pint's own string parser evaluates arithmetic:
``"9**9**9"`` froze the process). A decimal comma is a decimal point where it cannot be a
thousands separator (``"1,5"``), else refused. A string with a wrong dimension is a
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
        The magnitude in ``unit``.

    Raises
    ------
    ParameterError
        For text that is not a number with a known unit of that dimension (nothing in
        ``text`` is evaluated: see :func:`parse_number`).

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
    number, unit_text = parse_number(text, "quantity")
    if not unit_text:
        return number
    return _with_pint(number, unit_text, unit, text, "quantity", None, f"a quantity in {unit}")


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


#: Longest quantity string accepted ("-1.25e-3 kg*m**2/s" is 18 characters). A longer one is
#: refused before any parsing (a 3 000-term unit chain used to end in a RecursionError).
MAX_QUANTITY_CHARS = 64
#: Most unit names in one quantity ("kg*m**2/s**2" has three).
MAX_UNIT_TERMS = 6

_NUMBER = re.compile(r"[-+]?(?:\d+(?:[.,]\d*)?|[.,]\d+)(?:[eE][-+]?\d{1,4})?")
_UNIT_NAME = re.compile(r"[A-Za-z\u00b5\u03bc\u00b0%][A-Za-z0-9_\u00b5\u03bc\u00b0%]*")
_UNIT_TERM = re.compile(r"(?P<name>" + _UNIT_NAME.pattern + r")(?:(?:\*\*|\^)(?P<exp>-?[1-4]))?")
_DIGITS = re.compile(r"[-+]?[\d.,]+")
_USE_A_POINT = ("a number with a decimal point: use a decimal point ('1.5'), not a comma "
                "('1,500' could be 1.5 or 1500; no thousands separators)")
_PER = re.compile(r"1\s*/\s*")  # "160 1/m": a unit with nothing above the line
_UNIT_SEP = re.compile(r"\s*([*/])\s*|\s+")


def parse_number(text: str, field: str, source: str | None = None) -> tuple[float, str]:
    """Split a typed quantity into its number and its unit text, evaluating nothing.

    The number is a decimal literal (digits, one decimal point, an exponent); a decimal comma
    is read as a decimal point when it cannot be a thousands separator (``"1,5"``, ``"0,250"``)
    and refused with "use a decimal point" when it could (``"1,500"``, ``"1,234.5"``). Python
    spellings that are not numbers a user types (``"1_5"``, ``"inf"``, ``"0x10"``) and any
    arithmetic (``"9**9**9"``) are refused.

    Parameters
    ----------
    text : str
        What the user typed (``"1,5 cm"``, ``"56 fpm"``, ``"3"``).
    field : str
        The field or option name, for the error message.
    source : str, optional
        File and line, for the error message.

    Returns
    -------
    tuple of (float, str)
        The number and the unit text after it (``""`` when there is none).

    Raises
    ------
    ParameterError
        For anything else, naming ``field``.

    Examples
    --------
    >>> parse_number("1,5 cm", "--stroke")
    (1.5, 'cm')
    >>> parse_number(" 2e3 ", "--speed")
    (2000.0, '')
    """
    allowed = "a number with an optional unit, such as '1.5' or '56 fpm'"
    if len(text) > MAX_QUANTITY_CHARS:
        raise ParameterError(field, text, f"{allowed}, at most "
                             f"{MAX_QUANTITY_CHARS} characters", source)
    stripped = text.strip()
    head = _DIGITS.match(stripped)
    if head and "," in head.group(0) and ("." in head.group(0) or head.group(0).count(",") > 1):
        raise ParameterError(field, text, _USE_A_POINT, source)
    match = _NUMBER.match(stripped)
    if match is None:
        raise ParameterError(field, text, allowed, source)
    literal, unit = match.group(0), stripped[match.end():].strip()
    if unit and stripped[match.end()] not in " \t" and not _UNIT_NAME.match(unit):
        raise ParameterError(field, text, allowed + " (no arithmetic, no digit separators)",
                             source)
    if "," in literal:
        whole, _, fraction = literal.partition(",")
        digits = fraction.split("e")[0].split("E")[0]
        if (len(digits) == 3 and whole.lstrip("+-") not in ("", "0")) or "," in fraction:
            raise ParameterError(field, text, _USE_A_POINT, source)
        literal = literal.replace(",", ".")
    elif unit.startswith(",") or (unit[:1].isdigit() and not _PER.match(unit)):
        raise ParameterError(field, text, "a number with a decimal point (use a decimal "
                             "point, no thousands separators)", source)
    number = float(literal)
    if not math.isfinite(number):
        raise ParameterError(field, text, "a finite number", source)
    return number, unit


def unit_terms(unit: str, field: str, text: str, source: str | None = None, *,
               _group: bool = False) -> list[tuple[str, int]]:
    """The unit text ``"kg*m**2/s"`` as ``[("kg", 1), ("m", 2), ("s", -1)]``, or refused.

    Only unit names joined by ``*``, ``/`` or a space, each with an optional small integer
    power (``**2``, ``^3``), and one level of parentheses (``m^3/(s*Pa)``); no numbers, at
    most :data:`MAX_UNIT_TERMS` names.

    Parameters
    ----------
    unit : str
        The unit text after the number.
    field : str
        The field or option name, for the error message.
    text : str
        The whole quantity as typed, for the error message.
    source : str, optional
        File and line, for the error message.

    Returns
    -------
    list of (str, int)
        Each unit name with its power.

    Examples
    --------
    >>> unit_terms("N*s/m", "damping", "3 N*s/m")
    [('N', 1), ('s', 1), ('m', -1)]
    >>> unit_terms("m^3/(s*Pa)", "leakage", "2e-12 m^3/(s*Pa)")
    [('m', 3), ('s', -1), ('Pa', -1)]
    """
    allowed = ("a number with a unit such as '56 fpm' or '3 N*s/m' (unit names, '*', '/', "
               "small integer powers, one level of parentheses; no arithmetic)")
    terms: list[tuple[str, int]] = []
    position, sign = 0, 1
    per = _PER.match(unit)
    if per is not None:
        position, sign = per.end(), -1
    while position < len(unit):
        if unit[position] == "(":  # one group, not nested: "m^3/(s*Pa)"
            close = unit.find(")", position)
            if close < 0 or "(" in unit[position + 1:close]:
                raise ParameterError(field, text, allowed, source)
            inner = unit_terms(unit[position + 1:close].strip(), field, text, source, _group=True)
            terms += [(name, sign * power) for name, power in inner]
            position = close + 1
        else:
            term = _UNIT_TERM.match(unit, position)
            if term is None:
                raise ParameterError(field, text, allowed, source)
            terms.append((term.group("name"), sign * int(term.group("exp") or 1)))
            position = term.end()
        if len(terms) > MAX_UNIT_TERMS or (_group and "(" in unit):
            raise ParameterError(field, text, allowed, source)
        if position == len(unit):
            break
        separator = _UNIT_SEP.match(unit, position)
        if separator is None or separator.end() == len(unit):
            raise ParameterError(field, text, allowed, source)
        sign = -1 if separator.group(1) == "/" else 1
        position = separator.end()
    return terms


def _pint_unit(terms: list[tuple[str, int]], field: str, text: str,
               source: str | None) -> Any:
    """The pint unit of validated ``terms``; each name is looked up, nothing is evaluated."""
    import pint

    ureg = registry()
    result = ureg.Unit("")
    for name, power in terms:
        # In web handling "mil" is a thousandth of an inch (film thickness), never an angle.
        name = "thou" if name in ("mil", "mils") else name
        try:
            ureg.parse_unit_name(name)  # a plain lookup: raises for an unknown name
            unit = ureg.Unit(name)
        except (pint.errors.UndefinedUnitError, ValueError, AttributeError) as exc:
            raise ParameterError(field, text, f"a known unit ({exc})", source) from None
        result = result * unit**power
    return result


def _parse(text: str, dimension: str, field: str, source: str | None) -> float:
    number, unit = parse_number(text, field, source)
    target = SI_UNITS[dimension]
    if not unit:
        return number
    fast = _fast(f"{number!r} {unit}", target) if target else None
    if fast is not None:
        return fast
    return _with_pint(number, unit, target or "dimensionless", text, field, source,
                      f"a quantity in {_hint(dimension)}")


def _with_pint(number: float, unit: str, target: str, text: str, field: str,
               source: str | None, allowed: str) -> float:
    import pint

    pint_unit = _pint_unit(unit_terms(unit, field, text, source), field, text, source)
    try:
        return float(registry().Quantity(number, pint_unit).to(target).magnitude)
    except pint.errors.DimensionalityError:
        raise ParameterError(field, text, allowed, source) from None
    except (OverflowError, TypeError, ValueError):
        raise ParameterError(field, text, "a finite number", source) from None
