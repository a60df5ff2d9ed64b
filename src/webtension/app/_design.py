"""The designer's form: field values in (strings, possibly with units), a validated design out.

The page posts the values of its fields (``"56 fpm"``, ``"8.2 lbf"``, plain SI numbers) to the
server; :func:`parse_design` turns them into a :class:`Design` made of the library's parameter
objects. Bad input is a :class:`~webtension.errors.ParameterError` whose ``field`` is the form
field's name, so the page can show the message under that field.

:data:`DEFAULTS` are the form's initial values (the paper's OSU platform at 56 fpm) and
:data:`PRESETS` the starting points of the page's *Start from* menu.

Examples
--------
>>> design = parse_design({"speed": "200 fpm"})
>>> design.kind, round(design.section.speed, 3)
('passive', 1.016)
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from webtension.core.types import FloatArray
from webtension.errors import ParameterError
from webtension.model.params import Actuator, DancerSection, PassiveDancer, Roller, Web
from webtension.model.presets import (
    OSU_DISTURBANCE_CIRCUMFERENCE,
    OSU_SPEEDS,
    fife_section,
    osu_section,
)
from webtension.units import SI_UNITS, to_si

__all__ = ["BAND_HIGH", "BAND_LOW", "BELLOFRAM_STROKE", "DEFAULTS", "FIELD_RANGES",
           "PAGE_TUNINGS", "PRESETS", "Design", "Disturbance", "LoopSettings", "format_number",
           "loop_gains", "page_controllers", "parse_design"]

#: The tunings (a controller's declared ``Capabilities.tuning``) whose gains the page has
#: fields for: ``"pi"`` sets ``kp`` and ``ki``; ``"imc"`` sets ``kp`` and ``kimc`` at the IMC
#: frequency.
PAGE_TUNINGS = ("pi", "imc")


#: The Bellofram cylinder's stroke on the paper's OSU platform, m (paper, Section 5).
BELLOFRAM_STROKE = 0.0457


def format_number(value: float) -> str:
    """``value`` with 6 significant digits, as the form shows it."""
    return f"{value:.6g}"


_g = format_number


def _preset_defaults() -> dict[str, str]:
    """The form's initial values: the OSU platform preset (``presets.osu_section``) at 56 fpm."""
    s = osu_section()
    assert s.dancer is not None and s.actuator is not None
    assert s.web.modulus is not None and s.web.width is not None
    assert s.web.thickness is not None
    return {
        "web_input": "ea", "ea": _g(s.EA), "modulus": _g(s.web.modulus),
        "width": _g(s.web.width), "thickness": _g(s.web.thickness),
        "L1": _g(s.L1), "L2": _g(s.L2), "speed": _g(s.speed), "tension": _g(s.tension),
        "radius": _g(s.roller.radius), "inertia": _g(s.roller.inertia),
        "dancer": "passive", "model": "paper",
        "mass": _g(s.dancer.mass), "spring": _g(s.dancer.spring),
        "damping": _g(s.dancer.damping),
        "bandwidth_hz": _g(s.actuator.bandwidth_hz), "stroke": _g(BELLOFRAM_STROKE),
        "max_velocity": _g(s.actuator.max_velocity),
        "disturbance": "roller", "freq_hz": "0.74",
        "circumference": _g(OSU_DISTURBANCE_CIRCUMFERENCE), "amplitude": "2.0",
        "harmonics": "1",
        "controller": "pi", "kp": "5e-4", "ki": "2e-3", "kimc": "1e-4", "imc_freq_hz": "auto",
        "sample_period": "1e-3", "duration": "20",
    }


#: Default value of every form field (the OSU endless platform at 56 fpm; assumptions in
#: ``webtension.model.presets``). Gains: a PI that is stable with margin on this plant and an
#: IMC that removes the 0.74 Hz disturbance in a few seconds.
DEFAULTS: dict[str, str] = _preset_defaults()


def _fife_active() -> dict[str, str]:
    s = fife_section()
    assert s.actuator is not None
    return {**DEFAULTS, "L1": _g(s.L1), "L2": _g(s.L2), "speed": _g(s.speed),
            "tension": _g(s.tension), "dancer": "active",
            "bandwidth_hz": _g(s.actuator.bandwidth_hz), "stroke": _g(s.actuator.stroke),
            "max_velocity": _g(s.actuator.max_velocity), "disturbance": "frequency",
            "freq_hz": "5.5", "controller": "imc", "kp": "1e-4", "kimc": "1e-4",
            "duration": "10"}


