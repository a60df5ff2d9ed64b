"""Sweep results on disk: tidy CSV (one row per point), NetCDF, and heat maps.

Examples
--------
>>> from webtension.sweep.spec import parse_spec
>>> from webtension.sweep.runner import run_sweep
>>> spec = parse_spec({"sweep": {"model": "passive"},
...                    "axes": {"dancer.mass": [1.0, 3.0], "dancer.spring": [0.0, 400.0]}})
>>> frame = tidy_frame(run_sweep(spec).dataset)
>>> list(frame.columns[:3]), len(frame)
(['dancer.mass', 'dancer.spring', 'attenuation_ratio'], 4)
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from webtension.errors import ParameterError
from webtension.io.atomic import save_figure_atomic, write_text_atomic, write_with

__all__ = ["tidy_frame", "write_tidy_csv", "write_netcdf", "heat_map"]


def tidy_frame(dataset: Any) -> Any:
    """The dataset as a tidy ``pandas.DataFrame``: one row per point, axes then metrics.

    Parameters
    ----------
    dataset : xarray.Dataset
        A sweep's results.
    """
    frame = dataset.to_dataframe().reset_index()
    dims = list(dataset.dims)
    return frame[dims + [c for c in frame.columns if c not in dims]]


def write_tidy_csv(dataset: Any, path: str | Path) -> None:
    """Write :func:`tidy_frame` of ``dataset`` to ``path`` as CSV, atomically.

    Parameters
    ----------
    dataset : xarray.Dataset
        A sweep's results.
    path : str or Path
        Target file.
    """
    write_text_atomic(path, tidy_frame(dataset).to_csv(index=False, float_format="%.10g"))


def write_netcdf(dataset: Any, path: str | Path) -> None:
    """Write ``dataset`` to ``path`` as NetCDF (scipy engine, NetCDF3), atomically.

    Parameters
    ----------
    dataset : xarray.Dataset
        A sweep's results.
    path : str or Path
        Target file (``.nc``).
    """
    write_with(path, lambda tmp: dataset.to_netcdf(tmp, engine="scipy"))


def draw_metric(dataset: Any, ax: Any, *, metric: str | None = None,
                axes: tuple[str, str] | None = None) -> Any:
    """Draw ``metric`` on ``ax``: a heat map over two axes, a line over one.

    Further axes are held at their first value (named in the title).

    Parameters
    ----------
    dataset : xarray.Dataset
        A sweep's results.
    ax : matplotlib Axes
        Where to draw.
    metric : str, optional
        Variable to draw (default: the spec's ``metric`` attribute).
    axes : (str, str), optional
        The x and y axes (default: the last two dimensions).

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``.
    """
    name = metric or str(dataset.attrs.get("metric", "reduction_percent"))
    if name not in dataset.data_vars:
        raise ParameterError("metric", name, "one of " + ", ".join(map(str, dataset.data_vars)))
    dims = list(dataset[name].dims)
    if axes is not None:
        missing = [a for a in axes if a not in dims]
        if missing:
            raise ParameterError("axes", missing[0], "two of " + ", ".join(dims))
        x_dim, y_dim = axes
    elif len(dims) >= 2:
        y_dim, x_dim = dims[-2], dims[-1]
    else:
        x_dim, y_dim = dims[0], ""
    held = {d: 0 for d in dims if d not in (x_dim, y_dim)}
    data = dataset[name].isel(held) if held else dataset[name]
    if y_dim:
        grid = data.transpose(y_dim, x_dim)
        values = grid.values
        vmin, vmax = float(np.nanmin(values)), float(np.nanmax(values))
        extend = "neither"
        if name.endswith("percent") and vmin < -100.0:
            # Amplifications of thousands of percent would wash out the reductions.
            vmin, extend = -100.0, "min"
        mesh = ax.pcolormesh(grid[x_dim].values, grid[y_dim].values, values,
                             shading="nearest", cmap="viridis", vmin=vmin, vmax=vmax)
        ax.figure.colorbar(mesh, ax=ax, label=name, extend=extend)
        ax.set_ylabel(y_dim)
    else:
        ax.plot(data[x_dim].values, data.values, "o-")
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
    ax.set_xlabel(x_dim)
    title = f"{dataset.attrs.get('name', 'sweep')}: {name}"
    if held:
        title += " at " + ", ".join(f"{d}={dataset[d].values[0]:g}" for d in held)
    ax.set_title(title, fontsize=10)
    return ax


def heat_map(dataset: Any, path: str | Path, *, metric: str | None = None,
             axes: tuple[str, str] | None = None) -> None:
    """Draw ``metric`` as :func:`draw_metric` does and save it to ``path`` atomically.

    Parameters
    ----------
    dataset : xarray.Dataset
        A sweep's results.
    path : str or Path
        Image file (format from the suffix).
    metric, axes : optional
        As for :func:`draw_metric`.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    draw_metric(dataset, ax, metric=metric, axes=axes)
    fig.tight_layout()
    save_figure_atomic(fig, path, dpi=120)
    plt.close(fig)
