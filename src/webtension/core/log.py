"""Logging: every module logs to a child of the ``webtension`` logger; the CLI shows them.

As a library, webtension only creates loggers (``webtension.sim``, ``webtension.sweep``,
``webtension.app``, ``webtension.opcua``) and adds a :class:`logging.NullHandler` to the root
``webtension`` logger, so nothing is printed unless the application configures logging. The
command line does (:func:`configure_cli_logging`): warnings by default, progress and compile
messages with ``webtension --verbose``.

Examples
--------
>>> log = get_logger("sweep")
>>> log.name
'webtension.sweep'
"""

from __future__ import annotations

import logging
import sys

__all__ = ["configure_cli_logging", "get_logger"]

logging.getLogger("webtension").addHandler(logging.NullHandler())


def get_logger(name: str) -> logging.Logger:
    """The logger ``webtension.<name>``.

    Parameters
    ----------
    name : str
        The subpackage or topic (``"sim"``, ``"sweep"``, ``"app"``).

    Returns
    -------
    logging.Logger
    """
    return logging.getLogger(f"webtension.{name}")


def configure_cli_logging(verbose: bool = False) -> logging.Handler:
    """Send webtension's log records to stderr as ``webtension: <message>`` lines.

    Parameters
    ----------
    verbose : bool
        Show INFO records (compile, sweep and server progress); default: warnings and errors.

    Returns
    -------
    logging.Handler
        The handler installed (replacing one installed before by this function).
    """
    root = logging.getLogger("webtension")
    for handler in list(root.handlers):
        if getattr(handler, "_webtension_cli", False):
            root.removeHandler(handler)
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("webtension: %(message)s"))
    handler._webtension_cli = True  # type: ignore[attr-defined]
    root.addHandler(handler)
    root.setLevel(logging.INFO if verbose else logging.WARNING)
    return handler
