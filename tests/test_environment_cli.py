"""The console script in a hostile environment (issue 21 item 3, "The environment"): a closed
stdout, an output encoding without the symbols, a reader that stops (``| head -1``), a full
disk behind stdout. Never a traceback; exit codes as documented (EXIT_CODES)."""

from __future__ import annotations

import os
import subprocess
from collections.abc import Iterator

import pytest

from fuzz_counts import case_key, record
from test_exit_codes import env, script
from webtension.cli.main import ASCII_FALLBACKS, EXIT_CODES


@pytest.fixture(autouse=True)
def _counted(request: pytest.FixtureRequest) -> Iterator[None]:
    """Each case noted in the fuzz counts (tests/fuzz_counts.py), with how it ended."""
    yield
    report = getattr(request.node, "call_report", None)
    record("environment", case_key(request.node.nodeid),
           "ok" if report is not None and report.passed else "other")


def test_a_closed_stdout_is_one_line_not_a_traceback() -> None:
    done = subprocess.run(" ".join([*script(), "--version"]) + " >&-", shell=True,
                          capture_output=False, stderr=subprocess.PIPE, text=True, env=env(),
                          timeout=60)
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert done.stderr.strip() == "error: cannot write the output: stdout is closed"


@pytest.mark.parametrize("encoding", ["ascii", "cp1252", "latin-1"])
def test_any_output_encoding_prints_ascii_fallbacks(encoding: str) -> None:
    done = subprocess.run([*script(), "analyze", "passive"], capture_output=True, env={
        **env(), "PYTHONIOENCODING": encoding}, timeout=120)
    assert done.returncode == 0, done.stderr
    text = done.stdout.decode(encoding)
    if encoding == "ascii":
        assert "N*s/m" in text  # the middle dot of N·s/m, spelled in ASCII
    else:
        assert "N\u00b7s/m" in text  # these code pages have the middle dot


def test_every_fallback_is_ascii() -> None:
    assert all(v.isascii() for v in ASCII_FALLBACKS.values())
    assert all(not k.isascii() for k in ASCII_FALLBACKS)


def test_a_reader_that_stops_is_141_with_nothing_printed() -> None:
    # The reader is gone before the first write (its end of the pipe closed first), so the
    # write fails for certain; with "| head -1" the small output may fit the pipe first.
    read_end, write_end = os.pipe()
    os.close(read_end)
    try:
        done = subprocess.run([*script(), "analyze", "passive"], stdout=write_end,
                              stderr=subprocess.PIPE, text=True, env=env(), timeout=120)
    finally:
        os.close(write_end)
    assert done.returncode == 141 and done.stderr == "" and 141 in EXIT_CODES


def test_head_gets_its_line_and_nothing_is_said() -> None:
    done = subprocess.run(" ".join([*script(), "analyze", "passive"]) + " | head -1",
                          shell=True, capture_output=True, text=True, env=env(), timeout=120,
                          executable="/bin/bash")
    assert done.stdout.count("\n") == 1 and done.stderr == ""


@pytest.mark.parametrize("argv", [["--version"], ["analyze", "passive"]])
def test_stdout_on_a_full_disk_is_one_line(argv: list[str]) -> None:
    with open("/dev/full", "w") as full:
        done = subprocess.run([*script(), *argv], stdout=full, stderr=subprocess.PIPE,
                              text=True, env=env(), timeout=120)
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert done.stderr.strip() == "error: cannot write the output (stdout): No space left on " \
                                  "device"
