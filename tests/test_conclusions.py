"""The paper's conclusions are decided from their arguments alone (no module-level state).

``evaluate_conclusions`` once cleared and refilled a module dict of evidence texts that a
helper read while ignoring its argument; now the numbers and the texts travel together as an
argument. The guard parses the module and fails on any module-level container a function
mutates (shown failing on the old pattern).
"""

from __future__ import annotations

import ast
from pathlib import Path

from webtension.experiments import conclusions
from webtension.experiments.results import ExperimentResult

#: Methods that mutate a dict, list or set in place.
MUTATORS = {"clear", "update", "append", "extend", "pop", "popitem", "setdefault", "add",
            "remove", "discard", "insert", "__setitem__"}


def mutated_module_names(source: str) -> list[str]:
    """Module-level names that a function body mutates (method call, item or global write)."""
    tree = ast.parse(source)
    module_names = {t.id for node in tree.body if isinstance(node, ast.Assign | ast.AnnAssign)
                    for t in (node.targets if isinstance(node, ast.Assign) else [node.target])
                    if isinstance(t, ast.Name)}
    found = []
    for func in (n for n in ast.walk(tree) if isinstance(n, ast.FunctionDef)):
        for node in ast.walk(func):
            if isinstance(node, ast.Global):
                found += node.names
            elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
                  and isinstance(node.func.value, ast.Name)
                  and node.func.value.id in module_names and node.func.attr in MUTATORS):
                found.append(node.func.value.id)
            elif isinstance(node, ast.Assign | ast.AugAssign):
                targets = node.targets if isinstance(node, ast.Assign) else [node.target]
                found += [t.value.id for t in targets if isinstance(t, ast.Subscript)
                          and isinstance(t.value, ast.Name) and t.value.id in module_names]
    return sorted(set(found))


def _hardware(text: str) -> ExperimentResult:
    return ExperimentResult("hardware", "Hardware", metrics={"load_cell_holds": 1.0},
                            evidence={"load_cell": text})


def test_the_evidence_comes_from_the_argument() -> None:
    first = conclusions.evaluate_conclusions([_hardware("first run's words")])
    second = conclusions.evaluate_conclusions([_hardware("second run's words")])
    again = conclusions.evaluate_conclusions([_hardware("first run's words")])
    by_key = {v.key: v for v in first}
    assert by_key["load-cell"].holds
    assert by_key["load-cell"].evidence.startswith("first run's words. Test: ")
    assert {v.key: v for v in second}["load-cell"].evidence.startswith("second run's words")
    assert [v.evidence for v in again] == [v.evidence for v in first]
    assert conclusions.gather_evidence([_hardware("x")]) == {"hardware.load_cell": "x"}


def test_no_module_level_state_is_mutated() -> None:
    source = Path(conclusions.__file__).read_text(encoding="utf-8")
    assert mutated_module_names(source) == []


def test_the_guard_fails_on_the_old_pattern() -> None:
    old = '''
_EVIDENCE: dict[str, str] = {}
_CACHE = {}
COUNT = 0

def _text(m, key):
    return _EVIDENCE.get(key, "")

def evaluate(results):
    global COUNT
    _EVIDENCE.clear()
    _EVIDENCE.update({r: r for r in results})
    _CACHE["last"] = results
'''
    assert mutated_module_names(old) == ["COUNT", "_CACHE", "_EVIDENCE"]
