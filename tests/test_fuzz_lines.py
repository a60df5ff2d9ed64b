"""Fuzzed line files (issue 11 item 5): 1 000 structural mutations of the built-in lines.

Each mutated file is parsed, compiled and simulated for 0.1 s. It must give finite records
(or a run flagged as diverged), or a one-line :class:`ParameterError` naming the file -- never
another exception, a NaN or inf in the records, or a hang. Mutations: ``fuzz_line_cases``.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, seed, settings

from fuzz_counts import case_key, record
from fuzz_line_cases import BASES, dumps, mutated_lines
from webtension.errors import ParameterError, WebtensionError
from webtension.sim import SimOptions, simulate
from webtension.sim.schema import parse_line

#: 4 x 250 = 1 000 line files per run, in four tests so that two workers share them.
SHARDS, PER_SHARD = 4, 250


def test_the_round_trip_of_the_built_in_lines_parses() -> None:
    # The mutations are applied to a re-serialised file: unmutated, it must be the same line.
    for name, data in BASES.items():
        line = parse_line(dumps(data), filename=f"{name}.toml")
        assert [e.name for e in line.elements] == [e["name"] for e in data["element"]]


def check_line_text(text: str, mutations: list[str]) -> str:
    """Parse, compile and simulate 0.1 s; the outcome (``ok``, ``diverged``, ``error``)."""
    try:
        line = parse_line(text, filename="fuzz.toml", path="fuzz.toml")
    except ParameterError as exc:
        message = str(exc)
        assert "\n" not in message and "fuzz.toml" in message, (mutations, message)
        return "error"
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            result = simulate(line, duration=0.1,
                              options=SimOptions(on_divergence="warn", progress=False))
    except WebtensionError as exc:  # e.g. a dt the line's fastest mode cannot take
        assert "\n" not in str(exc) and "fuzz.toml" in str(exc), (mutations, str(exc))
        return "error"
    records = result.to_pandas().to_numpy(dtype=float)
    assert np.isfinite(records).all(), (mutations, "non-finite records")
    return "diverged" if result.diverged is not None else "ok"


def counted_check(text: str, mutations: list[str]) -> str:
    """:func:`check_line_text`, noted in the fuzz counts (tests/fuzz_counts.py)."""
    key = case_key(text)
    try:
        outcome = check_line_text(text, mutations)
    except AssertionError:
        record("line files", key, "wrong", "library")
        raise
    except BaseException:
        record("line files", key, "traceback", "library")
        raise
    record("line files", key, outcome, "library")
    return outcome


@pytest.mark.parametrize("shard", range(SHARDS))
def test_mutated_lines_parse_or_name_the_key(shard: int) -> None:
    @settings(max_examples=PER_SHARD, deadline=None, database=None,
              suppress_health_check=list(HealthCheck))
    @given(case=mutated_lines())
    def case(case: tuple[str, list[str]]) -> None:
        text, mutations = case
        counted_check(text, mutations)

    if settings.default.derandomize:
        # Derandomized (CI), the seed comes from the function's source, the same in every
        # shard (all four drew the same 250 files): one seed per shard.
        case = seed(11_100 + shard)(case)
    case()
