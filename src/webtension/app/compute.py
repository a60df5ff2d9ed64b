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
from typing import Any

import control
import numpy as np

from webtension.analysis.closed_loop import ActuatorLag, analyze_loop
from webtension.analysis.constraint import check_active_constraint
from webtension.analysis.spectrum import amplitude_at, amplitude_spectrum
from webtension.app import line_view
from webtension.app._design import (
    DEFAULTS,
    FIELD_RANGES,
    PAGE_TUNINGS,
    PRESETS,
    Design,
    Disturbance,
    LoopSettings,
    format_number,
    loop_gains,
    parse_design,
)
from webtension.app._toml import design_to_toml as design_line_toml
from webtension.app.loop_views import loop_controller_of
from webtension.control.registry import capabilities
from webtension.core.types import FloatArray
from webtension.design.declared_tuning import tune_declared
from webtension.design.tuning import MarginSpec
from webtension.errors import ParameterError, UnstableDesignError
from webtension.model.paper_active import (
    active_state_space,
    active_transfer_functions,
)
from webtension.model.paper_passive import passive_state_space, passive_transfer_functions
from webtension.model.params import DancerSection
from webtension.model.simplified_passive import (
    attenuation_ratio,
    low_frequency_ratio,
    resonance_hz,
)
from webtension.sim.lti import LoopOptions, n_samples_of, simulate_loop

__all__ = [
    "DEFAULTS",
    "FIELD_RANGES",
    "PRESETS",
    "Disturbance",
    "LoopSettings",
    "Design",
    "parse_design",
    "evaluate",
    "design_to_toml",
    "tune_gains",
    "tune_relaxed",
]

#: The robustness bounds the tuner tries, in order: the page's 1.6, then looser ones.
TUNE_LADDER = (1.6, 2.0, 3.0)


def design_to_toml(design: Design) -> str:
    """The design as a line TOML (``webtension.app._toml.design_to_toml``) that runs.

    When the design's sample period is above the line's integration stability limit (a stiff
    dancer), the file's ``[line] dt`` is lowered to a stable whole fraction of it and the file
    says so in a comment (``line_view.with_stable_step``).

    Parameters
    ----------
    design : Design
        From :func:`parse_design`.

    Returns
    -------
    str
        TOML text that ``webtension simulate`` reads.
    """
    text = design_line_toml(design)
    stable, note = line_view.with_stable_step(text, "design.toml")
    return stable if not note else f"# NOTE: {note}.\n" + stable


#: Frequency grid of the frequency-response plot, Hz.
PLOT_FREQ_HZ: FloatArray = np.logspace(-2, 2, 400)
#: At most this many points of a time trace are sent to the page.
MAX_TRACE_POINTS = 1500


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
    t, locked_out, _ = _run(active, loop_controller_of(loop, locked=True), "U_cmd", loop, dist)
    t2_locked = locked_out["T2"]

    part = _passive_part if design.kind == "passive" else _active_part
    frequency, outputs, diverged, comparison_rows = part(design, freq, locked_mag, active,
                                                         metrics, warnings_out)
    frequency["markers"].append({"x": f0, "label": f"disturbance {f0:.3g} Hz"})
    frequency["x"] = _sig(freq, 8)
    frequency["xlabel"] = "frequency (Hz)"
    frequency["band"] = list(dist.band_hz)

    n = outputs["T2"].size
    t2 = np.full(t.size, np.nan)
    x = np.full(t.size, np.nan)
    t2[:n], x[:n] = outputs["T2"], outputs["X"]
    _response_warnings(design, outputs, diverged, constraint.satisfied,
                       constraint.explanation, metrics, warnings_out)
    spectrum = _spectrum_plot(design, t, t2, t2_locked, diverged, metrics)
    cut = _decimate(t.size)
    half_stroke = 0.5 * s.actuator.stroke
    time = {
        "title": "Span-2 tension deviation T2(t) (the dancer displacement X(t) below)",
        "x": _sig(t[cut]), "xlabel": "time (s)", "ylabel": "T2 deviation (N)", "log_y": False,
        "series": [{"name": "T2 with the dancer", "values": _sig(t2[cut])},
                   {"name": "T2, dancer locked", "values": _sig(t2_locked[cut])}],
        "secondary": {"name": "X (mm)", "values": _sig(1e3 * x[cut]),
                      "limit": half_stroke * 1e3},
        "markers": [],
    }
    comparison = None
    if comparison_rows is not None and "reduction_percent" in metrics:
        comparison = _explain_passive(comparison_rows, metrics["reduction_percent"])
    return {
        "kind": design.kind,
        "model": "paper" if design.x_terms else "physical",
        **_model_names(design),
        "comparison": comparison,
        "frequency": frequency,
        "time": time,
        "spectrum": spectrum,
        "metrics": {k: (v if not isinstance(v, float) or math.isfinite(v) else None)
                    for k, v in metrics.items()},
        "warnings": warnings_out,
    }


