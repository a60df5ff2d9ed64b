"""webtension: web-tension control for roll-to-roll process lines.

Implements the active and passive dancer models of Dwivedula, Zhu & Pagilla, *Characteristics
of active and passive dancers: A comparative study*, Control Engineering Practice 14 (2006)
409-423, a first-principles nonlinear line simulator, the paper's controllers and better ones,
and design tools. All quantities are SI unless a name says otherwise.
"""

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
