"""Fuzzed argument sets for every command robust owns, run as a user runs them (issues 11, 21).

1 010 distinct argument sets per run (the examples per command below), each drawn once with a
fixed seed (``fuzz_cli_cases.draw_distinct``: repeats are drawn again, so every case counts).
Of every :data:`CONSOLE_OF` cases, :data:`CONSOLE_TAKE` go through the installed console script,
one process per case (``webtension ...``, exactly what a user types: start-up, signal guard,
``sys.exit``); the others run in one fresh process per shard (tests/cli_batch.py: the CLI's own
``run`` in a child of its own), because the console script's start-up costs about 1 s of CPU per
case and the whole set through it would add about 15 minutes to a 2-core CI run. Each case ends
in success with finite output, a diverged run (exit 1), or one line naming an option (exit 2) --
never a traceback, an internal error, a kill, a hang or ``nan``/``inf`` printed as a result.

``reproduce`` gets 20 sets of values it must refuse before any experiment runs (a real
reproduction takes minutes; tests/test_reproduce.py runs those): they exercise its parser and
checks, not the reproduction. Failures found so far are pinned in tests/test_fuzz_regressions.py.
"""

from __future__ import annotations

import functools
import zlib
from pathlib import Path

import pytest

from cli_batch import run_batch, run_console
from fuzz_cli_cases import COMMANDS, draw_distinct
from fuzz_counts import case_key, record

#: Distinct argument sets per command (1 010 in all); the slow commands get fewer.
EXAMPLES = {
    "analyze passive": 250, "analyze active": 250, "analyze loop": 50, "simulate": 160,
    "design loading": 200, "design passive": 50, "design active": 30, "reproduce": 20,
}
assert sum(EXAMPLES.values()) >= 1000 and set(EXAMPLES) == set(COMMANDS)

#: Of every ``CONSOLE_OF`` cases of a shard, the first ``CONSOLE_TAKE`` run through the console
#: script (40 %: 404 of 1 010), the rest in the shard's batch process.
CONSOLE_OF, CONSOLE_TAKE = 5, 2

#: Cases per test item: pytest-xdist shares the slow commands (design active and analyze loop
#: tune controllers: seconds per case) between its workers.
PER_SHARD = 25
SHARDS = [(command, shard) for command in sorted(EXAMPLES)
          for shard in range(-(-EXAMPLES[command] // PER_SHARD))]


def _options(command: str) -> tuple[str, ...]:
    base, table = COMMANDS[command]
    return (*table, *(a for a in base if a.startswith("--")))


@functools.cache
def cases_of(command: str) -> tuple[tuple[str, ...], ...]:
    """The command's distinct argument sets, the same in every run and every worker."""
    found = draw_distinct(command, EXAMPLES[command], zlib.crc32(command.encode()))
    return tuple(tuple(argv) for argv in found)


def test_every_command_gets_its_distinct_sets() -> None:
    for command, n in EXAMPLES.items():
        assert len(set(cases_of(command))) == n, command


@pytest.mark.parametrize(("command", "shard"), SHARDS)
def test_argument_sets_end_in_a_result_or_one_line(command: str, shard: int,
                                                   tmp_path: Path) -> None:
    cases = [list(c) for c in cases_of(command)[shard * PER_SHARD:(shard + 1) * PER_SHARD]]
    console = [c for k, c in enumerate(cases) if k % CONSOLE_OF < CONSOLE_TAKE]
    batch = [c for k, c in enumerate(cases) if k % CONSOLE_OF >= CONSOLE_TAKE]
    options = _options(command)
    results = [(r, "console script") for r in run_console(console, tmp_path, options=options)]
    results += [(r, "batch") for r in run_batch(batch, tmp_path, options=options)]
    bad = []
    for result, via in results:
        problems = result["problems"]
        assert isinstance(problems, list)
        record("CLI", case_key(result["argv"]),
               str(problems[0]).split(":", 1)[0] if problems else "ok", via)
        if problems:
            bad.append((via, result["argv"], problems, str(result["err"])[-300:]))
    assert not bad, bad[:3]
