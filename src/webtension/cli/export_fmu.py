"""``webtension export fmu LINE --out line.fmu``: the line as a co-simulation FMU (FMI 3 or 2)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from webtension.errors import ParameterError


def fmu_command(
    line: Annotated[str, typer.Argument(help="A line TOML file, or a built-in name (osu, fife).")],
    out: Annotated[Path | None, typer.Option("--out", help="The .fmu file to write.")] = None,
    fmi: Annotated[int, typer.Option("--fmi", help="FMI version: 3 (default) or 2.")] = 3,
    controller: Annotated[str | None, typer.Option(
        "--controller", help="Controller to run inside the FMU on the line's [control] loop "
        "(pi, imc, ...); without it the loop's command is an input.")] = None,
    param: Annotated[list[str] | None, typer.Option(
        "--param", help="Controller parameter KEY=VALUE (repeatable), as for simulate.")] = None,
    step: Annotated[str | None, typer.Option(
        "--step", help="Plant step ('1ms' or seconds; default: the line's [line] dt).")] = None,
) -> None:
    """Write a co-simulation FMU of the nonlinear line (C sources and a Linux x86-64 binary)."""
    from webtension.cli.simulate import parse_params
    from webtension.export.fmu import TranslationError, export_fmu
    from webtension.model.params import in_range
    from webtension.sim import load_line
    from webtension.sim.engine import MAX_DT, MIN_DT

    if out is None:
        raise ParameterError("--out", None, "a .fmu file to write")
    if out.suffix != ".fmu":
        raise ParameterError("--out", str(out), "a file name ending in .fmu")
    if fmi not in (2, 3):
        raise ParameterError("--fmi", fmi, "2 or 3")
    dt = in_range("--step", step, "time", lo=MIN_DT, hi=MAX_DT) if step is not None else None
    options = parse_params(param or [])
    if options and controller is None:
        raise ParameterError("--param", param, "given with --controller")
    the_line = load_line(line)
    try:
        result = export_fmu(the_line, out, fmi_version=fmi, controller=controller,
                            options=options, step=dt)
    except TranslationError as exc:
        raise ParameterError("--controller" if controller else "LINE", controller or line,
                             f"kernels the C translator supports ({exc})") from None
    counts = {c: sum(v.causality == c for v in result.variables)
              for c in ("output", "input", "parameter")}
    where = result.binary or "no binary (compile sources/ for this platform)"
    typer.echo(f"wrote {result.path}: FMI {fmi}.0 co-simulation, {counts['output']} outputs, "
               f"{counts['input']} inputs, {counts['parameter']} parameters; {where}")


def register_fmu(export_app: typer.Typer) -> None:
    """Add ``fmu`` to the ``webtension export`` group.

    Parameters
    ----------
    export_app : typer.Typer
        The ``export`` group (:mod:`webtension.cli.export`).
    """
    export_app.command("fmu")(fmu_command)
