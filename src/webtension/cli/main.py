"""Entry point of the ``webtension`` command line.

Each command group lives in its own module under ``webtension.cli`` and exposes
``register(app)``; this module only assembles them and turns every
:class:`~webtension.errors.WebtensionError` into one line on stderr and exit code 2.
"""

from __future__ import annotations

import importlib
import sys

import typer

from webtension.errors import WebtensionError


def _exception_classes() -> tuple[tuple[type[BaseException], ...], ...]:
    """Exit, abort and usage-error classes of typer and of whichever click it runs on.

    Newer typer ships its own copy of click (and does not install click); older typer uses
    click itself. Catch the classes of both, importing only what is there.
    """
    exits: list[type[BaseException]] = [typer.Exit]
    aborts: list[type[BaseException]] = [typer.Abort]
    errors: list[type[BaseException]] = []
    for module_name in ("typer._click.exceptions", "click.exceptions"):
        try:
            module = importlib.import_module(module_name)
        except ImportError:
            continue
        for names, target in ((("Exit",), exits), (("Abort",), aborts),
                              (("ClickException",), errors)):
            for name in names:
                cls = getattr(module, name, None)
                if isinstance(cls, type) and issubclass(cls, BaseException):
                    target.append(cls)
    return tuple(exits), tuple(aborts), tuple(errors)


_EXIT, _ABORT, _CLICK_ERROR = _exception_classes()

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
    except _EXIT as exc:
        sys.exit(getattr(exc, "exit_code", 0))
    except _ABORT:
        print("aborted", file=sys.stderr)
        sys.exit(130)
    except _CLICK_ERROR as exc:
        exc.show()  # type: ignore[attr-defined]
        code = getattr(exc, "exit_code", 2)
        sys.exit(2 if code in (1, 2) else code)
    except WebtensionError as exc:
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(2)
    except (ValueError, OSError, ImportError) as exc:
        # A library error we did not anticipate: still one line, never a traceback.
        first_line = (str(exc).strip().splitlines() or [""])[0]
        print(f"error: {type(exc).__name__}: {first_line}", file=sys.stderr)
        sys.exit(2)
