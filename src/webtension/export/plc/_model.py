"""The function-block model the generator fills and renders: variables, blocks, ST text.

A :class:`FunctionBlock` holds its interface (inputs, outputs, internal variables, constants)
and its body as Structured Text written with the placeholder type ``LREAL``; rendering with
``real_type="REAL"`` replaces the floating-point type and the largest-value constant, so one
template serves both precisions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

__all__ = ["REAL_TYPES", "FunctionBlock", "Var", "real_literal", "render_st"]

#: Floating-point types a block can be written in, and the largest finite value of each
#: (the stand-in for "unlimited": ST has no infinity literal).
REAL_TYPES: dict[str, str] = {"LREAL": "1.7976931348623157E308", "REAL": "3.4028234E38"}


def real_literal(value: float, real_type: str = "LREAL") -> str:
    """A Structured Text literal for ``value`` (±inf become ± the type's largest value).

    Parameters
    ----------
    value : float
        The number.
    real_type : str
        ``"LREAL"`` or ``"REAL"``.

    Examples
    --------
    >>> real_literal(1e-05), real_literal(-2.0), real_literal(float("inf"), "REAL")
    ('1.0E-05', '-2.0', '3.4028234E38')
    """
    if math.isnan(value):
        raise ValueError("NaN has no Structured Text literal")
    if math.isinf(value):
        text = REAL_TYPES[real_type]
        return text if value > 0 else "-" + text
    text = repr(float(value)).upper()
    mantissa, _, exponent = text.partition("E")
    if "." not in mantissa:
        mantissa += ".0"
    return mantissa + ("E" + exponent if exponent else "")


@dataclass(frozen=True)
class Var:
    """One declared variable.

    Parameters
    ----------
    name : str
        Identifier.
    type : str
        IEC type (``LREAL`` stands for the block's floating-point type), e.g. ``BOOL``,
        ``WORD``, ``DINT``, ``LREAL``, ``ARRAY[0..3] OF LREAL``.
    comment : str
        Meaning and unit, written as a comment after the declaration.
    init : str, optional
        Initial value as an ST literal (the exported parameter value for a parameter).
    """

    name: str
    type: str
    comment: str
    init: str | None = None


@dataclass(frozen=True)
class FunctionBlock:
    """A function block ready to render.

    Parameters
    ----------
    name : str
        POU name (``WT_PaperPI``...).
    kind : str
        The export name it was built for (``pi``, ``imc``...).
    header : tuple of str
        Comment lines above the declaration: the law and the equations it implements.
    inputs, outputs, internals, constants : tuple of Var
        ``VAR_INPUT`` (signals, then parameters with their exported values), ``VAR_OUTPUT``,
        ``VAR`` (the memory between calls) and ``VAR CONSTANT``.
    body : str
        The statements (ST, ``LREAL`` placeholder type).
    """

    name: str
    kind: str
    header: tuple[str, ...]
    inputs: tuple[Var, ...]
    outputs: tuple[Var, ...]
    internals: tuple[Var, ...]
    constants: tuple[Var, ...] = field(default=())
    body: str = ""

    def retyped(self, real_type: str) -> FunctionBlock:
        """This block with its floating-point type (and largest-value literal) replaced.

        Parameters
        ----------
        real_type : str
            ``"LREAL"`` or ``"REAL"``.
        """
        if real_type == "LREAL":
            return self
        big, new_big = REAL_TYPES["LREAL"], REAL_TYPES[real_type]

        def fix(text: str) -> str:
            return text.replace(big, new_big).replace("LREAL", real_type)

        def fix_init(text: str) -> str:
            # A finite LREAL value beyond the REAL range (e.g. a 1e300 "no limit") would be
            # an invalid REAL literal: it becomes the REAL's largest value, same meaning.
            try:
                value = float(text)
            except ValueError:
                return fix(text)
            if "." in text and abs(value) > float(new_big):
                return ("-" if value < 0 else "") + new_big
            return fix(text)

        def fix_vars(items: tuple[Var, ...]) -> tuple[Var, ...]:
            return tuple(Var(v.name, fix(v.type), v.comment,
                             None if v.init is None else fix_init(v.init)) for v in items)

        return FunctionBlock(self.name, self.kind, self.header, fix_vars(self.inputs),
                             fix_vars(self.outputs), fix_vars(self.internals),
                             fix_vars(self.constants), fix(self.body))


def _declare(keyword: str, items: tuple[Var, ...]) -> list[str]:
    if not items:
        return []
    lines = [keyword]
    for v in items:
        init = f" := {v.init}" if v.init is not None else ""
        lines.append(f"    {v.name} : {v.type}{init}; (* {v.comment} *)")
    lines.append("END_VAR")
    return lines


def render_st(block: FunctionBlock) -> str:
    """The block as one Structured Text source file.

    Parameters
    ----------
    block : FunctionBlock
        The block (already retyped).
    """
    lines = ["(*"] + [f"  {h}".rstrip() for h in block.header] + ["*)"]
    lines.append(f"FUNCTION_BLOCK {block.name}")
    lines += _declare("VAR_INPUT", block.inputs)
    lines += _declare("VAR_OUTPUT", block.outputs)
    lines += _declare("VAR", block.internals)
    lines += _declare("VAR CONSTANT", block.constants)
    body = block.body.strip("\n")
    lines += [line.rstrip() for line in body.splitlines()]
    lines.append("END_FUNCTION_BLOCK")
    return "\n".join(lines) + "\n"
