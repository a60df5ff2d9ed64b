"""What a controller class is, declared on the class and read through the registry.

Callers (the sweep, ``analyze loop``, ``export plc``, the page, the OPC UA server) ask
:func:`webtension.control.registry.capabilities` instead of knowing controllers by name, so a
new controller is added by declaring its :class:`Capabilities` and registering it:

- ``disturbance``: the constructor option that fixes the disturbance it rejects, and in what
  form: ``"frequency"`` (Hz) or ``"circumference"`` (m, of the out-of-round roller: the internal
  model follows the line speed). A caller that knows the disturbance frequency of the line
  fills it in with :meth:`Capabilities.disturbance_options` when the user gave none (its
  default: the line's disturbance frequency);
- ``linear``: the law has a fixed linear part, ``transfer_function()``, which ``analyze
  loop`` analyses (a self-tuning regulator has none);
- ``tuning``: how ``analyze loop`` tunes gains left out (``"pi"``: ``kp``/``ki`` with
  :func:`~webtension.design.tuning.tune_pi`; ``"imc"``: ``kimc`` with ``tune_imc``;
  ``"harmonic"``: the adaptation gain of a resonator bank), None when it cannot;
- ``actuator``: what the command drives: ``"dancer"`` (an active dancer's velocity) or
  ``"roller"`` (a driven roller's speed trim);
- ``plc_block``: the PLC function block that renders it, one ``webtension export plc``
  generates (``"pi"``, ``"imc"``, ...; for the built-in laws also their registered name, which
  ``export plc --controller`` takes), None when it has none;
- ``ranges``: the finite range of each numeric constructor option, in SI, checked by the
  commands before anything is computed.

Examples
--------
>>> from webtension.control.registry import capabilities
>>> caps = capabilities("imc")
>>> caps.linear, caps.disturbance, caps.plc_block
(True, 'frequency', 'imc')
>>> caps.disturbance_options(2.5, line_speed=1.0)
{'frequency': 2.5}
>>> capabilities("harmonic-imc").disturbance_options(2.5, line_speed=1.0)
{'circumference': 0.4}
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

from webtension.errors import ParameterError

__all__ = ["ACTUATORS", "DISTURBANCE_FORMS", "TUNINGS", "Capabilities"]

#: Forms in which a controller takes its disturbance: option name -> what it holds.
DISTURBANCE_FORMS = {"frequency": "the disturbance frequency, Hz",
                     "circumference": "the out-of-round roller's circumference, m"}
#: What a controller's command drives.
ACTUATORS = ("dancer", "roller")
#: How ``analyze loop`` tunes the gains left out.
TUNINGS = ("pi", "imc", "harmonic")


@dataclass(frozen=True)
class Capabilities:
    """What a controller class declares about itself (see the module's docstring).

    Parameters
    ----------
    disturbance : str, optional
        ``"frequency"`` or ``"circumference"``: the constructor option that fixes the rejected
        disturbance; None when the law needs none.
    linear : bool
        It has a fixed linear part (``transfer_function()``).
    tuning : str, optional
        ``"pi"``, ``"imc"`` or ``"harmonic"``: how ``analyze loop`` tunes gains left out.
    actuator : str
        ``"dancer"`` or ``"roller"``.
    plc_block : str, optional
        The PLC block that renders it (one ``export plc`` generates).
    ranges : mapping of str to (float, float)
        Constructor option -> (low, high), SI, both inclusive.
    """

    disturbance: str | None = None
    linear: bool = False
    tuning: str | None = None
    actuator: str = "dancer"
    plc_block: str | None = None
    ranges: Mapping[str, tuple[float, float]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.disturbance is not None and self.disturbance not in DISTURBANCE_FORMS:
            raise ParameterError("disturbance", self.disturbance, ", ".join(DISTURBANCE_FORMS))
        if self.tuning is not None and self.tuning not in TUNINGS:
            raise ParameterError("tuning", self.tuning, ", ".join(TUNINGS))
        if self.actuator not in ACTUATORS:
            raise ParameterError("actuator", self.actuator, ", ".join(ACTUATORS))
        if self.tuning is not None and not self.linear:
            raise ParameterError("tuning", self.tuning, "None for a law without a linear part")
        for name, (low, high) in self.ranges.items():
            if not low <= high:
                raise ParameterError(f"ranges[{name!r}]", (low, high), "low <= high")
        object.__setattr__(self, "ranges", MappingProxyType(dict(self.ranges)))

    @property
    def needs_disturbance(self) -> bool:
        """Whether the constructor needs the disturbance (a frequency or a circumference)."""
        return self.disturbance is not None

    def disturbance_options(self, frequency_hz: float, line_speed: float) -> dict[str, Any]:
        """The constructor option that rejects a disturbance at ``frequency_hz``.

        Parameters
        ----------
        frequency_hz : float
            The disturbance frequency, Hz (a line's: speed over the out-of-round roller's
            circumference).
        line_speed : float
            The web speed, m/s (turns the frequency into a circumference).

        Returns
        -------
        dict
            ``{"frequency": f}``, ``{"circumference": speed / f}``, or ``{}`` when the law
            needs none.
        """
        if self.disturbance == "frequency":
            return {"frequency": float(frequency_hz)}
        if self.disturbance == "circumference":
            return {"circumference": float(line_speed) / float(frequency_hz)}
        return {}
