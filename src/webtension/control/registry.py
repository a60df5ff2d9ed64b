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

from collections.abc import Callable
from typing import Any

from webtension.core.contract import Controller
from webtension.errors import ParameterError

# Each controller module is imported on first use, by an ordinary (function-level) import that
# readers, mypy and the architecture test see; importing the registry stays cheap.


def _pi() -> type[Controller]:
    from webtension.control.pi import PaperPI

    return PaperPI


def _industrial_pi() -> type[Controller]:
    from webtension.control.industrial_pi import IndustrialPI

    return IndustrialPI


def _imc() -> type[Controller]:
    from webtension.control.imc import PaperIMC

    return PaperIMC


def _stc() -> type[Controller]:
    from webtension.control.stc import DirectSTR

    return DirectSTR


def _harmonic_imc() -> type[Controller]:
    from webtension.control.harmonic_imc import HarmonicIMC

    return HarmonicIMC


def _repetitive() -> type[Controller]:
    from webtension.control.repetitive import RepetitiveController

    return RepetitiveController


#: name -> loader of the class
_REGISTRY: dict[str, Callable[[], type[Controller]]] = {
    "pi": _pi,
    "pi-industrial": _industrial_pi,
    "imc": _imc,
    "stc": _stc,
    "harmonic-imc": _harmonic_imc,
    "repetitive": _repetitive,
}

#: The registered controller names, in a stable order.
CONTROLLER_NAMES: tuple[str, ...] = tuple(_REGISTRY)


def controller_class(name: str) -> type[Controller]:
    """The class registered under ``name``.

    Parameters
    ----------
    name : str
        One of :data:`CONTROLLER_NAMES`.

    Returns
    -------
    type
        A class whose instances follow :class:`webtension.core.contract.Controller`.

    Raises
    ------
    ParameterError
        When ``name`` is not registered.
    """
    try:
        loader = _REGISTRY[name]
    except (KeyError, TypeError):
        raise ParameterError("controller", name, "one of " + ", ".join(CONTROLLER_NAMES)) from None
    return loader()


def make_controller(name: str, **options: Any) -> Controller:
    """Construct the controller registered under ``name`` with its keyword ``options``.

    Parameters
    ----------
    name : str
        One of :data:`CONTROLLER_NAMES`.
    **options : Any
        Passed to the class's constructor by keyword (see each class for its parameters).

    Returns
    -------
    Controller
        The constructed controller.

    Raises
    ------
    ParameterError
        When ``name`` is not registered or an option is out of range.

    See Also
    --------
    webtension.sim.simulate : runs any :class:`~webtension.core.contract.Controller`.
    """
    return controller_class(name)(**options)
