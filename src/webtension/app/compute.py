"""What the designer page computes: a form's values in, the plots' data and the warnings out.

The page posts the values of its fields (strings, possibly with units such as ``"56 fpm"``) to
``/api/compute``; :func:`parse_design` turns them into a validated :class:`Design` (the
library's parameter objects: bad input is a :class:`~webtension.errors.ParameterError` whose
``field`` is the form field's name), and :func:`evaluate` returns a JSON-ready dictionary with

- ``frequency``: r(ω) of the passive dancer (eq. 22) and the paper's full T2/T0 (eq. 18), or the
  closed-loop sensitivity |S| of the active dancer's tension loop and its T2/T0 attenuation;
- ``time``: the span-2 tension deviation T2(t) for the disturbance, with the dancer and with the
  dancer locked, and the dancer displacement X(t);
- ``spectrum``: the amplitude spectrum of both tension traces (the paper's FFT, Section 5);
- ``metrics`` and ``warnings``.

Every number comes from the library; this module only assembles the calls.

Examples
--------
>>> design = parse_design({**DEFAULTS, "L2": "3.0"})
>>> result = evaluate(design)
>>> [w["code"] for w in result["warnings"]]
['span_ratio']
>>> result["metrics"]["resonance_hz"] > 0
True
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import control
import numpy as np

from webtension.analysis.closed_loop import ActuatorLag, analyze_loop
from webtension.analysis.constraint import check_active_constraint
from webtension.analysis.spectrum import amplitude_at, amplitude_spectrum
from webtension.control.registry import make_controller
from webtension.core.types import FloatArray
from webtension.design.tuning import MarginSpec, tune_imc, tune_pi
from webtension.errors import ParameterError
from webtension.model.paper_active import (
    active_state_space,
    active_transfer_functions,
)
from webtension.model.paper_passive import passive_state_space, passive_transfer_functions
from webtension.model.params import Actuator, DancerSection, PassiveDancer, Roller, Web, positive
from webtension.model.presets import (
    OSU_DISTURBANCE_CIRCUMFERENCE,
    OSU_SPEEDS,
    fife_section,
    osu_section,
)
from webtension.model.simplified_passive import (
    attenuation_ratio,
    low_frequency_ratio,
    resonance_hz,
)
from webtension.sim.lti import LoopOptions, n_samples_of, simulate_loop
from webtension.units import to_si

__all__ = [
    "DEFAULTS",
    "PRESETS",
    "Disturbance",
    "LoopSettings",
    "Design",
    "parse_design",
    "evaluate",
    "design_to_toml",
    "tune_gains",
]


#: The Bellofram cylinder's stroke on the paper's OSU platform, m (paper, Section 5).
BELLOFRAM_STROKE = 0.0457


def _g(value: float) -> str:
    return f"{value:.6g}"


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

#: Frequency grid of the frequency-response plot, Hz.
PLOT_FREQ_HZ: FloatArray = np.logspace(-2, 2, 400)
#: At most this many points of a time trace are sent to the page.
MAX_TRACE_POINTS = 1500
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


@dataclass(frozen=True)
class LoopSettings:
    """The active dancer's outer tension loop and the time-response settings.

    Parameters
    ----------
    controller : str
        ``"pi"`` (eq. 24) or ``"imc"`` (eqs. 26–27).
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


def _field(values: Mapping[str, Any], name: str) -> Any:
    value = values.get(name, DEFAULTS.get(name))
    if isinstance(value, str):
        value = value.strip()
        if value == "":
            raise ParameterError(name, value, "a value (it is empty)")
    if value is None:
        raise ParameterError(name, value, "a value (it is missing)")
    return value


def _choice(values: Mapping[str, Any], name: str, allowed: tuple[str, ...]) -> str:
    value = str(_field(values, name)).lower()
    if value not in allowed:
        raise ParameterError(name, value, "one of " + ", ".join(allowed))
    return value


def _number(values: Mapping[str, Any], name: str, dimension: str = "dimensionless") -> float:
    return to_si(_field(values, name), dimension, name)


