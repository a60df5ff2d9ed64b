"""No test skips for a reason other than a missing optional dependency or platform feature.

A skip that waits for a webtension feature ("not there yet") hides a test that should either
run or be deleted: the feature is ours, so its absence is a failure, not an environment. The
rules, on every ``tests/**/*.py`` (parsed with :mod:`ast`):

- ``pytest.importorskip("webtension...")``: the package under test is not optional;
- a skip whose condition probes webtension itself (``if not hasattr(sim, "load_line")``, a
  ``"webtension.*"`` string): the condition of ``pytest.skip`` is the innermost ``if`` around
  it, that of ``pytest.mark.skipif`` its first argument;
- a reason that says the work is unfinished ("not there yet", "TODO", "not implemented");
- an unconditional ``pytest.mark.skip`` (a decorator or ``pytestmark`` outside any ``if``).

Skips still present in files other helpers are changing are listed in ``KNOWN`` with their
owner; the list only shrinks.
"""

from __future__ import annotations

import ast
import re
from dataclasses import dataclass
from pathlib import Path

import pytest

TESTS = Path(__file__).resolve().parent

#: (file relative to tests/, reason) -> owner. Only shrinks: a fixed entry fails the test.
KNOWN: dict[tuple[str, str], str] = {
}

UNFINISHED = re.compile(r"\b(not (there|implemented|ready|done)|yet|todo|fixme|wip)\b", re.I)


@dataclass(frozen=True)
class BadSkip:
    """A skip that breaks a rule: where, its reason, and which rule."""

    file: str
    line: int
    reason: str
    rule: str


def _call_name(node: ast.AST) -> str:
    """``pytest.mark.skipif`` for the call ``pytest.mark.skipif(...)``."""
    parts = []
    while isinstance(node, ast.Attribute):
        parts.append(node.attr)
        node = node.value
    if isinstance(node, ast.Name):
        parts.append(node.id)
    return ".".join(reversed(parts))


def _reason(call: ast.Call, positional: int) -> str:
    for kw in call.keywords:
        if kw.arg in ("reason", "msg") and isinstance(kw.value, ast.Constant):
            return str(kw.value.value)
    if len(call.args) > positional and isinstance(call.args[positional], ast.Constant):
        return str(call.args[positional].value)
    return ""


def _webtension_names(tree: ast.Module) -> set[str]:
    """Local names bound to webtension: imports, and ``x = pytest.importorskip("webtension...")``.

    ``HAVE_NUMBA``-style flags are left out: they are the package's record of whether an
    optional dependency is installed, the one webtension probe a skip may test.
    """
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update((a.asname or a.name.split(".")[0]) for a in node.names
                         if a.name.startswith("webtension"))
        elif isinstance(node, ast.ImportFrom) and (node.module or "").startswith("webtension"):
            names.update(a.asname or a.name for a in node.names)
        elif (isinstance(node, ast.Assign) and isinstance(node.value, ast.Call)
              and _call_name(node.value.func).endswith("importorskip")
              and node.value.args and isinstance(node.value.args[0], ast.Constant)
              and str(node.value.args[0].value).startswith("webtension")):
            names.update(t.id for t in node.targets if isinstance(t, ast.Name))
    return {n for n in names if not re.fullmatch(r"HAVE_[A-Z0-9_]+", n)}


def _probes_webtension(condition: ast.AST, names: set[str]) -> bool:
    for node in ast.walk(condition):
        if isinstance(node, ast.Name) and node.id in names:
            return True
        if isinstance(node, ast.Constant) and isinstance(node.value, str) \
                and node.value.startswith("webtension"):
            return True
    return False


