"""The line as a Functional Mock-up Unit (FMI 3.0 or 2.0 co-simulation) that needs no Python.

:func:`export_fmu` writes a ``.fmu`` whose C sources are generated from the simulator's own
kernels: :mod:`webtension.export.fmu.ctranslate` translates
:func:`webtension.sim.physics.line_rhs_kernel` (and everything it calls) and the controller's
kernel step from their Python source; :mod:`webtension.export.fmu.model_c` puts them in the
sampled-data loop of :func:`webtension.sim.loop.run_kernel`;
:mod:`webtension.export.fmu.variables` names the outputs as the simulator's result columns;
:mod:`webtension.export.fmu.description` writes modelDescription.xml;
:mod:`webtension.export.fmu.package` compiles the sources with the machine's ``cc`` and zips
the archive atomically. ``docs/fmu-export.md`` describes the FMU and its limits.
"""

from __future__ import annotations

from webtension.export.fmu.ckinds import TranslationError
from webtension.export.fmu.package import FmuExport, export_fmu

__all__ = ["FmuExport", "TranslationError", "export_fmu"]
