"""Helpers the commands share to check their options at the edge and name them in errors.

:func:`option_names` turns a :class:`~webtension.errors.ParameterError` raised deeper down
under a library name (``mass_range``, ``band_hz``, ``L1``) into the same error under the
option the user typed (``--mass-min/--mass-max``, ``--band``, ``--L1``), so the one line on
stderr points at the cause.

:func:`plain_numbers` makes every float option of a command read its text with
:func:`webtension.units.parse_number` instead of Python's ``float`` (which reads ``"1_5"`` as 15
and accepts ``"inf"``), and :func:`key_values` reads ``--param KEY=VALUE`` items the same way:
one parser for every number a user types.
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any, get_args

from webtension.errors import ParameterError

__all__ = ["key_values", "option_names", "plain_numbers"]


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


def key_values(items: list[str], option: str = "--param") -> dict[str, Any]:
    """``KEY=VALUE`` items as a dict: a plain number as a float, anything else as its text.

    The number is read by :func:`webtension.units.parse_number` (``"1,5"`` is 1.5, ``"1_5"``
    is not 15); text with a unit (``"56 fpm"``) is left for the parameter's own check.

    Parameters
    ----------
    items : list of str
        The ``KEY=VALUE`` strings, in the order given.
    option : str
        The option's name, for errors.

    Returns
    -------
    dict
        Key -> float or text.

    Examples
    --------
    >>> key_values(["kp=1,5", "mode=fast"])
    {'kp': 1.5, 'mode': 'fast'}
    """
    from webtension.units import parse_number

    out: dict[str, Any] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ParameterError(option, item, "KEY=VALUE (for example kp=0.002)")
        text = value.strip()
        try:
            number, unit = parse_number(text, f"{option} {key.strip()}")
        except ParameterError:
            if text[:1].isdigit() or text[:1] in "+-.,":
                raise  # a number badly written (1,500; 9**9): say so now
            out[key.strip()] = text
            continue
        out[key.strip()] = text if unit else number
    return out


def _is_float_option(param: Any) -> bool:
    """Whether ``param`` holds floats only: ``float``, ``float | None``, a tuple or list of them.

    Typer 0.29 describes a parameter by its annotation (``type_descriptor``); older typer by a
    click type (``param.type``, ``"float"`` or a tuple of them).
    """
    descriptor = getattr(param, "type_descriptor", None)
    if descriptor is not None:
        kinds: set[Any] = set()
        pending = [descriptor.annotation]
        while pending:
            kind = pending.pop()
            args = get_args(kind)
            if args:
                pending.extend(args)
            else:
                kinds.add(kind)
        return float in kinds and kinds <= {float, type(None)}
    kind = getattr(param, "type", None)
    types = getattr(kind, "types", None) or [kind]
    return all(getattr(t, "name", None) == "float" for t in types)


def _is_int_option(param: Any) -> bool:
    """Whether ``param`` holds integers only (``int``, ``int | None``, a list of them)."""
    descriptor = getattr(param, "type_descriptor", None)
    if descriptor is None:
        return getattr(getattr(param, "type", None), "name", None) == "integer"
    kinds = {k for k in (get_args(descriptor.annotation) or (descriptor.annotation,))}
    return int in kinds and kinds <= {int, type(None)}


_INTEGER = re.compile(r"\s*[-+]?\d{1,40}\s*")


def _integer(value: Any, name: str) -> Any:
    """``value`` with each string required to be an integer literal (``"1.0"``, ``"1_0"`` and
    ``"1e3"`` are refused: typer would read the first two as 1 and 10)."""
    if isinstance(value, tuple | list):
        return type(value)(_integer(v, name) for v in value)
    if isinstance(value, str) and not _INTEGER.fullmatch(value):
        raise ParameterError(name, value, "an integer written with digits only")
    return value


def _decimal(value: Any, name: str) -> Any:
    """``value`` with each string read by :func:`webtension.units.parse_number` (no unit)."""
    if isinstance(value, tuple | list):
        return type(value)(_decimal(v, name) for v in value)
    if not isinstance(value, str):
        return value
    from webtension.units import parse_number

    number, unit = parse_number(value, name)
    if unit:
        raise ParameterError(name, value, "a plain number (this option takes no unit)")
    return number


def plain_numbers(command: Any) -> Any:
    """Make every float option of ``command`` (and of its subcommands) parse like a quantity.

    Parameters
    ----------
    command : click.Command
        A built command or group; changed in place.

    Returns
    -------
    click.Command
        ``command``.

    Notes
    -----
    Click and typer read a float option with Python's ``float``: ``"1_5"`` becomes 15.0 and
    ``"inf"`` or ``"nan"`` are accepted. Here each float option's text is first read by
    :func:`webtension.units.parse_number`, so ``--kp 1,5`` is 1.5, ``--kp 1_5`` and ``--kp
    9**9`` are refused in one line naming ``--kp``.
    """
    for sub in getattr(command, "commands", {}).values():
        plain_numbers(sub)
    for param in getattr(command, "params", []):
        if getattr(param, "_plain_numbers", False):
            continue
        if _is_float_option(param):
            reader = _decimal
        elif _is_int_option(param):
            reader = _integer
        else:
            continue
        name = param.opts[0] if param.opts else param.name

        def process_value(ctx: Any, value: Any, _original: Any = param.process_value,
                          _name: str = name, _reader: Any = reader) -> Any:
            return _original(ctx, _reader(value, _name))

        param.process_value = process_value
        param._plain_numbers = True
    return command
