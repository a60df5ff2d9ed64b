"""Helpers the commands share to check their options at the edge and name them in errors.

:func:`option_names` turns a :class:`~webtension.errors.ParameterError` raised deeper down
under a library name (``mass_range``, ``band_hz``, ``L1``) into the same error under the
option the user typed (``--mass-min/--mass-max``, ``--band``, ``--L1``), so the one line on
stderr points at the cause.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

from webtension.errors import ParameterError

__all__ = ["option_names"]


@contextmanager
def option_names(mapping: dict[str, str]) -> Iterator[None]:
    """Re-raise ParameterErrors of the fields in ``mapping`` under their option names.

    Parameters
    ----------
    mapping : dict
        Library field name -> option name (``{"mass_range": "--mass-min/--mass-max"}``).

    Yields
    ------
    None

    Examples
    --------
    >>> try:
    ...     with option_names({"L1": "--L1"}):
    ...         raise ParameterError("L1", -1.0, "> 0 m")
    ... except ParameterError as exc:
    ...     print(exc)
    --L1 = -1.0 is not allowed: must be > 0 m
    """
    try:
        yield
    except ParameterError as exc:
        name = mapping.get(exc.field)
        if name is None:
            raise
        raise ParameterError(name, exc.value, exc.allowed, exc.source) from None