def _bounded(values: Mapping[str, Any], name: str, dimension: str, low: float,
             high: float) -> float:
    value = _number(values, name, dimension)
    if not low <= value <= high:
        raise ParameterError(name, _field(values, name), f"between {low:g} and {high:g}")
    return value


def parse_design(values: Mapping[str, Any]) -> Design:
    """Validate the page's field values and build the :class:`Design`.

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
    webtension.errors.ParameterError: L1 = '-1' is not allowed: must be > 0 ...
    """
    if values.get("web_input", DEFAULTS["web_input"]) == "material":
        web = Web(modulus=_field(values, "modulus"), width=_field(values, "width"),
                  thickness=_field(values, "thickness"))
    else:
        web = Web(ea=_field(values, "ea"))
    roller = Roller(radius=_field(values, "radius"), inertia=_field(values, "inertia"))
    kind = _choice(values, "dancer", ("passive", "active"))
    dancer = PassiveDancer(mass=_field(values, "mass"), spring=_field(values, "spring"),
                           damping=_field(values, "damping"))
    actuator = Actuator(bandwidth_hz=_field(values, "bandwidth_hz"),
                        stroke=_field(values, "stroke"),
                        max_velocity=_field(values, "max_velocity"))
    section = DancerSection(web=web, roller=roller, L1=_field(values, "L1"),
                            L2=_field(values, "L2"), speed=_field(values, "speed"),
                            tension=_field(values, "tension"), dancer=dancer, actuator=actuator)

    sample_period = _bounded(values, "sample_period", "time", 1e-4, 0.05)
    nyquist = 0.5 / sample_period
    harmonics = int(_bounded(values, "harmonics", "dimensionless", 1, 10))
    mode = _choice(values, "disturbance", ("frequency", "roller"))
    circumference: float | None = None
    if mode == "roller":
        circumference = positive("circumference", _field(values, "circumference"), "length")
        f0 = section.speed / circumference
        if harmonics * f0 > 0.4 * nyquist:
            raise ParameterError("circumference", _field(values, "circumference"),
                                 f"large enough that {harmonics} harmonic(s) of speed/"
                                 f"circumference stay below {0.4 * nyquist:g} Hz")
    else:
        f0 = positive("freq_hz", _field(values, "freq_hz"), "frequency")
        if harmonics * f0 > 0.4 * nyquist:
            raise ParameterError("freq_hz", _field(values, "freq_hz"),
                                 f"with its harmonics below {0.4 * nyquist:g} Hz (0.4/T_s)")
    amplitude = positive("amplitude", _field(values, "amplitude"), "force")
    disturbance = Disturbance(f0, amplitude, harmonics, circumference)

    controller = _choice(values, "controller", ("pi", "imc"))
    imc_text = str(_field(values, "imc_freq_hz")).lower()
    if imc_text == "auto":
        imc_freq = f0
    else:
        imc_freq = positive("imc_freq_hz", _field(values, "imc_freq_hz"), "frequency")
        if imc_freq >= nyquist:
            raise ParameterError("imc_freq_hz", imc_text, f"below the Nyquist {nyquist:g} Hz")
    duration = _bounded(values, "duration", "time", 1.0, 120.0)
    if duration / sample_period > 200_000:
        raise ParameterError("duration", _field(values, "duration"),
                             "at most 200000 samples (duration / sample_period)")
    if duration * f0 < 3:
        raise ParameterError("duration", _field(values, "duration"),
                             f"long enough for 3 periods of the disturbance (>= {3 / f0:.3g} s)")
    loop = LoopSettings(controller=controller, kp=_number(values, "kp"),
                        ki=_number(values, "ki"), kimc=_number(values, "kimc"),
                        imc_freq_hz=imc_freq, sample_period=sample_period, duration=duration)
    x_terms = _choice(values, "model", ("paper", "physical")) == "paper"
    return Design(section=section, kind=kind, disturbance=disturbance, loop=loop,
                  x_terms=x_terms)


# --------------------------------------------------------------------------------------------
# Library calls: the models, the controllers, the closed-loop simulation and the spectrum.
# --------------------------------------------------------------------------------------------

