"""``webtension lines``: list the built-in lines; ``webtension lines show NAME`` prints one."""

from __future__ import annotations

from typing import Annotated

import typer

lines_app = typer.Typer(help="Built-in web lines (TOML descriptions).", invoke_without_command=True)


@lines_app.callback()
def lines_command(ctx: typer.Context) -> None:
    """List the built-in lines with their description."""
    if ctx.invoked_subcommand is not None:
        return
    from webtension.sim import list_lines, load_line

    for name in list_lines():
        line = load_line(name)
        s = line.settings
        typer.echo(f"{name:8s} {s.topology:8s} {len(line.elements):3d} elements  "
                   f"{s.speed:.3g} m/s  {s.tension:.4g} N  {s.description}")


@lines_app.command("show")
def show_command(
    name: Annotated[str, typer.Argument(help="Name of a built-in line (see `webtension lines`).")],
) -> None:
    """Print a built-in line as TOML (save it, edit it, simulate the file)."""
    from webtension.sim import builtin_line_path

    typer.echo(builtin_line_path(name).read_text(encoding="utf-8"), nl=False)


def register(app: typer.Typer) -> None:
    app.add_typer(lines_app, name="lines")
