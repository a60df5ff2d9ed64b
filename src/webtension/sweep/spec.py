"""Sweep specifications: which model, which base parameters, which axes (a TOML file).

A spec names a *model* (what is evaluated at each point), its base parameters and one or more
*axes*; the sweep evaluates the model at every point of the grid spanned by the axes.

.. code-block:: toml

    [sweep]
    model = "active"          # "active" (sampled-data simulation) or "passive" (eq. 22)
    preset = "osu"            # base section: "osu" or "fife"
    duration = 12.0           # s, simulated time (active)
    settle_time = 8.0         # s, statistics after this time (active)
    sample_period = 0.001     # s, controller sample period (active)
    metric = "reduction_percent"   # what --plot draws

    [base]                    # any parameter, by its dotted name (see PARAMETERS)
    "section.speed" = 0.284
    "disturbance.amplitude" = 1.0
    "disturbance.circumference" = 0.38   # frequency = speed / circumference

    [controller]              # active model: a registered controller and its gains
    name = "pi"
    kp = 0.001
    ki = 0.02

    [axes]                    # a list of values, or {start, stop, num[, log]}
    "controller.ki" = {start = 0.005, stop = 0.05, num = 6}
    "section.L2" = [0.6, 1.2, 1.8, 2.4]

Examples
--------
>>> spec = parse_spec({"sweep": {"model": "passive"},
...                    "axes": {"dancer.mass": [1.0, 2.0], "dancer.spring": [0, 100, 400]}})
>>> spec.shape, spec.n_points, spec.axis_names
((2, 3), 6, ('dancer.mass', 'dancer.spring'))
>>> spec.point(5)["dancer.spring"]
400.0
"""

from __future__ import annotations

import itertools
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from webtension.errors import ParameterError
from webtension.units import to_si

__all__ = ["MODELS", "PARAMETERS", "SweepSpec", "chunk_indices", "load_spec",
           "disturbance_frequency", "make_spec_controller", "parse_spec", "point_controller"]

#: Models a sweep can evaluate.
MODELS = ("active", "passive", "line")

#: Parameters any sweep may set (dotted name -> dimension for unit strings). Controller
#: parameters (``controller.<keyword>``) are passed to the controller's constructor.
PARAMETERS: dict[str, str] = {
    "section.speed": "speed",
    "section.tension": "tension",
    "section.L1": "length",
    "section.L2": "length",
    "web.ea": "force",
    "roller.radius": "length",
    "roller.inertia": "inertia",
    "roller.bearing_friction": "rotary_damping",
    "dancer.mass": "mass",
    "dancer.spring": "stiffness",
    "dancer.damping": "damping",
    "actuator.bandwidth_hz": "frequency",
    "disturbance.frequency_hz": "frequency",
    "disturbance.amplitude": "force",
    "disturbance.circumference": "length",
}

_SWEEP_KEYS = {"model", "preset", "duration", "settle_time", "sample_period", "metric", "name",
               "x_terms", "chunk_size", "compiled", "linear", "line", "measure", "baseline"}


