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

Classes are imported on first use, so importing this module is cheap. Each class declares
what it is (:class:`~webtension.control.capabilities.Capabilities`: the disturbance option it
needs, whether it is linear and how it is tuned, its PLC block, its options' ranges);
:func:`capabilities` reads it, so the sweep, ``analyze loop`` and ``export plc`` name no
controller. :func:`register_controller` adds a controller (a plug-in, a test's toy) to every
command that takes a registered name.

Examples
--------
>>> from webtension.control.registry import (CONTROLLER_NAMES, capabilities, controller_names,
...                                          make_controller)
>>> CONTROLLER_NAMES
('pi', 'pi-industrial', 'imc', 'stc', 'harmonic-imc', 'repetitive')
>>> ctrl = make_controller("imc", kp=0.5, kimc=10.0, frequency=2.7, sample_period=0.001)
>>> type(ctrl).__name__
'PaperIMC'
>>> [n for n in controller_names() if capabilities(n).tuning is not None]
['pi', 'pi-industrial', 'imc', 'harmonic-imc']
>>> make_controller("pid", kp=1.0)
Traceback (most recent call last):
...
webtension.errors.ParameterError: controller = 'pid' is not allowed: must be one of pi, \
pi-industrial, imc, stc, harmonic-imc, repetitive
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from webtension.control.capabilities import Capabilities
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


def _dancer_trim() -> type[Controller]:
    from webtension.control.dancer_control import DancerPositionTrim

    return DancerPositionTrim


def _load_cell_pi() -> type[Controller]:
    from webtension.control.dancer_control import LoadCellTensionPI

    return LoadCellTensionPI


#: The speed-trim laws of a driven roller: built from a line's ``[control]`` table (not by
#: name), listed here for what they declare (their PLC blocks).
_ROLLER_LAWS: dict[str, Callable[[], type[Controller]]] = {
    "dancer-trim": _dancer_trim,
    "load-cell-pi": _load_cell_pi,
}

#: name -> loader of the class
_REGISTRY: dict[str, Callable[[], type[Controller]]] = {
    "pi": _pi,
    "pi-industrial": _industrial_pi,
    "imc": _imc,
    "stc": _stc,
    "harmonic-imc": _harmonic_imc,
    "repetitive": _repetitive,
}

#: The built-in controller names, in a stable order (:func:`controller_names` adds the ones
#: registered since).
CONTROLLER_NAMES: tuple[str, ...] = tuple(_REGISTRY)


def controller_names() -> tuple[str, ...]:
    """Every registered controller name: the built-in ones, then those registered since.

    Returns
    -------
    tuple of str
        In registration order.
    """
    return tuple(_REGISTRY)


def register_controller(name: str, loader: Callable[[], type[Controller]]) -> None:
    """Register a controller class under ``name`` for every command that takes one.

    Parameters
    ----------
    name : str
        The new name (``--controller``, ``controller.name`` of a sweep).
    loader : callable
        Returns the class (imported on first use); its ``CAPABILITIES`` say what it is.

    Raises
    ------
    ParameterError
        When ``name`` is taken.

    See Also
    --------
    unregister_controller : removes it again.
    """
    if name in _REGISTRY:
        raise ParameterError("controller", name, "a name not yet registered (taken: "
                             + ", ".join(_REGISTRY) + ")")
    _REGISTRY[name] = loader


def unregister_controller(name: str) -> None:
    """Remove a controller added by :func:`register_controller` (the built-in ones stay).

    Parameters
    ----------
    name : str
        A name added by :func:`register_controller`.

    Raises
    ------
    ParameterError
        When ``name`` is built in or not registered.
    """
    if name in CONTROLLER_NAMES or name not in _REGISTRY:
        raise ParameterError("controller", name, "a controller added by register_controller")
    del _REGISTRY[name]


def capabilities(name: str) -> Capabilities:
    """What the controller registered under ``name`` declares about itself.

    Parameters
    ----------
    name : str
        One of :func:`controller_names`.

    Returns
    -------
    Capabilities
        Its class's ``CAPABILITIES`` (the default :class:`Capabilities` when it declares none).

    Raises
    ------
    ParameterError
        When ``name`` is not registered.
    """
    return _declared(controller_class(name))


def _declared(cls: type) -> Capabilities:
    """A class's ``CAPABILITIES``; the default :class:`Capabilities` when it declares none."""
    declared = getattr(cls, "CAPABILITIES", None)
    return declared if isinstance(declared, Capabilities) else Capabilities()


def class_capabilities(cls: type) -> Capabilities:
    """What a controller class declares (its ``CAPABILITIES``), for a caller holding an object.

    Parameters
    ----------
    cls : type
        A controller class.

    Returns
    -------
    Capabilities
        The default :class:`Capabilities` when it declares none.
    """
    return _declared(cls)


def plc_controllers(actuator: str) -> tuple[str, ...]:
    """The registered laws with a PLC block that drive ``actuator`` (``export plc --controller``).

    Parameters
    ----------
    actuator : str
        ``"dancer"`` or ``"roller"``.

    Returns
    -------
    tuple of str
        Their registered names (for the built-in laws also the names of their blocks), in
        registration order: the controllers, then a driven roller's speed-trim laws.
    """
    out = []
    for name, loader in [*_REGISTRY.items(), *_ROLLER_LAWS.items()]:
        declared = _declared(loader())
        if declared.plc_block is not None and declared.actuator == actuator:
            out.append(name)
    return tuple(out)


def plc_law_class(name: str) -> type[Controller]:
    """The class behind a name :func:`plc_controllers` lists (a controller or a trim law).

    Parameters
    ----------
    name : str
        A registered controller or one of the roller laws (``dancer-trim``,
        ``load-cell-pi``).

    Returns
    -------
    type
        The class; its ``CAPABILITIES.plc_block`` says which block renders it.

    Raises
    ------
    ParameterError
        When ``name`` is neither.
    """
    if name in _ROLLER_LAWS:
        return _ROLLER_LAWS[name]()
    return controller_class(name)


def controller_class(name: str) -> type[Controller]:
    """The class registered under ``name``.

    Parameters
    ----------
    name : str
        One of :func:`controller_names`.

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
        raise ParameterError("controller", name, "one of " + ", ".join(_REGISTRY)) from None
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
        When ``name`` is not registered or an option is outside the range its class declares
        (``Capabilities.ranges``: ``kp = 1e9`` or ``kp = -1`` for a PI), naming the option.

    See Also
    --------
    webtension.sim.simulate : runs any :class:`~webtension.core.contract.Controller`.
    """
    cls = controller_class(name)
    check_declared_ranges(_declared(cls), options)
    return cls(**options)


def check_declared_ranges(caps: Capabilities, options: dict[str, Any]) -> None:
    """Refuse a numeric option outside the range the controller's class declares.

    Every caller that builds a controller from what a user typed (a sweep spec's
    ``[controller]``, ``simulate --param``, ``opcua serve --param``, the page) goes through
    :func:`make_controller`, so the ranges hold everywhere; a value of another type is left to
    the class (which names it).

    Parameters
    ----------
    caps : Capabilities
        The class's declaration.
    options : dict
        Keyword options about to be passed to its constructor.

    Raises
    ------
    ParameterError
        Naming the option, its value and the declared range (SI).

    Examples
    --------
    >>> check_declared_ranges(capabilities("pi"), {"kp": 0.5, "ki": 2.0})
    >>> check_declared_ranges(capabilities("pi"), {"kp": 1e9})
    Traceback (most recent call last):
    ...
    webtension.errors.ParameterError: kp = 1000000000.0 is not allowed: must be in [0, 1000] (SI)
    """
    import math

    for option, (low, high) in caps.ranges.items():
        value = options.get(option)
        if isinstance(value, bool) or not isinstance(value, int | float):
            continue
        if not (math.isfinite(value) and low <= value <= high):
            raise ParameterError(option, value, f"in [{low:g}, {high:g}] (SI)")