def bad_skips(path: Path, root: Path = TESTS) -> list[BadSkip]:
    """Every skip in ``path`` that breaks a rule of this module's docstring."""
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    names = _webtension_names(tree)
    rel = path.relative_to(root).as_posix()
    out: list[BadSkip] = []

    def visit(node: ast.AST, conditions: tuple[ast.AST, ...]) -> None:
        if isinstance(node, ast.If):
            visit(node.test, conditions)
            for child in node.body + node.orelse:
                visit(child, (*conditions, node.test))
            return
        if isinstance(node, ast.Call):
            name = _call_name(node.func)
            rules: list[str] = []
            reason = ""
            if name.endswith("importorskip"):
                reason = _reason(node, 0)
                if reason.startswith("webtension"):
                    rules.append("importorskip of webtension")
            elif name in ("pytest.skip", "pytest.mark.skip", "pytest.mark.skipif"):
                conditional = name == "pytest.mark.skipif"
                reason = _reason(node, 1 if conditional else 0)
                condition = node.args[0] if conditional and node.args else (
                    conditions[-1] if conditions else None)
                if condition is not None and _probes_webtension(condition, names):
                    rules.append("condition probes webtension")
                if UNFINISHED.search(reason):
                    rules.append("reason says unfinished")
                if name == "pytest.mark.skip" and not conditions:
                    rules.append("unconditional mark.skip")
            out.extend(BadSkip(rel, node.lineno, reason, rule) for rule in rules)
        for child in ast.iter_child_nodes(node):
            visit(child, conditions)

    visit(tree, ())
    return out


def all_bad_skips(root: Path = TESTS) -> list[BadSkip]:
    """:func:`bad_skips` over every test file under ``root``."""
    return [bad for path in sorted(root.rglob("*.py")) for bad in bad_skips(path, root)]


def test_no_skip_waits_for_a_webtension_feature() -> None:
    found = [b for b in all_bad_skips() if (b.file, b.reason) not in KNOWN]
    assert not found, "\n".join(f"tests/{b.file}:{b.line}: {b.rule}: {b.reason!r}"
                                for b in found)


def test_known_list_is_current() -> None:
    present = {(b.file, b.reason) for b in all_bad_skips()}
    fixed = sorted(k for k in KNOWN if k not in present)
    assert not fixed, f"fixed, remove from KNOWN: {fixed}"


ALLOWED = '''
import sys, shutil
import pytest
distributed = pytest.importorskip("distributed")
from webtension._jit import HAVE_NUMBA

@pytest.mark.skipif(not HAVE_NUMBA, reason="numba is not installed")
def test_a():
    pass

@pytest.mark.skipif(shutil.which("ruff") is None, reason="ruff is not installed")
def test_b():
    if sys.platform != "linux":
        pytest.skip("digests pinned for Linux")

if sys.platform == "win32":
    pytestmark = pytest.mark.skip("POSIX special files")
'''


@pytest.mark.parametrize(("source", "rule"), [
    ('sim = pytest.importorskip("webtension.sim")\n', "importorskip of webtension"),
    ('from webtension import sim\ndef test_c():\n    if not hasattr(sim, "load_line"):\n'
     '        pytest.skip("needs load_line")\n', "condition probes webtension"),
    ('def test_c():\n    if "webtension.cli.simulate" not in MODULES:\n'
     '        pytest.skip("needs simulate")\n', "condition probes webtension"),
    ('import webtension\n@pytest.mark.skipif(not hasattr(webtension, "x"), reason="x")\n'
     'def test_c():\n    pass\n', "condition probes webtension"),
    ('def test_c():\n    pytest.skip("not there yet")\n', "reason says unfinished"),
    ('@pytest.mark.skip(reason="TODO: flaky")\ndef test_c():\n    pass\n',
     "unconditional mark.skip"),
    ('pytestmark = pytest.mark.skip("later")\n', "unconditional mark.skip"),
])
def test_each_rule_fails_on_an_injected_skip(tmp_path: Path, source: str, rule: str) -> None:
    clean = tmp_path / "test_clean.py"
    clean.write_text(ALLOWED, encoding="utf-8")
    assert bad_skips(clean, tmp_path) == []
    injected = tmp_path / "test_injected.py"
    injected.write_text("import pytest\n" + ALLOWED + source, encoding="utf-8")
    assert rule in [b.rule for b in bad_skips(injected, tmp_path)]