@dataclass(frozen=True)
class SweepSpec:
    """A parsed sweep specification (see the module doc for the TOML form).

    Attributes
    ----------
    model : str
        One of :data:`MODELS`.
    preset : str
        Base section, ``"osu"`` or ``"fife"``.
    base : dict
        Parameters fixed for every point, SI.
    axes : dict
        Axis name -> tuple of values (SI; numbers, or strings for non-numeric controller
        options), in grid order.
    controller : dict
        ``name`` and fixed keyword options of the controller (active model).
    duration, settle_time, sample_period : float
        Simulation settings of the active model, s.
    metric : str
        The metric a plot draws by default.
    name : str
        A label for the sweep.
    x_terms : bool
        Use the paper's published model (True) or the one without the X terms.
    chunk_size : int
        Points per task on a Dask cluster (0: automatic).
    compiled : bool
        Run the simulator's numba kernel (True) or the same source as Python.
    linear : bool
        Active model: also analyse each point's sampled loop in the frequency domain
        (``loop_stable``, ``predicted_reduction_percent``; slower, about 0.1–0.3 s a point).
    line : str
        Line model: a built-in line name or a TOML path (default ``"osu"``).
    measure : str
        Line model: the result column analysed (default: the control sensor's load cell).
    baseline : str
        Line model: ``"locked"`` (reference run with the dancers locked) or ``"none"``.
    source : str
        Where the spec came from.
    """

    model: str
    preset: str = "osu"
    base: dict[str, float] = field(default_factory=dict)
    axes: dict[str, tuple[Any, ...]] = field(default_factory=dict)
    controller: dict[str, Any] = field(default_factory=dict)
    duration: float = 12.0
    settle_time: float = 8.0
    sample_period: float = 1e-3
    metric: str = "reduction_percent"
    name: str = "sweep"
    x_terms: bool = True
    chunk_size: int = 0
    compiled: bool = True
    linear: bool = False
    line: str = "osu"
    measure: str = ""
    baseline: str = "locked"
    source: str = "<spec>"

    @property
    def axis_names(self) -> tuple[str, ...]:
        """Axis names in grid order."""
        return tuple(self.axes)

    @property
    def shape(self) -> tuple[int, ...]:
        """Grid shape, one entry per axis."""
        return tuple(len(v) for v in self.axes.values())

    @property
    def n_points(self) -> int:
        """Number of grid points."""
        return int(math.prod(self.shape))

    def point(self, index: int) -> dict[str, Any]:
        """Parameters of the grid point with flat (C-order) ``index``: base plus axis values.

        Parameters
        ----------
        index : int
            Flat index into the grid, ``0 <= index < prod(shape)``.

        Returns
        -------
        dict
            Parameter name -> value (the base's values with this point's axis values).
        """
        coords = np.unravel_index(index, self.shape) if self.shape else ()
        values = dict(self.base)
        for (name, axis), i in zip(self.axes.items(), coords, strict=True):
            values[name] = axis[int(i)]
        return values

    def points(self) -> list[dict[str, Any]]:
        """All grid points in C order (the last axis varies fastest).

        Returns
        -------
        list of dict
            One :meth:`point` per flat index, in order.
        """
        grids = [range(n) for n in self.shape]
        out = []
        for combo in itertools.product(*grids):
            values = dict(self.base)
            for (name, axis), i in zip(self.axes.items(), combo, strict=True):
                values[name] = axis[i]
            out.append(values)
        return out


_MAY_BE_ZERO = frozenset({"dancer.spring", "dancer.damping", "roller.bearing_friction"})

#: Most grid points a sweep may have (a 1e12-point grid is refused before any allocation).
MAX_POINTS = 10_000_000


def _table(data: dict[str, Any], key: str, source: str) -> dict[str, Any]:
    """The table ``[key]`` (empty when absent); anything but a table is bad input."""
    value = data.get(key, {})
    if not isinstance(value, dict):
        raise ParameterError(key, value, f"a [{key}] table of key = value lines", source)
    return dict(value)


def _flag(sweep: dict[str, Any], key: str, default: bool, source: str) -> bool:
    value = sweep.get(key, default)
    if not isinstance(value, bool):  # "no" is not false: refuse instead of guessing
        raise ParameterError(f"sweep.{key}", value, "true or false", source)
    return value


def _text(sweep: dict[str, Any], key: str, default: str, source: str) -> str:
    value = sweep.get(key, default)
    if not isinstance(value, str):
        raise ParameterError(f"sweep.{key}", value, "a string", source)
    return value


def _check_name(name: str, source: str) -> str:
    if name in PARAMETERS or (name.startswith("controller.") and len(name) > 11):
        return name
    if name.startswith("line.") and name.count(".") >= 2:
        return name  # checked against the line itself (webtension.sweep.line_model)
    raise ParameterError("parameter", name, "one of " + ", ".join(PARAMETERS)
                         + " or controller.<option>", source)


def _value(name: str, value: Any, source: str) -> Any:
    if name.startswith("line."):
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ParameterError(name, value, "a number in SI units", source)
        return float(value)
    if name.startswith("controller."):
        if isinstance(value, str):
            return value
        if isinstance(value, bool) or not isinstance(value, int | float) \
                or not math.isfinite(value):
            raise ParameterError(name, value, "a finite number or a string", source)
        return float(value)
    from webtension.model.params import in_range

    # Every number in its finite physical range (model.params.PHYSICAL_RANGES); a spring, a
    # damping or a bearing friction may also be absent (0).
    return in_range(name, value, PARAMETERS[name], source, zero=name in _MAY_BE_ZERO)


