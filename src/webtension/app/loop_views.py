"""The designer's loop views: open-loop Bode with margins, pole–zero map, steps and a sweep.

What sisotool or a drive's commissioning tool shows, for the page's design, from the library's
own analysis (``webtension.analysis.closed_loop``) and python-control on the same sampled loop:

- :func:`loop_views` — for an active dancer the open loop ``L(e^{jωT_s}) = C(z) P_d(z)`` of the
  sampled tension loop (ZOH, actuator lag) as magnitude (dB) and phase (degrees) with the gain
  and phase margins at their crossovers; the closed-loop poles and the open-loop zeros in the
  z-plane with the slowest mode (the pole nearest the unit circle) named by its time constant;
  the step responses of T2 to a step of the upstream tension T0 (the disturbance: a step is
  exactly piecewise constant, so its ZOH sampling is exact) and to a step of the reference.
  For a passive dancer there is no loop: the views are T0 → T2 of the full model with the
  dancer (eqs. 1–6, 14) and with it locked, and its poles mapped to the z-plane at T_s.
- :func:`reduction_sweep` — the reduction at f0 against the line speed (the paper's Fig. 15),
  100 (1 − |S(f0)|) for the active loop, 100 (1 − |T2/T0|_dancer / |T2/T0|_locked) at f0 for
  the passive dancer, on the linear model.

Examples
--------
>>> from webtension.app._design import DEFAULTS, parse_design
>>> views = loop_views(parse_design({**DEFAULTS, "dancer": "active", "controller": "imc"}))
>>> views["pz"]["slowest"]["tau_s"] > 0
True
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import control
import numpy as np

from webtension.analysis.closed_loop import (
    ActuatorLag,
    analyze_loop,
    closed_loop_poles,
    controller_tf,
    discretize_plant,
    loop_frequency_response,
)
from webtension.app._design import FIELD_RANGES, Design, LoopSettings, loop_gains, parse_design
from webtension.control.registry import make_controller
from webtension.core.types import FloatArray
from webtension.errors import ParameterError, WebtensionError
from webtension.model.paper_active import active_transfer_functions
from webtension.model.paper_passive import passive_transfer_functions

__all__ = ["handle_loop", "handle_sweep", "loop_controller_of", "loop_views",
           "reduction_sweep"]

#: Frequency grid of the Bode plot, Hz (cut at 0.45/T_s).
BODE_FREQ_HZ: FloatArray = np.logspace(-2, 2, 300)
#: Points of a step response sent to the page.
STEP_POINTS = 3000
#: Longest step response, samples (scipy's dlsim steps in Python: ~0.1 s per 2000).
MAX_STEP_SAMPLES = 6000
#: Speeds of the sweep, as multiples of the design's speed.
SWEEP_FACTORS: FloatArray = np.geomspace(0.25, 4.0, 25)


def loop_controller_of(loop: LoopSettings, *, locked: bool = False) -> Any:
    """The design's outer-loop controller (``locked``: the zero controller, U = 0).

    Parameters
    ----------
    loop : LoopSettings
        ``Design.loop``: the controller, its gains and the sample period.
    locked : bool
        The zero PI (the dancer held).

    Returns
    -------
    object
        A controller from :func:`webtension.control.registry.make_controller`.
    """
    if locked:
        return make_controller("pi", kp=0.0, ki=0.0, sample_period=loop.sample_period)
    return make_controller(loop.controller, **loop_gains(loop), sample_period=loop.sample_period)


def _sig(values: Any, digits: int = 6) -> list[float | None]:
    out: list[float | None] = []
    for v in np.asarray(values, dtype=float).ravel().tolist():
        out.append(float(f"{v:.{digits}g}") if math.isfinite(v) else None)
    return out


def _pz(poles: np.ndarray, zeros: np.ndarray, ts: float, title: str) -> dict[str, Any]:
    """The z-plane map: poles, zeros and the slowest mode with its time constant."""
    poles = np.asarray(poles, dtype=complex)
    zeros = np.asarray(zeros, dtype=complex)
    zeros = zeros[np.isfinite(zeros) & (np.abs(zeros) < 10.0)]
    slowest = None
    if poles.size:
        i = int(np.argmax(np.abs(poles)))
        z = poles[i]
        s = complex(np.log(z)) / ts if abs(z) > 0 else complex(-np.inf)
        tau = -1.0 / s.real if s.real < 0 else math.inf
        slowest = {"re": float(z.real), "im": float(z.imag), "radius": float(abs(z)),
                   "tau_s": tau if math.isfinite(tau) else None,
                   "freq_hz": abs(s.imag) / (2 * math.pi),
                   "label": (f"slowest mode: τ = {tau:.3g} s" if math.isfinite(tau) else
                             f"slowest mode: |z| = {abs(z):.6g} (not decaying)")}
    return {"title": title, "poles": [[float(p.real), float(p.imag)] for p in poles],
            "zeros": [[float(q.real), float(q.imag)] for q in zeros], "slowest": slowest,
            "sample_period": ts}


def _step(system: Any, n: int, ts: float) -> FloatArray:
    t = np.arange(n) * ts
    return np.asarray(control.forced_response(system, T=t, U=np.ones(n)).outputs,
                      dtype=float).ravel()


def _steps_plot(t: FloatArray, series: list[tuple[str, FloatArray]], title: str) -> dict[str, Any]:
    step = max(1, math.ceil(t.size / STEP_POINTS))
    return {"title": title, "x": _sig(t[::step]), "xlabel": "time (s)",
            "ylabel": "T2 per unit step (N/N)", "log_y": False, "markers": [],
            "series": [{"name": name, "values": _sig(v[::step])} for name, v in series]}


def loop_views(design: Design) -> dict[str, Any]:
    """Bode, pole–zero map and step responses of the design.

    Parameters
    ----------
    design : Design
        From :func:`webtension.app.compute.parse_design`.

    Returns
    -------
    dict
        JSON-ready ``bode`` (``x`` in Hz, magnitude series in dB, ``phase`` in degrees,
        ``margins``), ``pz`` (``poles``, ``zeros`` as ``[re, im]`` in the z-plane, ``slowest``)
        and ``steps`` (a plot of the disturbance and reference step responses).
    """
    s, loop = design.section, design.loop
    assert s.actuator is not None
    ts = loop.sample_period
    freq = BODE_FREQ_HZ[BODE_FREQ_HZ < 0.45 / ts]
    n = int(min(loop.duration / ts, MAX_STEP_SAMPLES))
    t = np.arange(n, dtype=np.float64) * ts
    locked_tf = active_transfer_functions(s, x_terms=design.x_terms)["T0_to_T2"]
    dist_d = discretize_plant(locked_tf, ts)
    if design.kind == "passive":
        dancer_tf = passive_transfer_functions(s, x_terms=design.x_terms)["T0_to_T2"]
        w = 2j * np.pi * freq
        h_d = np.ravel(dancer_tf(w))
        h_l = np.ravel(locked_tf(w))
        poles = np.exp(np.asarray(dancer_tf.poles()) * ts)
        zeros = np.exp(np.asarray(dancer_tf.zeros()) * ts)
        return {
            "kind": "passive",
            "bode": {"title": "T0 → T2: the passive dancer against the dancer locked (no loop)",
                     "x": _sig(freq, 8), "xlabel": "frequency (Hz)", "ylabel": "magnitude (dB)",
                     "log_y": False, "markers": [],
                     "series": [{"name": "|T2/T0| with the dancer (dB)",
                                 "values": _sig(20 * np.log10(np.abs(h_d)))},
                                {"name": "|T2/T0|, dancer locked (dB)",
                                 "values": _sig(20 * np.log10(np.abs(h_l)))}],
                     "phase": [{"name": "phase with the dancer (°)",
                                "values": _sig(np.degrees(np.unwrap(np.angle(h_d))))},
                               {"name": "phase, dancer locked (°)",
                                "values": _sig(np.degrees(np.unwrap(np.angle(h_l))))}],
                     "margins": None},
            "pz": _pz(poles, zeros, ts, "Poles and zeros of T0 → T2 with the passive dancer "
                                        "(s mapped to z = exp(s T_s))"),
            "steps": _steps_plot(t, [
                ("T0 step → T2, with the dancer", _step(discretize_plant(dancer_tf, ts), n, ts)),
                ("T0 step → T2, dancer locked", _step(dist_d, n, ts))],
                "Step of the upstream tension T0 (a passive dancer has no reference input)"),
        }
    controller = loop_controller_of(design.loop)
    plant = active_transfer_functions(s, x_terms=design.x_terms)["U_to_T2"]
    lag = ActuatorLag(s.actuator.bandwidth_hz)
    analysis = analyze_loop(controller, plant, freq_hz=freq, actuator=lag, n_grid=500,
                            time_scale_s=s.time_scale_s)
    ctf = controller_tf(controller)
    plant_d = discretize_plant(plant, ts, actuator=lag)
    lg = np.asarray(analysis.loop_gain)
    open_loop = control.series(control.ss(ctf), plant_d)
    sens = control.feedback(_unity(ts), open_loop)
    comp = control.feedback(open_loop, _unity(ts))
    inside = analysis.spectral_radius < 1.0 - 1e-9
    margins = {"gain_margin_db": analysis.gain_margin_db if inside else None,
               "phase_margin_deg": analysis.phase_margin_deg if inside else None,
               "gain_crossover_hz": analysis.gain_crossover_hz,
               "phase_crossover_hz": analysis.phase_crossover_hz}
    markers = []
    for key, hz, label in (("phase_margin_deg", analysis.gain_crossover_hz, "PM"),
                           ("gain_margin_db", analysis.phase_crossover_hz, "GM")):
        value = margins[key]
        if value is not None and math.isfinite(hz) and math.isfinite(value):
            unit = "°" if label == "PM" else " dB"
            markers.append({"x": hz, "label": f"{label} {value:.3g}{unit} at {hz:.3g} Hz"})
    zeros = np.concatenate([np.atleast_1d(ctf.zeros()),
                            np.atleast_1d(control.ss2tf(plant_d).zeros())])
    ctrl_name = loop.controller.upper()
    return {
        "kind": "active",
        "bode": {"title": f"Open loop L = C·P of the sampled {ctrl_name} loop, with margins",
                 "x": _sig(freq, 8), "xlabel": "frequency (Hz)", "ylabel": "|L| (dB)",
                 "log_y": False, "markers": markers,
                 "series": [{"name": "|L(e^{jωT})| (dB)",
                             "values": _sig(20 * np.log10(np.abs(lg)))}],
                 "phase": [{"name": "arg L (°)",
                            "values": _sig(np.degrees(np.unwrap(np.angle(lg))))}],
                 "margins": margins, "stable": analysis.stable},
        "pz": _pz(closed_loop_poles(ctf, plant_d), zeros, ts,
                  f"Closed-loop poles (×) and open-loop zeros (○) of the {ctrl_name} loop, "
                  "z-plane"),
        "steps": _steps_plot(t, [("T0 step → T2 (disturbance, closed loop)",
                                  _step(control.series(dist_d, sens), n, ts)),
                                 ("T0 step → T2, dancer locked", _step(dist_d, n, ts)),
                                 ("reference step → T2", _step(comp, n, ts))],
                             f"Step responses of the sampled {ctrl_name} loop"),
    }


def _unity(ts: float) -> control.StateSpace:
    return control.ss([], [], [], [[1.0]], dt=ts)


def reduction_sweep(design: Design) -> dict[str, Any]:
    """The reduction at f0 against the line speed, on the linear model (as the paper's Fig. 15).

    With an out-of-round roller f0 follows the speed (speed / circumference); with a fixed
    frequency it stays. Speeds outside the form's range are left out.

    Parameters
    ----------
    design : Design
        From :func:`webtension.app.compute.parse_design`.

    Returns
    -------
    dict
        A plot: ``x`` the speed (m/s), the reduction (%) and whether each loop is stable.
    """
    s, loop, dist = design.section, design.loop, design.disturbance
    assert s.actuator is not None
    _, low, high = FIELD_RANGES["speed"]
    speeds = [v for v in s.speed * SWEEP_FACTORS if low <= v <= high]
    nyquist = 0.5 / loop.sample_period
    xs, reduction, stable_flags = [], [], []
    for v in speeds:
        sec = dataclasses.replace(s, speed=float(v))
        f0 = v / dist.circumference if dist.circumference else dist.fundamental_hz
        if f0 >= 0.45 * nyquist:
            continue
        w = np.array([2j * np.pi * f0])
        if design.kind == "passive":
            d = abs(complex(np.ravel(passive_transfer_functions(sec, x_terms=design.x_terms)
                                     ["T0_to_T2"](w))[0]))
            lk = abs(complex(np.ravel(active_transfer_functions(sec, x_terms=design.x_terms)
                                      ["T0_to_T2"](w))[0]))
            red, ok = 100.0 * (1.0 - d / lk), True
        else:
            plant = active_transfer_functions(sec, x_terms=design.x_terms)["U_to_T2"]
            ctf = controller_tf(loop_controller_of(design.loop))
            plant_d = discretize_plant(plant, loop.sample_period,
                                       actuator=ActuatorLag(s.actuator.bandwidth_hz))
            lg = complex(loop_frequency_response(
                control.series(control.ss(ctf), plant_d), [f0])[0])
            red = 100.0 * (1.0 - 1.0 / abs(1.0 + lg))
            ok = bool(np.max(np.abs(closed_loop_poles(ctf, plant_d))) < 1.0)
        xs.append(v)
        reduction.append(red)
        stable_flags.append(ok)
    red_arr = np.array(reduction, dtype=float)
    unstable = np.where(np.array(stable_flags, dtype=bool), np.nan, red_arr)
    return {
        "title": "Reduction at f0 against the line speed (linear model; cf. the paper's Fig. 15)",
        "x": _sig(xs), "xlabel": "web speed (m/s)", "ylabel": "reduction at f0 (%)",
        "log_y": False, "markers": [{"x": s.speed, "label": f"this design {s.speed:.3g} m/s"}],
        "series": [{"name": "reduction at f0 (%)", "values": _sig(red_arr)},
                   {"name": "closed loop unstable there (%)", "values": _sig(unstable)}],
        "stable": stable_flags,
    }



def _answer(build: Any, values: dict[str, Any]) -> tuple[int, dict[str, Any]]:
    """HTTP status and JSON body of a view: 200 with it, or 400 naming the field."""
    try:
        design = parse_design(values)
        return 200, {"ok": True, **build(design)}
    except WebtensionError as exc:
        field = exc.field if isinstance(exc, ParameterError) else None
        return 400, {"ok": False, "error": {"field": field, "message": str(exc)}}
    except (ArithmeticError, ValueError, np.linalg.LinAlgError) as exc:
        return 400, {"ok": False, "error": {"field": None, "message": (
            f"the loop views cannot be computed for these values ({type(exc).__name__}: "
            f"{exc})")}}


def handle_loop(values: dict[str, Any]) -> tuple[int, dict[str, Any]]:
    """Answer of ``POST /api/loop`` (body: the form's values): :func:`loop_views`.

    Parameters
    ----------
    values : dict
        The form's field values.

    Returns
    -------
    tuple of (int, dict)
        HTTP status and JSON body (400 with ``{"ok": false, "error": {"field", "message"}}``).
    """
    return _answer(loop_views, values)


def handle_sweep(values: dict[str, Any]) -> tuple[int, dict[str, Any]]:
    """Answer of ``POST /api/sweep`` (body: the form's values): :func:`reduction_sweep`.

    Parameters
    ----------
    values : dict
        The form's field values.

    Returns
    -------
    tuple of (int, dict)
        HTTP status and JSON body (``{"ok": true, "sweep": PLOT}``, or 400).
    """
    return _answer(lambda design: {"sweep": reduction_sweep(design)}, values)
