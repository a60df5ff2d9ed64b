"""Run an exported block and the kernel it transcribes on the same test vectors.

:func:`signal_vectors` builds the signals (steps, ramps, noise, saturation, enable toggling, NaN
dropouts, stale repeats, speed ramps); :func:`run_kernel` runs the project's own
implementation (the controller's kernel through its Python object, or the taper/diameter
function); :func:`run_block` executes the generated Structured Text with
:mod:`webtension.export.plc.evaluate`; :func:`compare` gives the largest difference.

Examples
--------
>>> from webtension.control.pi import PaperPI
>>> pi = PaperPI(kp=0.01, ki=0.5, sample_period=0.001, output_limits=(-0.02, 0.02))
>>> report = compare(pi, signal_vectors(n=400, seed=1))
>>> report.max_difference <= 1e-9, report.status_mismatches
(True, 0)
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any

import numpy as np

from webtension.core.types import FloatArray
from webtension.export.plc._build import block_for
from webtension.export.plc._model import FunctionBlock, render_st
from webtension.export.plc.evaluate import load_st

__all__ = ["Comparison", "LineComparison", "compare", "compare_on_line", "parameter_values",
           "run_block", "run_kernel", "signal_vectors"]



def signal_vectors(n: int = 2000, seed: int = 0, *,
                   reference: float = 36.5) -> dict[str, FloatArray]:
    """Signals for one comparison run, ``n`` samples.

    Tension: noise around the reference, a step of the reference at 40 %, a ramp of the
    measurement from 60 % to 75 % that drives a limited output into saturation and holds it
    there (wind-up), NaN dropouts (single samples and a run of 20), a stale run of repeats;
    enable off for the first 5 % and again from 80 to 85 % (toggling); feedforward ramp; line
    speed ramping 0.5 → 2 m/s; dancer position a sine with noise; a roll's angular speed for
    the diameter (including a stop).

    Parameters
    ----------
    n : int
        Number of samples (>= 100: the events sit at fixed fractions of ``n``).
    seed : int
        Seed of the noise.
    reference : float
        Reference tension, N.
    """
    if not (isinstance(n, int) and n >= 100):
        from webtension.errors import ParameterError

        raise ParameterError("n", n, "an integer >= 100 samples")
    rng = np.random.default_rng(seed)
    k = np.arange(n)
    meas = reference + rng.normal(0.0, 0.5, n)
    ref = np.full(n, reference)
    ref[int(0.4 * n):] = reference + 3.0
    lo, hi = int(0.6 * n), int(0.75 * n)
    meas[lo:hi] -= np.linspace(0.0, 40.0, hi - lo)
    meas[int(0.3 * n)] = np.nan
    meas[int(0.5 * n):int(0.5 * n) + 20] = np.nan
    meas[int(0.9 * n):int(0.9 * n) + 6] = meas[int(0.9 * n)]
    enabled = np.ones(n)
    enabled[:int(0.05 * n)] = 0.0
    enabled[int(0.8 * n):int(0.85 * n)] = 0.0
    speed = np.linspace(0.5, 2.0, n)
    position = 0.01 * np.sin(2 * np.pi * k / 300.0) + rng.normal(0.0, 1e-4, n)
    position[int(0.35 * n)] = np.nan
    position[int(0.7 * n):] += 0.05  # a large offset: the trim saturates
    radius = np.linspace(0.05, 0.08, n)
    angular = speed / radius
    angular[int(0.45 * n):int(0.5 * n)] = 0.0  # the roll stops: estimate held
    angular[int(0.55 * n)] = np.nan
    return {"measurement": meas, "reference": ref, "feedforward": np.linspace(0.0, 0.01, n),
            "line_speed": speed, "dancer_position": position, "enabled": enabled,
            "diameter": 2.0 * radius, "angular_speed": angular}


def run_kernel(obj: Any, vectors: dict[str, FloatArray], *,
               compiled: bool = False) -> tuple[FloatArray, FloatArray]:
    """The project's own implementation on ``vectors``: (outputs, status words).

    Parameters
    ----------
    obj : Any
        A controller (``KernelController``) or a taper/diameter calculation from
        :func:`webtension.export.plc.make_exported`.
    vectors : dict
        From :func:`signal_vectors`.
    compiled : bool
        Call the controller's compiled kernel (what the simulator runs) on a fresh state
        instead of the Python object's pure-Python path.
    """
    from webtension.control.diameter import estimate_diameter_kernel
    from webtension.control.taper import taper_tension

    n = len(vectors["measurement"])
    name = getattr(obj, "name", None)
    if name == "taper":
        on = vectors["enabled"] > 0.5
        off = float(obj.spec.profile[0][1]) if obj.spec.kind == "profile" \
            else float(obj.spec.reference)
        out = np.where(on, taper_tension(vectors["diameter"], obj.spec), off)
        return out, np.zeros(n)
    if name == "diameter":
        from webtension.export.plc._roll import diameter_block

        block = diameter_block(obj.spec, obj.sample_period, obj.initial)
        initial = float(next(v.init for v in block.inputs if v.name == "InitialDiameter")
                        or 0.0)
        out = np.empty(n)
        enabled = vectors["enabled"] > 0.5
        k = 0
        while k < n:  # each enabled stretch starts again from the initial diameter
            if not enabled[k]:
                out[k] = initial
                k += 1
                continue
            end = k
            while end < n and enabled[end]:
                end += 1
            out[k:end] = estimate_diameter_kernel(
                np.ascontiguousarray(vectors["line_speed"][k:end]),
                np.ascontiguousarray(vectors["angular_speed"][k:end]),
                float(obj.sample_period), initial, obj.spec.params())
            k = end
        return out, np.zeros(n)
    if compiled:
        return _run_compiled(obj, vectors)
    obj.reset()
    out = np.empty(n)
    flags = np.empty(n)
    for i in range(n):
        out[i] = obj.step(vectors["measurement"][i], vectors["reference"][i],
                          feedforward=vectors["feedforward"][i],
                          line_speed=vectors["line_speed"][i],
                          dancer_position=vectors["dancer_position"][i],
                          enabled=vectors["enabled"][i])
        flags[i] = obj.flags
    return out, flags


def _run_compiled(obj: Any, vectors: dict[str, FloatArray]) -> tuple[FloatArray, FloatArray]:
    from webtension.core.contract import (
        DANCER_POSITION,
        ENABLED,
        FEEDFORWARD,
        LINE_SPEED,
        MEASUREMENT,
        N_SIGNALS,
        REFERENCE,
        TIME,
    )

    kernel = obj.kernel()
    state = kernel.initial_state.copy()
    signals = np.zeros(N_SIGNALS)
    n = len(vectors["measurement"])
    out = np.empty(n)
    flags = np.empty(n)
    for i in range(n):
        signals[MEASUREMENT] = vectors["measurement"][i]
        signals[REFERENCE] = vectors["reference"][i]
        signals[FEEDFORWARD] = vectors["feedforward"][i]
        signals[LINE_SPEED] = vectors["line_speed"][i]
        signals[DANCER_POSITION] = vectors["dancer_position"][i]
        signals[ENABLED] = vectors["enabled"][i]
        signals[TIME] = i * kernel.sample_period
        out[i] = kernel.step(state, kernel.params, signals)
        flags[i] = state[0]
    return out, flags


_INPUTS = {"Measurement": "measurement", "TensionReference": "reference",
           "Feedforward": "feedforward", "LineSpeed": "line_speed",
           "DancerPosition": "dancer_position", "Diameter": "diameter",
           "AngularSpeed": "angular_speed"}


def run_block(source: str, name: str, vectors: dict[str, FloatArray],
              parameters: dict[str, Any] | None = None) -> tuple[FloatArray, FloatArray]:
    """Execute function block ``name`` of ``source`` on ``vectors``: (outputs, status).

    The first output (``Command``, ``TensionSetpoint`` or ``Diameter``) and the ``Status``
    word (0 when the block has none) are recorded each call.

    Parameters
    ----------
    source : str
        Structured Text.
    name : str
        The function block to run.
    vectors : dict
        From :func:`signal_vectors`; an optional ``"reset"`` vector drives the ``Reset``
        input (> 0.5: TRUE).
    parameters : dict, optional
        Parameter inputs set at every call (instead of the declared defaults).
    """
    definition = _load_cached(source)[name]
    inst = definition.instance()
    feeds = [(st, vectors[key]) for st, key in _INPUTS.items() if st in definition.inputs]
    enabled = vectors["enabled"] > 0.5
    first = definition.outputs[0]
    n = len(enabled)
    out = np.empty(n)
    flags = np.zeros(n)
    has_status = "Status" in definition.outputs
    reset = vectors["reset"] > 0.5 if "reset" in vectors else np.zeros(n, dtype=bool)
    for i in range(n):
        inputs: dict[str, Any] = {st: float(values[i]) for st, values in feeds}
        inputs["Enable"] = bool(enabled[i])
        if "Reset" in definition.inputs:
            inputs["Reset"] = bool(reset[i])
        if parameters:
            inputs.update(parameters)
        result = inst(**inputs)
        out[i] = result[first]
        if has_status:
            flags[i] = result["Status"]
    return out, flags


@functools.lru_cache(maxsize=16)
def _load_cached(source: str) -> dict[str, Any]:
    return load_st(source)


def parameter_values(block: FunctionBlock) -> dict[str, Any]:
    """The parameter inputs of ``block`` and their exported values (from the declarations).

    Parameters
    ----------
    block : FunctionBlock
        A generated block.
    """
    values: dict[str, Any] = {}
    for v in block.inputs:
        if v.init is None:
            continue
        if v.type == "BOOL":
            values[v.name] = v.init == "TRUE"
        elif v.type in ("DINT", "WORD"):
            values[v.name] = int(v.init)
        elif v.type.startswith("ARRAY"):
            values[v.name] = [float(x) for x in v.init.strip("[]").split(",")]
        else:
            values[v.name] = float(v.init)
    return values


@dataclass(frozen=True)
class Comparison:
    """Result of :func:`compare`.

    Attributes
    ----------
    block : str
        Function block name.
    samples : int
        Samples compared.
    max_difference : float
        Largest |block output − kernel output| (NaN where both are NaN counts as equal).
    max_relative : float
        Largest difference relative to max(1, |kernel output|).
    status_mismatches : int
        Samples whose status word differs from the kernel's.
    real_type : str
        ``"LREAL"`` or ``"REAL"``.
    """

    block: str
    samples: int
    max_difference: float
    max_relative: float
    status_mismatches: int
    real_type: str


def compare(obj: Any, vectors: dict[str, FloatArray], real_type: str = "LREAL", *,
            source: str | None = None) -> Comparison:
    """Generate the block for ``obj``, run it and its kernel on ``vectors``, compare.

    Parameters
    ----------
    obj : Any
        What :func:`webtension.export.plc.make_exported` returns.
    vectors : dict
        From :func:`signal_vectors`.
    real_type : str
        ``"LREAL"`` or ``"REAL"`` for the generated block.
    source : str, optional
        Run this text (a block of the same kind generated for other parameter values) with
        ``obj``'s parameters set as inputs, instead of the text generated for ``obj``: parsing
        is the slow part, so random-parameter tests parse once.
    """
    block = block_for(obj).retyped(real_type)
    if source is None:
        ours, our_flags = run_block(render_st(block), block.name, vectors)
    else:
        ours, our_flags = run_block(source, block.name, vectors, parameter_values(block))
    ref, ref_flags = run_kernel(obj, vectors)
    both_nan = np.isnan(ours) & np.isnan(ref)
    diff = np.where(both_nan, 0.0, np.abs(ours - ref))
    diff = np.where(np.isnan(diff), np.inf, diff)
    rel = diff / np.maximum(1.0, np.abs(np.nan_to_num(ref)))
    return Comparison(block.name, len(ref), float(diff.max()), float(rel.max()),
                      int(np.count_nonzero(our_flags != ref_flags)), real_type)


@dataclass(frozen=True)
class LineComparison:
    """Result of :func:`compare_on_line`.

    Attributes
    ----------
    block : str
        Function block name.
    samples : int
        Controller samples run.
    max_command_difference : float
        Largest |block command − kernel command| over the run (command unit).
    max_tension_difference : float
        Largest difference of any span tension between the two runs, N.
    status_mismatches : int
        Samples whose status word differs.
    time : ndarray
        Line time at the end of each sample, s.
    command : ndarray
        The block's command each sample.
    """

    block: str
    samples: int
    max_command_difference: float
    max_tension_difference: float
    status_mismatches: int
    time: FloatArray
    command: FloatArray


def compare_on_line(line: Any, obj: Any, *, duration: float, switch_on: float = 0.0,
                    seed: int = 0) -> LineComparison:
    """Close the line's ``[control]`` loop with the executed block, and with the kernel.

    Two :class:`webtension.sim.stepper.LineStepper` s advance the nonlinear line one controller
    sample at a time: one runs ``obj``'s compiled kernel inside the simulator; the other takes
    its command from the generated Structured Text (executed by the evaluator) through the
    stepper's external-command mode. The block reads what the kernel reads: the load cell's
    filtered tension with the same seeded noise and resolution, the dancer position, the
    line's tension reference, feedforward 0, ``Enable`` from ``switch_on``.

    Parameters
    ----------
    line : webtension.sim.Line
        A line with a ``[control]`` table whose sample period is ``obj``'s.
    obj : Any
        A controller (``pi``, ``pi-industrial``, ``imc``, ``dancer-trim``, ``load-cell-pi``;
        not speed-proportional: the block's ``LineSpeed`` input is left at 0).
    duration : float
        Line time, s.
    switch_on : float
        Time the controller is enabled, s.
    seed : int
        Seed of the load-cell noise (both runs).
    """
    from webtension.sim.stepper import LineStepper, StepperOptions

    spec = line.control
    block = block_for(obj)
    inst = _load_cached(render_st(block))[block.name].instance()
    ref = LineStepper(line, obj, options=StepperOptions(seed=seed, enabled=False))
    ext = LineStepper(line, obj, options=StepperOptions(seed=seed, external=True))
    cell = next(c for c in line.load_cells if c.name == spec.sensor)
    dancer = spec.dancer or (spec.actuator if line.element(spec.actuator).dancer else None)
    rng = np.random.default_rng(seed)  # the stepper's draws: one per controller sample
    ts = ref.dt * ref.ctrl_every
    n = int(round(duration / ts))
    time, ours, theirs = np.empty(n), np.empty(n), np.empty(n)
    worst_t, mismatches = 0.0, 0
    tension_names = [f"{s.name}.tension_N" for s in line.spans]
    for k in range(n):
        on = k * ts >= switch_on - 1e-12
        meas = ext.value(f"{cell.name}.filtered_N") + cell.noise * float(
            rng.standard_normal(1)[0])
        if cell.resolution > 0.0:
            meas = cell.resolution * float(np.floor(meas / cell.resolution + 0.5))
        inputs: dict[str, Any] = {"Enable": on, "Feedforward": 0.0}
        if "Measurement" in inst.definition.inputs:
            inputs.update(Measurement=meas, TensionReference=float(spec.reference))
        if "DancerPosition" in inst.definition.inputs and dancer is not None:
            inputs["DancerPosition"] = ext.value(f"{dancer}.position_m")
        result = inst(**inputs)
        ext.external_command = float(result["Command"])
        ref.enabled = on
        ext.advance(ts)
        ref.advance(ts)
        time[k], ours[k], theirs[k] = ext.time, result["Command"], ref.command
        mismatches += int(result["Status"]) != ref.flags
        worst_t = max(worst_t, max(abs(ext.value(t) - ref.value(t)) for t in tension_names))
    return LineComparison(block.name, n, float(np.max(np.abs(ours - theirs))), worst_t,
                          mismatches, time, ours)
