"""Sphinx configuration of the webtension API reference (``docs/api``).

Build: ``python -m sphinx -W --keep-going -b html docs/api docs/api/_build/html`` (warnings are
errors; ``tests/test_api_docs.py`` runs the same build). ``index.rst`` and one page per public
module (``modules/<name>.rst``) are generated here from the package itself, layer by layer, so
a new module has its page without anyone writing it; the text is the numpydoc docstrings.
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "src"))

import webtension  # noqa: E402

#: Layers of docs/architecture.md, lowest first: title, first components of the module names.
LAYERS = [
    ("Core", ("core", "errors", "units")),
    ("Models and data", ("model", "io")),
    ("Control laws", ("control",)),
    ("Simulation", ("sim",)),
    ("Analysis and design", ("analysis", "design")),
    ("Studies, sweeps, reports, exports, plant connections",
     ("experiments", "sweep", "report", "export", "opcua")),
    ("Designer app", ("app",)),
]

#: Pages written by hand (not regenerated).
CUSTOM_PAGES = {
    "webtension.core.types": """webtension.core.types
=====================

.. automodule:: webtension.core.types
   :no-members:

.. data:: FloatArray

   ``numpy.typing.NDArray[numpy.float64]``: float64 array of any shape.

.. data:: ComplexArray

   ``numpy.typing.NDArray[numpy.complex128]``.

.. data:: IntArray

   ``numpy.typing.NDArray[numpy.int64]``.

.. data:: BoolArray

   ``numpy.typing.NDArray[numpy.bool_]``.
""",
}


def public_modules() -> list[str]:
    """Every public module (no ``._`` in its name; the CLI is documented by ``--help``)."""
    import pkgutil

    return sorted(i.name for i in pkgutil.walk_packages(webtension.__path__, "webtension.")
                  if "._" not in i.name and i.name != "webtension.__main__"
                  and not i.name.startswith(("webtension.cli", "webtension.app.static")))


def _write(path: Path, text: str) -> None:
    if not path.exists() or path.read_text(encoding="utf-8") != text:  # keep mtimes: fast
        path.write_text(text, encoding="utf-8")


def write_pages(here: Path) -> None:
    """Write ``index.rst`` and ``modules/*.rst`` for :func:`public_modules`."""
    (here / "modules").mkdir(exist_ok=True)
    modules = public_modules()
    index = ["webtension API reference", "=" * 24, "",
             "Generated from the numpydoc docstrings of the public modules; private",
             "``_module.py`` files are documented through the namespace that re-exports them.",
             "The modules are grouped by layer, lowest first (``docs/architecture.md``: a module",
             "imports only from its own layer and the layers below).", ""]
    for title, tops in LAYERS:
        names = [m for m in modules if m.split(".")[1] in tops]
        index += [title, "-" * len(title), "", ".. toctree::", "   :maxdepth: 1", ""]
        index += [f"   modules/{m}" for m in names] + [""]
        for m in names:
            _write(here / "modules" / f"{m}.rst",
                   CUSTOM_PAGES.get(m, f"{m}\n{'=' * len(m)}\n\n.. automodule:: {m}\n"))
    _write(here / "index.rst", "\n".join(index))


write_pages(Path(__file__).resolve().parent)

project = "webtension"
author = "webtension contributors"
release = version = webtension.__version__

extensions = ["sphinx.ext.autodoc", "numpydoc"]
exclude_patterns = ["_build"]
root_doc = "index"
html_theme = "pydata_sphinx_theme"
html_theme_options = {"navigation_depth": 2, "show_toc_level": 1}
html_static_path: list[str] = []

autodoc_typehints = "none"  # numpydoc's Parameters sections say the types
autodoc_member_order = "bysource"
autodoc_default_options = {"members": True, "show-inheritance": False}
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False
suppress_warnings = ["ref.python"]  # a short name (``LoopAnalysis``) may match two objects


def _escape_bars(app: object, what: str, name: str, obj: object, options: object,
                 lines: list[str]) -> None:
    """Docstrings write magnitudes as ``|S|`` for the terminal; to reST a bar pair is a
    substitution. Escape bars outside ````literals```` and math roles."""
    import re

    literal = re.compile(r"(``.*?``|:math:`[^`]*`|`[^`]*`)")
    for i, line in enumerate(lines):
        parts = literal.split(line)
        lines[i] = "".join(p if k % 2 else p.replace("|", r"\|") for k, p in enumerate(parts))


def setup(app: object) -> None:
    app.connect("autodoc-process-docstring", _escape_bars)  # type: ignore[attr-defined]
