"""What every exported block gets so that an HMI cannot break it: ``Reset`` and checked inputs.

A block's memory (integrals, filter states, ring buffers, latched status bits such as
``FLAG_UNSTABLE``) otherwise lives as long as its instance: ``Enable`` only switches the law
off and on bumplessly, it does not clear a latched divergence. ``Reset`` TRUE puts the memory
and the outputs back to their declared initial values *before* the scan, so that scan (and
every scan while ``Reset`` stays TRUE) runs as the first scan of a new instance; the kernel
equivalent is its ``initial_state``. ``tests/test_export_plc_hmi.py`` runs a block with a
Reset pulse against the kernel restarted at that sample.

The parameters are inputs, so an HMI can retune them while the block runs, and nothing
checked them: ``Lead = -3`` indexed the repetitive controller's ring at -2, ``Circumference =
0`` took the harmonic IMC to ``TRUNC(inf)``. Every scan, after the reset, the block now checks
each retunable input: every floating-point one (and every element of an array) finite, and
the ranges the constructor checks (:data:`RULES`: ``SamplePeriod > 0``, ``OutputMin <
OutputMax``, the repetitive ``Lead`` within ``[0, N - 1 - max(M, 1)]``...). A bad one sets
``FLAG_BAD_PARAMETER`` (16#0010) in ``Status`` (``Held`` TRUE for the diameter block, which has
no status word) and the block returns at once: outputs and memory hold their last good values
until the input is good again. The exported values always pass (the constructor checked them),
so the law's own statements, and the bit-identical comparison with the kernel, are unchanged.
"""

from __future__ import annotations

import re
from dataclasses import replace

from webtension.export.plc._model import FunctionBlock, Var

__all__ = ["FLAG_BAD_PARAMETER", "RESET_INPUT", "RULES", "with_checked_inputs", "with_reset"]

#: Status bit of a block whose retunable input is out of range (PLC only: a Python kernel's
#: parameters are checked once, by its constructor).
FLAG_BAD_PARAMETER = 0x10

#: Range conditions of retunable inputs, by name, besides finiteness (ST, the input as ``{}``).
RULES: dict[str, str] = {
    "SamplePeriod": "{} > 0.0", "Frequency": "{} > 0.0", "Circumference": "{} > 0.0",
    "RateLimit": "{} > 0.0", "StaleSamples": "{} >= 0",
    "StaleTolerance": "{} >= 0.0", "DivergenceSamples": "{} >= 0",
    "DivergenceWindows": "{} >= 0", "DerivativeFilter": "{} >= 0.0",
    "CoreDiameter": "{} > 0.0", "Thickness": "{} > 0.0", "FilterTime": "{} >= 0.0",
    "MinAngularSpeed": "{} >= 0.0", "Taper": "{} >= 0.0 AND {} <= 1.0",
    "Leakage": "{} >= 0.0",
}

RESET_INPUT = Var("Reset", "BOOL", "TRUE: memory and outputs back to their initial values "
                  "before this scan, as a new instance (clears a latched FLAG_UNSTABLE)")

_BAD_PARAMETER = Var("FLAG_BAD_PARAMETER", "WORD", "status bit: a retunable input is out of "
                     "range; outputs and memory held", f"16#{FLAG_BAD_PARAMETER:04X}")

_ARRAY = re.compile(r"ARRAY\[(\d+)\.\.(\d+)\] OF (\w+)$")
_ZERO = {"BOOL": "FALSE", "WORD": "0", "DINT": "0", "LREAL": "0.0", "REAL": "0.0"}


def _clear(v: Var, index: str) -> list[str]:
    match = _ARRAY.match(v.type)
    if match is not None:
        low, high, base = match.groups()
        return [f"    FOR {index} := {low} TO {high} DO",
                f"        {v.name}[{index}] := {_ZERO[base]};", "    END_FOR;"]
    return [f"    {v.name} := {v.init if v.init is not None else _ZERO[v.type]};"]


