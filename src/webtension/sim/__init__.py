"""The nonlinear line simulator and its sampled-data engine.

Names are imported on first use (``webtension.sim.simulate`` loads the engine, not the
linearization, python-control or scipy.signal), so a command loads only what it runs.

>>> from webtension.sim import list_lines, load_line, simulate, SimOptions
>>> sorted(list_lines())[:2]
['fife', 'osu']
"""

from __future__ import annotations

from types import ModuleType
from typing import TYPE_CHECKING

from webtension.core.lazy import attach

if TYPE_CHECKING:
    from webtension.sim.batch import BatchOptions, BatchResult, simulate_batch  # noqa: F401
    from webtension.sim.elements import (  # noqa: F401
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
    from webtension.sim.engine import SimOptions, check_step, jacobian, simulate  # noqa: F401
    from webtension.sim.line import CompiledLine, Line, builtin_line_path, list_lines  # noqa: F401
    from webtension.sim.linearization import (  # noqa: F401
        dancer_subsystem,
        linearize,
        linearize_line,
    )
    from webtension.sim.loading import load_line  # noqa: F401
    from webtension.sim.lti import LoopOptions, LoopResult, simulate_loop  # noqa: F401
    from webtension.sim.result import SimEvent, SimResult, SimulationWarning  # noqa: F401
    from webtension.sim.schema import parse_line  # noqa: F401

_LAZY: dict[str, str] = {
    **dict.fromkeys(["BatchOptions", "BatchResult", "simulate_batch"], "batch"),
    **dict.fromkeys(["ControlSpec", "Dancer", "Drive", "ElectroHydraulic", "ElectroMechanical",
                     "Element", "LineSettings", "LoadCell", "Roll", "Runout", "Span",
                     "WebSpec"], "elements"),
    **dict.fromkeys(["SimOptions", "check_step", "jacobian", "simulate"], "engine"),
    **dict.fromkeys(["CompiledLine", "Line", "builtin_line_path", "list_lines"], "line"),
    "load_line": "loading",
    **dict.fromkeys(["dancer_subsystem", "linearize", "linearize_line"], "linearization"),
    **dict.fromkeys(["LoopOptions", "LoopResult", "simulate_loop"], "lti"),
    **dict.fromkeys(["SimEvent", "SimResult", "SimulationWarning"], "result"),
    "parse_line": "schema",
}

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


def _module(name: str) -> ModuleType:
    """The submodule ``name``, imported now (plain imports: visible to readers and mypy)."""
    if name == "batch":
        from webtension.sim import batch

        return batch
    if name == "elements":
        from webtension.sim import elements

        return elements
    if name == "engine":
        from webtension.sim import engine

        return engine
    if name == "line":
        from webtension.sim import line

        return line
    if name == "loading":
        from webtension.sim import loading

        return loading
    if name == "linearization":
        from webtension.sim import linearization

        return linearization
    if name == "lti":
        from webtension.sim import lti

        return lti
    if name == "result":
        from webtension.sim import result

        return result
    from webtension.sim import schema

    return schema


__getattr__, __dir__ = attach(globals(), _LAZY, _module)