def _axis(name: str, raw: Any, source: str) -> tuple[Any, ...]:
    if isinstance(raw, dict):
        unknown = set(raw) - {"start", "stop", "num", "log"}
        if unknown or not {"start", "stop", "num"} <= set(raw):
            raise ParameterError(f"axes.{name}", raw, "{start, stop, num[, log]} or a list",
                                 source)
        num = raw["num"]
        if not isinstance(num, int) or isinstance(num, bool) or not 1 <= num <= MAX_POINTS:
            raise ParameterError(f"axes.{name}.num", num, f"an integer in [1, {MAX_POINTS}]",
                                 source)
        start, stop = _value(name, raw["start"], source), _value(name, raw["stop"], source)
        for key, end in (("start", start), ("stop", stop)):
            if isinstance(end, str):  # a controller option may be a string, a range not
                raise ParameterError(f"axes.{name}.{key}", end,
                                     "a number (a {start, stop, num} axis spans numbers)",
                                     source)
        if raw.get("log", False):
            if not (start > 0 and stop > 0):
                raise ParameterError(f"axes.{name}", raw, "start, stop > 0 for a log axis",
                                     source)
            values = np.geomspace(start, stop, num)
        else:
            values = np.linspace(start, stop, num)
        return tuple(float(v) for v in values)
    if isinstance(raw, list | tuple):
        if not raw or len(raw) > MAX_POINTS:
            raise ParameterError(f"axes.{name}", raw, f"a list of 1 to {MAX_POINTS} values",
                                 source)
        return tuple(_value(name, v, source) for v in raw)
    raise ParameterError(f"axes.{name}", raw, "a list of values or {start, stop, num}", source)


def _check_controller_names(controller: dict[str, Any], axes: dict[str, tuple[Any, ...]],
                            source: str) -> None:
    """Every controller name the spec gives (``[controller] name``, a ``controller.name``
    axis) is a registered controller: refused here, naming the key and the file, instead of
    after the warm-up run without either."""
    from webtension.control.registry import controller_names

    names = controller_names()
    allowed = "a registered controller: one of " + ", ".join(names)
    if "name" in controller and controller["name"] not in names:
        raise ParameterError("controller.name", controller["name"], allowed, source)
    for name in axes.get("controller.name", ()):
        if name not in names:
            raise ParameterError("axes.controller.name", name, allowed, source)


def parse_spec(data: dict[str, Any], *, source: str = "<spec>") -> SweepSpec:
    """Validate a spec given as nested dicts (the parsed TOML).

    Parameters
    ----------
    data : dict
        Tables ``sweep``, ``base``, ``controller`` and ``axes``.
    source : str
        Where it came from, for error messages.

    Returns
    -------
    SweepSpec
    """
    unknown_tables = set(data) - {"sweep", "base", "controller", "axes"}
    if unknown_tables:
        raise ParameterError("table", sorted(unknown_tables)[0],
                             "one of [sweep], [base], [controller], [axes]", source)
    sweep = _table(data, "sweep", source)
    bad = set(sweep) - _SWEEP_KEYS
    if bad:
        raise ParameterError("sweep." + sorted(bad)[0], sweep[sorted(bad)[0]],
                             "a key among " + ", ".join(sorted(_SWEEP_KEYS)), source)
    model = sweep.get("model")
    if model not in MODELS:
        raise ParameterError("sweep.model", model, "one of " + ", ".join(MODELS), source)
    preset = sweep.get("preset", "osu")
    if preset not in ("osu", "fife"):
        raise ParameterError("sweep.preset", preset, "'osu' or 'fife'", source)
    base = {_check_name(k, source): _value(k, v, source)
            for k, v in _table(data, "base", source).items()}
    axes_raw = _table(data, "axes", source)
    if not axes_raw:
        raise ParameterError("axes", None, "at least one axis in [axes]", source)
    axes = {_check_name(k, source): _axis(k, v, source) for k, v in axes_raw.items()}
    if math.prod(len(v) for v in axes.values()) > MAX_POINTS:
        raise ParameterError("axes", {k: len(v) for k, v in axes.items()},
                             f"at most {MAX_POINTS} grid points in all", source)
    controller = _table(data, "controller", source)
    baseline = sweep.get("baseline", "locked")
    if baseline not in ("locked", "none"):
        raise ParameterError("sweep.baseline", baseline, "'locked' or 'none'", source)
    if model != "line" and any(k.startswith("line.") for k in [*base, *axes]):
        raise ParameterError("sweep.model", model, "'line' for line.* parameters", source)
    if model == "active" and "name" not in controller:
        raise ParameterError("controller.name", None,
                             "a registered controller name (e.g. 'pi', 'imc')", source)
    _check_controller_names(controller, axes, source)
    timing = {}
    limits = {"duration": (1e-3, 1e5), "settle_time": (0.0, 1e5), "sample_period": (1e-6, 0.1)}
    for key, default in (("duration", 12.0), ("settle_time", 8.0), ("sample_period", 1e-3)):
        timing[key] = to_si(sweep.get(key, default), "time", f"sweep.{key}", source)
        lo, hi = limits[key]
        if not lo <= timing[key] <= hi or (key != "settle_time" and timing[key] == 0):
            raise ParameterError(f"sweep.{key}", sweep.get(key), f"in [{lo:g}, {hi:g}] s",
                                 source)
    if timing["settle_time"] >= timing["duration"]:
        raise ParameterError("sweep.settle_time", timing["settle_time"],
                             f"< duration ({timing['duration']:g} s)", source)
    chunk = sweep.get("chunk_size", 0)
    if not isinstance(chunk, int) or isinstance(chunk, bool) or not 0 <= chunk <= MAX_POINTS:
        raise ParameterError("sweep.chunk_size", chunk, f"an integer in [0, {MAX_POINTS}]",
                             source)
    return SweepSpec(model=str(model), preset=str(preset), base=base, axes=axes,
                     controller=controller,
                     metric=_text(sweep, "metric", "reduction_percent", source),
                     name=_text(sweep, "name", "sweep", source),
                     x_terms=_flag(sweep, "x_terms", True, source),
                     chunk_size=chunk, compiled=_flag(sweep, "compiled", True, source),
                     linear=_flag(sweep, "linear", False, source),
                     line=_text(sweep, "line", "osu", source),
                     measure=_text(sweep, "measure", "", source),
                     baseline=str(baseline),
                     source=source, **timing)