#: Starting points offered by the page: the paper's experiments (Section 5) on the presets.
PRESETS: dict[str, dict[str, str]] = {
    "OSU platform, passive dancer, 56 fpm": DEFAULTS,
    "OSU platform, passive dancer, 200 fpm": {**DEFAULTS, "speed": _g(OSU_SPEEDS[1])},
    "OSU platform, active dancer (PI), 56 fpm": {**DEFAULTS, "dancer": "active"},
    "OSU platform, active dancer (IMC), 56 fpm": {**DEFAULTS, "dancer": "active",
                                                  "controller": "imc"},
    "Fife line, active dancer (IMC), 300 fpm, 5.5 Hz": _fife_active(),
}

#: The disturbance band is [BAND_LOW * f0, BAND_HIGH * n * f0] for n harmonics of f0.
BAND_LOW = 0.8
BAND_HIGH = 1.25


@dataclass(frozen=True)
class Disturbance:
    """A periodic upstream tension disturbance T0(t) = Σ_n (A/n) sin(2π n f0 t).

    Parameters
    ----------
    fundamental_hz : float
        f0, Hz (from an out-of-round roller: line speed / circumference).
    amplitude : float
        A, the fundamental's amplitude in T0, N.
    harmonics : int
        Number n of harmonics (1 = a pure sinusoid); harmonic h has amplitude A/h.
    circumference : float or None
        The out-of-round roller's circumference, m, when the frequency came from it.
    """

    fundamental_hz: float
    amplitude: float
    harmonics: int = 1
    circumference: float | None = None

    @property
    def band_hz(self) -> tuple[float, float]:
        """The band the disturbance occupies, Hz: [0.8 f0, 1.25 n f0]."""
        return BAND_LOW * self.fundamental_hz, BAND_HIGH * self.harmonics * self.fundamental_hz

    def signal(self, t: FloatArray) -> FloatArray:
        """T0(t), N, at the times ``t`` (s)."""
        out = np.zeros_like(t)
        for h in range(1, self.harmonics + 1):
            out += self.amplitude / h * np.sin(2 * np.pi * h * self.fundamental_hz * t)
        return out


def page_controllers() -> tuple[str, ...]:
    """The registered controllers the page can run and tune, by what they declare.

    A controller qualifies when its ``Capabilities.tuning`` is one of :data:`PAGE_TUNINGS`
    (the page has fields for those gains) and it needs no disturbance option other than a
    frequency (the page's IMC frequency).

    Returns
    -------
    tuple of str
        In registration order.
    """
    from webtension.control.registry import capabilities, controller_names

    return tuple(n for n in controller_names() if capabilities(n).tuning in PAGE_TUNINGS
                 and capabilities(n).disturbance in (None, "frequency"))


def loop_gains(loop: LoopSettings) -> dict[str, float]:
    """The constructor options of the loop's controller, from what its class declares.

    Parameters
    ----------
    loop : LoopSettings
        The page's loop.

    Returns
    -------
    dict
        ``kp`` and ``ki`` (a ``"pi"`` tuning) or ``kp``, ``kimc`` and the disturbance option
        (``frequency``: the IMC frequency); without ``sample_period``.
    """
    from webtension.control.registry import capabilities

    caps = capabilities(loop.controller)
    if caps.tuning == "pi":
        return {"kp": loop.kp, "ki": loop.ki}
    return {"kp": loop.kp, "kimc": loop.kimc,
            **caps.disturbance_options(loop.imc_freq_hz, line_speed=math.nan)}


@dataclass(frozen=True)
class LoopSettings:
    """The active dancer's outer tension loop and the time-response settings.

    Parameters
    ----------
    controller : str
        A registered controller the page runs (:func:`page_controllers`): ``"pi"`` (eq. 24),
        ``"imc"`` (eqs. 26–27), or any that declares one of :data:`PAGE_TUNINGS`.
    kp, ki : float
        Proportional (m/s per N) and integral (m/s per N·s) gains.
    kimc : float
        The IMC resonator gain K_imc (m/s per N).
    imc_freq_hz : float
        The IMC's internal-model frequency ϖ/2π, Hz.
    sample_period : float
        T_s, s.
    duration : float
        Length of the simulated time response, s.
    """

    controller: str
    kp: float
    ki: float
    kimc: float
    imc_freq_hz: float
    sample_period: float
    duration: float


