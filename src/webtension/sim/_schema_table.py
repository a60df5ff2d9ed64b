"""The located TOML tables behind :mod:`webtension.sim.schema` (private).

:class:`SourceMap` finds the line number of a table or key in the raw text (``tomllib`` gives
none); :class:`Table` reads typed, unit-converted and range-checked values out of one table and
words every error as ``"<file>:<line> [<table>] <key>: ..."``.
"""

from __future__ import annotations

import difflib
import math
import re
from typing import Any

from webtension.errors import ParameterError
from webtension.model.params import PHYSICAL_RANGES, in_range
from webtension.units import SI_UNITS, to_si

__all__ = ["GRAVITY", "SourceMap", "Table"]

_REQUIRED: Any = object()
GRAVITY = 9.80665

_HEADER = re.compile(r"^\s*(\[\[?)\s*([^\]]+?)\s*\]\]?")
_KEY = re.compile(r"""^\s*("[^"]*"|'[^']*'|[A-Za-z0-9_\-\.]+)\s*=""")


class SourceMap:
    """Line numbers of the tables and keys of a TOML text.

    Parameters
    ----------
    text : str
        The TOML text.

    Examples
    --------
    >>> m = SourceMap('[a]\\nx = 1\\n[[b]]\\ny = 2\\n[[b]]\\ny = 3\\n[b.c]\\nz = 4\\n')
    >>> m.line(("a",), "x"), m.line(("b", 1), "y"), m.line(("b", 1, "c"), "z")
    (2, 6, 8)
    """

    def __init__(self, text: str) -> None:
        self._keys: dict[tuple[tuple[Any, ...], str], int] = {}
        self._tables: dict[tuple[Any, ...], int] = {}
        counts: dict[tuple[str, ...], int] = {}
        current: tuple[Any, ...] = ()
        for number, raw in enumerate(text.splitlines(), start=1):
            line = raw.split("#", 1)[0] if '"' not in raw and "'" not in raw else raw
            header = _HEADER.match(line)
            if header and "=" not in line.split("]", 1)[0]:
                names = tuple(part.strip().strip('"\'') for part in header.group(2).split("."))
                if header.group(1) == "[[":
                    counts[names] = counts.get(names, -1) + 1
                current = self._resolve(names, counts)
                self._tables.setdefault(current, number)
                continue
            key = _KEY.match(line)
            if key:
                self._keys.setdefault((current, key.group(1).strip('"\'')), number)

    @staticmethod
    def _resolve(names: tuple[str, ...], counts: dict[tuple[str, ...], int]) -> tuple[Any, ...]:
        path: list[Any] = []
        for i, name in enumerate(names):
            path.append(name)
            prefix = names[: i + 1]
            if prefix in counts:
                path.append(counts[prefix])
        return tuple(path)

    def line(self, table: tuple[Any, ...], key: str | None = None) -> int | None:
        """Line number of ``key`` in ``table`` (or of the table's header), if found.

        Parameters
        ----------
        table : tuple
            Path of the table: names, with the index after an array of tables.
        key : str, optional
            Key inside the table; None for the header.
        """
        if key is not None and (table, key) in self._keys:
            return self._keys[(table, key)]
        return self._tables.get(table)


