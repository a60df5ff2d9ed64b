"""The layer stack of ``docs/architecture.md``, enforced on the import graph.

Every ``import`` of a webtension module anywhere in ``src/webtension`` (module level, inside a
function, under ``TYPE_CHECKING``) is an edge of the graph built here with :mod:`ast`. The tests
fail on

- an import from a lower layer to a higher one (``LAYERS`` below is the stack);
- a cycle between subpackages, or between the modules of one package at import time;
- a *string import*: ``importlib.import_module``/``__import__`` outside the CLI's command
  registration (``webtension.cli.main``, ``webtension.cli.analyze``), or a call that names a
  ``"webtension.*"`` module in a string literal (``require("webtension.control.pi", ...)``) —
  such edges are invisible to readers, IDEs and mypy;
- a private name (``_name``) imported from another module, or a private module imported from
  outside its package (a ``_module.py`` is private to the package that re-exports it, as in
  ``scipy.signal``);
- a second definition of a shared array alias (``FloatArray`` lives in ``webtension.core.types``).

Violations that live in files other helpers are still changing are listed in ``KNOWN`` with the
owner; the list only shrinks — an entry that no longer occurs fails the test, so it must be
removed when fixed.

``python tests/test_architecture.py`` prints the size statistics (largest files, longest
functions, cross-layer edges) that the closing note of issue 13 reports.
"""

from __future__ import annotations

import ast
import functools
import re
import sys
from collections import defaultdict
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"
PACKAGE = SRC / "webtension"

#: The stack, lowest first; a module may import from its own layer or any layer below.
#: The first component after ``webtension.`` decides the layer; ``""`` is the package itself.
LAYERS: dict[str, int] = {
    # 0 core: what every layer uses
    "core": 0, "errors": 0, "units": 0, "_jit": 0, "_numba_tweaks": 0,
    # 1 model: parameters, the paper's models, data readers
    "model": 1, "io": 1, "": 1,
    # 2 control laws
    "control": 2,
    # 3 simulators and linearization
    "sim": 3,
    # 4 analysis and design
    "analysis": 4, "design": 4,
    # 5 studies, sweeps, reports, exports, plant connections
    "experiments": 5, "sweep": 5, "report": 5, "export": 5, "opcua": 5,
    # 6 user interfaces
    "app": 6, "cli": 6, "__main__": 6,
}
LAYER_NAMES = ("core", "model", "control", "sim", "analysis/design",
               "experiments/sweep/report/export/opcua", "app/cli")

#: Modules allowed to import by string: the CLI registers its commands from a table of modules.
STRING_IMPORT_ALLOWED = frozenset({"webtension.cli.main", "webtension.cli.analyze"})

#: Calls that name a package without importing code: data files, loggers.
RESOURCE_CALLS = frozenset({"files", "as_file", "read_text", "read_binary", "open_text",
                            "getLogger"})

#: Aliases that must be defined once, in the module named.
SHARED_ALIASES = {"FloatArray": "webtension.core.types", "ComplexArray": "webtension.core.types"}

#: Known violations in files still being changed by their owners: (kind, importer, detail) -> owner.
#: This list only shrinks: an entry that no longer occurs fails ``test_known_list_is_current``.
KNOWN: dict[tuple[str, str, str], str] = {
}


@dataclass(frozen=True)
class Edge:
    """One import: ``importer`` imports ``target`` (a module), optionally a ``name`` from it."""

    importer: str
    target: str
    name: str | None
    line: int
    module_level: bool


@dataclass(frozen=True)
class Violation:
    """A broken rule, with where it happens."""

    kind: str
    importer: str
    detail: str
    where: str

    @property
    def key(self) -> tuple[str, str, str]:
        return (self.kind, self.importer, self.detail)


@dataclass(frozen=True)
class Source:
    """A source tree to check: its ``src`` folder, module name -> path, module name -> AST.

    The tests check the real package (:data:`REAL`) and synthetic copies written to a temporary
    folder, which is how each rule is shown to fail on an injected violation.
    """

    root: Path
    modules: dict[str, Path]
    trees: dict[str, ast.Module]

    def where(self, module: str, line: int) -> str:
        """``path:line`` of a module, relative to the folder above ``src``."""
        return f"{self.modules[module].relative_to(self.root.parent)}:{line}"

    def is_package(self, module: str) -> bool:
        """Whether ``module`` is a package (an ``__init__.py``)."""
        return self.modules[module].name == "__init__.py"


