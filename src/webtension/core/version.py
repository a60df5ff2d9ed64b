"""The version of webtension, from one source: the ``version`` of ``pyproject.toml``.

The installed distribution's metadata (written from ``pyproject.toml`` by the build) is read
with :mod:`importlib.metadata`; ``webtension.__version__`` and ``webtension --version`` both
come from here.

Examples
--------
>>> from webtension.core.version import __version__
>>> __version__.count(".") >= 1
True
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

__all__ = ["__version__"]

try:
    __version__: str = version("webtension")
except PackageNotFoundError:  # pragma: no cover - a source tree that was never installed
    __version__ = "0+unknown"
