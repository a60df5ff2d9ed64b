"""Controllers by name: the map the CLI, the analysis tools and the experiments use.

=================  ==============================================================
name               class
=================  ==============================================================
``pi``             :class:`webtension.control.pi.PaperPI` (eq. 24)
``pi-industrial``  :class:`webtension.control.industrial_pi.IndustrialPI`
``imc``            :class:`webtension.control.imc.PaperIMC` (eqs. 26–27)
``stc``            :class:`webtension.control.stc.DirectSTR` (Åström & Wittenmark)
``harmonic-imc``   :class:`webtension.control.harmonic_imc.HarmonicIMC`
``repetitive``     :class:`webtension.control.repetitive.RepetitiveController`
=================  ==============================================================

Classes are imported on first use, so importing this module is cheap.

Examples
--------
>>> from webtension.control.registry import CONTROLLER_NAMES, make_controller
>>> CONTROLLER_NAMES
('pi', 'pi-industrial', 'imc', 'stc', 'harmonic-imc', 'repetitive')
>>> ctrl = make_controller("imc", kp=0.5, kimc=10.0, frequency=2.7, sample_period=0.001)
>>> type(ctrl).__name__
'PaperIMC'
>>> make_controller("pid", kp=1.0)
Traceback (most recent call last):
...
webtension.errors.ParameterError: controller = 'pid' is not allowed: must be one of pi, \
pi-industrial, imc, stc, harmonic-imc, repetitive
"""

from __future__ import annotations

import importlib
from typing import Any

from webtension.errors import ParameterError

#: name -> (module, class name)
_REGISTRY: dict[str, tuple[str, str]] = {
    "pi": ("webtension.control.pi", "PaperPI"),
    "pi-industrial": ("webtension.control.industrial_pi", "IndustrialPI"),
    "imc": ("webtension.control.imc", "PaperIMC"),
    "stc": ("webtension.control.stc", "DirectSTR"),
    "harmonic-imc": ("webtension.control.harmonic_imc", "HarmonicIMC"),
    "repetitive": ("webtension.control.repetitive", "RepetitiveController"),
}

#: The registered controller names, in a stable order.
CONTROLLER_NAMES: tuple[str, ...] = tuple(_REGISTRY)


def controller_class(name: str) -> type[Any]:
    """The class registered under ``name``.

    Parameters
    ----------
    name : str
        One of :data:`CONTROLLER_NAMES`.
    """
    try:
        module_name, class_name = _REGISTRY[name]
    except (KeyError, TypeError):
        raise ParameterError("controller", name, "one of " + ", ".join(CONTROLLER_NAMES)) from None
    cls: type[Any] = getattr(importlib.import_module(module_name), class_name)
    return cls


def make_controller(name: str, **options: Any) -> Any:
    """Construct the controller registered under ``name`` with its keyword ``options``.

    Parameters
    ----------
    name : str
        One of :data:`CONTROLLER_NAMES`.
    **options : Any
        Passed to the class's constructor by keyword (see each class for its parameters).
    """
    return controller_class(name)(**options)
