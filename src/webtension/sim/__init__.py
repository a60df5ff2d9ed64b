"""The nonlinear line simulator and its sampled-data engine.

>>> from webtension.sim import load_line, simulate, SimOptions
>>> sorted(list_lines())[:2]
['fife', 'osu']
"""

from webtension.sim.batch import BatchOptions, BatchResult, simulate_batch
from webtension.sim.elements import (
    ControlSpec,
    Dancer,
    Drive,
    ElectroHydraulic,
    ElectroMechanical,
    Element,
    LineSettings,
    LoadCell,
    Roll,
    Runout,
    Span,
    WebSpec,
)
from webtension.sim.engine import SimOptions, check_step, jacobian, simulate
from webtension.sim.line import CompiledLine, Line, builtin_line_path, list_lines, load_line
from webtension.sim.linearize import dancer_subsystem, linearize, linearize_line
from webtension.sim.lti import LoopOptions, LoopResult, simulate_loop
from webtension.sim.result import SimEvent, SimResult, SimulationWarning
from webtension.sim.schema import parse_line

__all__ = [
    "CompiledLine",
    "ControlSpec",
    "Dancer",
    "Drive",
    "Element",
    "ElectroHydraulic",
    "ElectroMechanical",
    "Line",
    "LineSettings",
    "LoadCell",
    "Roll",
    "Runout",
    "SimEvent",
    "SimOptions",
    "SimResult",
    "SimulationWarning",
    "Span",
    "WebSpec",
    "builtin_line_path",
    "check_step",
    "jacobian",
    "list_lines",
    "load_line",
    "parse_line",
    "simulate",
    # sampled-data LTI engine, batch, linearization (H3)
    "BatchOptions",
    "BatchResult",
    "LoopOptions",
    "LoopResult",
    "dancer_subsystem",
    "linearize",
    "linearize_line",
    "simulate_batch",
    "simulate_loop",
]