@dataclass(frozen=True)
class Design:
    """Everything the page describes: the section, the dancer kind, disturbance and loop.

    Parameters
    ----------
    section : DancerSection
        Web, rollers, spans, operating point, and the passive dancer or the actuator.
    kind : str
        ``"passive"`` or ``"active"``.
    disturbance : Disturbance
        The upstream tension disturbance.
    loop : LoopSettings
        Controller (used when ``kind == "active"``) and simulation settings.
    x_terms : bool
        Use the paper's model as published (with the X terms of eqs. 2 and 4), or the
        first-principles model without them.
    """

    section: DancerSection
    kind: str
    disturbance: Disturbance
    loop: LoopSettings
    x_terms: bool = True


#: Physical range of every numeric form field: (dimension, lowest, highest) in SI. A value
#: outside it is refused naming the field, before any model sees it (an EA of 1e300 N or a
#: roller inertia of 1e-300 kg·m² would only make the linear algebra fail). The ranges are wide
#: enough for any real line, from lab rigs to paper machines.
FIELD_RANGES: dict[str, tuple[str, float, float]] = {
    "ea": ("force", 1.0, 1e10),
    "modulus": ("modulus", 1e6, 1e12),
    "width": ("length", 1e-3, 10.0),
    "thickness": ("length", 1e-7, 0.1),
    "tension": ("force", 0.01, 1e6),
    "L1": ("length", 0.01, 100.0),
    "L2": ("length", 0.01, 100.0),
    "speed": ("speed", 1e-3, 50.0),
    "radius": ("length", 1e-3, 2.0),
    "inertia": ("inertia", 1e-7, 1e4),
    "mass": ("mass", 1e-3, 1e4),
    "spring": ("stiffness", 0.0, 1e8),
    "damping": ("damping", 0.0, 1e6),
    "bandwidth_hz": ("frequency", 0.01, 1e3),
    "stroke": ("length", 1e-5, 10.0),
    "max_velocity": ("speed", 1e-3, 100.0),
    "circumference": ("length", 1e-3, 100.0),
    "freq_hz": ("frequency", 1e-3, 1e4),
    "amplitude": ("force", 1e-6, 1e6),
    "harmonics": ("dimensionless", 1.0, 10.0),
    "kp": ("dimensionless", 0.0, 1e3),
    "ki": ("dimensionless", 0.0, 1e4),
    "kimc": ("dimensionless", 0.0, 1e3),
    "imc_freq_hz": ("frequency", 1e-3, 1e4),
    "sample_period": ("time", 1e-4, 0.05),
    "duration": ("time", 1.0, 120.0),
}
#: Longest text accepted in a field (a number with a unit needs a few dozen characters).
MAX_FIELD_CHARS = 64
#: The longest simulated record, s (the upper end of ``duration``).
MAX_DURATION = FIELD_RANGES["duration"][2]


def _field(values: Mapping[str, Any], name: str) -> Any:
    value = values.get(name, DEFAULTS.get(name))
    if isinstance(value, str):
        value = value.strip()
        if value == "":
            raise ParameterError(name, value, "a value (it is empty)")
        if len(value) > MAX_FIELD_CHARS:
            raise ParameterError(name, value[:20] + "...",
                                 f"at most {MAX_FIELD_CHARS} characters")
    elif value is None:
        raise ParameterError(name, value, "a value (it is missing)")
    elif isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(name, value, "a number or a text such as '56 fpm'")
    return value


def _choice(values: Mapping[str, Any], name: str, allowed: tuple[str, ...]) -> str:
    value = str(_field(values, name)).lower()
    if value not in allowed:
        raise ParameterError(name, value, "one of " + ", ".join(allowed))
    return value


def _ranged(values: Mapping[str, Any], name: str) -> float:
    """The field in SI, inside its :data:`FIELD_RANGES` (else a ParameterError naming it)."""
    dimension, low, high = FIELD_RANGES[name]
    raw = _field(values, name)
    try:
        value = to_si(raw, dimension, name)
    except (OverflowError, ArithmeticError):
        value = math.inf
    if not low <= value <= high:  # also refuses NaN
        unit = SI_UNITS[dimension]
        raise ParameterError(name, raw, f"between {low:g} and {high:g}" + (
            f" {unit}" if unit else "") + " (finite)")
    return value


