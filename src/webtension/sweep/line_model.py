"""The ``line`` sweep model: H2's nonlinear line simulator, one run per point.

Parameters of the line are addressed by dotted paths into its description
(:class:`webtension.sim.line.Line`), all in SI:

- ``line.settings.<field>`` (``speed``, ``tension``, ``dt``...),
- ``line.web.<field>`` (``ea``, ``damping``...),
- ``line.element.<name>.<field>[.<field>...]`` (``line.element.passive.dancer.mass``,
  ``line.element.active.dancer.actuator.bandwidth``...),
- ``line.span.<name>.<field>`` (``line.span.span4.length``),
- switches take 0 or 1: ``line.element.passive.dancer.locked = 1`` locks the passive dancer,
- ``line.load_cell.<name>.<field>``, ``line.control.<field>``.

Each point runs :func:`webtension.sim.simulate` with the spec's controller (if any) on the
line's ``[control]`` loop and, as the paper's reference, once more with every dancer locked and
no controller (``baseline = "locked"``, the default; ``"none"`` skips it). Metrics, from the
``measure`` column (default: the control sensor's filtered load cell, else the first load cell)
after ``settle_time``: ``amplitude`` (peak amplitude at the disturbance fundamental, N, by
:mod:`webtension.analysis.spectrum`), ``baseline_amplitude``, ``reduction_percent``
(``100 (1 − amplitude / baseline_amplitude)``, both read at the fundamental of the baseline —
the paper's measure), ``fundamental_hz``, ``rms_deviation`` (N, mean removed), ``stable``
(0 when the simulation diverged; its metrics are NaN) and ``events`` (how many events — slack
web, dancer on its end stop, saturation — the simulator reported; they are counted here
instead of printed as warnings).
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from typing import Any

import numpy as np

from webtension.core.types import FloatArray
from webtension.errors import ParameterError, WebtensionError
from webtension.sweep.spec import SweepSpec, disturbance_frequency, point_controller

__all__ = ["LINE_METRICS", "apply_line_parameter", "evaluate_line_points"]


LINE_METRICS = ("amplitude", "baseline_amplitude", "reduction_percent", "fundamental_hz",
                "rms_deviation", "stable", "events")

_COLLECTIONS = {"element": "elements", "span": "spans", "load_cell": "load_cells"}


#: The physical dimension of the line's numeric fields, by field name (the schema's, see
#: :mod:`webtension.sim.schema`): a value a sweep sets is checked against the same finite
#: range (:data:`webtension.model.params.PHYSICAL_RANGES`) a line file's value is.
_DIMENSIONS = {
    "mass": "mass", "length": "length", "radius": "length", "core_radius": "length",
    "backlash": "length", "width": "length", "thickness": "length", "inertia": "inertia",
    "core_inertia": "inertia", "stiffness": "stiffness", "stop_stiffness": "stiffness",
    "damping": "damping", "stop_damping": "damping", "bandwidth": "frequency",
    "sensor_bandwidth": "frequency", "speed": "speed", "max_velocity": "speed",
    "tension": "force", "max_tension": "force", "ea": "force", "max_force": "force",
    "coulomb": "force", "sample_period": "time", "friction": "rotary_damping",
    "area": "area", "bulk_modulus": "pressure", "supply_pressure": "pressure",
    "wrap": "dimensionless",
}
#: Fields for which 0 means "absent" (no spring, no friction...), as in a line file.
_MAY_BE_ZERO = frozenset({"stiffness", "damping", "friction", "coulomb", "backlash", "width",
                          "thickness", "sensor_bandwidth", "stop_damping"})
#: Largest magnitude of a field without a listed dimension (the widest physical range's top).
_MAX_MAGNITUDE = 1e15


def _checked(attr: str, old: Any, value: float, name: str) -> float:
    """``value`` for the line's field ``attr`` (now ``old``), in the range a line file allows.

    A field of a known dimension takes that dimension's physical range (``dt`` the schema's
    step range); any other keeps the sign the line gives it (a positive field stays
    positive, a non-negative one non-negative) and a finite magnitude. Without this a sweep
    could set what a line file may not -- a negative EA ran and reported a reduction.
    """
    from webtension.model.params import in_range
    from webtension.sim.schema import DT_RANGE

    number = float(value)
    if attr == "dt":
        return in_range(name, number, "time", lo=DT_RANGE[0], hi=DT_RANGE[1])
    if attr in _DIMENSIONS:
        return in_range(name, number, _DIMENSIONS[attr],
                        zero=attr in _MAY_BE_ZERO or old == 0)
    if abs(number) > _MAX_MAGNITUDE:
        raise ParameterError(name, value, f"a magnitude <= {_MAX_MAGNITUDE:g} (SI)")
    if old is not None and old > 0 and number <= 0:
        raise ParameterError(name, value, "> 0 (the line's value is positive)")
    if old is not None and old >= 0 and number < 0:
        raise ParameterError(name, value, ">= 0 (the line's value is not negative)")
    return number


def _check_point_line(line: Any, names: list[str]) -> Any:
    """The settings that must hold together, and the spans over the dancers' strokes."""
    from webtension.sim.guards import check_dancer_strokes

    what = ", ".join(names) or "the line"
    settings = line.settings
    if settings.max_tension <= settings.tension:
        raise ParameterError("line.settings.max_tension", settings.max_tension,
                             f"above the operating tension {settings.tension:g} N "
                             f"(with {what})")
    if line.control is not None and not settings.dt <= line.control.sample_period <= 1.0:
        raise ParameterError("line.control.sample_period", line.control.sample_period,
                             f"a period in [dt = {settings.dt:g} s, 1 s] (with {what})")
    try:
        return check_dancer_strokes(line)
    except ParameterError as exc:  # the line file's keys, but this point's values broke it
        raise ParameterError(what, exc.value, f"{exc.allowed} ({exc.source})") from None


