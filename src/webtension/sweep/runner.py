"""Evaluate a sweep: vectorised in this process, or in chunks on a Dask cluster.

The unit of work is a *chunk* of grid points (flat indices). :func:`evaluate_chunk` evaluates one
chunk with the project's own engines and returns one array per metric:

- ``model = "passive"``: the simplified passive dancer of eqs (19)–(22), vectorised over all
  points with :func:`webtension.model.simplified_passive.attenuation_ratio_of`. Metrics:
  ``attenuation_ratio`` r at the disturbance frequency, ``reduction_percent`` = 100 (1 − r),
  ``resonance_hz``, ``equilibrium_tension_sum`` (eq. 21: t1 + t2 at rest, N).
- ``model = "line"``: H2's nonlinear line simulator, one run per point (and a baseline run
  with the dancers locked): see :mod:`webtension.sweep.line_model`.
- ``model = "active"``: the paper's active dancer (eqs 1–6,
  :func:`webtension.model.paper_active.active_matrices`) behind a first-order actuator lag at
  the section's bandwidth (velocity command → dancer velocity), closed by a registered
  controller at the spec's sample period, with a sinusoidal T0 disturbance; every point of a
  chunk runs in one call of :func:`webtension.sim.batch.simulate_batch`. Metrics:
  ``rms_error`` and ``peak_error`` of T2 after ``settle_time`` (N), ``open_loop_amplitude``
  (the T2 amplitude with the dancer held, from the plant's frequency response, N),
  ``reduction_percent`` = 100 (1 − √2 rms / open-loop amplitude) — the paper's amplitude ratio at
  the fundamental for a linear loop in steady state — ``stable`` (1 when the simulation did
  not diverge; the actuator's velocity limit can hold an unstable loop in a saturated limit
  cycle, which shows as a large negative reduction) and ``constraint_ok`` (1 when L2 < 2 L1).
  With ``linear = true`` each point's sampled loop is also analysed by
  :func:`webtension.analysis.closed_loop.analyze_loop`: ``loop_stable`` (closed-loop poles
  inside the unit circle and settled within 100 transport times of the section's longest span,
  the settling rule of :func:`~webtension.analysis.closed_loop.settling`) and
  ``predicted_reduction_percent`` (100 (1 − |S|) at the frequency).

:func:`run_sweep` runs every chunk — one after the other here, or with ``scheduler`` (a Dask
scheduler address or a ``distributed.Client``) spread over the cluster — shows a progress bar
on request, and assembles an ``xarray.Dataset`` with one dimension per axis
(:mod:`webtension.sweep.output` writes it as tidy CSV and draws heat maps).

Examples
--------
>>> from webtension.sweep.spec import parse_spec
>>> spec = parse_spec({"sweep": {"model": "passive"},
...                    "axes": {"dancer.mass": [1.0, 3.0], "dancer.spring": [0.0, 400.0]}})
>>> result = run_sweep(spec)
>>> result.dataset["resonance_hz"].dims
('dancer.mass', 'dancer.spring')
>>> bool((result.dataset["attenuation_ratio"] < 1).all())
True
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np

from webtension.core.log import get_logger
from webtension.core.results import ResultProtocol, SignalTable
from webtension.core.types import FloatArray
from webtension.errors import ParameterError
from webtension.model.params import Actuator, DancerSection, PassiveDancer, Roller, Web
from webtension.sweep.spec import (
    PARAMETERS,
    SweepSpec,
    chunk_indices,
    disturbance_frequency,
    point_controller,
)
from webtension.units import SI_UNITS

__all__ = [
    "PASSIVE_METRICS",
    "ACTIVE_METRICS",
    "LINEAR_METRICS",
    "METRIC_UNITS",
    "SweepResult",
    "build_section",
    "disturbance_frequency",
    "evaluate_chunk",
    "chunk_indices",
    "run_sweep",
]


PASSIVE_METRICS = ("attenuation_ratio", "reduction_percent", "resonance_hz",
                   "equilibrium_tension_sum", "frequency_hz")
ACTIVE_METRICS = ("rms_error", "peak_error", "open_loop_amplitude", "reduction_percent",
                  "stable", "constraint_ok", "frequency_hz")
LINEAR_METRICS = ("loop_stable", "predicted_reduction_percent")
#: |state| beyond which a batch member counts as diverged (far above any physical tension or
#: speed in SI: only a run-away loop gets there).
DIVERGENCE_LIMIT = 1e9
#: Frequency-grid points of the loop analysis behind ``loop_stable`` (margins, stability).
LOOP_GRID_POINTS = 200
#: A local sweep is cut into about this many chunks (progress and cancellation points) ...
LOCAL_CHUNKS = 20
#: ... of at least this many points (fewer cost more in per-chunk set-up than they run).
MIN_CHUNK = 32


@dataclass(frozen=True, repr=False)
class SweepResult(ResultProtocol):
    """What :func:`run_sweep` returns.

    Follows the result protocol (:class:`webtension.core.results.ResultProtocol`): the
    independent variable is the grid point (flat, C order); ``outputs["rms_error"]`` is the
    metric at every point (a :class:`~webtension.core.results.NamedSignal` column, one value
    per row of ``to_pandas()``, which has the same column names), :meth:`grid` the same values
    in the grid's shape, ``units`` the metrics' units (:data:`METRIC_UNITS`), ``to_xarray()``
    the dataset with CF ``units`` on every metric and axis, and ``plot()`` a heat map over two
    axes.

    Attributes
    ----------
    dataset : xarray.Dataset
        One variable per metric over the axes; throughput and settings in ``attrs``.
    elapsed_s : float
        Wall time of the evaluation, s.
    points_per_s : float
        Grid points evaluated per second.
    steps_per_s : float
        Simulated controller samples per second, summed over points (active model; NaN else).
    n_chunks : int
        Chunks the grid was split into.
    scheduler : str
        ``"local"`` or the Dask scheduler's address.
    warmup_s : float
        Time of the untimed warm-up run that imports the models and compiles the simulator's
        kernel (local passive and active sweeps; on a Dask cluster, ``client.run`` of the same
        warm-up once on every worker before the map; 0 otherwise), s.
    """

    dataset: Any
    elapsed_s: float
    points_per_s: float
    steps_per_s: float
    n_chunks: int
    scheduler: str
    warmup_s: float = 0.0

    def signal_table(self) -> SignalTable:
        """The metrics as named signals over the grid points (flattened in grid order).

        Returns
        -------
        SignalTable
        """
        names = tuple(str(n) for n in self.dataset.data_vars)
        n = int(np.prod([self.dataset.sizes[d] for d in self.dataset.dims])) \
            if self.dataset.dims else 1
        values = np.column_stack([np.asarray(self.dataset[v].values, dtype=np.float64)
                                  .reshape(-1) for v in names]) if names else np.zeros((n, 0))
        return SignalTable("point", "1", np.arange(n, dtype=np.float64), names,
                           tuple(METRIC_UNITS.get(v, "1") for v in names), values,
                           attrs=dict(self.dataset.attrs),
                           title=str(self.dataset.attrs.get("name", "sweep")))

    @property
    def success(self) -> bool:
        """Whether every metric is finite at every grid point (NaN: a diverged run)."""
        values = np.asarray(self.signal_table().values, dtype=np.float64)
        return bool(np.all(np.isfinite(values)))

    @property
    def message(self) -> str:
        """How many grid points have a metric that is not finite."""
        values = np.asarray(self.signal_table().values, dtype=np.float64)
        bad = int(np.sum(~np.all(np.isfinite(values), axis=1))) if values.size else 0
        return f"{bad} of {values.shape[0]} grid points without a finite metric" if bad else ""

    def grid(self, metric: str) -> Any:
        """A metric over the grid, as an array of the grid's shape (axes in spec order).

        ``outputs[metric]`` is the same values flattened in grid order (C order: the last
        axis varies fastest), one per row of :meth:`to_pandas`.

        Parameters
        ----------
        metric : str
            One of the dataset's variables.

        Returns
        -------
        ndarray
            Shape: the sizes of the sweep's axes.
        """
        if metric not in self.dataset.data_vars:
            raise ParameterError("metric", metric,
                                 "one of " + ", ".join(map(str, self.dataset.data_vars)))
        return np.asarray(self.dataset[metric].values)

    def plot(self, signals: Iterable[str] | None = None, ax: Any = None) -> Any:
        """A heat map of one metric over the sweep's last two axes (a line over one axis).

        Further axes are held at their first value (named in the title), as in ``webtension
        sweep --plot``.

        Parameters
        ----------
        signals : iterable of str, optional
            The metric to draw (the first one given; default: the spec's ``metric``).
        ax : matplotlib Axes, optional
            Where to draw (default: a new figure).

        Returns
        -------
        matplotlib.axes.Axes
        """
        import matplotlib.pyplot as plt

        from webtension.sweep.output import draw_metric

        if not self.dataset.dims:
            return super().plot(signals, ax)
        chosen = list(signals) if signals is not None else []
        if ax is None:
            _, ax = plt.subplots(figsize=(6.4, 4.8))
        return draw_metric(self.dataset, ax, metric=chosen[0] if chosen else None)

    def _summary(self) -> list[tuple[str, Any]]:
        grid = " x ".join(f"{d}={self.dataset.sizes[d]}" for d in self.dataset.dims)
        return [("grid", grid or "1 point"), ("metrics", len(self.dataset.data_vars)),
                ("elapsed_s", self.elapsed_s), ("points_per_s", self.points_per_s)]

    def to_xarray(self) -> Any:
        """The dataset, with CF ``units``/``long_name`` attributes on metrics and axes.

        Returns
        -------
        xarray.Dataset
        """
        ds = self.dataset.copy()
        for v in ds.data_vars:
            if str(v) in METRIC_UNITS:
                ds[v].attrs.setdefault("units", METRIC_UNITS[str(v)])
            ds[v].attrs.setdefault("long_name", str(v))
        for c in ds.coords:
            dim = PARAMETERS.get(str(c))
            if dim is not None:
                ds[c].attrs.setdefault("units", udunits(SI_UNITS[dim]))
            ds[c].attrs.setdefault("long_name", str(c))
        return ds

    def to_pandas(self) -> Any:
        """One row per grid point (a MultiIndex over the axes), one column per metric.

        Returns
        -------
        pandas.DataFrame
        """
        frame = self.dataset.to_dataframe()
        frame.attrs.update(self.dataset.attrs)
        frame.attrs["units"] = {str(v): METRIC_UNITS.get(str(v), "1")
                                for v in self.dataset.data_vars}
        return frame


_log = get_logger("sweep")

#: Units of the sweep metrics (UDUNITS; ``"1"``: a ratio or a flag).
METRIC_UNITS: dict[str, str] = {
    "attenuation_ratio": "1", "reduction_percent": "%", "resonance_hz": "Hz",
    "equilibrium_tension_sum": "N", "frequency_hz": "Hz", "rms_error": "N", "peak_error": "N",
    "open_loop_amplitude": "N", "stable": "1", "constraint_ok": "1", "loop_stable": "1",
    "predicted_reduction_percent": "%", "amplitude": "N", "baseline_amplitude": "N",
    "fundamental_hz": "Hz", "rms_deviation": "N", "events": "1",
}


def udunits(pint_unit: str) -> str:
    """A pint unit string (``"kg*m**2"``) as UDUNITS writes it (``"kg m2"``).

    Parameters
    ----------
    pint_unit : str
        As in :data:`webtension.units.SI_UNITS`.

    Returns
    -------
    str
    """
    return pint_unit.replace("**", "").replace("*", " ") or "1"


def build_section(spec: SweepSpec, values: dict[str, Any]) -> DancerSection:
    """The dancer section of one point: the spec's preset with the point's parameters applied.

    Parameters
    ----------
    spec : SweepSpec
        The sweep (its ``preset``).
    values : dict
        The point's parameters by dotted name (SI).
    """
    from webtension.model import presets

    make = presets.osu_section if spec.preset == "osu" else presets.fife_section
    base = make()
    speed = values.get("section.speed", base.speed)
    tension = values.get("section.tension", base.tension)
    web = base.web if "web.ea" not in values else Web(ea=values["web.ea"])
    roller = Roller(radius=values.get("roller.radius", base.roller.radius),
                    inertia=values.get("roller.inertia", base.roller.inertia),
                    bearing_friction=values.get("roller.bearing_friction",
                                                base.roller.bearing_friction))
    default_dancer = base.dancer or presets.osu_section().dancer
    assert default_dancer is not None
    dancer = PassiveDancer(mass=values.get("dancer.mass", default_dancer.mass),
                           spring=values.get("dancer.spring", default_dancer.spring),
                           damping=values.get("dancer.damping", default_dancer.damping))
    actuator = base.actuator
    if actuator is not None and "actuator.bandwidth_hz" in values:
        actuator = Actuator(bandwidth_hz=values["actuator.bandwidth_hz"], stroke=actuator.stroke,
                            max_velocity=actuator.max_velocity, max_force=actuator.max_force)
    return DancerSection(web=web, roller=roller, L1=values.get("section.L1", base.L1),
                         L2=values.get("section.L2", base.L2), speed=speed, tension=tension,
                         dancer=dancer, actuator=actuator)


_PASSIVE_CHECKS = {"dancer.mass": "> 0", "section.L1": "> 0", "section.L2": "> 0",
                   "web.ea": "> 0", "section.speed": "> 0", "dancer.spring": ">= 0",
                   "dancer.damping": ">= 0", "disturbance.frequency_hz": "> 0",
                   "disturbance.circumference": "> 0"}


def _columns(spec: SweepSpec, indices: Any) -> dict[str, FloatArray]:
    """Each parameter's values at the given flat indices, as arrays (no per-point objects)."""
    idx = np.asarray(indices, dtype=np.int64)
    coords = np.unravel_index(idx, spec.shape)
    cols: dict[str, FloatArray] = {k: np.full(idx.size, float(v)) for k, v in spec.base.items()
                                   if not isinstance(v, str)}
    for (name, axis), where in zip(spec.axes.items(), coords, strict=True):
        cols[name] = np.asarray(axis, dtype=np.float64)[where]
    for name, rule in _PASSIVE_CHECKS.items():
        if name in cols:
            bad = cols[name] <= 0 if rule == "> 0" else cols[name] < 0
            if np.any(bad):
                raise ParameterError(name, float(cols[name][np.argmax(bad)]), rule, spec.source)
    return cols


def _passive(spec: SweepSpec, indices: Any) -> dict[str, FloatArray]:
    """The simplified passive dancer, vectorised over all points (no per-point objects)."""
    from webtension.model import presets
    from webtension.model.simplified_passive import GRAVITY, attenuation_ratio_of

    cols = _columns(spec, indices)
    base = presets.osu_section() if spec.preset == "osu" else presets.fife_section()
    dancer = base.dancer or presets.osu_section().dancer
    assert dancer is not None
    n = np.asarray(indices).size

    def col(name: str, default: float) -> FloatArray:
        return cols.get(name, np.full(n, float(default)))

    ea = col("web.ea", base.EA)
    stiffness = ea / col("section.L1", base.L1) + ea / col("section.L2", base.L2)
    mass = col("dancer.mass", dancer.mass)
    spring = col("dancer.spring", dancer.spring)
    damping = col("dancer.damping", dancer.damping)
    if "disturbance.frequency_hz" in cols:
        freq = cols["disturbance.frequency_hz"]
    else:
        freq = col("section.speed", base.speed) / col("disturbance.circumference",
                                                      presets.OSU_DISTURBANCE_CIRCUMFERENCE)
    r = attenuation_ratio_of(freq, mass=mass, spring=spring, damping=damping, stiffness=stiffness)
    return {
        "attenuation_ratio": r,
        "reduction_percent": 100.0 * (1.0 - r),
        "resonance_hz": np.sqrt((spring + stiffness) / mass) / (2.0 * math.pi),
        "equilibrium_tension_sum": stiffness * mass * GRAVITY / (spring + stiffness),
        "frequency_hz": freq,
    }


def _active_plant(section: DancerSection, x_terms: bool) -> tuple[FloatArray, ...]:
    """Paper's active dancer with a first-order actuator lag on the velocity input U."""
    from webtension.model.paper_active import active_matrices

    a, b, c, d = (np.asarray(m, dtype=np.float64) for m in active_matrices(section,
                                                                            x_terms=x_terms))
    if section.actuator is None:
        raise ParameterError("actuator", None, "a section with an actuator (active model)")
    wb = 2.0 * math.pi * section.actuator.bandwidth_hz
    n = a.shape[0]
    aa = np.zeros((n + 1, n + 1))
    aa[:n, :n] = a
    aa[:n, n] = b[:, 2]  # the lagged velocity drives the plant where U did
    aa[n, n] = -wb
    bb = np.zeros((n + 1, 3))
    bb[:n, :2] = b[:, :2]
    bb[n, 2] = wb
    cc = np.zeros((c.shape[0], n + 1))
    cc[:, :n] = c
    return aa, bb, cc, np.zeros((c.shape[0], 3))


def _open_loop_amplitude(a: FloatArray, b: FloatArray, c: FloatArray, freq_hz: float) -> float:
    w = 2.0 * math.pi * freq_hz
    x = np.linalg.solve(1j * w * np.eye(a.shape[0]) - a, b[:, 0])
    return float(abs(c[1] @ x))


def _active(spec: SweepSpec, points: list[dict[str, Any]]) -> dict[str, FloatArray]:
    from webtension.sim.batch import BatchOptions, simulate_batch

    n = len(points)
    out = {name: np.full(n, np.nan) for name in _metrics(spec)}
    groups: dict[tuple[Any, ...], list[int]] = {}
    prepared = []
    for i, values in enumerate(points):
        section = build_section(spec, values)
        freq = disturbance_frequency(values, section.speed)
        amp = float(values.get("disturbance.amplitude", 1.0))
        options = {k: v for k, v in spec.controller.items() if k != "name"}
        options.update({k.split(".", 1)[1]: v for k, v in values.items()
                        if k.startswith("controller.") and k != "controller.name"})
        name = str(values.get("controller.name", spec.controller["name"]))
        options["sample_period"] = spec.sample_period
        controller = point_controller(name, options, freq, section.speed, spec.source)
        plant = _active_plant(section, spec.x_terms)
        vmax = section.actuator.max_velocity if section.actuator is not None else math.inf
        prepared.append((plant, controller, freq, amp))
        out["frequency_hz"][i] = freq
        out["constraint_ok"][i] = 1.0 if section.L2 < 2.0 * section.L1 else 0.0
        out["open_loop_amplitude"][i] = amp * _open_loop_amplitude(plant[0], plant[1], plant[2],
                                                                  freq)
        groups.setdefault((name, freq, amp, vmax), []).append(i)
        if spec.linear:
            stable, reduction = _linear_analysis(section, controller, freq, spec.x_terms)
            out["loop_stable"][i] = stable
            out["predicted_reduction_percent"][i] = reduction
    for (_, freq, amp, vmax), members in groups.items():
        def disturbance(t: FloatArray, f: float = freq, a: float = amp) -> FloatArray:
            d = np.zeros((t.size, 3))
            d[:, 0] = a * np.sin(2.0 * math.pi * f * t)
            return d

        limits = (-vmax, vmax) if math.isfinite(vmax) else (-math.inf, math.inf)
        batch_options = BatchOptions(control_input=2, measurement_output=1, reference=0.0,
                               disturbance=disturbance, settle_time=spec.settle_time,
                               actuator_limits=limits, divergence_limit=DIVERGENCE_LIMIT,
                               compiled=spec.compiled)
        plants = [prepared[i][0] for i in members]
        controllers = [prepared[i][1] for i in members]
        result = simulate_batch(plants, controllers, duration=spec.duration,
                                options=batch_options)
        idx = np.asarray(members)
        finished = ~np.isfinite(result.diverged_time)
        out["stable"][idx] = finished.astype(float)
        out["rms_error"][idx] = np.where(finished, result.rms_error, np.nan)
        out["peak_error"][idx] = np.where(finished, result.peak_error, np.nan)
    with np.errstate(invalid="ignore", divide="ignore"):
        out["reduction_percent"] = 100.0 * (1.0 - math.sqrt(2.0) * out["rms_error"]
                                            / out["open_loop_amplitude"])
    return out


def _linear_analysis(section: DancerSection, controller: Any, freq_hz: float,
                     x_terms: bool) -> tuple[float, float]:
    from webtension.analysis.closed_loop import ActuatorLag, analyze_loop
    from webtension.model.paper_active import active_transfer_functions

    plant = active_transfer_functions(section, x_terms=x_terms)["U_to_T2"]
    assert section.actuator is not None
    analysis = analyze_loop(controller, plant, freq_hz=[freq_hz], n_grid=LOOP_GRID_POINTS,
                            actuator=ActuatorLag(bandwidth_hz=section.actuator.bandwidth_hz),
                            time_scale_s=section.time_scale_s)
    return float(analysis.stable), float(analysis.reduction_percent[0])


def evaluate_chunk(spec: SweepSpec, indices: list[int] | FloatArray) -> dict[str, FloatArray]:
    """Evaluate the grid points with the given flat indices; one array per metric.

    This is the function a Dask worker runs; it only needs the (picklable) spec.

    Parameters
    ----------
    spec : SweepSpec
        The sweep.
    indices : sequence of int
        Flat (C-order) indices of the points.
    """
    if spec.model == "passive":
        return _passive(spec, indices)
    points = [spec.point(int(i)) for i in indices]
    if spec.model == "line":
        from webtension.sweep.line_model import evaluate_line_points

        return evaluate_line_points(spec, points)
    return _active(spec, points)


def _metrics(spec: SweepSpec) -> tuple[str, ...]:
    if spec.model == "passive":
        return PASSIVE_METRICS
    if spec.model == "line":
        from webtension.sweep.line_model import LINE_METRICS

        return LINE_METRICS
    return ACTIVE_METRICS + (LINEAR_METRICS if spec.linear else ())


def run_sweep(spec: SweepSpec, *, scheduler: Any = None, chunk_size: int | None = None,
              progress: Callable[[int, int], None] | None = None) -> SweepResult:
    """Evaluate every point of ``spec`` and return the results as an ``xarray.Dataset``.

    Parameters
    ----------
    spec : SweepSpec
        The sweep.
    scheduler : str or distributed.Client, optional
        Dask scheduler address (``"tcp://host:8786"``) or a connected client; default: this
        process, vectorised.
    chunk_size : int, optional
        Points per chunk (default: the spec's ``chunk_size``, else about 20 chunks locally and
        4 per worker thread on a cluster).
    progress : callable, optional
        Called as ``progress(done_points, total_points)`` after each chunk.

    Returns
    -------
    SweepResult
    """
    import xarray as xr

    n = spec.n_points
    metrics = _metrics(spec)
    if spec.metric not in metrics:  # before the run, naming the spec's key (not --metric)
        raise ParameterError("sweep.metric", spec.metric,
                             f"a metric of the {spec.model} model: one of " + ", ".join(metrics),
                             spec.source)
    out = {name: np.full(n, np.nan) for name in metrics}
    size = chunk_size or spec.chunk_size
    warmup = 0.0
    if scheduler is None and spec.model in ("active", "passive"):
        # Import the models and compile the kernel on a one-point, 10-sample run first, so the
        # throughput measures the sweep itself; the warm-up time is reported separately.
        _log.info("sweep %s: warm-up run (imports the models, compiles the kernels)", spec.name)
        t_warm = time.perf_counter()
        evaluate_chunk(dataclasses.replace(spec, duration=10 * spec.sample_period,
                                           settle_time=0.0), [0])
        warmup = time.perf_counter() - t_warm
    _log.info("sweep %s: %d points of model %r", spec.name, n, spec.model)
    t_start = time.perf_counter()
    address = "local"
    if scheduler is None:
        chunks = chunk_indices(n, size or max(MIN_CHUNK, math.ceil(n / LOCAL_CHUNKS)))
        done = 0
        for chunk in chunks:
            for name, values in evaluate_chunk(spec, chunk).items():
                out[name][chunk] = values
            done += len(chunk)
            _log.debug("sweep %s: %d / %d points", spec.name, done, n)
            if progress is not None:
                progress(done, n)
    else:
        from webtension.sweep.dask_runner import run_on_dask

        # Each worker warms up once (client.run) before the map; the sweep reports that time.
        chunks, address, warmup = run_on_dask(spec, scheduler, out, size, progress,
                                              evaluate=evaluate_chunk)
    elapsed = time.perf_counter() - t_start - (warmup if scheduler is not None else 0.0)
    _log.info("sweep %s: %d points in %.3g s (%d chunks, scheduler %s)", spec.name, n, elapsed,
              len(chunks), address)
    dims = spec.axis_names
    shape = spec.shape
    coords = {name: list(values) for name, values in spec.axes.items()}
    dataset = xr.Dataset({name: (dims, values.reshape(shape)) for name, values in out.items()},
                         coords=coords)
    steps = math.nan
    if spec.model == "active":
        steps = n * round(spec.duration / spec.sample_period) / elapsed if elapsed > 0 else math.nan
    points_per_s = n / elapsed if elapsed > 0 else math.inf
    dataset.attrs.update({
        "name": spec.name, "model": spec.model, "preset": spec.preset,
        "base": json.dumps(spec.base), "controller": json.dumps(spec.controller),
        "duration_s": spec.duration, "settle_time_s": spec.settle_time,
        "sample_period_s": spec.sample_period, "elapsed_s": elapsed,
        "points_per_s": points_per_s, "scheduler": address, "n_chunks": len(chunks),
        "metric": spec.metric, "warmup_s": warmup,
    })
    return SweepResult(dataset, elapsed, points_per_s, steps, len(chunks), address, warmup)