class Table:
    """A TOML table being read: typed getters that convert units and name the source.

    Parameters
    ----------
    data : dict
        The table's content from ``tomllib``.
    path : tuple
        Its path for :class:`SourceMap`.
    label : str
        How errors name it (``"element 'master'.drive"``).
    filename : str
        File name used in errors.
    source_map : SourceMap
        Line numbers of the file.
    """

    def __init__(self, data: dict[str, Any], path: tuple[Any, ...], label: str,
                 filename: str, source_map: SourceMap) -> None:
        if not isinstance(data, dict):
            raise ParameterError(label, data, "a table", f"{filename}")
        self.data = data
        self.path = path
        self.label = label
        self.filename = filename
        self.map = source_map
        self.used: set[str] = set()
        #: Keys this table knows (when set, a missing key is never blamed on one of them).
        self.known: frozenset[str] = frozenset()

    def where(self, key: str | None = None) -> str:
        """Source string ``"file:line [table] key"`` of ``key``.

        Parameters
        ----------
        key : str, optional
            The key; None for the table itself.
        """
        number = self.map.line(self.path, key)
        loc = f"{self.filename}:{number}" if number is not None else self.filename
        return f"{loc} [{self.label}]" + (f" {key}" if key else "")

    def error(self, key: str, value: Any, allowed: str) -> ParameterError:
        """A :class:`ParameterError` for ``key`` of this table.

        Parameters
        ----------
        key : str
            The key.
        value : object
            Its value.
        allowed : str
            What is allowed.
        """
        return ParameterError(key, value, allowed, self.where(key))

    def has(self, key: str) -> bool:
        """Whether the table has ``key``.

        Parameters
        ----------
        key : str
            The key.
        """
        return key in self.data

    def raw(self, key: str, default: Any = _REQUIRED) -> Any:
        """The value of ``key`` as parsed, or ``default``; missing and required is an error.

        Parameters
        ----------
        key : str
            The key.
        default : object, optional
            Returned when the key is absent; absent and no default is an error.
        """
        self.used.add(key)
        if key in self.data:
            return self.data[key]
        if default is _REQUIRED:
            unused = [k for k in self.data if k not in self.used and k not in self.known]
            close = difflib.get_close_matches(key, unused, n=1)
            if close:  # a typo of a required key: name the line of the typo
                raise self.error(close[0], self.data[close[0]],
                                 f"a known key of [{self.label}] (did you mean '{key}'?)")
            raise ParameterError(key, None, "given (this key is required)", self.where())
        return default

    def quantity(self, key: str, dimension: str, default: Any = _REQUIRED, *,
                 minimum: float | None = None, strict: bool = False) -> float:
        """A quantity in SI (``"1.2 m"`` or a plain SI number), checked against ``minimum``.

        Parameters
        ----------
        key : str
            The key.
        dimension : str
            A dimension of :data:`webtension.units.SI_UNITS`.
        default : float, optional
            Value when absent (SI); absent and no default is an error.
        minimum : float, optional
            Lower bound.
        strict : bool
            The bound is exclusive (``> minimum``).
        """
        value = self.raw(key, default)
        if value is default and key not in self.data:
            return float(value)
        number = to_si(value, dimension, key, self.where(key))
        if minimum is not None and (number < minimum or (strict and number == minimum)):
            op = ">" if strict else ">="
            bound = "0" if minimum == 0 else f"{minimum:g}"
            raise self.error(key, value, f"{op} {bound} ({dimension})")
        return self._physical(key, value, number, dimension, strict)

    def _physical(self, key: str, value: Any, number: float, dimension: str,
                  strict: bool) -> float:
        """``number`` inside the dimension's finite physical range (model.params).

        A strictly positive quantity must lie in ``[lo, hi]`` (a web modulus of 1e-300 Pa
        passed ``> 0`` and made the Jacobian non-finite); any other one (a damping or friction
        that may be 0, a signed offset) only in ``|x| <= hi``: tiny values are harmless there.
        """
        if dimension not in PHYSICAL_RANGES:
            return number
        if strict:  # model.params' own check and message ("must be in [lo, hi] unit")
            in_range(key, value, dimension, self.where(key))
            return number
        hi = PHYSICAL_RANGES[dimension][1]
        if not abs(number) <= hi:
            unit = SI_UNITS.get(dimension, "") or "(no unit)"
            raise self.error(key, value, f"at most {hi:g} {unit} in magnitude")
        return number

    def unit_quantity(self, key: str, unit: str, default: Any = _REQUIRED, *,
                      minimum: float | None = None, strict: bool = False) -> float:
        """A quantity in ``unit`` (a pint unit string; a plain number is taken as SI).

        Parameters
        ----------
        key : str
            The key.
        unit : str
            The SI unit, as pint spells it (``"kg/m**3"``, ``"N*m"``, ``"m**3/s"``).
        default : float, optional
            Value when absent (SI).
        minimum : float, optional
            Lower bound.
        strict : bool
            The bound is exclusive.
        """
        from webtension.units import convert

        value = self.raw(key, default)
        if key not in self.data:
            return float(value)
        if isinstance(value, bool) or not isinstance(value, int | float | str):
            raise self.error(key, value, f"a number (SI, {unit}) or a quantity in {unit}")
        if isinstance(value, str):
            try:
                number = convert(value, unit)
            except Exception:  # noqa: BLE001 - any pint failure is a bad value
                raise self.error(key, value, f"a quantity in {unit}") from None
        else:
            number = float(value)
        if not math.isfinite(number) and not (number == math.inf and default == math.inf):
            raise self.error(key, value, "a finite number")
        if minimum is not None and (number < minimum or (strict and number == minimum)):
            op = ">" if strict else ">="
            raise self.error(key, value, f"{op} {minimum:g} ({unit})")
        return number

    def optional_quantity(self, key: str, dimension: str, *, minimum: float | None = None,
                          strict: bool = False) -> float | None:
        """Like :meth:`quantity`, None when the key is absent.

        Parameters
        ----------
        key : str
            The key.
        dimension : str
            Dimension name.
        minimum : float, optional
            Lower bound.
        strict : bool
            The bound is exclusive.
        """
        if key not in self.data:
            self.used.add(key)
            return None
        return self.quantity(key, dimension, minimum=minimum, strict=strict)

    def string(self, key: str, default: Any = _REQUIRED,
               choices: tuple[str, ...] | None = None) -> str:
        """A string, optionally one of ``choices``.

        Parameters
        ----------
        key : str
            The key.
        default : str, optional
            Value when absent.
        choices : tuple of str, optional
            Allowed values.
        """
        value = self.raw(key, default)
        if not isinstance(value, str):
            raise self.error(key, value, "a string")
        if choices is not None and value not in choices:
            raise self.error(key, value, f"one of {list(choices)}")
        return value

    def boolean(self, key: str, default: bool) -> bool:
        """A boolean (``true``/``false``).

        Parameters
        ----------
        key : str
            The key.
        default : bool
            Value when absent.
        """
        value = self.raw(key, default)
        if not isinstance(value, bool):
            raise self.error(key, value, "true or false")
        return value

    def sub(self, key: str, label: str | None = None) -> Table | None:
        """The sub-table ``key``, or None.

        Parameters
        ----------
        key : str
            The key of the sub-table.
        label : str, optional
            How errors name it (default ``"<this label>.<key>"``).
        """
        value = self.raw(key, None)
        if value is None:
            return None
        if not isinstance(value, dict):
            raise self.error(key, value, "a table")
        return Table(value, (*self.path, key), label or f"{self.label}.{key}", self.filename,
                     self.map)

    def finish(self) -> None:
        """Reject keys this table does not know (a typo must not pass silently)."""
        for key in self.data:
            if key not in self.used:
                known = sorted(self.used)
                raise self.error(key, self.data[key], f"a known key of [{self.label}]: {known}")
