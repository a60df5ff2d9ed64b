"""Parameter sweeps over a line and its controller, in this process or on a Dask cluster.

:func:`~webtension.sweep.spec.load_spec` reads a TOML spec,
:func:`~webtension.sweep.runner.run_sweep` evaluates it, :mod:`webtension.sweep.output` writes
tidy CSV and NetCDF and draws heat maps. See ``docs/sweeps.md``.
"""

from webtension.sweep.runner import SweepResult, run_sweep
from webtension.sweep.spec import SweepSpec, load_spec, parse_spec

__all__ = ["SweepResult", "SweepSpec", "load_spec", "parse_spec", "run_sweep"]