def _replace_path(obj: Any, attrs: list[str], value: Any, name: str) -> Any:
    if not dataclasses.is_dataclass(obj) or isinstance(obj, type):
        raise ParameterError(name, value, f"a path to a field (no table at {attrs[0]!r})")
    fields = {f.name for f in dataclasses.fields(obj)}
    if attrs[0] not in fields:
        raise ParameterError(name, value, "a path whose last parts are fields: one of "
                             + ", ".join(sorted(fields)))
    if len(attrs) == 1:
        old = getattr(obj, attrs[0])
        if isinstance(old, bool):
            if value not in (0, 1):
                raise ParameterError(name, value, "0 or 1 (a switch such as 'locked')")
            return dataclasses.replace(obj, **{attrs[0]: bool(value)})
        if not isinstance(old, int | float) and old is not None:
            raise ParameterError(name, value, "a numeric field")
        if not (isinstance(value, int | float) and math.isfinite(value)):
            raise ParameterError(name, value, "a finite number (SI)")
        return dataclasses.replace(obj, **{attrs[0]: _checked(attrs[0], old, value, name)})
    sub = getattr(obj, attrs[0])
    if sub is None:
        raise ParameterError(name, value, f"a path through an existing table ({attrs[0]} is "
                             "not set on this line)")
    return dataclasses.replace(obj, **{attrs[0]: _replace_path(sub, attrs[1:], value, name)})


def apply_line_parameter(line: Any, name: str, value: Any) -> Any:
    """A copy of ``line`` with the parameter at dotted path ``name`` set to ``value``.

    Parameters
    ----------
    line : webtension.sim.Line
        The line.
    name : str
        ``line.<part>...`` (see the module doc).
    value : float
        New value, SI.
    """
    parts = name.split(".")
    if len(parts) < 3 or parts[0] != "line":
        raise ParameterError("parameter", name, "line.<settings|web|control>.<field> or "
                             "line.<element|span|load_cell>.<name>.<field>")
    head = parts[1]
    if head in ("settings", "web", "control"):
        return dataclasses.replace(line, **{head: _replace_path(getattr(line, head), parts[2:],
                                                                 value, name)})
    if head in _COLLECTIONS and len(parts) >= 4:
        attr = _COLLECTIONS[head]
        items = list(getattr(line, attr))
        names = [item.name for item in items]
        if parts[2] not in names:
            raise ParameterError("parameter", name, f"a {head} of the line: one of {names}")
        i = names.index(parts[2])
        items[i] = _replace_path(items[i], parts[3:], value, name)
        return dataclasses.replace(line, **{attr: tuple(items)})
    raise ParameterError("parameter", name, "line.<settings|web|control>.<field> or "
                         "line.<element|span|load_cell>.<name>.<field>")


def _measure_column(line: Any, spec: SweepSpec) -> str:
    if spec.measure:
        return spec.measure
    if line.control is not None:
        return f"{line.control.sensor}.filtered_N"
    if line.load_cells:
        return f"{line.load_cells[0].name}.filtered_N"
    return f"{line.spans[0].name}.tension_N"


def _segment(result: Any, column: str, settle: float) -> tuple[FloatArray, float]:
    if column not in result.columns:
        raise ParameterError("sweep.measure", column, "a result column: one of "
                             + ", ".join(result.columns[:12]) + ", ...")
    t = np.asarray(result.time, dtype=np.float64)
    x = np.asarray(result[column], dtype=np.float64)
    keep = t >= settle
    return x[keep], 1.0 / float(np.median(np.diff(t)))


