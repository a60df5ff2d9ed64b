"""Entry point of the ``webtension`` command line.

Each command group lives in its own module under ``webtension.cli`` and exposes
``register(app)``; this module only assembles them and turns every
:class:`~webtension.errors.WebtensionError` into one line on stderr and exit code 2.
"""

from __future__ import annotations

import importlib
import sys

import click
import typer

from webtension.errors import WebtensionError

#: Command modules, in the order their commands appear in ``webtension --help``.
COMMAND_MODULES = [
    "webtension.cli.analyze",
    "webtension.cli.simulate",
    "webtension.cli.lines",
    "webtension.cli.fft",
    "webtension.cli.design",
    "webtension.cli.sweep",
    "webtension.cli.reproduce",
    "webtension.cli.app",
]

app = typer.Typer(
    name="webtension",
    help="Web-tension control for roll-to-roll lines: dancer models, simulation, control, "
    "design. Plain numbers are SI; strings with units ('56 fpm', '8.2 lbf') are converted.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

for _name in COMMAND_MODULES:
    importlib.import_module(_name).register(app)


def main(argv: list[str] | None = None) -> None:
    """Run the CLI; bad input exits with code 2 and one line naming what is wrong."""
    try:
        app(args=argv, standalone_mode=False)
    except click.exceptions.Exit as exc:
        sys.exit(exc.exit_code)
    except click.exceptions.Abort:
        print("aborted", file=sys.stderr)
        sys.exit(130)
    except click.ClickException as exc:
        exc.show()
        sys.exit(2 if exc.exit_code in (1, 2) else exc.exit_code)
    except WebtensionError as exc:
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(2)
    except (ValueError, OSError) as exc:
        # A library error we did not anticipate: still one line, never a traceback.
        print(f"error: {type(exc).__name__}: {exc}", file=sys.stderr)
        sys.exit(2)
