"""The fuzz strategies draw the same way every time.

Hypothesis replays a failing or shrinking case by feeding a strategy the same choices again; a
strategy whose options depend on state that an earlier case changed raises
``FlakyStrategyDefinition`` ("data generation behaved differently between test cases"). The
mutation strategies put RETYPES' own lists and tables into a case, and a later mutation of that
case (a parameter dangled into a ``base`` retyped to ``{}``) changed the module's list: the
next case's ``paths`` and ``sampled_from`` then had other options. 3 000 random draws of the
old strategy changed RETYPES; the scripted cases below do the same in a few draws.
"""

from __future__ import annotations

import copy
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings

sys.path.insert(0, str(Path(__file__).resolve().parent))

import fuzz_line_cases  # noqa: E402
import fuzz_sweep_cases  # noqa: E402


def scripted_draw(picks: list[Callable[[Any], bool]]) -> Callable[[Any], Any]:
    """A ``draw`` that takes, from each ``sampled_from``, the first element a pick accepts.

    Other strategies (booleans, integers) get ``False``/their minimum: the scripts below only
    steer the choices that matter.
    """
    queue: Iterator[Callable[[Any], bool]] = iter(picks)

    def draw(strategy: Any) -> Any:
        elements = getattr(strategy, "elements", None)
        if elements is None:
            return False
        pick = next(queue)
        return next(e for e in elements if pick(e))

    return draw


@pytest.mark.parametrize(("path", "retyped"), [(("base", "disturbance.frequency_hz"), {}),
                                               (("base",), [])], ids=["table", "list"])
def test_a_retyped_value_is_the_case_own_copy(path: tuple[str, ...], retyped: Any) -> None:
    snapshot = copy.deepcopy(fuzz_sweep_cases.RETYPES)
    data = copy.deepcopy(fuzz_sweep_cases.BASES["passive"])
    draw = scripted_draw([lambda kind: kind == "retype", lambda p: p == path,
                          lambda value: value == retyped and type(value) is type(retyped)])
    assert fuzz_sweep_cases.mutate(draw, data) == "retype " + ".".join(path)
    # Whatever the case does to its own data next must not reach the module's table.
    value = fuzz_sweep_cases.parent_of(data, path)[path[-1]]
    if isinstance(value, dict):
        value["line.settings.nowhere"] = 1.0
    else:
        value.append(1.0)
    assert fuzz_sweep_cases.RETYPES == snapshot


_SETTINGS = settings(max_examples=200, deadline=None, database=None, derandomize=True,
                     suppress_health_check=list(HealthCheck))
LINE_TABLES = {name: copy.deepcopy(getattr(fuzz_line_cases, name))
               for name in ("RETYPES", "EXTREMES", "BASES")}
SWEEP_TABLES = {name: copy.deepcopy(getattr(fuzz_sweep_cases, name))
                for name in ("RETYPES", "EXTREMES", "BASES", "DANGLING_PARAMETERS")}


@_SETTINGS
@given(case=fuzz_line_cases.mutated_lines())
def test_line_mutations_leave_the_tables_alone(case: tuple[str, list[str]]) -> None:
    for name, before in LINE_TABLES.items():
        assert getattr(fuzz_line_cases, name) == before, f"a case changed {name}"


@_SETTINGS
@given(case=fuzz_sweep_cases.mutated_specs())
def test_sweep_mutations_leave_the_tables_alone(case: tuple[str, list[str], float]) -> None:
    for name, before in SWEEP_TABLES.items():
        assert getattr(fuzz_sweep_cases, name) == before, f"a case changed {name}"