def load_spec(path: str | Path) -> SweepSpec:
    """Read and validate a sweep spec from a TOML file.

    Parameters
    ----------
    path : str or Path
        The TOML file.

    Returns
    -------
    SweepSpec
    """
    try:
        with open(path, "rb") as handle:
            data = tomllib.load(handle)
    except OSError as exc:
        raise ParameterError("spec", str(path), f"a readable TOML file ({exc.strerror})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError("spec", str(path), f"valid TOML ({exc})") from None
    return parse_spec(data, source=str(path))


def chunk_indices(n_points: int, chunk_size: int) -> list[list[int]]:
    """Split ``range(n_points)`` into consecutive chunks of at most ``chunk_size``.

    Parameters
    ----------
    n_points : int
        Number of grid points.
    chunk_size : int
        Largest chunk (>= 1).
    """
    size = max(1, int(chunk_size))
    return [list(range(s, min(s + size, n_points))) for s in range(0, n_points, size)]


def make_spec_controller(name: str, options: dict[str, Any], source: str | None) -> Any:
    """The controller of one sweep point, its errors blamed on the spec's keys.

    Parameters
    ----------
    name : str
        Registry name (``controller.name``).
    options : dict
        Keyword options of the controller (``controller.<option>``).
    source : str or None
        The spec file, for the error.

    Returns
    -------
    object
        The controller.

    Raises
    ------
    ParameterError
        A missing or unknown option (blamed on ``controller``), or an option's value (on
        ``controller.<option>``), naming the spec file.
    """
    from webtension.control.registry import make_controller

    try:
        return make_controller(name, **options)
    except TypeError as exc:  # a missing or unknown option: name the table, not Python
        raise ParameterError("controller", name, f"the options of {name!r} ({exc})",
                             source) from None
    except ParameterError as exc:  # an option's value: name its key and this spec
        if exc.source:
            raise
        raise ParameterError(f"controller.{exc.field}", exc.value, exc.allowed,
                             source) from None


def disturbance_frequency(values: dict[str, Any], speed: float) -> float:
    """Disturbance frequency, Hz: ``disturbance.frequency_hz``, else speed / circumference.

    Parameters
    ----------
    values : dict
        The point's parameters.
    speed : float
        Web speed, m/s.
    """
    from webtension.model.presets import OSU_DISTURBANCE_CIRCUMFERENCE

    if "disturbance.frequency_hz" in values:
        return float(values["disturbance.frequency_hz"])
    circumference = float(values.get("disturbance.circumference", OSU_DISTURBANCE_CIRCUMFERENCE))
    return speed / circumference


def point_controller(name: str, options: dict[str, Any], frequency_hz: float, line_speed: float,
                     source: str | None) -> Any:
    """:func:`make_spec_controller`, with the disturbance option the law declares filled in.

    A law that needs the disturbance (``Capabilities.disturbance``: its frequency or the
    out-of-round roller's circumference) and was given none gets the point's
    (``frequency_hz`` at ``line_speed``); the registry says which, so no controller is named
    here.

    Parameters
    ----------
    name : str
        Registry name (``controller.name``).
    options : dict
        Keyword options of the controller (``controller.<option>``); not changed.
    frequency_hz : float
        The point's disturbance frequency, Hz (:func:`disturbance_frequency`).
    line_speed : float
        The point's web speed, m/s.
    source : str or None
        The spec file, for errors.

    Returns
    -------
    object
        The controller.
    """
    from webtension.control.registry import capabilities

    caps = capabilities(name)
    opts = dict(options)
    if caps.disturbance is not None and caps.disturbance not in opts:
        opts.update(caps.disturbance_options(frequency_hz, line_speed))
    return make_spec_controller(name, opts, source)
