"""Shared test settings: no plot windows, a fixed hypothesis profile."""

from __future__ import annotations

import os
import signal
from collections.abc import Iterator

import matplotlib
import pytest
from hypothesis import HealthCheck, settings

os.environ.setdefault("MPLBACKEND", "Agg")

# The interrupt tests send SIGINT/SIGTERM as a user's Ctrl-C or a supervisor would, to a
# command whose signals are not ignored. A suite started as a background job of a script
# (``pytest ... &``) inherits SIGINT ignored, its commands too, and the CLI rightly leaves an
# ignored signal ignored; restore the foreground disposition here, for this process and (being
# the default again at exec) for every process the tests start.
for _sig, _handler in ((signal.SIGINT, signal.default_int_handler), (signal.SIGTERM, signal.SIG_DFL)):
    if signal.getsignal(_sig) is signal.SIG_IGN:
        signal.signal(_sig, _handler)
matplotlib.use("Agg")

# CI is derandomized (a landing must not depend on the draw); local runs explore new examples.
settings.register_profile("webtension", max_examples=50, deadline=None,
                          derandomize=bool(os.environ.get("CI")),
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("webtension")


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo[None]) -> Iterator[None]:
    """Keep each test's call report on its item (the fuzz counts' fixtures read it)."""
    outcome = yield
    report = outcome.get_result()  # type: ignore[attr-defined]
    if report.when == "call":
        item.call_report = report  # type: ignore[attr-defined]


def pytest_configure(config: object) -> None:
    """Give the fuzz tests a folder for their counts (xdist workers inherit it)."""
    import tempfile

    from fuzz_counts import COUNTS_ENV

    if not hasattr(config, "workerinput") and not os.environ.get(COUNTS_ENV):
        os.environ[COUNTS_ENV] = tempfile.mkdtemp(prefix="webtension-fuzz-counts-")


def pytest_terminal_summary(terminalreporter: object, exitstatus: int, config: object) -> None:
    """End the run with the fuzz counts table when fuzz tests ran (issue 21 item 7)."""
    from pathlib import Path

    from fuzz_counts import COUNTS_ENV, read_counts, table

    folder = os.environ.get(COUNTS_ENV)
    rows = read_counts(Path(folder)) if folder and Path(folder).is_dir() else []
    if rows and not hasattr(config, "workerinput"):
        terminalreporter.write_sep("=", "fuzz counts (python tests/fuzzing.py)")  # type: ignore[attr-defined]
        terminalreporter.write_line(table(rows))  # type: ignore[attr-defined]