def _module_name(path: Path, src: Path) -> str:
    parts = list(path.relative_to(src).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def load_source(src: Path) -> Source:
    """Parse every module of ``src/webtension`` (its ``static`` data aside)."""
    package = src / "webtension"
    modules = {_module_name(p, src): p for p in sorted(package.rglob("*.py"))
               if "static" not in p.relative_to(package).parts}
    trees = {name: ast.parse(path.read_text(encoding="utf-8"), str(path))
             for name, path in modules.items()}
    return Source(src, modules, trees)


REAL = load_source(SRC)
MODULES = REAL.modules
TREES = REAL.trees


def _resolve(importer: str, node: ast.ImportFrom, src: Source = REAL) -> str:
    if node.level == 0:
        return node.module or ""
    base = importer.split(".")
    if not src.is_package(importer):
        base = base[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def _walk(tree: ast.Module) -> Iterator[tuple[ast.AST, bool]]:
    """Every node with whether it runs at import time (not inside a function)."""
    stack: list[tuple[ast.AST, bool]] = [(tree, True)]
    while stack:
        node, top = stack.pop()
        yield node, top
        inner = top and not isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda)
        stack.extend((child, inner) for child in ast.iter_child_nodes(node))


def _type_checking_block(node: ast.AST) -> bool:
    return (isinstance(node, ast.If) and isinstance(node.test, ast.Name)
            and node.test.id == "TYPE_CHECKING")


def edges(src: Source = REAL) -> list[Edge]:
    """Every import of a webtension module, from every module of the package."""
    found: list[Edge] = []
    for importer, tree in src.trees.items():
        guarded: set[int] = set()
        for node, _ in _walk(tree):
            if _type_checking_block(node):
                guarded.update(id(n) for n in ast.walk(node))
        for node, top in _walk(tree):
            at_import = top and id(node) not in guarded
            if isinstance(node, ast.Import):
                for alias in node.names:
                    if alias.name.split(".")[0] == "webtension":
                        found.append(Edge(importer, alias.name, None, node.lineno, at_import))
            elif isinstance(node, ast.ImportFrom):
                target = _resolve(importer, node, src)
                if target.split(".")[0] != "webtension":
                    continue
                for alias in node.names:
                    sub = f"{target}.{alias.name}"
                    if sub in src.modules:  # ``from package import module``
                        found.append(Edge(importer, sub, None, node.lineno, at_import))
                    else:
                        found.append(Edge(importer, target, alias.name, node.lineno, at_import))
    return found


def _top(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else ""


def layer_of(module: str) -> int:
    """The layer of a module (``LAYERS`` of its first component)."""
    return LAYERS[_top(module)]


def layer_violations(graph: list[Edge], src: Source = REAL) -> list[Violation]:
    """Imports from a lower layer to a higher one."""
    out = []
    for e in graph:
        if e.target in src.modules and layer_of(e.importer) < layer_of(e.target):
            out.append(Violation("upward", e.importer, e.target, src.where(e.importer, e.line)))
    return out


def _cycles(nodes: set[str], succ: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one node (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    comps: list[list[str]] = []
    counter = [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(succ.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                comps.append(sorted(comp))

    for v in sorted(nodes):
        if v not in index:
            visit(v)
    return comps


def package_cycles(graph: list[Edge]) -> list[Violation]:
    """Cycles between subpackages (any import, function level included)."""
    succ: dict[str, set[str]] = defaultdict(set)
    for e in graph:
        a, b = _top(e.importer), _top(e.target)
        if a != b and a and b:
            succ[a].add(b)
    return [Violation("package-cycle", " <-> ".join(c), " <-> ".join(c), "")
            for c in _cycles(set(succ), succ)]


def module_cycles(graph: list[Edge], src: Source = REAL) -> list[Violation]:
    """Cycles between the modules of one package (any import; ``__init__`` re-exports aside).

    A function-level import that breaks an import-time cycle still couples the two modules both
    ways, so it counts.
    """
    succ: dict[str, set[str]] = defaultdict(set)
    for e in graph:
        if (e.target in src.modules and e.target != e.importer
                and _top(e.target) == _top(e.importer)
                and not src.is_package(e.target) and not src.is_package(e.importer)):
            succ[e.importer].add(e.target)
    return [Violation("module-cycle", c[0], " <-> ".join(c), "")
            for c in _cycles(set(succ), succ)]


def _literal_module(node: ast.Call) -> str | None:
    for arg in node.args[:1]:
        if isinstance(arg, ast.Constant) and isinstance(arg.value, str) \
                and arg.value.startswith("webtension."):
            return arg.value
    return None


def string_imports(src: Source = REAL) -> list[Violation]:
    """``importlib.import_module``/``__import__`` calls, and calls naming a module by string."""
    out = []
    for module, tree in src.trees.items():
        for node in ast.walk(tree):
            if not isinstance(node, ast.Call):
                continue
            func = node.func
            name = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", "")
            if name in ("import_module", "__import__"):
                if module not in STRING_IMPORT_ALLOWED:
                    out.append(Violation("string-import", module, "importlib.import_module",
                                         src.where(module, node.lineno)))
            elif name not in RESOURCE_CALLS and (literal := _literal_module(node)) is not None:
                target = literal.split(":")[0]
                if target in src.modules:
                    out.append(Violation("string-import", module, f"{name}({literal!r})",
                                         src.where(module, node.lineno)))
    return out


def private_imports(graph: list[Edge], src: Source = REAL) -> list[Violation]:
    """Private names from another module; private modules from outside their package."""
    out = []
    for e in graph:
        if e.name and e.name.startswith("_") and not e.name.startswith("__") \
                and e.target != e.importer:
            out.append(Violation("private-name", e.importer, f"{e.target}.{e.name}",
                                 src.where(e.importer, e.line)))
        parts = e.target.split(".")
        for i, part in enumerate(parts):
            if part.startswith("_") and not part.startswith("__") and i > 0:
                owner = ".".join(parts[:i])
                if not (e.importer == owner or e.importer.startswith(owner + ".")):
                    out.append(Violation("private-module", e.importer, e.target,
                                         src.where(e.importer, e.line)))
                break
    return out


def alias_definitions(src: Source = REAL) -> list[Violation]:
    """Module-level assignments of a shared alias outside its home module."""
    out = []
    for module, tree in src.trees.items():
        for node in tree.body:
            targets = (node.targets if isinstance(node, ast.Assign)
                       else [node.target] if isinstance(node, ast.AnnAssign) else [])
            for target in targets:
                if isinstance(target, ast.Name) and target.id in SHARED_ALIASES \
                        and SHARED_ALIASES[target.id] != module:
                    out.append(Violation("alias-definition", module, target.id,
                                         src.where(module, node.lineno)))
    return out


def _bound_imports(importer: str, tree: ast.Module, src: Source) -> dict[str, str]:
    """Local names bound by imports to webtension modules or to names from other modules.

    ``import webtension.sim.engine as engine`` and ``from webtension.sim import engine`` bind
    ``engine`` to the module; ``from webtension.io.logs import Log`` binds ``Log`` to
    ``webtension.io.logs.Log``. The value is the dotted name the local name stands for.
    """
    bound: dict[str, str] = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split(".")[0] == "webtension":
                    local = alias.asname or alias.name.split(".")[0]
                    bound[local] = alias.name if alias.asname else "webtension"
        elif isinstance(node, ast.ImportFrom):
            target = _resolve(importer, node, src)
            if target.split(".")[0] != "webtension":
                continue
            for alias in node.names:
                bound[alias.asname or alias.name] = f"{target}.{alias.name}"
    # ``probe = Log(...)``: an instance of an imported class reaches its private names too
    for node in ast.walk(tree):
        if (isinstance(node, ast.Assign) and len(node.targets) == 1
                and isinstance(node.targets[0], ast.Name) and isinstance(node.value, ast.Call)
                and isinstance(node.value.func, ast.Name) and node.value.func.id in bound):
            bound.setdefault(node.targets[0].id, bound[node.value.func.id])
    return bound


def _dotted(node: ast.AST) -> list[str] | None:
    """``a.b.c`` as ``["a", "b", "c"]`` (None for anything but names and attributes)."""
    parts: list[str] = []
    while isinstance(node, ast.Attribute):
        parts.append(node.attr)
        node = node.value
    if not isinstance(node, ast.Name):
        return None
    return [node.id, *reversed(parts)]


def _owner_module(dotted: str, src: Source) -> str | None:
    """The webtension module a dotted name lives in (the longest module prefix)."""
    parts = dotted.split(".")
    for i in range(len(parts), 0, -1):
        if ".".join(parts[:i]) in src.modules:
            return ".".join(parts[:i])
    return None


def private_attributes(src: Source = REAL) -> list[Violation]:
    """Private names reached through an imported name: ``engine._x``, ``Log._find``,
    ``getattr(engine, "_x")``, ``webtension.sim.engine._x``.

    The imported name may be a module (``from webtension.sim import engine``, ``import
    webtension.sim.engine as engine``), an object of another module (a class whose private
    method is called) or a local name assigned a call of one (``probe = Log(...)``, then
    ``probe._find``). Access inside the module that defines the name is not counted.
    """
    out = []
    for module, tree in src.trees.items():
        bound = _bound_imports(module, tree, src)
        for node in ast.walk(tree):
            chain: list[str] | None = None
            if isinstance(node, ast.Attribute):
                chain = _dotted(node)
            elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
                  and node.func.id in ("getattr", "hasattr", "setattr", "delattr")
                  and len(node.args) >= 2 and isinstance(node.args[1], ast.Constant)
                  and isinstance(node.args[1].value, str)):
                base = _dotted(node.args[0])
                chain = None if base is None else [*base, node.args[1].value]
            if not chain or chain[0] not in bound:
                continue
            full = [*bound[chain[0]].split("."), *chain[1:]]
            for i, part in enumerate(full):
                if i == 0 or not part.startswith("_") or part.startswith("__"):
                    continue
                prefix = ".".join(full[:i])
                if _is_private_module_access(module, f"{prefix}.{part}", src):
                    continue  # ``from . import _text``: a private module of its own package
                owner = _owner_module(prefix, src)
                if owner is None or owner == module:
                    break
                out.append(Violation("private-attribute", module, ".".join(full[:i + 1]),
                                     src.where(module, node.lineno)))
                break
    return out


def _is_private_module_access(importer: str, target: str, src: Source) -> bool:
    """``package._module`` reached from inside ``package`` (allowed, as a private import is)."""
    if target not in src.modules:
        return False
    owner = target.rsplit(".", 1)[0]
    return importer == owner or importer.startswith(owner + ".")


def _collect(src: Source) -> list[Violation]:
    graph = edges(src)
    return (layer_violations(graph, src) + package_cycles(graph) + module_cycles(graph, src)
            + string_imports(src) + private_imports(graph, src) + private_attributes(src)
            + alias_definitions(src))


@functools.cache
def _all_violations() -> tuple[Violation, ...]:
    return tuple(_collect(REAL))


def all_violations(src: Source | None = None) -> list[Violation]:
    """Every rule, over the whole package (or over ``src``)."""
    return list(_all_violations()) if src is None else _collect(src)


def _report(found: list[Violation]) -> str:
    return "\n".join(f"{v.kind}: {v.importer} -> {v.detail} ({v.where})" for v in found)


# --------------------------------------------------------------------------------------------
# Tests
# --------------------------------------------------------------------------------------------


def test_every_subpackage_has_a_layer() -> None:
    missing = sorted({_top(m) for m in MODULES} - set(LAYERS))
    assert not missing, (f"declare the layer of {missing} in LAYERS here and in "
                         "docs/architecture.md")


def test_the_graph_sees_function_level_and_relative_imports() -> None:
    graph = edges()
    lazy = [e for e in graph if not e.module_level]
    relative = [e for e in graph if e.importer.startswith("webtension.io")
                and e.target.startswith("webtension.io._")]
    assert lazy and relative
    assert any(e.importer == "webtension.control.registry" and e.target == "webtension.control.pi"
               for e in graph)


KINDS = ["upward", "package-cycle", "module-cycle", "string-import", "private-name",
         "private-module", "private-attribute", "alias-definition"]


@pytest.mark.parametrize("kind", KINDS)
def test_no_new_violation(kind: str) -> None:
    found = [v for v in all_violations() if v.kind == kind and v.key not in KNOWN]
    assert not found, "\n" + _report(found)


def test_known_list_is_current() -> None:
    present = {v.key for v in all_violations()}
    fixed = sorted(k for k in KNOWN if k not in present)
    assert not fixed, f"fixed, remove from KNOWN: {fixed}"


def test_the_rules_catch_what_they_claim(tmp_path: Path) -> None:
    # The detectors on a synthetic graph: an upward edge, a cycle, a private name.
    graph = [Edge("webtension.sim.engine", "webtension.analysis.closed_loop", "x", 1, True),
             Edge("webtension.analysis.closed_loop", "webtension.sim.engine", "_y", 2, True)]
    assert [v.kind for v in layer_violations(graph)] == ["upward"]
    assert [v.kind for v in package_cycles(graph)] == ["package-cycle"]
    assert [v.detail for v in private_imports(graph)] == ["webtension.sim.engine._y"]
    inside = [Edge("webtension.sim.engine", "webtension.sim.line", None, 1, False),
              Edge("webtension.sim.line", "webtension.sim.engine", "y", 2, True)]
    assert module_cycles(inside)[0].detail == "webtension.sim.engine <-> webtension.sim.line"


def documented_layers(text: str) -> tuple[dict[str, int], list[str]]:
    """The layer table of ``docs/architecture.md``: package -> layer, and the layers' names.

    A row reads ``| 2 control | `control` | holds |``: the number and name of the layer, then
    its packages in backticks (``webtension``, the package itself, is ``""``).
    """
    section = text.split("## The layer stack", 1)[1].split("\n## ", 1)[0]
    packages: dict[str, int] = {}
    names: list[tuple[int, str]] = []
    for line in section.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) < 2 or not cells[0][:1].isdigit():
            continue
        number, name = cells[0].split(" ", 1)
        names.append((int(number), name))
        for package in re.findall(r"`([^`]+)`", cells[1]):
            packages["" if package == "webtension" else package] = int(number)
    return packages, [name for _, name in sorted(names)]


def test_the_stack_is_documented() -> None:
    text = (ROOT / "docs" / "architecture.md").read_text(encoding="utf-8")
    packages, names = documented_layers(text)
    assert packages == LAYERS, "docs/architecture.md's layer table and LAYERS differ"
    assert tuple(names) == LAYER_NAMES


def test_a_wrong_layer_table_fails() -> None:
    text = (ROOT / "docs" / "architecture.md").read_text(encoding="utf-8")
    moved = text.replace("| 3 sim | `sim` |", "| 3 sim | `sim`, `report` |")
    assert moved != text
    assert documented_layers(moved)[0] != LAYERS  # report documented in two layers: 3 wins
    dropped = text.replace("| 2 control | `control` |", "| 2 control | |")
    assert "control" not in documented_layers(dropped)[0]


# --------------------------------------------------------------------------------------------
# The rules on a synthetic package (each shown failing on an injected violation)
# --------------------------------------------------------------------------------------------

CLEAN = {
    "webtension/__init__.py": "",
    "webtension/core/__init__.py": "",
    "webtension/core/types.py": "FloatArray = object\n",
    "webtension/io/__init__.py": "from ._text import read\n",
    "webtension/io/_text.py": "def read():\n    return 1\n\ndef _helper():\n    return 2\n",
    "webtension/io/logs.py": ("from . import _text\n\n\ndef go():\n    return _text.read()\n"),
    "webtension/sim/__init__.py": "",
    "webtension/sim/engine.py": ("from typing import TYPE_CHECKING\n"
                                 "from webtension.core import types\n"
                                 "if TYPE_CHECKING:\n    from webtension.io import logs\n\n"
                                 "class Engine:\n    def _x(self):\n        return 1\n\n"
                                 "def run():\n    from ..io.logs import go\n    return go()\n"),
    "webtension/analysis/__init__.py": "",
    "webtension/analysis/loop.py": "from webtension.sim.engine import Engine, run\n",
}


def _synthetic(tmp_path: Path, **changes: str) -> Source:
    """A copy of :data:`CLEAN` with ``changes`` (``"sim/engine.py"`` -> added source)."""
    files = dict(CLEAN)
    for name, extra in changes.items():
        key = "webtension/" + name.replace("__", "/")
        files[key] = files.get(key, "") + extra
    for rel, text in files.items():
        path = tmp_path / "src" / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
    return load_source(tmp_path / "src")


def test_the_edge_builder_on_synthetic_files(tmp_path: Path) -> None:
    src = _synthetic(tmp_path)
    found = {(e.importer, e.target, e.name, e.module_level) for e in edges(src)}
    assert found == {
        ("webtension.io", "webtension.io._text", "read", True),
        ("webtension.io.logs", "webtension.io._text", None, True),
        ("webtension.sim.engine", "webtension.core.types", None, True),
        ("webtension.sim.engine", "webtension.io.logs", None, False),  # TYPE_CHECKING
        ("webtension.sim.engine", "webtension.io.logs", "go", False),  # relative, in a function
        ("webtension.analysis.loop", "webtension.sim.engine", "Engine", True),
        ("webtension.analysis.loop", "webtension.sim.engine", "run", True),
    }
    assert all_violations(src) == []


@pytest.mark.parametrize(("changes", "kind", "detail"), [
    ({"core__types.py": "from webtension.sim import engine\n"}, "upward", "webtension.sim.engine"),
    ({"io__logs.py": "from webtension.analysis import loop\n"}, "upward",
     "webtension.analysis.loop"),
    ({"io__logs.py": "from webtension.sim.engine import run\n",
      "sim__engine.py": "from webtension.io.logs import go\n"}, "upward", "webtension.sim.engine"),
    ({"io__logs.py": "\ndef late():\n    import importlib\n"
      "    return importlib.import_module('webtension.sim')\n"}, "string-import",
     "importlib.import_module"),
    ({"analysis__loop.py": "from webtension.io._text import read\n"}, "private-module",
     "webtension.io._text"),
    ({"analysis__loop.py": "from webtension.sim.engine import _private\n"}, "private-name",
     "webtension.sim.engine._private"),
    ({"analysis__loop.py": "from webtension.sim import engine\nengine._state\n"},
     "private-attribute", "webtension.sim.engine._state"),
    ({"analysis__loop.py": "import webtension.sim.engine as eng\neng._state\n"},
     "private-attribute", "webtension.sim.engine._state"),
    ({"analysis__loop.py": "from webtension.sim import engine\ngetattr(engine, '_state')\n"},
     "private-attribute", "webtension.sim.engine._state"),
    ({"analysis__loop.py": "Engine._x\n"}, "private-attribute", "webtension.sim.engine.Engine._x"),
    ({"analysis__loop.py": "probe = Engine()\nprobe._x()\n"}, "private-attribute",
     "webtension.sim.engine.Engine._x"),
    ({"io__logs.py": "_text._helper()\n"}, "private-attribute", "webtension.io._text._helper"),
    ({"analysis__loop.py": "FloatArray = float\n"}, "alias-definition", "FloatArray"),
])
def test_each_rule_fails_on_an_injected_violation(tmp_path: Path, changes: dict[str, str],
                                                  kind: str, detail: str) -> None:
    found = [(v.kind, v.detail) for v in all_violations(_synthetic(tmp_path, **changes))]
    assert (kind, detail) in found, found


def test_a_module_cycle_in_synthetic_files(tmp_path: Path) -> None:
    src = _synthetic(tmp_path, **{"sim__other.py": "from webtension.sim.engine import run\n",
                                  "sim__engine.py": "from webtension.sim import other\n"})
    assert [v.detail for v in all_violations(src) if v.kind == "module-cycle"] == [
        "webtension.sim.engine <-> webtension.sim.other"]


# --------------------------------------------------------------------------------------------
# Size statistics (python tests/test_architecture.py)
# --------------------------------------------------------------------------------------------


def _functions(tree: ast.Module) -> Iterator[ast.FunctionDef | ast.AsyncFunctionDef]:
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            yield node


def statistics() -> str:
    """Largest files, longest functions and the cross-layer edges, as text."""
    sizes = sorted(((len(p.read_text(encoding="utf-8").splitlines()), m)
                    for m, p in MODULES.items()), reverse=True)
    funcs = sorted(((f.end_lineno or f.lineno) - f.lineno + 1, f"{m}.{f.name}")
                   for m, t in TREES.items() for f in _functions(t))[::-1]
    graph = edges()
    module_edges = {(e.importer, e.target) for e in graph if e.target in MODULES}
    cross = {(a, b) for a, b in module_edges if layer_of(a) != layer_of(b)}
    upward = {(a, b) for a, b in module_edges if layer_of(a) < layer_of(b)}
    packages = {(_top(a), _top(b)) for a, b in module_edges if _top(a) != _top(b)}
    lines = ["largest files (lines):"]
    lines += [f"  {n:5d}  {m}" for n, m in sizes[:5]]
    lines += ["longest functions (lines):"]
    lines += [f"  {n:5d}  {name}" for n, name in funcs[:5]]
    lines += [f"files over 600 lines: {sum(1 for n, _ in sizes if n > 600)}",
              f"module import edges: {len(module_edges)}; between layers: {len(cross)}; "
              f"upward: {len(upward)}; subpackage edges: {len(packages)}",
              f"violations: {len(all_violations())} (known, owned by others or being fixed: "
              f"{len(KNOWN)})"]
    return "\n".join(lines)


if __name__ == "__main__":  # pragma: no cover - a report, not a test
    print(statistics())
    sys.exit(0)