# The parts of evaluate(): each fills the plot it owns and adds to ``metrics`` and ``warnings``.

def _passive_part(design: Design, freq: FloatArray, locked_mag: FloatArray,
                  active: control.StateSpace, metrics: dict[str, Any],
                  warnings_out: list[dict[str, str]]) -> tuple[dict[str, Any], dict[str, Any],
                                                               float | None, Any]:
    """The passive dancer: r(ω) beside the full model, its run with the force input held."""
    s, dist, loop = design.section, design.disturbance, design.loop
    assert s.dancer is not None
    # No actuator: the force input F of eq. (14) is held at zero.
    _, outputs, diverged = _run(passive_state_space(s, x_terms=design.x_terms),
                                loop_controller_of(loop, locked=True), "F", loop, dist)
    f0 = dist.fundamental_hz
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
    return frequency, outputs, diverged, _passive_comparison(design, f0)


def _active_part(design: Design, freq: FloatArray, locked_mag: FloatArray,
                 active: control.StateSpace, metrics: dict[str, Any],
                 warnings_out: list[dict[str, str]]) -> tuple[dict[str, Any], dict[str, Any],
                                                              float | None, Any]:
    """The active dancer: the sampled loop's sensitivity, margins and its run."""
    s, dist, loop = design.section, design.disturbance, design.loop
    assert s.actuator is not None
    f0 = dist.fundamental_hz
    controller = loop_controller_of(loop)
    analysis = analyze_loop(
        controller, active_transfer_functions(s, x_terms=design.x_terms)["U_to_T2"],
        freq_hz=freq, actuator=ActuatorLag(s.actuator.bandwidth_hz), n_grid=500,
        time_scale_s=s.time_scale_s)
    # Margins of a loop with a pole on or outside the unit circle are numbers without a
    # meaning: not shown. A loop inside it that does not settle keeps them (they are true).
    inside = analysis.spectral_radius < 1.0 - 1e-9
    metrics.update(stable=analysis.stable, stability_note=analysis.stability_note,
                   gain_margin_db=analysis.gain_margin_db if inside else None,
                   phase_margin_deg=analysis.phase_margin_deg if inside else None,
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
        warnings_out.append({"code": "unstable", "field": "kp",
                             "message": _unstable_message(analysis.spectral_radius)})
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
    return frequency, outputs, diverged, None


def _unstable_message(radius: float) -> str:
    """Why the loop is not stable, for the warning banner (the metrics say it exactly)."""
    if radius < 1.0 - 1e-9:
        return ("The closed loop does not settle on the line's time scale: a mode slower than "
                "100 transport times of the longest span carries more than 2 % of a step "
                "disturbance (the PI's integral action is too weak here; see 'why').")
    if radius <= 1.0 + 1e-9:
        return ("The closed loop is only marginally stable: a closed-loop pole on the unit "
                "circle (e.g. the PI's integrator cancelling the zero of U→T2 at s = 0 of the "
                "model without X terms: the dancer drifts).")
    return "The closed loop is unstable: lower the gains."


def _response_warnings(design: Design, outputs: dict[str, Any], diverged: float | None,
                       constraint_ok: bool, explanation: str, metrics: dict[str, Any],
                       warnings_out: list[dict[str, str]]) -> None:
    """Divergence, end stops and the span-ratio constraint, from the run of either dancer."""
    s = design.section
    assert s.actuator is not None
    n = outputs["T2"].size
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
    if not constraint_ok:
        warnings_out.insert(0, {"code": "span_ratio", "field": "L2",
                                "message": ("L2 > 2·L1: " if design.kind == "active" else
                                            "L2 > 2·L1 (matters for an active dancer): ")
                                + explanation})


def _spectrum_plot(design: Design, t: FloatArray, t2: FloatArray, t2_locked: FloatArray,
                   diverged: float | None, metrics: dict[str, Any]) -> dict[str, Any]:
    """The FFT of the steady half of the record, and the reduction at the fundamental."""
    dist, fs = design.disturbance, 1.0 / design.loop.sample_period
    f0 = dist.fundamental_hz
    if diverged is not None:
        return {"title": "FFT: none, the response diverged", "x": [], "series": [],
                "xlabel": "frequency (Hz)", "ylabel": "amplitude (N)", "markers": []}
    steady = t >= 0.5 * t[-1]
    a_locked = float(amplitude_at(t2_locked[steady], fs, f0))
    a_dancer = float(amplitude_at(t2[steady], fs, f0))
    metrics["amplitude_locked_N"] = a_locked
    metrics["amplitude_dancer_N"] = a_dancer
    metrics["reduction_percent"] = 100.0 * (1.0 - a_dancer / a_locked)
    sp_dancer = amplitude_spectrum(t2[steady], fs)
    sp_locked = amplitude_spectrum(t2_locked[steady], fs)
    keep = (sp_dancer.freq_hz > 0) & (
        sp_dancer.freq_hz <= min(0.5 * fs, max(4.0 * dist.harmonics * f0, 5.0)))
    return {
        "title": "FFT of the T2 deviation (steady half of the record)",
        "x": _sig(sp_dancer.freq_hz[keep]), "xlabel": "frequency (Hz)",
        "ylabel": "amplitude (N)", "log_y": False,
        "series": [{"name": "with the dancer", "values": _sig(sp_dancer.amplitude[keep])},
                   {"name": "dancer locked", "values": _sig(sp_locked.amplitude[keep])}],
        "markers": [{"x": f0, "label": f"{f0:.3g} Hz"}],
    }


def _model_names(design: Design) -> dict[str, Any]:
    """Which model produced each plot and metric (the page shows it beside the number)."""
    model_name = ("the paper's model (eqs. 1–6 with the X terms)" if design.x_terms else
                  "the model without X terms (eqs. 1–6)")
    return {
        "model_name": model_name,
        "models": {
            "frequency": ("eq. 22 (spans as springs) and " if design.kind == "passive" else
                          "sampled loop, ") + model_name,
            "time": f"sampled linear simulation of {model_name}",
            "spectrum": f"FFT of the simulated T2 ({model_name})",
            "r_at_fundamental": "eq. 22, simplified passive model",
            "resonance_hz": "eq. 21, simplified passive model",
            "low_frequency_ratio": "eq. 22 at ω = 0",
            "reduction_percent": "time simulation, " + model_name,
            "stable": "sampled closed loop, " + model_name,
        },
    }


def _passive_comparison(design: Design, f0: float) -> dict[str, float]:
    """The attenuation at f0 by the simplified model (eq. 22) and by the full model."""
    s = design.section
    w = np.array([2j * np.pi * f0])
    dancer = float(np.abs(np.ravel(passive_transfer_functions(s, x_terms=design.x_terms)
                                   ["T0_to_T2"](w)))[0])
    locked = float(np.abs(np.ravel(active_transfer_functions(s, x_terms=design.x_terms)
                                   ["T0_to_T2"](w)))[0])
    return {"r_eq22": float(attenuation_ratio([f0], s)[0]), "full_dancer": dancer,
            "full_locked": locked, "full_reduction": 100.0 * (1.0 - dancer / locked)}


def _explain_passive(rows: dict[str, float], simulated: float) -> dict[str, Any]:
    """Eq. 22 against the full model at f0, side by side, with the reason they differ."""
    r = rows["r_eq22"]
    return {
        "rows": [
            {"model": "eq. 22 (simplified: spans as springs)",
             "quantity": "r(f0) = |(T1+T2)/(d1+d2)|", "value": r,
             "reading": f"{100 * (1 - r):.3g} % attenuation"},
            {"model": "eqs. 1–6 with 14 (full linear model)",
             "quantity": "|T2/T0| at f0, dancer / locked",
             "value": rows["full_dancer"],
             "reading": f"{rows['full_dancer']:.3g} / {rows['full_locked']:.3g} → "
                        f"{rows['full_reduction']:.3g} % reduction"},
            {"model": "time simulation of the full model",
             "quantity": "reduction at f0 (FFT)", "value": simulated,
             "reading": f"{simulated:.3g} %"},
        ],
        "sentence": ("They answer different questions: eq. 22 treats the spans as springs and "
                     "divides the tension change on the dancer by the disturbance entering the "
                     "spans, while the reduction compares T2 with the dancer against T2 with the "
                     "dancer locked in the full model, which has the rollers' inertia and the "
                     "web transport (and there the locked section already passes only "
                     f"{rows['full_locked']:.3g} of T0 at f0)."),
    }


def tune_gains(design: Design, *, max_sensitivity: float = 1.6,
               settle: bool = True) -> dict[str, str]:
    """Gains of the design's controller tuned for ``max |S| <= max_sensitivity``.

    The controller's declared tuning (``Capabilities.tuning``, not its name) picks the search
    (``design.declared_tuning.tune_declared``, as ``analyze loop``): ``"pi"``: the largest
    integral gain (``tune_pi``); ``"imc"``: the largest K_imc at the IMC frequency
    (``tune_imc``); both on the paper's U→T2 (or the model without X terms) behind the
    actuator lag, sampled at T_s.

    Parameters
    ----------
    design : Design
        From :func:`parse_design`; its ``loop.controller`` says which gains.
    max_sensitivity : float
        The robustness bound M_s.
    settle : bool
        Also require the loop to settle within 100 transport times of the longest span (the
        settling rule); False: poles inside the unit circle suffice.

    Returns
    -------
    dict
        Form fields to set: ``kp`` and ``ki`` (PI) or ``kp`` and ``kimc`` (IMC), as strings.

    Raises
    ------
    UnstableDesignError
        When no gains meet the bound; the message says why.
    ParameterError
        When the controller declares a tuning the page has no gain fields for.
    """
    s, loop = design.section, design.loop
    assert s.actuator is not None
    plant = active_transfer_functions(s, x_terms=design.x_terms)["U_to_T2"]
    margins = MarginSpec(max_sensitivity=max_sensitivity)
    lag = ActuatorLag(s.actuator.bandwidth_hz)
    time_scale = s.time_scale_s if settle else None
    tuning = capabilities(loop.controller).tuning
    if tuning not in PAGE_TUNINGS:
        raise ParameterError("controller", loop.controller,
                             "a controller whose declared tuning is one of "
                             f"{', '.join(PAGE_TUNINGS)} (its Capabilities.tuning is {tuning!r})")
    # The tuning the controller declares, not its name, picks the search.
    tuned = tune_declared(loop.controller, plant, sample_period=loop.sample_period,
                          margins=margins, actuator=lag, frequency_hz=loop.imc_freq_hz,
                          time_scale_s=time_scale)
    # The form's gain fields (loop_gains' keys) that the search set.
    return {key: format_number(tuned.gains[key]) for key in loop_gains(loop)
            if key in tuned.gains}


def tune_relaxed(design: Design) -> dict[str, Any]:
    """Tune for max |S| <= 1.6; when no gains meet it, relax to the best reachable bound.

    Tries the bounds of :data:`TUNE_LADDER` with the settling rule (the loop settles within
    100 transport times of the longest span), then the page's 1.6 with stability alone (poles
    inside the unit circle). Every relaxation is stated in ``note``.

    Parameters
    ----------
    design : Design
        From :func:`parse_design`.

    Returns
    -------
    dict
        ``values`` (form fields to set; empty when nothing could be tuned), ``met`` (the page's
        own bound met), ``max_sensitivity`` (the bound the gains meet, or None), ``settles``
        and ``note`` (what was relaxed and why, or why nothing works).
    """
    reasons: list[str] = []
    for bound, settle in [(b, True) for b in TUNE_LADDER] + [(TUNE_LADDER[0], False)]:
        try:
            values = tune_gains(design, max_sensitivity=bound, settle=settle)
        except UnstableDesignError as exc:
            reasons.append(f"max|S| <= {bound:g}{'' if settle else ' (stability alone)'}: "
                           f"{exc}")
            continue
        met = bound == TUNE_LADDER[0] and settle
        note = "" if met else (
            f"max|S| <= {TUNE_LADDER[0]:g} is not reachable with the settling rule ("
            + reasons[0] + "); tuned to the best reachable: max|S| <= " + f"{bound:g}"
            + ("" if settle else ", poles inside the unit circle but the loop does not settle "
               "within 100 transport times of the longest span") + ".")
        return {"values": values, "met": met, "max_sensitivity": bound, "settles": settle,
                "note": note}
    return {"values": {}, "met": False, "max_sensitivity": None, "settles": False,
            "note": "no gains of this controller are stable on this design: " + reasons[-1]}
