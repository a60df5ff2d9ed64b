"""Controllers: the paper's PI, IMC and STC, industrial dancer control, and beyond."""

from webtension.control.cascade import Cascade, compose_cascade
from webtension.control.harmonic_imc import HarmonicIMC
from webtension.control.imc import PaperIMC
from webtension.control.industrial_pi import IndustrialPI
from webtension.control.pi import PaperPI
from webtension.control.registry import CONTROLLER_NAMES, controller_class, make_controller
from webtension.control.repetitive import RepetitiveController
from webtension.control.robust import Safeguards
from webtension.control.stc import DirectSTR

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
