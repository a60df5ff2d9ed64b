"""The types and literals of the C translator (:mod:`webtension.export.fmu.ctranslate`).

Examples
--------
>>> c_type_name(ArrayType("f", 2)), c_type_name(SCALAR_INT)
('wt_f2', 'int64_t')
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from webtension.errors import WebtensionError

__all__ = ["SCALAR_BOOL", "SCALAR_FLOAT", "SCALAR_INT", "ArrayType", "CType", "ScalarType",
           "TranslationError", "TupleType", "UnknownName", "c_float", "c_type_name", "unify"]


class TranslationError(WebtensionError):
    """A kernel uses a construct the C translator does not support."""


@dataclass(frozen=True)
class ScalarType:
    """A scalar: ``"b"`` bool, ``"i"`` int64, ``"f"`` float64.

    Parameters
    ----------
    kind : str
        ``"b"``, ``"i"`` or ``"f"``.
    """

    kind: str


@dataclass(frozen=True)
class ArrayType:
    """A float64 (``"f"``) or int64 (``"i"``) array of 1 or 2 dimensions.

    Parameters
    ----------
    elem : str
        ``"f"`` or ``"i"``.
    ndim : int
        1 or 2.
    """

    elem: str
    ndim: int


@dataclass(frozen=True)
class TupleType:
    """A named tuple of arrays (``LineTables``), a C struct ``name`` with these fields.

    Parameters
    ----------
    name : str
        Name of the C struct type.
    fields : tuple of (str, ArrayType)
        Field names and types, in order.
    """

    name: str
    fields: tuple[tuple[str, ArrayType], ...]


CType = ScalarType | ArrayType | TupleType
SCALAR_BOOL = ScalarType("b")
SCALAR_INT = ScalarType("i")
SCALAR_FLOAT = ScalarType("f")
RANK = {"b": 0, "i": 1, "f": 2}


def unify(a: ScalarType, b: ScalarType) -> ScalarType:
    """The wider of two scalar types (bool < int < float), as numba unifies them.

    Parameters
    ----------
    a, b : ScalarType
        The two types.

    Returns
    -------
    ScalarType
    """
    return a if RANK[a.kind] >= RANK[b.kind] else b


def c_type_name(t: CType) -> str:
    """The C spelling of a type (``double``, ``int64_t``, ``wt_f2``, a struct name).

    Parameters
    ----------
    t : CType
        The type.

    Returns
    -------
    str
    """
    if isinstance(t, ScalarType):
        return "double" if t.kind == "f" else "int64_t"
    if isinstance(t, ArrayType):
        return f"wt_{t.elem}{t.ndim}"
    return t.name


def c_float(value: float) -> str:
    """A C literal that parses to exactly ``value`` (``repr`` round-trips a double).

    Parameters
    ----------
    value : float
        The number.

    Returns
    -------
    str

    Examples
    --------
    >>> c_float(0.1), c_float(float("inf")), c_float(2.0)
    ('0.1', 'INFINITY', '2.0')
    """
    if math.isnan(value):
        return "NAN"
    if math.isinf(value):
        return "INFINITY" if value > 0 else "(-INFINITY)"
    text = repr(float(value))
    return text if value >= 0 else f"({text})"




class UnknownName(Exception):
    """A name whose type is not known yet (type inference iterates until it is)."""
