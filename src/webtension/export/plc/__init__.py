"""IEC 61131-3 Structured Text and PLCopen XML from webtension's controllers.

Each exported block transcribes one kernel of :mod:`webtension.control` (or one of the roll
calculations) statement by statement: the same limits, status word, dropout hold and
bumpless switch-on. :mod:`webtension.export.plc.evaluate` executes the generated text over
blark's IEC 61131-3 parse tree, and :mod:`webtension.export.plc.verify` compares the run with
the kernel's.

=================  ===========================  =============================================
export name        block                        transcribes
=================  ===========================  =============================================
``pi``             ``WT_PaperPI``               ``control.pi.pi_step`` (eq. 24)
``pi-industrial``  ``WT_IndustrialPI``          ``control.industrial_pi.industrial_pi_step``
``imc``            ``WT_PaperIMC``              ``control.imc.imc_step`` (eqs. 26-27)
``harmonic-imc``   ``WT_HarmonicIMC``           ``control.harmonic_imc.harmonic_imc_step``
``repetitive``     ``WT_RepetitiveController``  ``control.repetitive.repetitive_step``
``dancer-trim``    ``WT_DancerPositionTrim``    ``control.dancer_control.trim_step``
``load-cell-pi``   ``WT_LoadCellTensionPI``     ``control.dancer_control.trim_step``
``taper``          ``WT_TaperTension``          ``control.taper.taper_tension``
``diameter``       ``WT_DiameterCalc``          ``control.diameter.estimate_diameter_kernel``
=================  ===========================  =============================================

Examples
--------
>>> from webtension.export.plc import make_exported, st_source
>>> pi = make_exported("pi", {"kp": 0.002, "ki": 0.02}, sample_period=0.001)
>>> text = st_source(pi)
>>> text.splitlines()[7]
'FUNCTION_BLOCK WT_PaperPI'
>>> "Kp : LREAL := 0.002;" in text
True
"""

from __future__ import annotations

from typing import Any

from webtension.export.plc._build import PLC_BLOCKS, SAFEGUARD_KEYS, block_for, make_exported
from webtension.export.plc._model import REAL_TYPES, FunctionBlock, Var, render_st

__all__ = ["PLC_BLOCKS", "REAL_TYPES", "SAFEGUARD_KEYS", "FunctionBlock", "Var", "block_for",
           "make_exported", "render_st", "st_source"]


def st_source(obj: Any, real_type: str = "LREAL") -> str:
    """The Structured Text of the block for ``obj``.

    Parameters
    ----------
    obj : Any
        What :func:`make_exported` returns (or a controller object built directly).
    real_type : str
        ``"LREAL"`` (default) or ``"REAL"``.
    """
    from webtension.errors import ParameterError

    if real_type not in REAL_TYPES:
        raise ParameterError("--type", real_type, "LREAL or REAL")
    return render_st(block_for(obj).retyped(real_type))
