"""``webtension sweep SPEC.toml``: a parameter sweep, locally or on a Dask cluster."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Annotated, Any

import typer


def sweep_command(
    spec_path: Annotated[Path, typer.Argument(metavar="SPEC.toml", help="Sweep spec (TOML).")],
    scheduler: Annotated[str | None, typer.Option(
        "--scheduler", help="Dask scheduler address (tcp://host:8786); default: this process.")
    ] = None,
    csv: Annotated[Path | None, typer.Option(
        "--csv", help="Tidy CSV of the results (default: SPEC stem + .csv here).")] = None,
    netcdf: Annotated[Path | None, typer.Option(
        "--netcdf", help="Also save the xarray Dataset as NetCDF.")] = None,
    plot: Annotated[Path | None, typer.Option("--plot", help="Save a heat map here.")] = None,
    metric: Annotated[str | None, typer.Option(
        "--metric", help="Metric the heat map and summary use.")] = None,
    chunk_size: Annotated[int | None, typer.Option(
        "--chunk-size", help="Points per chunk/task.")] = None,
    no_progress: Annotated[bool, typer.Option(
        "--no-progress", help="Hide the progress bar.")] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print a JSON summary.")] = False,
) -> None:
    """Evaluate a model over a grid of parameters; write tidy CSV, a heat map, throughput."""
    from webtension.errors import ParameterError
    from webtension.io.atomic import atomic_files
    from webtension.sweep import load_spec, run_sweep
    from webtension.sweep.output import heat_map, write_netcdf, write_tidy_csv

    spec = load_spec(spec_path)
    if chunk_size is not None and chunk_size < 1:
        raise ParameterError("--chunk-size", chunk_size, ">= 1")
    if metric is not None and not metric.strip():
        raise ParameterError("--metric", metric, "a metric name (it is empty)")
    name = metric or spec.metric
    progress_cb, finish = _progress(spec.n_points, enabled=not no_progress)
    try:
        result = run_sweep(spec, scheduler=scheduler, chunk_size=chunk_size, progress=progress_cb)
    finally:
        finish()
    ds = result.dataset
    if name not in ds.data_vars:
        raise ParameterError("--metric", name, "one of " + ", ".join(map(str, ds.data_vars)))
    csv_path = csv or Path(spec_path.stem + ".csv")
    # All outputs staged, then moved in together: an interrupt leaves the previous set whole.
    with atomic_files() as staging:
        write_tidy_csv(ds, staging.path(csv_path))
        if netcdf is not None:
            write_netcdf(ds, staging.path(netcdf))
        if plot is not None:
            heat_map(ds, staging.path(plot), metric=name)
    values = ds[name].values
    summary: dict[str, Any] = {
        "n_points": spec.n_points, "model": spec.model, "axes": list(spec.axis_names),
        "elapsed_s": result.elapsed_s, "points_per_s": result.points_per_s,
        "steps_per_s": None if math.isnan(result.steps_per_s) else result.steps_per_s,
        "warmup_s": result.warmup_s, "scheduler": result.scheduler,
        "n_chunks": result.n_chunks, "csv": str(csv_path),
        "netcdf": None if netcdf is None else str(netcdf),
        "plot": None if plot is None else str(plot), "metric": name,
    }
    finite = values[~(values != values)]
    if finite.size:
        best = int(_nanargmax(values))
        index = dict(zip(spec.axis_names, (int(i) for i in _unravel(best, values.shape)),
                         strict=True))
        summary["best"] = {**{k: _plain(ds[k].values[i]) for k, i in index.items()},
                           name: float(values.flat[best])}
        summary["min"], summary["max"] = float(finite.min()), float(finite.max())
    if as_json:
        typer.echo(json.dumps(summary, indent=2))
        return
    rate = f"{result.points_per_s:.4g} points/s"
    if summary["steps_per_s"]:
        rate += f", {result.steps_per_s:.4g} controller samples/s"
    typer.echo(f"{spec.n_points} points of model {spec.model!r} in {result.elapsed_s:.3g} s "
               f"({rate}) on {result.scheduler}"
               + (f"; warm-up (imports, kernel compile) {result.warmup_s:.3g} s" if result.warmup_s
                  else ""))
    if "best" in summary:
        typer.echo(f"{name}: {summary['min']:.4g} .. {summary['max']:.4g}; best at "
                   + ", ".join(f"{k}={v}" for k, v in summary["best"].items() if k != name))
    typer.echo(f"wrote {csv_path}" + (f", {netcdf}" if netcdf else "")
               + (f", {plot}" if plot else ""))


def _plain(value: Any) -> Any:
    try:
        return float(value)
    except (TypeError, ValueError):
        return str(value)


def _nanargmax(values: Any) -> int:
    import numpy as np

    return int(np.nanargmax(values))


def _unravel(index: int, shape: tuple[int, ...]) -> tuple[int, ...]:
    import numpy as np

    return tuple(int(i) for i in np.unravel_index(index, shape))


def _progress(total: int, *, enabled: bool) -> tuple[Any, Any]:
    if not enabled:
        return None, lambda: None
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeRemainingColumn

    bar = Progress("sweep", BarColumn(), MofNCompleteColumn(), TimeRemainingColumn(),
                   console=Console(file=sys.stderr), transient=True)
    task = bar.add_task("sweep", total=total)
    bar.start()

    def update(done: int, _total: int) -> None:
        bar.update(task, completed=done)

    return update, bar.stop


def register(app: typer.Typer) -> None:
    """Add ``sweep`` to the ``webtension`` app."""
    app.command("sweep")(sweep_command)
