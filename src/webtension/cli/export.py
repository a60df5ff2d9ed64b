"""``webtension export plc``: the controllers as IEC 61131-3 function blocks and PLCopen XML."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

from webtension.errors import ParameterError

#: Largest difference an LREAL block may show against its kernel under ``--verify`` (the
#: standard of tests/test_export_plc_blocks.py: the same IEEE operations in the same order).
_VERIFY_TOLERANCE = 1e-9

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
        "repetitive, dancer-trim, load-cell-pi, taper, diameter.")] = None,
    param: Annotated[list[str] | None, typer.Option(
        "--param", help="Parameter KEY=VALUE (repeatable), as for simulate; limits as "
        "output_min, output_max, rate_limit, ...")] = None,
    sample_period: Annotated[str | None, typer.Option(
        "--sample-period", help="Sample period T_s ('1 ms' or seconds).")] = None,
    out: Annotated[Path | None, typer.Option(
        "--out", help="Directory for the .st files and the PLCopen XML project.")] = None,
    from_line: Annotated[str | None, typer.Option(
        "--from-line", help="A line TOML file (or built-in name): export the blocks it "
        "configures (the law of its control loop with --controller, a diameter calculation per "
        "wound roll).")] = None,
    real: Annotated[bool, typer.Option(
        "--real", help="Write REAL (single precision) instead of LREAL.")] = False,
    type_name: Annotated[str | None, typer.Option(
        "--type", help="Floating-point type: LREAL (default) or REAL.")] = None,
    allow_unlimited: Annotated[bool, typer.Option(
        "--allow-unlimited", help="Export blocks whose command has no finite limit (written "
        "as the type's largest value).")] = False,
    xhtml: Annotated[bool, typer.Option(
        "--xhtml", help="Wrap the ST bodies and documentation of the PLCopen XML in "
        "<xhtml xmlns=\"http://www.w3.org/1999/xhtml\">, as CODESYS writes them (default: "
        "<xhtml:p>).")] = False,
    verify: Annotated[bool, typer.Option(
        "--verify", help="Parse every written block with blark, execute it against its kernel "
        "on the built-in test vectors and print the largest difference (exit 1 if an LREAL "
        "block differs by more than 1e-9).")] = False,
) -> None:
    """Write IEC 61131-3 Structured Text function blocks and a PLCopen XML project."""
    from webtension.cli.simulate import parse_params
    from webtension.export.plc import block_for, make_exported
    from webtension.export.plc.lines import Exported, blocks_from_line, check_limited, write_plc
    from webtension.export.plc.verify import compare, signal_vectors
    from webtension.units import to_si

    chosen = _real_type(real, type_name)
    if out is None:
        raise ParameterError("--out", None, "a directory for the exported files")
    ts = to_si(sample_period, "time", "--sample-period") if sample_period is not None else None
    if ts is not None and not ts > 0:
        raise ParameterError("--sample-period", sample_period, "> 0 s")
    options = parse_params(param or [])
    if from_line is not None:
        from webtension.sim import load_line

        line = load_line(from_line)
        exported = blocks_from_line(line, controller, options, sample_period=ts)
        project = line.settings.name
    elif controller is None:
        raise ParameterError("--controller", None, "a block name (pi, imc, ...) or --from-line")
    else:
        obj = make_exported(controller, options, sample_period=ts)
        exported = [Exported(obj, block_for(obj), "from --param")]
        project = f"webtension_{controller.replace('-', '_')}"
    check_limited(exported, allow_unlimited)
    paths = write_plc(exported, out, real_type=chosen, project=project, xhtml=xhtml)
    for item in exported:
        typer.echo(f"{item.block.name}: {item.note}")
    for path in paths:
        typer.echo(f"wrote {path}")
    if chosen == "REAL":
        units = {"taper": "N", "diameter": "m"}
        for item in exported:
            check = compare(item.obj, signal_vectors(), "REAL")
            unit = units.get(item.block.kind, "m/s")
            typer.echo(f"REAL precision of {item.block.name}: on the built-in test vectors "
                       f"({check.samples} samples) it differs from the LREAL kernel by up to "
                       f"{check.max_difference:.3g} {unit} (relative {check.max_relative:.3g}); "
                       f"{check.status_mismatches} status words differ")
    if verify:
        _verify(exported, chosen)


def _verify(exported: list[Any], chosen: str) -> None:
    """Parse (blark) and execute each written block against its kernel; print the result."""
    from webtension.export.plc import render_st
    from webtension.export.plc.evaluate import parse_st
    from webtension.export.plc.verify import compare, signal_vectors

    worst = 0.0
    units = {"taper": "N", "diameter": "m"}
    for item in exported:
        text = render_st(item.block.retyped(chosen))
        parse_st(text)
        check = compare(item.obj, signal_vectors(), chosen, source=text)
        unit = units.get(item.block.kind, "m/s")
        typer.echo(f"verified {item.block.name}: blark parses it; executed against its kernel "
                   f"on {check.samples} samples the largest difference is "
                   f"{check.max_difference:.3g} {unit}, {check.status_mismatches} status words "
                   f"differ")
        if chosen == "LREAL":
            worst = max(worst, check.max_difference, float(check.status_mismatches))
    if worst > _VERIFY_TOLERANCE:
        typer.echo("verification failed: an LREAL block differs from its kernel", err=True)
        raise typer.Exit(1)


def register(app: typer.Typer) -> None:
    from webtension.cli.export_fmu import register_fmu

    register_fmu(export_app)
    app.add_typer(export_app, name="export")
