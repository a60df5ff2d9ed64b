"""Controllers: the paper's PI, IMC and STC, industrial dancer control, and beyond.

Names are imported on first use (``webtension.control.PaperPI`` loads only
:mod:`webtension.control.pi`), so code that needs the controller contract
(:mod:`webtension.control.base`) does not load every controller.
"""

from __future__ import annotations

from types import ModuleType
from typing import TYPE_CHECKING

from webtension.core.lazy import attach

if TYPE_CHECKING:
    from webtension.control.cascade import Cascade, compose_cascade  # noqa: F401
    from webtension.control.harmonic_imc import HarmonicIMC  # noqa: F401
    from webtension.control.imc import PaperIMC  # noqa: F401
    from webtension.control.industrial_pi import IndustrialPI  # noqa: F401
    from webtension.control.pi import PaperPI  # noqa: F401
    from webtension.control.registry import (  # noqa: F401
        CONTROLLER_NAMES,
        controller_class,
        make_controller,
    )
    from webtension.control.repetitive import RepetitiveController  # noqa: F401
    from webtension.control.robust import Safeguards  # noqa: F401
    from webtension.control.stc import DirectSTR  # noqa: F401

_LAZY: dict[str, str] = {
    "Cascade": "cascade",
    "compose_cascade": "cascade",
    "HarmonicIMC": "harmonic_imc",
    "PaperIMC": "imc",
    "IndustrialPI": "industrial_pi",
    "PaperPI": "pi",
    "CONTROLLER_NAMES": "registry",
    "controller_class": "registry",
    "make_controller": "registry",
    "RepetitiveController": "repetitive",
    "Safeguards": "robust",
    "DirectSTR": "stc",
}

__all__ = [
    "CONTROLLER_NAMES",
    "Cascade",
    "DirectSTR",
    "HarmonicIMC",
    "IndustrialPI",
    "PaperIMC",
    "PaperPI",
    "RepetitiveController",
    "Safeguards",
    "compose_cascade",
    "controller_class",
    "make_controller",
]


def _module(name: str) -> ModuleType:
    """The submodule ``name``, imported now (plain imports: visible to readers and mypy)."""
    if name == "cascade":
        from webtension.control import cascade

        return cascade
    if name == "harmonic_imc":
        from webtension.control import harmonic_imc

        return harmonic_imc
    if name == "imc":
        from webtension.control import imc

        return imc
    if name == "industrial_pi":
        from webtension.control import industrial_pi

        return industrial_pi
    if name == "pi":
        from webtension.control import pi

        return pi
    if name == "registry":
        from webtension.control import registry

        return registry
    if name == "repetitive":
        from webtension.control import repetitive

        return repetitive
    if name == "robust":
        from webtension.control import robust

        return robust
    from webtension.control import stc

    return stc


__getattr__, __dir__ = attach(globals(), _LAZY, _module)
