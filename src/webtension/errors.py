"""Exceptions raised by webtension.

Every error a user can cause names the field, the value, what is allowed and, where the value came
from a file, the file and line. The CLI turns these into one line and exit code 2.
"""

from __future__ import annotations

from typing import Any


class WebtensionError(Exception):
    """Base class of all errors webtension raises on purpose."""


class ParameterError(WebtensionError, ValueError):
    """A parameter is missing, of the wrong kind or outside its allowed range.

    Parameters
    ----------
    field : str
        Name of the parameter as the user wrote it (``"L1"``, ``"web.E"``, ``"--speed"``).
    value : object
        The offending value, as given.
    allowed : str
        What would have been accepted (``"> 0"``, ``"a length such as '2 m' or '36 in'"``).
    source : str, optional
        Where the value came from: ``"line.toml:12"`` or ``"line.toml [span.s1]"``.

    Examples
    --------
    >>> err = ParameterError("L1", -1.0, "> 0 m", source="osu.toml:7")
    >>> str(err)
    'osu.toml:7: L1 = -1.0 is not allowed: must be > 0 m'
    """

    def __init__(self, field: str, value: Any, allowed: str, source: str | None = None) -> None:
        self.field = field
        self.value = value
        self.allowed = allowed
        self.source = source
        where = f"{source}: " if source else ""
        super().__init__(f"{where}{field} = {_shown(value)} is not allowed: must be {allowed}")


#: Longest value repeated in an error message (file paths fit); a longer one is cut (a
#: 6 000-character unit chain would bury the option's name and the rule in one long line).
SHOWN_CHARS = 240


def _shown(value: Any) -> str:
    text = repr(value)
    if len(text) <= SHOWN_CHARS:
        return text
    return f"{text[:SHOWN_CHARS - 8]}... ({len(text)} characters)"


class ComputationFailedError(WebtensionError):
    """A computation on valid input did not reach a usable result (the CLI exits 1).

    A fit whose confidence intervals are undefined, a design that misses its tolerance: the
    input was acceptable, the answer is "no result", said in one line, never printed as one.
    """


class UnstableDesignError(WebtensionError):
    """A design or closed loop is unstable or non-physical; the message says why."""


class SimulationDivergedError(WebtensionError):
    """A simulation left its physical range (NaN, runaway tension, slack web, end stop).

    Parameters
    ----------
    message : str
        What happened.
    time : float
        Simulated time at which it happened, s.
    element : str
        Name of the line element where it happened.
    """

    def __init__(self, message: str, *, time: float, element: str) -> None:
        self.time = time
        self.element = element
        super().__init__(f"t = {time:.6g} s, {element}: {message}")
