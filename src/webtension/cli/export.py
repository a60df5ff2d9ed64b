"""``webtension export plc``: the controllers as IEC 61131-3 function blocks and PLCopen XML."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from webtension.errors import ParameterError

export_app = typer.Typer(help="Export controllers to the tools that run a real line.",
                         no_args_is_help=True)


def _real_type(real: bool, type_name: str | None) -> str:
    chosen = (type_name or ("REAL" if real else "LREAL")).upper()
    if chosen not in ("LREAL", "REAL"):
        raise ParameterError("--type", type_name, "LREAL or REAL")
    if real and chosen != "REAL":
        raise ParameterError("--type", type_name, "REAL when --real is given (or leave it out)")
    return chosen


@export_app.command("plc")
def plc_command(
    controller: Annotated[str | None, typer.Option(
        "--controller", help="Block to export: pi, pi-industrial, imc, harmonic-imc, "
        "dancer-trim, load-cell-pi, taper, diameter.")] = None,
    param: Annotated[list[str] | None, typer.Option(
        "--param", help="Parameter KEY=VALUE (repeatable), as for simulate; limits as "
        "output_min, output_max, rate_limit, ...")] = None,
    sample_period: Annotated[str | None, typer.Option(
        "--sample-period", help="Sample period T_s ('1 ms' or seconds).")] = None,
    out: Annotated[Path | None, typer.Option(
        "--out", help="Directory for the .st files and the PLCopen XML project.")] = None,
    real: Annotated[bool, typer.Option(
        "--real", help="Write REAL (single precision) instead of LREAL.")] = False,
    type_name: Annotated[str | None, typer.Option(
        "--type", help="Floating-point type: LREAL (default) or REAL.")] = None,
) -> None:
    """Write IEC 61131-3 Structured Text function blocks and a PLCopen XML project."""
    from webtension.cli.simulate import _parse_params
    from webtension.export.plc import make_exported, st_source
    from webtension.export.plc.verify import compare, signal_vectors
    from webtension.io.atomic import write_text_atomic
    from webtension.units import to_si

    chosen = _real_type(real, type_name)
    if out is None:
        raise ParameterError("--out", None, "a directory for the exported files")
    if controller is None:
        raise ParameterError("--controller", None, "a block name (pi, imc, ...)")
    ts = to_si(sample_period, "time", "--sample-period") if sample_period is not None else None
    if ts is not None and not ts > 0:
        raise ParameterError("--sample-period", sample_period, "> 0 s")
    obj = make_exported(controller, _parse_params(param or []), sample_period=ts)
    text = st_source(obj, chosen)
    name = text.split("FUNCTION_BLOCK ", 1)[1].split()[0]
    target = out / f"{name}.st"
    write_text_atomic(target, text)
    typer.echo(f"wrote {target}")
    if chosen == "REAL":
        check = compare(obj, signal_vectors(), "REAL")
        typer.echo(f"REAL precision: on the built-in test vectors ({check.samples} samples) "
                   f"the REAL block differs from the LREAL kernel by up to "
                   f"{check.max_difference:.3g} (relative {check.max_relative:.3g}); "
                   f"{check.status_mismatches} status words differ")


def register(app: typer.Typer) -> None:
    app.add_typer(export_app, name="export")