def evaluate_line_points(spec: SweepSpec, points: list[dict[str, Any]]) -> dict[str, FloatArray]:
    """Simulate the spec's line at each point; one array per metric (:data:`LINE_METRICS`).

    Parameters
    ----------
    spec : SweepSpec
        A sweep with ``model = "line"``.
    points : list of dict
        The points' parameters.
    """
    from webtension.sim import load_line

    try:
        base_line = load_line(spec.line)
    except ParameterError as exc:
        if exc.field != "line":  # the line file itself is bad: its own file and line
            raise
        raise ParameterError("sweep.line", spec.line, exc.allowed, spec.source) from None
    try:
        return _evaluate(spec, base_line, points)
    except ParameterError as exc:
        if exc.source:
            raise
        # Raised by the line or the controller without a file: this spec's keys set the
        # value, so name the spec (the field is the spec's dotted parameter name).
        raise ParameterError(exc.field, exc.value, exc.allowed, spec.source) from None


def _spectrum_error(exc: ParameterError, spec: SweepSpec) -> ParameterError:
    """A spectrum refused the record: blame the spec's timing keys, not ``fundamental_hz``."""
    record = spec.duration - spec.settle_time
    return ParameterError("sweep.settle_time", spec.settle_time,
                          f"a record after it (duration - settle_time = {record:g} s) long "
                          f"enough for the spectrum ({exc.allowed})", spec.source)


def _point_error(exc: ParameterError, spec: SweepSpec, values: dict[str, Any]
                 ) -> ParameterError:
    """A simulation's refusal of a point's line, blamed on this spec and the point's values.

    The simulator names the line file's key (``osu.toml [line] dt`` when an actuator
    bandwidth of 1 MHz makes the line too stiff for its step), but the line file is fine:
    this point's values broke it.
    """
    if exc.source == spec.source:
        return exc
    what = ", ".join(f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v}"
                     for k, v in values.items() if k.startswith("line.")) or "the line"
    field = "line.settings.dt" if exc.field == "dt" else exc.field
    return ParameterError(field, exc.value, f"{exc.allowed} (with {what})", spec.source)


def _evaluate(spec: SweepSpec, base_line: Any,
              points: list[dict[str, Any]]) -> dict[str, FloatArray]:
    from webtension.analysis import spectrum as sp
    from webtension.sim import SimOptions, SimulationWarning, simulate

    n = len(points)
    out = {name: np.full(n, np.nan) for name in LINE_METRICS}
    options = SimOptions(on_divergence="raise")
    for i, values in enumerate(points):
        line = base_line
        controller_options = {k: v for k, v in spec.controller.items() if k != "name"}
        for name, value in values.items():
            if name.startswith("line."):
                line = apply_line_parameter(line, name, value)
            elif name.startswith("controller.") and name != "controller.name":
                controller_options[name.split(".", 1)[1]] = value
        line = _check_point_line(line, [k for k in values if k.startswith("line.")])
        controller = None
        cname = values.get("controller.name", spec.controller.get("name"))
        if cname:
            if line.control is None:
                raise ParameterError("controller", cname, "a line with a [control] table",
                                     spec.source)
            controller_options.setdefault("sample_period", line.control.sample_period)
            # the OSU out-of-round roller's circumference unless the point sets the frequency
            # (or the circumference): the same default as the model sweeps'
            speed = line.settings.speed
            controller = point_controller(str(cname), controller_options,
                                          disturbance_frequency(values, speed), speed,
                                          spec.source)
        column = _measure_column(line, spec)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", SimulationWarning)
                run = simulate(line, controller, duration=spec.duration, options=options)
        except WebtensionError as exc:
            if isinstance(exc, ParameterError):
                raise _point_error(exc, spec, values) from None
            out["stable"][i] = 0.0
            continue
        x, fs = _segment(run, column, spec.settle_time)
        out["stable"][i] = 1.0
        out["events"][i] = float(len(run.events))
        out["rms_deviation"][i] = float(np.std(x))
        f0 = values.get("disturbance.frequency_hz")
        try:
            if spec.baseline == "locked":
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", SimulationWarning)
                    ref = simulate(line.with_locked(), None, duration=spec.duration,
                                   options=options)
                xb, fsb = _segment(ref, column, spec.settle_time)
                first = sp.analyze(xb, fsb, n_harmonics=1, fundamental_hz=f0)
                out["baseline_amplitude"][i] = first.fundamental_amplitude
                out["fundamental_hz"][i] = first.fundamental_hz
                out["amplitude"][i] = sp.amplitude_at(x, fs, first.fundamental_hz)
                out["reduction_percent"][i] = 100.0 * (1.0 - out["amplitude"][i]
                                                       / first.fundamental_amplitude)
            else:
                own = sp.analyze(x, fs, n_harmonics=1, fundamental_hz=f0)
                out["fundamental_hz"][i] = own.fundamental_hz
                out["amplitude"][i] = own.fundamental_amplitude
        except ParameterError as exc:
            if exc.field != "fundamental_hz":
                raise
            if f0 is not None:
                raise ParameterError("disturbance.frequency_hz", f0, exc.allowed,
                                     spec.source) from None
            raise _spectrum_error(exc, spec) from None
    return out
