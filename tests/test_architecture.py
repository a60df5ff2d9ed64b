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
    "core": 0, "errors": 0, "units": 0, "_jit": 0,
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


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(SRC).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _modules() -> dict[str, Path]:
    return {_module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))
            if "static" not in p.relative_to(PACKAGE).parts}


MODULES = _modules()
TREES = {name: ast.parse(path.read_text(encoding="utf-8"), str(path))
         for name, path in MODULES.items()}


def _is_package(module: str) -> bool:
    return MODULES[module].name == "__init__.py"


def _resolve(importer: str, node: ast.ImportFrom) -> str:
    if node.level == 0:
        return node.module or ""
    base = importer.split(".")
    if not _is_package(importer):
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


def edges() -> list[Edge]:
    """Every import of a webtension module, from every module of the package."""
    found: list[Edge] = []
    for importer, tree in TREES.items():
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
                target = _resolve(importer, node)
                if target.split(".")[0] != "webtension":
                    continue
                for alias in node.names:
                    sub = f"{target}.{alias.name}"
                    if sub in MODULES:  # ``from package import module``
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


def _where(module: str, line: int) -> str:
    return f"{MODULES[module].relative_to(ROOT)}:{line}"


def layer_violations(graph: list[Edge]) -> list[Violation]:
    """Imports from a lower layer to a higher one."""
    out = []
    for e in graph:
        if e.target in MODULES and layer_of(e.importer) < layer_of(e.target):
            out.append(Violation("upward", e.importer, e.target, _where(e.importer, e.line)))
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


def module_cycles(graph: list[Edge]) -> list[Violation]:
    """Cycles between the modules of one package (any import; ``__init__`` re-exports aside).

    A function-level import that breaks an import-time cycle still couples the two modules both
    ways, so it counts.
    """
    succ: dict[str, set[str]] = defaultdict(set)
    for e in graph:
        if (e.target in MODULES and e.target != e.importer and _top(e.target) == _top(e.importer)
                and not _is_package(e.target) and not _is_package(e.importer)):
            succ[e.importer].add(e.target)
    return [Violation("module-cycle", c[0], " <-> ".join(c), "")
            for c in _cycles(set(succ), succ)]


def _literal_module(node: ast.Call) -> str | None:
    for arg in node.args[:1]:
        if isinstance(arg, ast.Constant) and isinstance(arg.value, str) \
                and arg.value.startswith("webtension."):
            return arg.value
    return None


def string_imports() -> list[Violation]:
    """``importlib.import_module``/``__import__`` calls, and calls naming a module by string."""
    out = []
    for module, tree in TREES.items():
        for node in ast.walk(tree):
            if not isinstance(node, ast.Call):
                continue
            func = node.func
            name = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", "")
            if name in ("import_module", "__import__"):
                if module not in STRING_IMPORT_ALLOWED:
                    out.append(Violation("string-import", module, "importlib.import_module",
                                         _where(module, node.lineno)))
            elif name not in RESOURCE_CALLS and (literal := _literal_module(node)) is not None:
                target = literal.split(":")[0]
                if target in MODULES:
                    out.append(Violation("string-import", module, f"{name}({literal!r})",
                                         _where(module, node.lineno)))
    return out


def private_imports(graph: list[Edge]) -> list[Violation]:
    """Private names from another module; private modules from outside their package."""
    out = []
    for e in graph:
        if e.name and e.name.startswith("_") and not e.name.startswith("__") \
                and e.target != e.importer:
            out.append(Violation("private-name", e.importer, f"{e.target}.{e.name}",
                                 _where(e.importer, e.line)))
        parts = e.target.split(".")
        for i, part in enumerate(parts):
            if part.startswith("_") and not part.startswith("__") and i > 0:
                owner = ".".join(parts[:i])
                if not (e.importer == owner or e.importer.startswith(owner + ".")):
                    out.append(Violation("private-module", e.importer, e.target,
                                         _where(e.importer, e.line)))
                break
    return out


def alias_definitions() -> list[Violation]:
    """Module-level assignments of a shared alias outside its home module."""
    out = []
    for module, tree in TREES.items():
        for node in tree.body:
            targets = (node.targets if isinstance(node, ast.Assign)
                       else [node.target] if isinstance(node, ast.AnnAssign) else [])
            for target in targets:
                if isinstance(target, ast.Name) and target.id in SHARED_ALIASES \
                        and SHARED_ALIASES[target.id] != module:
                    out.append(Violation("alias-definition", module, target.id,
                                         _where(module, node.lineno)))
    return out


@functools.cache
def _all_violations() -> tuple[Violation, ...]:
    graph = edges()
    return tuple(layer_violations(graph) + package_cycles(graph) + module_cycles(graph)
                 + string_imports() + private_imports(graph) + alias_definitions())


def all_violations() -> list[Violation]:
    """Every rule, over the whole package."""
    return list(_all_violations())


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


@pytest.mark.parametrize("kind", ["upward", "package-cycle", "module-cycle", "string-import",
                                  "private-name", "private-module", "alias-definition"])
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


def test_the_stack_is_documented() -> None:
    text = (ROOT / "docs" / "architecture.md").read_text(encoding="utf-8")
    for name in LAYER_NAMES:
        assert f"| {name} " in text or f"| `{name}`" in text or name in text, name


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