def _active_plant(section: DancerSection, x_terms: bool) -> control.StateSpace:
    """Eqs (1)–(6) behind the actuator lag: inputs T0, T3, U_cmd; outputs T2, X, U."""
    assert section.actuator is not None
    lag = control.ss(ActuatorLag(section.actuator.bandwidth_hz).transfer_function(),
                     inputs="U_cmd", outputs="U", name="actuator")
    dancer = active_state_space(section, x_terms=x_terms)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # T1 is an output nobody reads
        return control.interconnect([lag, dancer], inplist=["T0", "T3", "U_cmd"],
                                    outlist=["T2", "X", "U"], inputs=["T0", "T3", "U_cmd"],
                                    outputs=["T2", "X", "U"])


def _controller(loop: LoopSettings, *, locked: bool = False) -> Any:
    """The outer-loop controller of the page (``locked``: the zero controller, U = 0)."""
    if locked:
        return make_controller("pi", kp=0.0, ki=0.0, sample_period=loop.sample_period)
    if loop.controller == "pi":
        return make_controller("pi", kp=loop.kp, ki=loop.ki, sample_period=loop.sample_period)
    return make_controller("imc", kp=loop.kp, kimc=loop.kimc, frequency=loop.imc_freq_hz,
                           sample_period=loop.sample_period)


def _run(plant: control.StateSpace, controller: Any, control_input: str, loop: LoopSettings,
         disturbance: Disturbance) -> tuple[FloatArray, dict[str, FloatArray], float | None]:
    """Time, outputs by name and the divergence time of the sampled loop (T0 disturbed)."""
    n_in = len(plant.input_labels)

    def inputs(times: FloatArray) -> FloatArray:
        out = np.zeros((times.size, n_in))
        out[:, 0] = disturbance.signal(times)
        return out

    options = LoopOptions(control_input=control_input, measurement_output="T2",
                          disturbance=inputs, on_divergence="flag", divergence_limit=1e9)
    result = simulate_loop(plant, controller, duration=loop.duration, options=options)
    outputs = {name: result.outputs[:, i] for i, name in enumerate(result.output_names)}
    times = np.arange(n_samples_of(loop.duration, loop.sample_period),
                      dtype=np.float64) * loop.sample_period
    return times, outputs, result.diverged_time


# --------------------------------------------------------------------------------------------
# Assembling the page's data.
# --------------------------------------------------------------------------------------------

def _sig(values: FloatArray, digits: int = 6) -> list[float | None]:
    """A JSON-safe list with ``digits`` significant digits; NaN and infinities become ``None``
    (a gap in the plot)."""
    out: list[float | None] = []
    for v in np.asarray(values, dtype=float).tolist():
        out.append(float(f"{v:.{digits}g}") if math.isfinite(v) else None)
    return out


def _decimate(n: int) -> slice:
    return slice(0, n, max(1, math.ceil(n / MAX_TRACE_POINTS)))


