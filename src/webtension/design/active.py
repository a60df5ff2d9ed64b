"""Active dancer design: actuator bandwidth, stroke, velocity and force, and a tuned controller.

Given the section (web, spans, speed, tension), a **tension tolerance** ``ΔT`` (peak, N) and the
**disturbance** the downstream load cell sees with the dancer held — lines ``(f_i, a_i)``, e.g.
the harmonics of ``webtension fft`` on a log — the design answers:

1. **The L2 < 2·L1 check.** The paper's U → T2 transfer function (eq. 9, from
   :func:`webtension.model.paper_active.active_transfer_functions`) has a right-half-plane zero
   when L2 > 2 L1 (the constant term of D_ad, β(2/τ2 − 1/τ1), turns negative); its frequency is
   reported (:func:`webtension.design.tuning.rhp_zeros_hz`) and bounds any controller.
2. **Kinematics.** To cancel line i the dancer must move with the velocity amplitude
   ``|U_i| = a_i / |G_U(j ω_i)|``; the stroke (peak to peak) is ``2 Σ |U_i| / ω_i``, the
   velocity ``Σ |U_i|``, the acceleration ``Σ ω_i |U_i|`` and the force
   ``M Σ ω_i |U_i| + wrap · (t_r + ΔT)`` (inertia plus the web's pull on the roll), each times
   ``safety_factor``.
3. **Bandwidth and controller.** The required reduction is ``ρ = ΔT / Σ a_i`` at every line,
   and it must hold for frequencies within ``±frequency_tolerance`` of each line (the speed,
   hence the frequency, is known only approximately). For each candidate actuator bandwidth
   (ascending) the project's controllers are tuned by :mod:`webtension.design.tuning` with the
   actuator as a first-order lag — the paper's IMC (eq. 26) at the strongest line first when one
   line dominates, the paper's PI (eq. 24) first otherwise — and the sampled loop is analysed
   (:func:`webtension.analysis.closed_loop.analyze_loop`). The first bandwidth where some
   controller meets ``|S| <= ρ`` on all lines, with the stated margins, is the loop's
   requirement. The recommended bandwidth is the larger of that and the paper's practical rule
   ``bandwidth_factor`` × the highest line (the actuator must be "well above" the disturbance).

Examples
--------
>>> from webtension.model.presets import osu_section
>>> design = design_active(osu_section(), tolerance=0.5, spectrum=[(0.74, 2.0)])
>>> design.constraint_ok, design.controller
(True, 'imc')
>>> design.meets_tolerance and bool(design.bandwidth_hz >= 3 * 0.74)
True
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from webtension.core.types import FloatArray
from webtension.design.disturbance import spectrum_lines
from webtension.errors import ParameterError, UnstableDesignError
from webtension.model.params import DancerSection

__all__ = ["ActiveDesignOptions", "ActiveDesign", "design_active", "DEFAULT_BANDWIDTHS_HZ"]


#: Actuator bandwidths tried, Hz (electro-mechanical to electro-hydraulic).
DEFAULT_BANDWIDTHS_HZ: tuple[float, ...] = (1.0, 2.0, 3.0, 5.0, 7.0, 10.0, 15.0, 20.0, 30.0,
                                            50.0, 75.0, 100.0)


@dataclass(frozen=True)
class ActiveDesignOptions:
    """Options of :func:`design_active` (SI).

    Parameters
    ----------
    sample_period : float
        Controller sample period, s (default 1 ms).
    max_sensitivity : float
        Robustness bound ``max |S|`` the tuned loop must meet (default 1.6).
    frequency_tolerance : float
        Relative uncertainty of each line's frequency the reduction must cover (default 0.05).
    moving_mass : float, optional
        Moving mass of the dancer and actuator, kg (default: the section's dancer mass, else
        3 kg).
    wrap_angle_deg : float
        Web wrap on the dancer roll, degrees (default 180).
    safety_factor : float
        Multiplies stroke, velocity, acceleration and force (default 1.5).
    bandwidth_factor : float
        Practical rule: bandwidth at least this times the highest line (default 3).
    bandwidths_hz : tuple of float
        Candidate actuator bandwidths, ascending.
    x_terms : bool
        Use the paper's model as published (default) or the one without the X terms.
    """

    sample_period: float = 1e-3
    max_sensitivity: float = 1.6
    frequency_tolerance: float = 0.05
    moving_mass: float | None = None
    wrap_angle_deg: float = 180.0
    safety_factor: float = 1.5
    bandwidth_factor: float = 3.0
    bandwidths_hz: tuple[float, ...] = DEFAULT_BANDWIDTHS_HZ
    x_terms: bool = True

    def __post_init__(self) -> None:
        if not self.sample_period > 0:
            raise ParameterError("sample_period", self.sample_period, "> 0 s")
        if not self.max_sensitivity > 1:
            raise ParameterError("max_sensitivity", self.max_sensitivity, "> 1")
        if not 0 <= self.frequency_tolerance < 0.5:
            raise ParameterError("frequency_tolerance", self.frequency_tolerance, "in [0, 0.5)")
        if self.moving_mass is not None and not self.moving_mass > 0:
            raise ParameterError("moving_mass", self.moving_mass, "> 0 kg")
        if not 0 < self.wrap_angle_deg < 360:
            raise ParameterError("wrap_angle_deg", self.wrap_angle_deg, "in (0, 360) degrees")
        if not self.safety_factor >= 1:
            raise ParameterError("safety_factor", self.safety_factor, ">= 1")
        if not self.bandwidth_factor > 0:
            raise ParameterError("bandwidth_factor", self.bandwidth_factor, "> 0")
        bws = tuple(float(b) for b in self.bandwidths_hz)
        if not bws or any(b <= 0 for b in bws) or list(bws) != sorted(bws):
            raise ParameterError("bandwidths_hz", self.bandwidths_hz,
                                 "positive bandwidths in ascending order")


@dataclass(frozen=True)
class ActiveDesign:
    """The result of :func:`design_active`.

    Attributes
    ----------
    tolerance : float
        Tension tolerance ΔT (peak), N.
    freq_hz, amplitude : ndarray
        The disturbance lines (Hz, N).
    required_ratio : float
        ρ = ΔT / Σ a_i (capped at 1).
    constraint_ok : bool
        L2 < 2 L1.
    rhp_zeros_hz : list of float
        Right-half-plane zeros of U → T2, Hz.
    stroke, velocity, acceleration, force : float
        Required actuator stroke (peak to peak, m), velocity (m/s), acceleration (m/s²) and
        force (N), with the safety factor.
    bandwidth_hz : float
        Recommended actuator bandwidth, Hz (NaN when none of the candidates works).
    loop_bandwidth_hz : float
        Smallest candidate bandwidth the tuned loop needs, Hz (NaN when none).
    rule_bandwidth_hz : float
        ``bandwidth_factor`` × the highest line, Hz.
    controller : str
        Recommended controller (a :mod:`webtension.control.registry` name), or ``""``.
    gains : dict
        Its constructor keywords (from the tuning).
    achieved_ratio : ndarray
        ``|S|`` of the tuned loop at each line (worst over its frequency tolerance).
    peak_sensitivity : float
        ``max |S|`` of the tuned loop.
    meets_tolerance : bool
        Whether the recommended design reaches ρ at every line.
    notes : list of str
        What was decided and why.
    """

    tolerance: float
    freq_hz: FloatArray
    amplitude: FloatArray
    required_ratio: float
    constraint_ok: bool
    rhp_zeros_hz: list[float]
    stroke: float
    velocity: float
    acceleration: float
    force: float
    bandwidth_hz: float
    loop_bandwidth_hz: float
    rule_bandwidth_hz: float
    controller: str
    gains: dict[str, float]
    achieved_ratio: FloatArray
    peak_sensitivity: float
    meets_tolerance: bool
    notes: list[str] = field(default_factory=list)

    def as_dict(self) -> dict[str, Any]:
        """A JSON-ready summary."""
        def num(v: float) -> float | None:
            return None if not math.isfinite(v) else float(v)

        return {
            "tolerance_N": self.tolerance, "freq_hz": self.freq_hz.tolist(),
            "amplitude_N": self.amplitude.tolist(), "required_ratio": self.required_ratio,
            "constraint_ok": self.constraint_ok, "rhp_zeros_hz": self.rhp_zeros_hz,
            "stroke_m": self.stroke, "velocity_m_s": self.velocity,
            "acceleration_m_s2": self.acceleration, "force_N": self.force,
            "bandwidth_hz": num(self.bandwidth_hz),
            "loop_bandwidth_hz": num(self.loop_bandwidth_hz),
            "rule_bandwidth_hz": self.rule_bandwidth_hz, "controller": self.controller,
            "gains": self.gains,
            "achieved_ratio": [num(float(v)) for v in self.achieved_ratio],
            "reduction_percent": [num(100.0 * (1.0 - float(v))) for v in self.achieved_ratio],
            "peak_sensitivity": num(self.peak_sensitivity),
            "meets_tolerance": self.meets_tolerance, "notes": self.notes,
        }


def design_active(section: DancerSection, *, tolerance: float, spectrum: Any,
                  options: ActiveDesignOptions = ActiveDesignOptions()) -> ActiveDesign:
    """Size an active dancer's actuator and pick and tune its controller.

    Parameters
    ----------
    section : DancerSection
        Web, rollers, spans, speed and tension (its actuator, if any, is ignored: it is what is
        being designed).
    tolerance : float
        Allowed peak tension deviation at the load cell, N.
    spectrum : sequence of (float, float)
        Disturbance lines with the dancer held: frequency (Hz) and amplitude (N).
    options : ActiveDesignOptions
        Sample period, margins, safety factors, candidate bandwidths.

    Returns
    -------
    ActiveDesign
    """
    from webtension.design.tuning import rhp_zeros_hz
    from webtension.model.paper_active import active_transfer_functions

    if not (isinstance(tolerance, int | float) and math.isfinite(tolerance) and tolerance > 0):
        raise ParameterError("tolerance", tolerance, "> 0 N")
    freq, amp = spectrum_lines(spectrum)
    nyquist = 0.5 / options.sample_period
    if freq.max() * (1 + options.frequency_tolerance) >= nyquist:
        raise ParameterError("spectrum", freq.max(), f"frequencies below Nyquist {nyquist:g} Hz")
    total = float(amp.sum())
    rho = min(1.0, tolerance / total)
    notes: list[str] = []
    plant = active_transfer_functions(section, x_terms=options.x_terms)["U_to_T2"]
    constraint_ok = section.L2 < 2.0 * section.L1
    rhp = rhp_zeros_hz(plant)
    if not constraint_ok:
        # At L2 = 2 L1 exactly the zero sits at the origin-or-infinity boundary: no number.
        zero = f"at {rhp[0]:.3g} Hz" if rhp else "on the stability boundary (L2 = 2 L1)"
        notes.append(f"L2 = {section.L2:g} m >= 2 L1 = {2 * section.L1:g} m: U -> T2 has a "
                     f"right-half-plane zero {zero}, which "
                     "limits any controller (the paper's constraint: an active dancer needs "
                     "L2 < 2 L1; move the dancer or the load cell)")

    stroke, velocity, acceleration, force = _cancellation_kinematics(
        section, plant, freq, amp, tolerance, options)
    rule = options.bandwidth_factor * float(freq.max())
    if rho >= 1.0:
        notes.append(f"the disturbance ({total:.3g} N) is already within the tolerance "
                     f"({tolerance:g} N): no active dancer is needed")
    dominant = int(np.argmax(amp))
    one_line = amp[dominant] >= 0.8 * total
    chosen, best_attempt, loop_bw = _first_bandwidth_meeting(
        plant, freq, amp, rho, ["imc", "pi"] if one_line else ["pi", "imc"], options, notes,
        section.time_scale_s)
    if chosen is None:
        notes.append(f"no candidate bandwidth up to {options.bandwidths_hz[-1]:g} Hz reaches "
                     f"|S| <= {rho:.3g} at every line with max|S| <= {options.max_sensitivity:g}"
                     "; the best loop found is reported")
        if not one_line:
            notes.append("several strong lines: a harmonic internal model ('harmonic-imc' in "
                         "the controller registry) or a repetitive controller may reach more")
        final = best_attempt
        bandwidth = math.nan
    else:
        final = chosen
        bandwidth = max(loop_bw, rule)
        notes.append(f"{final[0]} meets the tolerance from {loop_bw:g} Hz; the practical rule "
                     f"asks {options.bandwidth_factor:g} x {freq.max():g} Hz = {rule:.3g} Hz")
    empty: dict[str, float] = {}
    name, gains, achieved, peak = final if final is not None else (
        "", empty, np.full(freq.size, np.nan), math.nan)
    return ActiveDesign(
        tolerance=float(tolerance), freq_hz=freq, amplitude=amp, required_ratio=rho,
        constraint_ok=constraint_ok, rhp_zeros_hz=rhp, stroke=stroke, velocity=velocity,
        acceleration=acceleration, force=force, bandwidth_hz=bandwidth,
        loop_bandwidth_hz=loop_bw, rule_bandwidth_hz=rule, controller=name,
        gains={k: float(v) for k, v in gains.items()}, achieved_ratio=np.asarray(achieved),
        peak_sensitivity=peak, meets_tolerance=chosen is not None, notes=notes)


_Attempt = tuple[str, dict[str, float], FloatArray, float]


def _cancellation_kinematics(section: DancerSection, plant: Any, freq: FloatArray,
                             amp: FloatArray, tolerance: float, options: ActiveDesignOptions
                             ) -> tuple[float, float, float, float]:
    """Stroke (p-p), velocity, acceleration and force for full cancellation of every line.

    The command amplitude that cancels a line of amplitude ``a`` at ``ω`` is ``a/|P(jω)|``;
    the lines are summed in phase (the worst case), times the safety factor.
    """
    import control

    w = 2.0 * math.pi * freq
    gain = np.array([abs(complex(control.evalfr(plant, 1j * wi))) for wi in w])
    u_amp = amp / gain
    sf = options.safety_factor
    mass = options.moving_mass if options.moving_mass is not None else (
        section.dancer.mass if section.dancer is not None else 3.0)
    wrap = 2.0 * math.sin(math.radians(options.wrap_angle_deg) / 2.0)
    stroke = sf * 2.0 * float((u_amp / w).sum())
    velocity = sf * float(u_amp.sum())
    acceleration = sf * float((w * u_amp).sum())
    force = sf * (mass * float((w * u_amp).sum()) + wrap * (section.tension + tolerance))
    return stroke, velocity, acceleration, force


def _first_bandwidth_meeting(plant: Any, freq: FloatArray, amp: FloatArray, rho: float,
                             order: list[str], options: ActiveDesignOptions, notes: list[str],
                             time_scale_s: float | None = None
                             ) -> tuple[_Attempt | None, _Attempt | None, float]:
    """The slowest candidate actuator whose tuned loop meets ``|S| <= rho`` at every line.

    Returns ``(chosen, best attempt, loop bandwidth Hz)``; ``chosen`` is None (and the
    bandwidth NaN) when no candidate meets it, the best attempt then being the loop with the
    smallest worst-line ``|S|``. Failed tunings are explained in ``notes``.
    """
    from webtension.analysis.closed_loop import ActuatorLag, analyze_loop
    from webtension.design.tuning import MarginSpec, tune_imc, tune_pi

    check = np.concatenate([freq * (1 - options.frequency_tolerance), freq,
                            freq * (1 + options.frequency_tolerance)])
    dominant = int(np.argmax(amp))
    margins = MarginSpec(max_sensitivity=options.max_sensitivity)
    best_attempt: _Attempt | None = None
    for bw in options.bandwidths_hz:
        lag = ActuatorLag(bandwidth_hz=bw)
        for name in order:
            try:
                if name == "imc":
                    tuned = tune_imc(plant, sample_period=options.sample_period,
                                     frequency_hz=float(freq[dominant]), margins=margins,
                                     actuator=lag, n_grid=200, time_scale_s=time_scale_s)
                else:
                    tuned = tune_pi(plant, sample_period=options.sample_period,
                                    margins=margins, actuator=lag, n_grid=200,
                                    time_scale_s=time_scale_s)
            except UnstableDesignError as exc:
                notes.append(f"{name} at {bw:g} Hz: {exc}")
                continue
            analysis = analyze_loop(tuned, plant, freq_hz=check, actuator=lag, n_grid=200,
                                    time_scale_s=time_scale_s)
            sens = np.asarray(analysis.sensitivity).reshape(3, -1).max(axis=0)
            attempt = (name, tuned.gains(), sens, float(analysis.peak_sensitivity))
            if best_attempt is None or sens.max() < best_attempt[2].max():
                best_attempt = attempt
            if analysis.stable and np.all(sens <= rho + 1e-12):
                return attempt, best_attempt, bw
    return None, best_attempt, math.nan
