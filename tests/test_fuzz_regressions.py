"""Every case issue 11 lists (and the fuzzers found) as a regression test.

Each was a traceback, an internal error or a nonsense result with exit 0; each must now be
exit 2 with one line naming the option or key at fault (or, for the runaway PI, exit 1).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from fuzzing import run_case

TRACEBACKS = [
    *[["analyze", cmd, opt, value] for cmd in ("passive", "active")
      for opt in ("--EA", "--L1", "--speed", "--radius") for value in ("1e300", "1e-300")],
    ["simulate", "osu", "--duration", "1e300"],
    ["simulate", "osu", "--duration", "0.1", "--dt", "1e-300"],
    ["simulate", "osu", "--duration", "0.1", "--record-every", "100000000000000000000000"],
    ["simulate", "osu", "--duration", "0.1", "--switch-on", "1e300"],
    ["design", "loading", "--pressure", "40 psi", "--bore", "1e300"],
]
NONSENSE_WITH_EXIT_0 = [
    (["analyze", "passive", "--mass", "1e300"], "--mass"),
    (["analyze", "loop", "--sample-period", "1e-300"], "--sample-period"),
    (["design", "passive", "--band", "0.5", "5", "--spring-max", "1e300"], "--spring-max"),
    (["design", "active", "--tolerance", "1", "--line", "2.7:1", "--safety-factor", "inf"],
     "--safety-factor"),
    (["simulate", "osu", "--duration", "0.1", "--speed", "-1"], "--speed"),
]
FOUND_BY_FUZZING = [
    (["simulate", "osu", "--duration", "0.1", "--seed", "-1"], "--seed"),
    (["simulate", "osu", "--duration", "0.1", "--lock", ""], "--lock"),
    (["simulate", "osu", "--duration", "0.1", "--speed", "1e6"], "--speed"),
    (["design", "passive", "--band", "0", "1"], "--band"),
    (["design", "passive", "--band", "0.5", "5", "--mass-min", "1e3"], "--mass-max"),
    (["analyze", "loop", "--kp", "1e300", "--ki", "0"], "--kp"),
    (["analyze", "loop", "--sample-period", "inf"], "--sample-period"),
]


def _option_of(argv: list[str]) -> str:
    return next(a for a in reversed(argv) if a.startswith("--"))


@pytest.mark.parametrize("argv", TRACEBACKS, ids=" ".join)
def test_former_tracebacks_are_one_line(argv: list[str]) -> None:
    outcome = run_case(argv)
    assert outcome.code == 2, outcome.err
    assert not outcome.problems, outcome.problems
    assert _option_of(argv) in outcome.err


@pytest.mark.parametrize(("argv", "option"), NONSENSE_WITH_EXIT_0 + FOUND_BY_FUZZING,
                         ids=lambda v: " ".join(v) if isinstance(v, list) else v)
def test_former_nonsense_is_refused(argv: list[str], option: str) -> None:
    outcome = run_case(argv, options=(option,))
    assert outcome.code == 2, (outcome.code, outcome.out[-300:])
    assert not outcome.problems, outcome.problems
    assert option in outcome.err


def test_infinite_margins_are_said_in_words(tmp_path: Path) -> None:
    # A zero gain has no crossover: its margins are "none", not "inf" printed as a number.
    outcome = run_case(["analyze", "loop", "--kp", "0", "--ki", "1e-9"])
    assert outcome.code == 0, outcome.err
    assert not outcome.problems, outcome.problems
    assert "none (no" in outcome.out