def evaluate(design: Design) -> dict[str, Any]:
    """Compute the plots, metrics and warnings of a design.

    Parameters
    ----------
    design : Design
        From :func:`parse_design`.

    Returns
    -------
    dict
        JSON-ready: ``kind``, ``frequency``, ``time``, ``spectrum`` (each with ``x``, ``series``
        of ``{"name", "values"}``, axis labels), ``metrics`` and ``warnings`` (a list of
        ``{"code", "field", "message"}``).
    """
    s, dist, loop = design.section, design.disturbance, design.loop
    assert s.actuator is not None
    fs = 1.0 / loop.sample_period
    f0 = dist.fundamental_hz
    freq = PLOT_FREQ_HZ[PLOT_FREQ_HZ < 0.45 * fs]
    warnings_out: list[dict[str, str]] = []
    constraint = check_active_constraint(s, model="paper" if design.x_terms else "physical")
    metrics: dict[str, Any] = {
        "fundamental_hz": f0,
        "band_hz": list(dist.band_hz),
        "K1_N_per_m": s.K1,
        "K2_N_per_m": s.K2,
        "EA_N": s.EA,
        "non_minimum_phase": constraint.non_minimum_phase,
        "rhp_zeros": [[float(z.real), float(z.imag)] for z in constraint.rhp_zeros],
    }
    active = _active_plant(s, design.x_terms)
    locked_mag = np.abs(np.ravel(
        active_transfer_functions(s, x_terms=design.x_terms)["T0_to_T2"](2j * np.pi * freq)))
    t, locked_out, _ = _run(active, _controller(loop, locked=True), "U_cmd", loop, dist)
    t2_locked = locked_out["T2"]

    if design.kind == "passive":
        assert s.dancer is not None
        # No actuator: the force input F of eq. (14) is held at zero.
        _, outputs, diverged = _run(passive_state_space(s, x_terms=design.x_terms),
                                    _controller(loop, locked=True), "F", loop, dist)
        r = attenuation_ratio(freq, s)
        full = np.abs(np.ravel(passive_transfer_functions(s, x_terms=design.x_terms)
                               ["T0_to_T2"](2j * np.pi * freq)))
        resonance = resonance_hz(s)
        metrics.update(
            resonance_hz=resonance,
            low_frequency_ratio=low_frequency_ratio(s),
            r_at_fundamental=float(attenuation_ratio([f0], s)[0]),
        )
        frequency: dict[str, Any] = {
            "title": "Passive dancer: attenuation r(ω) = |G_passive(jω)| (eq. 22)",
            "ylabel": "magnitude", "log_y": True,
            "series": [
                {"name": "r(ω), simplified model (eq. 22)", "values": _sig(r)},
                {"name": "|T2/T0| with the dancer (eqs. 1–6, 14)", "values": _sig(full)},
                {"name": "|T2/T0|, dancer locked", "values": _sig(locked_mag)},
            ],
            "markers": [{"x": resonance, "label": f"resonance {resonance:.3g} Hz"}],
        }
        band = dist.band_hz
        if band[0] <= resonance <= band[1]:
            warnings_out.append({
                "code": "resonance_in_band", "field": "spring",
                "message": f"The dancer's resonance {resonance:.3g} Hz lies inside the "
                           f"disturbance band {band[0]:.3g}–{band[1]:.3g} Hz: it amplifies "
                           "instead of attenuating; change M or k."})
    else:
        controller = _controller(loop)
        analysis = analyze_loop(
            controller, active_transfer_functions(s, x_terms=design.x_terms)["U_to_T2"],
            freq_hz=freq, actuator=ActuatorLag(s.actuator.bandwidth_hz), n_grid=500)
        metrics.update(stable=analysis.stable, gain_margin_db=analysis.gain_margin_db,
                       phase_margin_deg=analysis.phase_margin_deg,
                       peak_sensitivity=analysis.peak_sensitivity)
        _, outputs, diverged = _run(active, controller, "U_cmd", loop, dist)
        frequency = {
            "title": f"Active dancer, {loop.controller.upper()} loop: sensitivity |S(jω)|",
            "ylabel": "magnitude", "log_y": True,
            "series": [
                {"name": "|S|, closed-loop sensitivity", "values": _sig(analysis.sensitivity)},
                {"name": "|T2/T0|, closed loop",
                 "values": _sig(analysis.sensitivity * locked_mag)},
                {"name": "|T2/T0|, dancer locked", "values": _sig(locked_mag)},
            ],
            "markers": [{"x": s.actuator.bandwidth_hz,
                         "label": f"actuator {s.actuator.bandwidth_hz:.3g} Hz"}],
        }
        if not analysis.stable:
            marginal = analysis.spectral_radius <= 1.0 + 1e-9
            warnings_out.append({
                "code": "unstable", "field": "kp",
                "message": ("The closed loop is only marginally stable: a closed-loop pole on "
                            "the unit circle (e.g. the PI's integrator cancelling the zero of "
                            "U→T2 at s = 0 of the model without X terms: the dancer drifts)."
                            if marginal else
                            "The closed loop is unstable: lower the gains.")})
        if dist.harmonics * f0 > s.actuator.bandwidth_hz:
            warnings_out.append({
                "code": "bandwidth", "field": "bandwidth_hz",
                "message": f"The disturbance reaches {dist.harmonics * f0:.3g} Hz, above the "
                           f"actuator bandwidth {s.actuator.bandwidth_hz:.3g} Hz: the dancer "
                           "cannot follow it."})
        peak_u = float(np.max(np.abs(outputs["U"]))) if outputs["U"].size else 0.0
        metrics["peak_velocity_m_s"] = peak_u
        if peak_u > s.actuator.max_velocity:
            warnings_out.append({
                "code": "velocity", "field": "max_velocity",
                "message": f"The dancer needs {peak_u:.3g} m/s, above the actuator's velocity "
                           f"limit {s.actuator.max_velocity:.3g} m/s."})

    frequency["markers"].append({"x": f0, "label": f"disturbance {f0:.3g} Hz"})
    frequency["x"] = _sig(freq, 8)
    frequency["xlabel"] = "frequency (Hz)"
    frequency["band"] = list(dist.band_hz)

    n = outputs["T2"].size
    t2 = np.full(t.size, np.nan)
    x = np.full(t.size, np.nan)
    t2[:n], x[:n] = outputs["T2"], outputs["X"]
    half_stroke = 0.5 * s.actuator.stroke
    peak_x = float(np.max(np.abs(outputs["X"]))) if n else 0.0
    metrics["peak_displacement_m"] = peak_x
    if diverged is not None:
        warnings_out.append({"code": "diverged", "field": "kp",
                             "message": f"The response diverged at t = {diverged:.3g} s."})
    if peak_x > half_stroke:
        warnings_out.append({
            "code": "stroke", "field": "stroke",
            "message": f"The dancer moves ±{peak_x * 1e3:.3g} mm, beyond its stroke "
                       f"±{half_stroke * 1e3:.3g} mm: it hits its end stops."})
    if not constraint.satisfied:
        warnings_out.insert(0, {"code": "span_ratio", "field": "L2",
                                "message": ("L2 > 2·L1: " if design.kind == "active" else
                                            "L2 > 2·L1 (matters for an active dancer): ")
                                + constraint.explanation})

    steady = t >= 0.5 * t[-1]
    if diverged is None:
        a_locked = float(amplitude_at(t2_locked[steady], fs, f0))
        a_dancer = float(amplitude_at(t2[steady], fs, f0))
        metrics["amplitude_locked_N"] = a_locked
        metrics["amplitude_dancer_N"] = a_dancer
        metrics["reduction_percent"] = 100.0 * (1.0 - a_dancer / a_locked)
        sp_dancer = amplitude_spectrum(t2[steady], fs)
        sp_locked = amplitude_spectrum(t2_locked[steady], fs)
        keep = (sp_dancer.freq_hz > 0) & (
            sp_dancer.freq_hz <= min(0.5 * fs, max(4.0 * dist.harmonics * f0, 5.0)))
        spectrum: dict[str, Any] = {
            "title": "FFT of the T2 deviation (steady half of the record)",
            "x": _sig(sp_dancer.freq_hz[keep]), "xlabel": "frequency (Hz)",
            "ylabel": "amplitude (N)", "log_y": False,
            "series": [{"name": "with the dancer", "values": _sig(sp_dancer.amplitude[keep])},
                       {"name": "dancer locked", "values": _sig(sp_locked.amplitude[keep])}],
            "markers": [{"x": f0, "label": f"{f0:.3g} Hz"}],
        }
    else:
        spectrum = {"title": "FFT: none, the response diverged", "x": [], "series": [],
                    "xlabel": "frequency (Hz)", "ylabel": "amplitude (N)", "markers": []}

    cut = _decimate(t.size)
    time = {
        "title": "Span-2 tension deviation T2(t) and dancer displacement X(t)",
        "x": _sig(t[cut]), "xlabel": "time (s)", "ylabel": "T2 deviation (N)", "log_y": False,
        "series": [{"name": "T2 with the dancer", "values": _sig(t2[cut])},
                   {"name": "T2, dancer locked", "values": _sig(t2_locked[cut])}],
        "secondary": {"name": "X (mm)", "values": _sig(1e3 * x[cut]),
                      "limit": half_stroke * 1e3},
        "markers": [],
    }
    return {
        "kind": design.kind,
        "model": "paper" if design.x_terms else "physical",
        "frequency": frequency,
        "time": time,
        "spectrum": spectrum,
        "metrics": {k: (v if not isinstance(v, float) or math.isfinite(v) else None)
                    for k, v in metrics.items()},
        "warnings": warnings_out,
    }


