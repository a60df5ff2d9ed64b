"""asyncua's ``ua`` module, imported on first use and untyped for the checker.

asyncua declares its NewType aliases (``UInt32``, ``DateTime``, ``String``...) in its
signatures but accepts plain ints, strs and datetimes at run time; passing those through a
typed module would need a cast at every call.
"""

from __future__ import annotations

from typing import Any

__all__ = ["ua_module"]


def ua_module() -> Any:
    """``asyncua.ua``, imported on first use (asyncua is an optional dependency).

    Returns
    -------
    module
        ``asyncua.ua``, typed ``Any``.

    Examples
    --------
    >>> ua_module().StatusCodes.BadNodeIdUnknown == 0x80340000
    True
    """
    from asyncua import ua

    return ua
