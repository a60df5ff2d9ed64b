"""``webtension app``: the interactive dancer designer on http://127.0.0.1:PORT/."""

from __future__ import annotations

import threading
import webbrowser
from pathlib import Path
from typing import Annotated

import typer


def app_command(
    port: Annotated[int, typer.Option("--port", help="TCP port on 127.0.0.1 (0: any free one).")
                    ] = 8050,
    no_browser: Annotated[bool, typer.Option(
        "--no-browser", help="Do not open a browser window; just serve.")] = False,
    verbose: Annotated[bool, typer.Option("--verbose", help="Log every request.")] = False,
    report: Annotated[Path | None, typer.Option(
        "--report", help="A `webtension reproduce --out` directory (or its summary.json) "
        "whose numbers the paper's presets show; default ./webtension-report when it has a "
        "summary.json.")] = None,
) -> None:
    """Serve the dancer designer on 127.0.0.1 only (offline; Ctrl-C stops it)."""
    from webtension.app.experiments import read_summary
    from webtension.app.server import DesignerServer

    if report is not None:
        read_summary(report)  # a bad --report exits 2 here, not later in the page
    elif (Path("webtension-report") / "summary.json").is_file():
        report = Path("webtension-report")
    server = DesignerServer(port=port, quiet=not verbose, report=report)
    if report is not None:
        typer.echo(f"the paper's presets show the numbers of {report}")
    typer.echo("preparing the models (compiling the simulation kernels)...")
    server.warm_up()
    server.experiments.start()  # the paper's experiments' calibrated presets, in the background
    typer.echo(f"webtension designer on {server.url}  (Ctrl-C to stop)")
    if not no_browser:
        threading.Timer(0.5, webbrowser.open, args=(server.url,)).start()
    try:
        server.serve_forever()
    except KeyboardInterrupt:
        typer.echo("stopped")
    finally:
        server.stop()


def register(app: typer.Typer) -> None:
    """Add ``app`` to the ``webtension`` app."""
    app.command("app")(app_command)