def tune_gains(design: Design, *, max_sensitivity: float = 1.6) -> dict[str, str]:
    """Gains of the design's controller tuned for ``max |S| <= max_sensitivity``.

    PI: the largest integral gain (``design.tuning.tune_pi``); IMC: the largest K_imc at the
    IMC frequency (``design.tuning.tune_imc``); both on the paper's U→T2 (or the model without
    X terms) behind the actuator lag, sampled at T_s.

    Parameters
    ----------
    design : Design
        From :func:`parse_design`; its ``loop.controller`` says which gains.
    max_sensitivity : float
        The robustness bound M_s.

    Returns
    -------
    dict
        Form fields to set: ``kp`` and ``ki`` (PI) or ``kp`` and ``kimc`` (IMC), as strings.

    Raises
    ------
    UnstableDesignError
        When no gains meet the bound; the message says why.
    """
    s, loop = design.section, design.loop
    assert s.actuator is not None
    plant = active_transfer_functions(s, x_terms=design.x_terms)["U_to_T2"]
    margins = MarginSpec(max_sensitivity=max_sensitivity)
    lag = ActuatorLag(s.actuator.bandwidth_hz)
    if loop.controller == "pi":
        pi = tune_pi(plant, sample_period=loop.sample_period, margins=margins, actuator=lag)
        return {"kp": _g(pi.kp), "ki": _g(pi.ki)}
    imc = tune_imc(plant, sample_period=loop.sample_period, frequency_hz=loop.imc_freq_hz,
                   margins=margins, actuator=lag)
    return {"kp": _g(imc.kp), "kimc": _g(imc.kimc)}


