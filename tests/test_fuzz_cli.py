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
import zlib
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, seed, settings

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


#: Examples per test item: each command's examples are cut into shards so that pytest-xdist can
#: share the slow commands (design active and analyze loop tune controllers: seconds per case)
#: between its workers instead of leaving one worker on a whole command at the end of the run.
PER_SHARD = 25
SHARDS = [(command, shard) for command in sorted(EXAMPLES)
          for shard in range(-(-EXAMPLES[command] // PER_SHARD))]


def _examples(command: str, shard: int) -> int:
    return min(PER_SHARD, EXAMPLES[command] - shard * PER_SHARD)


assert sum(_examples(c, k) for c, k in SHARDS) == sum(EXAMPLES.values())


@pytest.mark.parametrize(("command", "shard"), SHARDS)
def test_argument_sets_end_in_a_result_or_one_line(command: str, shard: int, tmp_path: Path,
                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)  # anything a case writes lands here

    @settings(max_examples=_examples(command, shard), deadline=None, database=None,
              suppress_health_check=list(HealthCheck))
    @given(argv=argument_sets(command))
    def case(argv: list[str]) -> None:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            outcome = run_case(argv, options=_options(command),
                               written=tmp_path)
        assert not outcome.problems, (argv, outcome.problems, outcome.err[-500:])

    if settings.default.derandomize:
        # Derandomized (CI), the seed comes from the function's source, the same in every
        # shard: one seed per command and shard, so the shards draw different cases.
        case = seed(zlib.crc32(f"{command}/{shard}".encode()))(case)
    case()