def with_reset(block: FunctionBlock) -> FunctionBlock:
    """``block`` with a ``Reset`` input that re-initialises its memory and outputs.

    Parameters
    ----------
    block : FunctionBlock
        A generated block (LREAL placeholder type), without a ``Reset`` input.

    Returns
    -------
    FunctionBlock
        The same block, ``Reset`` declared after the signal inputs and cleared first in the
        body.

    Examples
    --------
    >>> from webtension.export.plc import make_exported, block_for
    >>> block = block_for(make_exported("pi", {"kp": 0.01, "ki": 0.1}, sample_period=0.001))
    >>> [v.name for v in block.inputs][:5]
    ['Enable', 'Measurement', 'TensionReference', 'Feedforward', 'Reset']
    """
    index = "ResetIndex"
    internals = block.internals
    lines = ["(* Reset: the memory and the outputs back to their initial values before this",
             "   scan, as a new instance has them (clears a latched FLAG_UNSTABLE). *)",
             "IF Reset THEN"]
    for v in (*internals, *block.outputs):
        lines += _clear(v, index)
    lines.append("END_IF;")
    if any(_ARRAY.match(v.type) for v in internals):
        internals = (*internals, Var(index, "DINT", "loop index of the reset"))
    # after the signals, before the parameters (the inputs with an exported value)
    at = next((i for i, v in enumerate(block.inputs) if v.init is not None),
              len(block.inputs))
    inputs = (*block.inputs[:at], RESET_INPUT, *block.inputs[at:])
    return replace(block, inputs=inputs, internals=internals,
                   body="\n" + "\n".join(lines) + "\n" + block.body.lstrip("\n"))


def _conditions(block: FunctionBlock) -> tuple[list[str], list[tuple[str, str, str]]]:
    """Scalar conditions and ``(array, low, high)`` finiteness loops of ``block``'s inputs."""
    consts = {v.name: v.init for v in block.constants}
    names = {v.name for v in block.inputs}
    scalar: list[str] = []
    arrays: list[tuple[str, str, str]] = []
    for v in block.inputs:
        if v.init is None:  # a signal, not a parameter
            continue
        match = _ARRAY.match(v.type)
        if match is not None:
            arrays.append((v.name, match.group(1), match.group(2)))
            continue
        if v.type == "LREAL":
            scalar.append(f"ABS({v.name}) <= MAX_VALUE")
        if v.name in RULES:
            scalar.append(RULES[v.name].replace("{}", v.name))
    if {"OutputMin", "OutputMax"} <= names:
        scalar.append("OutputMin < OutputMax")
    if {"CoreDiameter", "MaxDiameter"} <= names:
        scalar.append("MaxDiameter > CoreDiameter")
    if "Lead" in names and consts.get("N") and consts.get("HALF"):
        high = int(str(consts["N"])) - 1 - max(int(str(consts["HALF"])), 1)
        scalar.append(f"Lead >= 0 AND Lead <= {high}")
    return scalar, arrays


def with_checked_inputs(block: FunctionBlock) -> FunctionBlock:
    """``block`` checking its retunable inputs every scan (module description).

    Parameters
    ----------
    block : FunctionBlock
        A generated block (with its ``Reset``, which runs first).

    Returns
    -------
    FunctionBlock
        The block with the checks after the reset and before the law.

    Examples
    --------
    >>> from webtension.export.plc import make_exported, block_for
    >>> block = block_for(make_exported("pi", {"kp": 0.01, "ki": 0.1}, sample_period=0.001))
    >>> "SamplePeriod > 0.0" in block.body and "FLAG_BAD_PARAMETER" in block.body
    True
    """
    scalar, arrays = _conditions(block)
    if not scalar and not arrays:
        return block
    index = "CheckIndex"
    lines = ["(* Retunable inputs, checked every scan: a value the law cannot use (an HMI's",
             "   typo) sets FLAG_BAD_PARAMETER and holds the outputs and the memory. *)",
             "InputsGood := " + ("\n    AND ".join(scalar) if scalar else "TRUE") + ";"]
    for name, low, high in arrays:
        lines += [f"FOR {index} := {low} TO {high} DO",
                  f"    InputsGood := InputsGood AND ABS({name}[{index}]) <= MAX_VALUE;",
                  "END_FOR;"]
    outputs = {v.name for v in block.outputs}
    hold = "    Status := Status OR FLAG_BAD_PARAMETER;" if "Status" in outputs else \
        "    Held := TRUE;"
    lines += ["IF NOT InputsGood THEN", hold, "    RETURN;", "END_IF;"]
    internals = (*block.internals, Var("InputsGood", "BOOL", "every retunable input usable"))
    if arrays:
        internals = (*internals, Var(index, "DINT", "loop index of the input checks"))
    constants = tuple(block.constants)
    if "MAX_VALUE" not in {v.name for v in constants}:
        constants = (*constants, next(v for v in _common_constants() if v.name == "MAX_VALUE"))
    if "Status" in outputs:
        constants = (*constants, _BAD_PARAMETER)
    reset_end = block.body.index("END_IF;") + len("END_IF;")
    body = block.body[:reset_end] + "\n" + "\n".join(lines) + block.body[reset_end:]
    return replace(block, internals=internals, constants=constants, body=body)


def _common_constants() -> tuple[Var, ...]:
    from webtension.export.plc._common import FLAG_CONSTANTS

    return FLAG_CONSTANTS
