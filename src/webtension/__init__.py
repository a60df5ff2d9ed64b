"""webtension: web-tension control for roll-to-roll process lines.

Implements the active and passive dancer models of Dwivedula, Zhu & Pagilla, *Characteristics
of active and passive dancers: A comparative study*, Control Engineering Practice 14 (2006)
409-423, a first-principles nonlinear line simulator, the paper's controllers and better ones,
and design tools. All quantities are SI unless a name says otherwise.
"""

from __future__ import annotations

from types import ModuleType

from webtension.core.lazy import attach

# typing.TYPE_CHECKING without importing typing: the console script runs this file before
# its signal guard, and typing's 30 ms were most of that window (type checkers read the
# name TYPE_CHECKING as True whatever it is bound to).
TYPE_CHECKING = False

# The names are loaded on first use (PEP 562): the ``webtension`` console script imports this
# package before its command line can take over Ctrl-C, and numpy (through the model) made
# that window 60 ms longer; ``import webtension`` alone now loads nothing heavy.
_ERRORS = ("ParameterError", "SimulationDivergedError", "WebtensionError")
_MODEL = ("Actuator", "DancerSection", "OperatingPoint", "PassiveDancer", "Roller", "Web")

if TYPE_CHECKING:  # pragma: no cover - for type checkers and IDEs
    from webtension.core.version import __version__
    from webtension.errors import ParameterError, SimulationDivergedError, WebtensionError
    from webtension.model.params import (
        Actuator,
        DancerSection,
        OperatingPoint,
        PassiveDancer,
        Roller,
        Web,
    )

__all__ = [
    "Actuator",
    "DancerSection",
    "OperatingPoint",
    "ParameterError",
    "PassiveDancer",
    "Roller",
    "SimulationDivergedError",
    "Web",
    "WebtensionError",
    "__version__",
]


def _module(name: str) -> ModuleType:
    # Plain import statements (not importlib): the edges stay visible to readers, IDEs, mypy
    # and tests/test_architecture.py.
    if name == "version":
        from webtension.core import version

        return version
    if name == "errors":
        from webtension import errors

        return errors
    from webtension.model import params

    return params


_LAZY: dict[str, str] = {"__version__": "version", **dict.fromkeys(_ERRORS, "errors"),
                         **dict.fromkeys(_MODEL, "params")}

__getattr__, __dir__ = attach(globals(), _LAZY, _module)
