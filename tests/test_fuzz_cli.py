"""Fuzzed argument sets for every command robust owns, run in process (issue 11 item 5).

At least 1 000 argument sets per run (the examples per command below add up to 1 000):
each ends in success with finite output, a diverged run (exit 1), or one line naming an option
(exit 2) -- never a traceback, an internal error, a hang or ``nan``/``inf`` printed as a result.
CI derandomizes hypothesis (tests/conftest.py), so a landing does not depend on the draw;
locally each run explores new cases. Failures found so far are pinned in
``tests/test_fuzz_regressions.py``.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings

from fuzz_cli_cases import COMMANDS, argument_sets
from fuzzing import run_case

#: Examples per command (1 000 in all); the slow commands get fewer.
EXAMPLES = {
    "analyze passive": 250, "analyze active": 250, "analyze loop": 50, "simulate": 150,
    "design loading": 200, "design passive": 50, "design active": 30, "reproduce": 20,
}
assert sum(EXAMPLES.values()) >= 1000 and set(EXAMPLES) == set(COMMANDS)


def _options(command: str) -> tuple[str, ...]:
    base, table = COMMANDS[command]
    return (*table, *(a for a in base if a.startswith("--")))


@pytest.mark.parametrize("command", sorted(EXAMPLES))
def test_argument_sets_end_in_a_result_or_one_line(command: str, tmp_path: Path,
                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)  # anything a case writes lands here

    @settings(max_examples=EXAMPLES[command], deadline=None, database=None,
              suppress_health_check=list(HealthCheck))
    @given(argv=argument_sets(command))
    def case(argv: list[str]) -> None:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            outcome = run_case(argv, options=_options(command),
                               written=tmp_path)
        assert not outcome.problems, (argv, outcome.problems, outcome.err[-500:])

    case()
