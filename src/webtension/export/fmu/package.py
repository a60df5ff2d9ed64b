"""Build the .fmu: generate the sources, compile them with the machine's C compiler, zip.

The archive is assembled in memory and written with :func:`webtension.io.atomic.write_bytes_atomic`:
an export that fails (a kernel the translator refuses, a missing compiler, a compile error)
leaves no file, and an existing one as it was.
"""

from __future__ import annotations

import hashlib
import io
import math
import os
import platform
import re
import shutil
import subprocess
import sys
import tempfile
import uuid
import zipfile
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from webtension.errors import ParameterError

__all__ = ["BINARY_DIRS", "FmuExport", "compile_sources", "export_fmu", "tunable_gains"]

#: The binaries/ folder of the one platform compiled at export time, per FMI version.
BINARY_DIRS = {2: "linux64", 3: "x86_64-linux"}
_HEADERS = {2: ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"),
            3: ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h")}
_FLAGS = ("-std=c99", "-O2", "-fPIC", "-shared", "-ffp-contract=off", "-fno-fast-math")


@dataclass(frozen=True)
class FmuExport:
    """What :func:`export_fmu` wrote.

    Parameters
    ----------
    path : Path
        The .fmu file.
    identifier : str
        Model identifier (name of the shared library).
    fmi_version : int
        2 or 3.
    variables : tuple
        The FMU's variables (:class:`~webtension.export.fmu.variables.FmuVariable`).
    binary : str or None
        Path of the compiled library inside the archive (None: sources only).
    """

    path: Path
    identifier: str
    fmi_version: int
    variables: tuple[Any, ...]
    binary: str | None


def _include(name: str) -> str:
    return resources.files("webtension.export.fmu").joinpath("include", name).read_text(
        encoding="utf-8")


def compile_sources(sources: dict[str, str], library: str) -> bytes:
    """Compile C ``sources`` (file name -> text) into a shared library; its bytes.

    The compiler is ``$CC`` or ``cc`` (no fast-math, no floating-point contraction: the
    library computes what the numba kernels compute).

    Parameters
    ----------
    sources : dict
        File name -> C text (headers included); every ``.c`` file is compiled.
    library : str
        File name of the library.

    Returns
    -------
    bytes

    Raises
    ------
    ParameterError
        When no compiler is found or the compiler fails.
    """
    cc = os.environ.get("CC") or "cc"
    found = shutil.which(cc)
    if found is None:
        raise ParameterError("CC", cc, "a C compiler on PATH: install gcc (apt-get install gcc) "
                             "or set CC to a compiler")
    with tempfile.TemporaryDirectory(prefix="webtension-fmu-") as tmp:
        folder = Path(tmp)
        for name, text in sources.items():
            (folder / name).write_text(text, encoding="utf-8")
        target = folder / library
        cmd = [found, *_FLAGS, "-I", str(folder), "-o", str(target),
               *sorted(str(folder / n) for n in sources if n.endswith(".c")), "-lm"]
        try:
            run = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
        except (OSError, subprocess.TimeoutExpired) as exc:
            raise ParameterError("CC", cc, f"a working C compiler ({exc})") from None
        if run.returncode != 0 or not target.exists():
            first = next((ln for ln in run.stderr.splitlines() if "error" in ln),
                         run.stderr.strip().splitlines()[:1] or ["no output"])
            raise ParameterError("CC", cc, f"a compiler that builds the FMU's C sources "
                                 f"(it failed: {str(first).strip()})")
        return target.read_bytes()


def tunable_gains(make: Any, options: dict[str, Any]) -> dict[str, int]:
    """Controller options stored as-is in the kernel's ``params`` (index of each).

    An option is tunable in the FMU when changing it changes exactly one entry of
    ``kernel().params`` and that entry is the option's value; options the controller
    transforms (``frequency`` -> ``cos(w T_s)``) are fixed at export.

    Parameters
    ----------
    make : callable
        ``make(**options)`` -> controller.
    options : dict
        The options given (``--param``).

    Returns
    -------
    dict
        Option name -> index into ``params``.
    """
    base = np.asarray(make(**options).kernel().params, dtype=float)
    found: dict[str, int] = {}
    for key, value in options.items():
        if key == "sample_period" or not isinstance(value, float) or not math.isfinite(value):
            continue
        new = value * 1.5 + 0.25
        try:
            other = np.asarray(make(**{**options, key: new}).kernel().params, dtype=float)
        except (ParameterError, TypeError, ValueError):
            continue
        if other.shape != base.shape:
            continue
        changed = np.flatnonzero(base != other)
        if len(changed) == 1 and base[changed[0]] == value and other[changed[0]] == new:
            found[key] = int(changed[0])
    return found


def _identifier(name: str) -> str:
    ident = re.sub(r"\W", "_", name) or "line"
    return ident if not ident[0].isdigit() else "line_" + ident


def export_fmu(line: Any, out: str | os.PathLike[str], *, fmi_version: int = 3,
               controller: str | None = None, options: dict[str, Any] | None = None,
               step: float | None = None) -> FmuExport:
    """Write a co-simulation FMU of ``line`` to ``out``.

    Parameters
    ----------
    line : Line
        The line (:func:`webtension.sim.load_line`).
    out : path
        The .fmu file to write.
    fmi_version : int
        3 (default) or 2.
    controller : str, optional
        A controller of :mod:`webtension.control.registry` to run inside the FMU on the
        line's ``[control]`` loop (None: the loop's command is an input).
    options : dict, optional
        The controller's options (``--param``); ``sample_period`` defaults to the line's.
    step : float, optional
        The plant step, s (default: the line's ``[line] dt``).

    Returns
    -------
    FmuExport

    Raises
    ------
    ParameterError
        For an unknown controller or options, a step the integrator cannot take, a missing
        compiler.
    TranslationError
        For a kernel the C translator does not support.
    """
    from webtension.core.contract import as_controller_kernel
    from webtension.export.fmu.description import build_description, model_description, stubs
    from webtension.export.fmu.model_c import model_source, template
    from webtension.export.fmu.variables import line_variables
    from webtension.io.atomic import write_bytes_atomic
    from webtension.sim import SimOptions
    from webtension.sim.engine import check_step, loop_config

    if fmi_version not in (2, 3):
        raise ParameterError("--fmi", fmi_version, "2 or 3")
    if line.events:
        # the C loop (templates/runtime.c) does not mirror the roll change and the front's
        # arrival check: refused rather than exported without them
        raise ParameterError("event", line.events[0].source or line.name,
                             "a line without [[event]] splices (the FMU does not model them)")
    slipping = [e.name for e in line.elements if e.slip is not None]
    if slipping:
        raise ParameterError("slip", slipping[0], "a line without [element.slip] rollers "
                             "(the FMU does not report slip)")
    plant = line.compile()
    dt = float(step if step is not None else line.settings.dt)
    check_step(plant, dt, "rk4")
    ctrl, kernel, gains = None, None, {}
    if controller is not None:
        from webtension.control.registry import make_controller

        if line.control is None:
            raise ParameterError("--controller", controller, "used with a line that has a "
                                 "[control] table")
        opts = dict(options or {})
        opts.setdefault("sample_period", line.control.sample_period)

        given = [f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}"
                 for k, v in (options or {}).items()]

        def make(**kw: Any) -> Any:
            try:
                return make_controller(controller, **kw)
            except TypeError as exc:
                raise ParameterError("--param", given, f"parameters of {controller} ({exc})"
                                     ) from None

        ctrl = make(**opts)
        kernel = as_controller_kernel(ctrl)
        gains = tunable_gains(make, opts)
    elif options:
        raise ParameterError("--param", options, "given with --controller")
    cfg = loop_config(line, plant, SimOptions(dt=dt), 1,
                      kernel.sample_period if kernel is not None else None)
    variables = line_variables(line, plant, cfg, ctrl, gains, inside=kernel is not None)
    identifier = _identifier(line.name)

    def source(token: str) -> str:
        return model_source(plant, cfg, kernel.step if kernel else None,
                            kernel.initial_state if kernel else np.zeros(1),
                            kernel.params if kernel else np.zeros(1), variables, token)

    digest = hashlib.sha256(source("").encode()).hexdigest()
    token = "{" + str(uuid.UUID(digest[:32])) + "}"
    wrapper = template(f"fmi{fmi_version}.c")
    header = _include(f"fmi{fmi_version}FunctionTypes.h")
    files = {"model.c": source(token), "model.h": template("model.h"),
             f"fmi{fmi_version}.c": wrapper.replace("@STUBS@", stubs(header, wrapper))}
    files.update({name: _include(name) for name in _HEADERS[fmi_version]})
    if fmi_version == 3:
        files["buildDescription.xml"] = build_description(identifier)
    text = (f"{line.name}: the nonlinear line of webtension (spans, rollers, dancers, "
            f"actuators, load cells), RK4 with dt = {dt:g} s"
            + (f", controller {controller} inside" if controller else ""))
    md = model_description(variables, version=fmi_version, model_name=line.name,
                           identifier=identifier, token=token, step=dt, description=text)
    binary = None
    if sys.platform.startswith("linux") and platform.machine() in ("x86_64", "AMD64"):
        lib = compile_sources({k: v for k, v in files.items() if not k.endswith(".xml")},
                              identifier + ".so")
        binary = f"binaries/{BINARY_DIRS[fmi_version]}/{identifier}.so"
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("modelDescription.xml", md)
        for name, body in files.items():
            archive.writestr(f"sources/{name}", body)
        archive.writestr("documentation/LICENSE-FMI-headers.txt", _include("LICENSE.txt"))
        if binary is not None:
            archive.writestr(binary, lib)
    path = write_bytes_atomic(out, buffer.getvalue())
    return FmuExport(Path(path), identifier, fmi_version, tuple(variables), binary)
