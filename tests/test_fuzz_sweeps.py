"""Fuzzed sweep specs (issue 11 item 5): 1 600 structural mutations of the documented specs.

Each mutated spec is written to a file and read with :func:`webtension.sweep.load_spec`. It
must be refused with one line naming the file and the key (a :class:`ParameterError`), or be
valid; a valid spec has one of its grid points evaluated (``run_sweep`` on that point, the
simulated time cut to :data:`CAP_S`) and its tidy CSV written: the point must give finite
metrics (NaN only where a metric has no value: a run that diverged, a baseline not run), or a
one-line :class:`WebtensionError` naming the file -- never another exception, inf or nan in
the CSV, or more than :data:`TIME_LIMIT_S` of CPU (a hang). Mutations: ``fuzz_sweep_cases``.
"""

from __future__ import annotations

import dataclasses
import math
import signal
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, seed, settings

from fuzz_counts import case_key, record
from fuzz_sweep_cases import BASES, dumps, mutated_specs
from fuzzing import NON_FINITE, Hang
from webtension.errors import ParameterError, WebtensionError
from webtension.sweep import load_spec, run_sweep
from webtension.sweep.output import write_tidy_csv

#: 4 x 400 = 1 600 specs per run (about 1 100 distinct), in four tests for two workers.
SHARDS, PER_SHARD = 4, 400
#: First shard's seed when derandomized (CI).
SEED = 11_000

#: Simulated time of an evaluated point, s: 0.1 s of the active model; the line model needs a
#: record long enough for the spectrum at its 0.74 Hz fundamental (settle time scaled alike).
CAP_S = {"active": 0.1, "line": 3.0, "passive": 0.0}

#: CPU seconds one case may take (numba compiles the kernels once per process, in the first).
TIME_LIMIT_S = 60.0

#: Metrics that may be NaN without the point having diverged (a baseline that is not run).
NO_BASELINE = ("baseline_amplitude", "reduction_percent")


@contextmanager
def time_limit(seconds: float) -> Iterator[None]:
    """Raise :class:`fuzzing.Hang` in the block after ``seconds`` of CPU time."""
    def on_alarm(_signum: int, _frame: object) -> None:
        raise Hang

    previous = signal.signal(signal.SIGPROF, on_alarm)
    signal.setitimer(signal.ITIMER_PROF, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_PROF, 0)
        signal.signal(signal.SIGPROF, previous)


def one_point(spec: object, where: float) -> object:
    """The spec cut to one grid point (the ``where`` fraction of the grid) and :data:`CAP_S`."""
    n = spec.n_points  # type: ignore[attr-defined]
    index = min(int(where * n), n - 1)
    coords = np.unravel_index(index, spec.shape)  # type: ignore[attr-defined]
    axes = {name: (values[int(i)],) for (name, values), i
            in zip(spec.axes.items(), coords, strict=True)}  # type: ignore[attr-defined]
    duration = spec.duration  # type: ignore[attr-defined]
    cap = CAP_S[spec.model] or duration  # type: ignore[attr-defined]
    short = min(duration, cap)
    return dataclasses.replace(spec, axes=axes, duration=short,  # type: ignore[type-var]
                               settle_time=spec.settle_time * short / duration)  # type: ignore[attr-defined]


def _one_line_naming(exc: Exception, path: Path, mutations: list[str]) -> None:
    message = str(exc)
    assert "\n" not in message, (mutations, message)
    assert path.name in message, (mutations, f"names no file: {message}")


def check_spec_text(text: str, mutations: list[str], where: float, folder: Path) -> str:
    """Load, validate and evaluate one point of a spec; the outcome.

    Returns ``error`` (refused when read), ``refused`` (refused when evaluated), ``ok`` or
    ``diverged``; an :class:`AssertionError` for a contract violation, and any other
    exception (a traceback) or :class:`fuzzing.Hang` propagates.
    """
    path = folder / "fuzz.toml"
    path.write_text(text, encoding="utf-8")
    with time_limit(TIME_LIMIT_S):
        try:
            spec = load_spec(path)
        except ParameterError as exc:
            _one_line_naming(exc, path, mutations)
            return "error"
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                result = run_sweep(one_point(spec, where))
        except WebtensionError as exc:
            _one_line_naming(exc, path, mutations)
            return "refused"
        csv = folder / "fuzz.csv"
        write_tidy_csv(result.dataset, csv)
    assert not NON_FINITE.search(csv.read_text(encoding="utf-8")), (mutations, "inf in CSV")
    values = {str(k): float(v.values.ravel()[0]) for k, v in result.dataset.data_vars.items()}
    assert not any(math.isinf(v) for v in values.values()), (mutations, values)
    stable = values.get("stable", 1.0)
    if stable == 1.0:
        empty = [k for k, v in values.items() if math.isnan(v)
                 and not (spec.baseline == "none" and k in NO_BASELINE)]
        assert not empty, (mutations, f"NaN metrics of a point that ran: {empty}")
        return "ok"
    assert stable == 0.0, (mutations, values)
    return "diverged"


def test_the_documented_specs_are_valid_and_run(tmp_path: Path) -> None:
    # Unmutated, every base spec is read and one point of each evaluates cleanly.
    for name, data in BASES.items():
        assert check_spec_text(dumps(data), [name], 0.0, tmp_path) == "ok", name


@pytest.mark.parametrize("shard", range(SHARDS))
def test_mutated_specs_load_or_name_the_key(shard: int, tmp_path: Path) -> None:
    @settings(max_examples=PER_SHARD, deadline=None, database=None,
              suppress_health_check=list(HealthCheck))
    @given(case=mutated_specs())
    def case(case: tuple[str, list[str], float]) -> None:
        key = case_key(case[0], case[2])
        try:
            outcome = check_spec_text(*case, folder=tmp_path)
        except AssertionError:
            record("sweep specs", key, "wrong")
            raise
        except Hang:
            record("sweep specs", key, "hang")
            raise
        except BaseException:
            record("sweep specs", key, "traceback")
            raise
        record("sweep specs", key, outcome)

    if settings.default.derandomize:
        # Derandomized (CI), the seed comes from the test function's source, the same in
        # every shard: each shard gets its own seed so the four draw different specs.
        case = seed(SEED + shard)(case)
    case()
