"""The public API imports: every name a package exports, and every import line the docs show.

Each check runs in a fresh interpreter, as a user's first line would: the lazy packages
(``webtension``, ``webtension.model``, ``webtension.control``, ``webtension.sim``) load a name
only when it is looked up, and a name that is also a submodule's once made ``from webtension.sim
import linearize_line`` (docs/linearization.md's first line) raise ``RecursionError``.
"""

from __future__ import annotations

import json
import pkgutil
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src" / "webtension"
PACKAGES = sorted("webtension" + ("." + ".".join(p.parent.relative_to(SRC).parts)
                                  if p.parent != SRC else "")
                  for p in SRC.rglob("__init__.py") if "__pycache__" not in p.parts)
_IMPORT_LINE = re.compile(r"^\s*(from webtension[\w.]* import [\w, ]+?)\s*(?:#.*)?$", re.M)
#: The pages that show an import line, and their lines.
DOC_LINES = {doc.name: sorted(set(_IMPORT_LINE.findall(doc.read_text(encoding="utf-8"))))
             for doc in sorted([*ROOT.glob("docs/*.md"), ROOT / "README.md"])}
DOC_LINES = {name: lines for name, lines in DOC_LINES.items() if lines}

#: Run in a fresh interpreter: each name of the package's ``__all__``, looked up one at a time
#: with a from-import (the path that recursed), described as the test checks it.
_PROBE = """
import importlib, inspect, json, sys, types
package = sys.argv[1]
module = importlib.import_module(package)
out = {}
for name in getattr(module, "__all__", []):
    scope = {}
    exec(f"from {package} import {name} as value", scope)
    value = scope["value"]
    out[name] = {
        "is_module": isinstance(value, types.ModuleType),
        "kind": "class" if inspect.isclass(value) else
                "function" if callable(value) else type(value).__name__,
        "module": getattr(value, "__module__", None) or "",
        "doc": bool(inspect.getdoc(value)) if callable(value) else True,
    }
print(json.dumps(out))
"""


def _fresh(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, timeout=300,
                          cwd=ROOT)


@pytest.mark.parametrize("package", PACKAGES)
def test_every_exported_name_imports_in_a_fresh_interpreter(package: str) -> None:
    result = _fresh("-c", _PROBE, package)
    assert result.returncode == 0, result.stderr[-2000:]
    names = json.loads(result.stdout)
    for name, info in names.items():
        # What the package's docs and __all__ promise: a documented class or function (or a
        # constant) of webtension's own, never a submodule that shadowed it.
        assert not info["is_module"], f"{package}.{name} is a module, not the name it exports"
        if info["kind"] in ("class", "function"):
            assert info["module"].startswith("webtension"), (package, name, info)
            assert info["doc"], f"{package}.{name} has no docstring"


@pytest.mark.parametrize("package", PACKAGES)
def test_no_exported_name_is_also_a_submodule(package: str) -> None:
    # The rule of webtension.core.lazy: a from-import of such a name finds the submodule or
    # recurses, depending on what was imported before.
    init = SRC.joinpath(*package.split(".")[1:], "__init__.py")
    submodules = {m.name for m in pkgutil.iter_modules([str(init.parent)])}
    text = init.read_text(encoding="utf-8")
    match = re.search(r"__all__\s*=\s*\[(.*?)\]", text, re.S)
    exported = set(re.findall(r'"(\w+)"', match.group(1))) if match else set()
    assert not exported & submodules, (package, sorted(exported & submodules))


def test_the_docs_show_import_lines() -> None:
    # The next test has something to check (README and the guides show the API).
    assert {"README.md", "linearization.md"} <= set(DOC_LINES), sorted(DOC_LINES)


@pytest.mark.parametrize("doc", sorted(DOC_LINES))
def test_the_import_lines_of_the_docs_run(doc: str) -> None:
    for line in DOC_LINES[doc]:  # each alone, in its own interpreter: none may rely on another
        result = _fresh("-c", line)
        assert result.returncode == 0, f"{doc}: {line!r}\n{result.stderr[-1500:]}"


def test_the_lazy_loader_refuses_a_name_that_is_a_submodule() -> None:
    from webtension.core.lazy import attach

    with pytest.raises(ImportError, match="linearize"):
        attach({"__name__": "demo"}, {"linearize": "linearize"}, lambda name: sys)


def test_the_recursion_is_gone_on_the_documented_line() -> None:
    # docs/linearization.md's first line, exactly.
    result = _fresh("-c", "from webtension.sim import load_line, linearize_line, "
                    "dancer_subsystem; print(linearize_line.__module__)")
    assert result.returncode == 0, result.stderr[-1500:]
    assert result.stdout.strip() == "webtension.sim.linearization"
