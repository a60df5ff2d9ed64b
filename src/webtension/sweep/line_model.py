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
from webtension.sweep.spec import SweepSpec

__all__ = ["LINE_METRICS", "apply_line_parameter", "evaluate_line_points"]


LINE_METRICS = ("amplitude", "baseline_amplitude", "reduction_percent", "fundamental_hz",
                "rms_deviation", "stable", "events")

_COLLECTIONS = {"element": "elements", "span": "spans", "load_cell": "load_cells"}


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
        return dataclasses.replace(obj, **{attrs[0]: float(value)})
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
    from webtension.analysis import spectrum as sp
    from webtension.control.registry import make_controller
    from webtension.sim import SimOptions, SimulationWarning, load_line, simulate

    base_line = load_line(spec.line)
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
        controller = None
        cname = values.get("controller.name", spec.controller.get("name"))
        if cname:
            if line.control is None:
                raise ParameterError("controller", cname, "a line with a [control] table",
                                     spec.source)
            controller_options.setdefault("sample_period", line.control.sample_period)
            if cname in ("imc", "harmonic-imc") and "frequency" not in controller_options:
                controller_options["frequency"] = float(values.get(
                    "disturbance.frequency_hz", line.settings.speed / 0.38))
            controller = make_controller(str(cname), **controller_options)
        column = _measure_column(line, spec)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", SimulationWarning)
                run = simulate(line, controller, duration=spec.duration, options=options)
        except WebtensionError as exc:
            if isinstance(exc, ParameterError):
                raise
            out["stable"][i] = 0.0
            continue
        x, fs = _segment(run, column, spec.settle_time)
        out["stable"][i] = 1.0
        out["events"][i] = float(len(run.events))
        out["rms_deviation"][i] = float(np.std(x))
        f0 = values.get("disturbance.frequency_hz")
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
    return out
