"""webtension: web-tension control for roll-to-roll process lines.

Implements the active and passive dancer models of Dwivedula, Zhu & Pagilla, *Characteristics
of active and passive dancers: A comparative study*, Control Engineering Practice 14 (2006)
409-423, a first-principles nonlinear line simulator, the paper's controllers and better ones,
and design tools. All quantities are SI unless a name says otherwise.
"""

from __future__ import annotations

from types import ModuleType
from typing import TYPE_CHECKING, Any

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


def __getattr__(name: str) -> Any:
    # Plain import statements (not importlib): the edges stay visible to readers, IDEs, mypy
    # and tests/test_architecture.py.
    module: ModuleType
    if name == "__version__":
        from webtension.core import version

        module = version
    elif name in _ERRORS:
        from webtension import errors

        module = errors
    elif name in _MODEL:
        from webtension.model import params

        module = params
    else:
        raise AttributeError(f"module 'webtension' has no attribute {name!r}")
    value = getattr(module, name)
    globals()[name] = value  # later look-ups skip this function
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