def _section(values: Mapping[str, Any]) -> DancerSection:
    if values.get("web_input", DEFAULTS["web_input"]) == "material":
        web = Web(modulus=_ranged(values, "modulus"), width=_ranged(values, "width"),
                  thickness=_ranged(values, "thickness"))
    else:
        web = Web(ea=_ranged(values, "ea"))
    if web.EA > FIELD_RANGES["ea"][2]:
        raise ParameterError("modulus", _field(values, "modulus"),
                             f"such that E × width × thickness <= {FIELD_RANGES['ea'][2]:g} N")
    roller = Roller(radius=_ranged(values, "radius"), inertia=_ranged(values, "inertia"))
    dancer = PassiveDancer(mass=_ranged(values, "mass"), spring=_ranged(values, "spring"),
                           damping=_ranged(values, "damping"))
    actuator = Actuator(bandwidth_hz=_ranged(values, "bandwidth_hz"),
                        stroke=_ranged(values, "stroke"),
                        max_velocity=_ranged(values, "max_velocity"))
    return DancerSection(web=web, roller=roller, L1=_ranged(values, "L1"),
                         L2=_ranged(values, "L2"), speed=_ranged(values, "speed"),
                         tension=_ranged(values, "tension"), dancer=dancer, actuator=actuator)


def _disturbance(values: Mapping[str, Any], speed: float, nyquist: float) -> Disturbance:
    harmonics_value = _ranged(values, "harmonics")
    if harmonics_value != int(harmonics_value):
        raise ParameterError("harmonics", _field(values, "harmonics"), "a whole number")
    harmonics = int(harmonics_value)
    mode = _choice(values, "disturbance", ("frequency", "roller"))
    circumference: float | None = None
    lowest = 3.0 / MAX_DURATION  # three periods in the longest record
    if mode == "roller":
        circumference = _ranged(values, "circumference")
        f0 = speed / circumference
        source = "circumference"
        if harmonics * f0 > 0.4 * nyquist:
            raise ParameterError("circumference", _field(values, "circumference"),
                                 f"large enough that {harmonics} harmonic(s) of speed/"
                                 f"circumference stay below {0.4 * nyquist:g} Hz")
    else:
        f0 = _ranged(values, "freq_hz")
        source = "freq_hz"
        if harmonics * f0 > 0.4 * nyquist:
            raise ParameterError("freq_hz", _field(values, "freq_hz"),
                                 f"with its harmonics below {0.4 * nyquist:g} Hz (0.4/T_s)")
    if f0 < lowest:
        raise ParameterError(source, _field(values, source),
                             f"giving a disturbance of at least {lowest:g} Hz (three periods "
                             f"in the longest record, {MAX_DURATION:g} s); it gives {f0:.3g} Hz")
    return Disturbance(f0, _ranged(values, "amplitude"), harmonics, circumference)


def parse_design(values: Mapping[str, Any]) -> Design:
    """Validate the page's field values and build the :class:`Design`.

    Every numeric field must lie in its :data:`FIELD_RANGES` (physical units, finite).

    Parameters
    ----------
    values : mapping
        Field name → value (a number, or a string with or without a unit). Missing fields take
        :data:`DEFAULTS`.

    Returns
    -------
    Design

    Raises
    ------
    ParameterError
        Naming the offending field (its ``field`` attribute is the form field's name).

    Examples
    --------
    >>> d = parse_design({"speed": "200 fpm", "circumference": "0.38 m"})
    >>> round(d.disturbance.fundamental_hz, 3)
    2.674
    >>> parse_design({"L1": "-1"})
    Traceback (most recent call last):
    ...
    webtension.errors.ParameterError: L1 = '-1' is not allowed: must be between 0.01 and 100 m ...
    """
    section = _section(values)
    kind = _choice(values, "dancer", ("passive", "active"))
    sample_period = _ranged(values, "sample_period")
    nyquist = 0.5 / sample_period
    disturbance = _disturbance(values, section.speed, nyquist)
    f0 = disturbance.fundamental_hz

    controller = _choice(values, "controller", page_controllers())
    imc_text = str(_field(values, "imc_freq_hz")).lower()
    if imc_text == "auto":
        imc_freq = f0
    else:
        imc_freq = _ranged(values, "imc_freq_hz")
        if imc_freq >= nyquist:
            raise ParameterError("imc_freq_hz", imc_text, f"below the Nyquist {nyquist:g} Hz")
    duration = _ranged(values, "duration")
    if duration / sample_period > 200_000:
        raise ParameterError("duration", _field(values, "duration"),
                             "at most 200000 samples (duration / sample_period)")
    if duration * f0 < 3:
        raise ParameterError("duration", _field(values, "duration"),
                             f"long enough for 3 periods of the disturbance (>= {3 / f0:.3g} s)")
    loop = LoopSettings(controller=controller, kp=_ranged(values, "kp"),
                        ki=_ranged(values, "ki"), kimc=_ranged(values, "kimc"),
                        imc_freq_hz=imc_freq, sample_period=sample_period, duration=duration)
    x_terms = _choice(values, "model", ("paper", "physical")) == "paper"
    return Design(section=section, kind=kind, disturbance=disturbance, loop=loop,
                  x_terms=x_terms)
