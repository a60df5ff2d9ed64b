"""No hidden module-level state: results flow through arguments and return values.

``experiments.conclusions.evaluate_conclusions`` once cleared and refilled a module dict of
evidence texts that a helper read while ignoring its argument; now the numbers and the texts
travel together as an argument. The guard parses every module of the package and fails on a
module-level container that a function mutates (a method call such as ``.clear()``, an item
assignment, or ``global``), unless :data:`KNOWN` says why that state is there: the extension
registries, bounded caches of pure functions, and process-wide signal handling. It is shown
failing on the old pattern.
"""

from __future__ import annotations

import ast
from pathlib import Path

import webtension
from webtension.experiments import conclusions
from webtension.experiments.results import ExperimentResult

PACKAGE = Path(webtension.__file__).resolve().parent

#: Module (relative to the package) -> its mutated module-level names and why they are state.
KNOWN: dict[str, tuple[tuple[str, ...], str]] = {
    "control/registry.py": (("_REGISTRY",), "the controllers' registry: register_controller "
                            "is the extension point"),
    "io/_formats.py": (("_FORMATS",), "the log-format table: register_log_format is the "
                       "extension point"),
    "control/cascade.py": (("_STEPS",), "cache of compiled kernel steps by their key (a pure "
                           "function of the key)"),
    "sim/stability.py": (("_EIGENVALUES",), "bounded cache (256) of eigenvalues by the "
                         "Jacobian's bytes (a pure function of the key)"),
    "design/_tuning_search.py": (("_VERDICTS",), "bounded cache (32 plants) of closed-loop "
                                 "verdicts by the discrete plant's bytes and the gains (a "
                                 "pure function of the key)"),
    "_numba_tweaks.py": (("_FLAGS_STATE",), "nesting depth of fast_flags(), so numba's "
                         "methods are put back by the outermost exit"),
    "opcua/_diagnostics.py": (("_REGISTRY",), "weak map from each running OPC UA server to "
                              "its diagnostics counters (entries die with their server)"),
    "core/interrupts.py": (("_pending",), "the signal this process received, recorded so "
                           "that every output commit refuses after it (one per process)"),
    "cli/main.py": (("_BUILT", "_PREVIOUS_UNRAISABLE", "_received", "_redelivering"),
                    "the command process's signal handling and its lazily built command "
                    "table (one per process)"),
}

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


def test_module_state_only_where_known() -> None:
    found = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        names = mutated_module_names(path.read_text(encoding="utf-8"))
        if names:
            found[path.relative_to(PACKAGE).as_posix()] = tuple(names)
    known = {module: names for module, (names, _why) in KNOWN.items()}
    assert found == known, ("new module-level state (pass it as an argument, or add it to "
                            "KNOWN with its reason)", found)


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