def _q(value: float, unit: str) -> str:
    return f'"{value:.6g} {unit}"'


def design_to_toml(design: Design) -> str:
    """The design as a line description (TOML) that ``webtension simulate`` reads.

    The line is an endless loop: a master speed roller with a nip, the out-of-round roller
    (circumference = speed / f0), the roller before the dancer, the dancer between spans L1 and
    L2, and the roller carrying the load cell on span L2. The designer's disturbance is an
    amplitude of T0; the file's runout eccentricity is the quasi-static estimate
    e = A·L/EA for the span after the out-of-round roller (stated in the file).

    Parameters
    ----------
    design : Design
        From :func:`parse_design`.

    Returns
    -------
    str
        TOML text (schema: ``docs/line-schema.md``).

    Examples
    --------
    >>> text = design_to_toml(parse_design({"dancer": "active"}))
    >>> "[control]" in text and 'type = "electro-mechanical"' in text
    True
    """
    s, dist, loop = design.section, design.disturbance, design.loop
    assert s.actuator is not None and s.dancer is not None
    circumference = dist.circumference or s.speed / dist.fundamental_hz
    ecc_radius = circumference / (2 * math.pi)
    feed_span = 1.0
    ecc = dist.amplitude * feed_span / s.EA
    r, j = s.roller.radius, s.roller.inertia
    lines = [
        "# A line written by the webtension dancer designer (`webtension app`).",
        f"# Model in the designer: {'paper (with X terms)' if design.x_terms else 'physical'};"
        f" dancer: {design.kind}.",
        f"# Disturbance: T0 amplitude {dist.amplitude:.6g} N at f0 = "
        f"{dist.fundamental_hz:.6g} Hz, {dist.harmonics} harmonic(s).",
        "# ASSUMPTION: the runout eccentricity below is the quasi-static estimate "
        "e = A * L / EA",
        f"# (A = {dist.amplitude:.6g} N, L = {feed_span:g} m, EA = {s.EA:.6g} N); "
        "check the simulated amplitude.",
    ]
    command = f"webtension simulate design.toml --duration {loop.duration:g}"
    if design.kind == "active":
        gains = ({"kp": loop.kp, "ki": loop.ki} if loop.controller == "pi" else
                 {"kp": loop.kp, "kimc": loop.kimc, "frequency": loop.imc_freq_hz})
        command += f" --controller {loop.controller}" + "".join(
            f" --param {key}={value:.6g}" for key, value in gains.items())
    lines.append(f"# Run it: {command}")
    lines += [
        "",
        "[line]",
        'name = "designer"',
        'description = "Dancer section designed in the webtension designer"',
        'topology = "endless"',
        f"speed = {_q(s.speed, 'm/s')}",
        f"tension = {_q(s.tension, 'N')}",
        f"dt = {_q(loop.sample_period, 's')}",
        "",
        "[web]",
    ]
    web = s.web
    if web.modulus is not None and web.width is not None and web.thickness is not None:
        lines += [f"modulus = {_q(web.modulus, 'Pa')}", f"width = {_q(web.width, 'm')}",
                  f"thickness = {_q(web.thickness, 'm')}"]
    else:
        lines.append(f"ea = {_q(s.EA, 'N')}")
    idler = ['type = "idler"', f"radius = {_q(r, 'm')}", f"inertia = {_q(j, 'kg*m^2')}"]
    lines += [
        "", "[[element]]", 'name = "master"', 'type = "driven"', f"radius = {_q(r, 'm')}",
        f"inertia = {_q(j, 'kg*m^2')}", "nip = true", "[element.drive]", 'mode = "speed"',
        "master = true", 'bandwidth = "5 Hz"',
        "", "[[element]]", 'name = "ecc"', 'type = "idler"',
        f"radius = {_q(ecc_radius, 'm')}", f"inertia = {_q(j, 'kg*m^2')}",
        "[element.runout]", f"eccentricity = {_q(ecc, 'm')}",
    ]
    if dist.harmonics > 1:
        terms = ", ".join(f'{{ order = {h}, amplitude = "{ecc / h:.6g} m" }}'
                          for h in range(2, dist.harmonics + 1))
        lines.append(f"harmonics = [{terms}]")
    lines += ["", "[[element]]", 'name = "roller0"', *idler,
              "", "[[element]]", 'name = "dancer"', 'type = "dancer"',
              f"radius = {_q(r, 'm')}", f"inertia = {_q(j, 'kg*m^2')}", "[element.dancer]",
              f"mass = {_q(s.dancer.mass, 'kg')}"]
    if design.kind == "passive":
        lines += [f"stiffness = {_q(s.dancer.spring, 'N/m')}",
                  f"damping = {_q(s.dancer.damping, 'N*s/m')}"]
    lines += ['wrap_angle = "180 deg"', f"stroke = {_q(s.actuator.stroke, 'm')}"]
    if design.kind == "active":
        lines += ["[element.actuator]", 'type = "electro-mechanical"',
                  f"bandwidth = {_q(s.actuator.bandwidth_hz, 'Hz')}",
                  f"max_velocity = {_q(s.actuator.max_velocity, 'm/s')}"]
    lines += ["", "[[element]]", 'name = "roller2"', *idler]
    for name, length in (("feed", feed_span), ("approach", 1.0), ("L1", s.L1), ("L2", s.L2),
                         ("return", 1.5)):
        lines += ["", "[[span]]", f'name = "{name}"', f"length = {_q(length, 'm')}"]
    lines += ["", "[[load_cell]]", 'name = "lc"', 'span = "L2"', 'roller = "roller2"',
              'bandwidth = "50 Hz"']
    if design.kind == "active":
        lines += ["", "[control]", 'sensor = "lc"', 'actuator = "dancer"',
                  f"reference = {_q(s.tension, 'N')}",
                  f"sample_period = {_q(loop.sample_period, 's')}"]
    return "\n".join(lines) + "\n"
