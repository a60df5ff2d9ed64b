"""``webtension analyze``: frequency-domain analysis of dancers and closed loops.

The group is assembled from modules that each add commands to :data:`analyze_app`:
``analyze_dancer`` (``passive``, ``active``) and ``analyze_loop`` (``loop``).
"""

from __future__ import annotations

import importlib

import typer

analyze_app = typer.Typer(help="Frequency responses, attenuation and constraint checks.",
                          no_args_is_help=True)

#: Modules whose ``register(analyze_app)`` adds analyze subcommands.
ANALYZE_MODULES: list[str] = ["webtension.cli.analyze_dancer", "webtension.cli.analyze_loop"]


def register(app: typer.Typer) -> None:
    for name in ANALYZE_MODULES:
        importlib.import_module(name).register(analyze_app)
    app.add_typer(analyze_app, name="analyze")
