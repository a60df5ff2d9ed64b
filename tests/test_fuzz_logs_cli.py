"""Mutated tension logs through the command line: ``webtension fft LOG --column ...``.

400 logs of every format the readers take (tests/fuzz_log_cases.py), drawn with a fixed seed,
each written to disk and analysed the way a user runs it; one in ``CONSOLE_OF`` through the
installed console script (a process per log), the others in one subprocess of
tests/cli_batch.py. Each must end in exit 0/1 with finite output, or exit 2 with one line
naming the file or an option -- never a traceback, an internal error, a hang or a kill.
Distinct logs are counted in the fuzz table's ``logs`` row.
"""

from __future__ import annotations

import hashlib
from collections import Counter
from pathlib import Path

from hypothesis import HealthCheck, given, seed, settings

from cli_batch import names_the_file, run_batch, run_console
from fuzz_counts import case_key, record
from fuzz_log_cases import mutated_logs

N_LOGS = 400
CONSOLE_OF = 8
#: Every option of ``fft`` that takes a value (an error may name one the case left out).
OPTIONS = ("--column", "--fs", "--time-column", "--compare", "--switch-on", "--settle",
           "--harmonics", "--fundamental", "--fmin", "--fmax", "--gaps", "--plot")


def draw_logs(n: int, folder: Path, start_seed: int = 21_700) -> list[tuple[Path, list[str]]]:
    """``n`` mutated logs written to ``folder`` with their fft options (the same every run)."""
    drawn: list[tuple[str, bytes, list[str]]] = []

    @settings(max_examples=n, deadline=None, database=None,
              suppress_health_check=list(HealthCheck))
    @given(case=mutated_logs())
    def collect(case: tuple[str, bytes, list[str], list[str]]) -> None:
        drawn.append(case[:3])

    seed(start_seed)(collect)()
    out = []
    for k, (suffix, data, options) in enumerate(drawn):
        path = folder / f"log{k:04d}{suffix}"
        path.write_bytes(data)
        out.append((path, options))
    return out


def test_mutated_logs_through_the_cli(tmp_path: Path) -> None:
    logs = draw_logs(N_LOGS, tmp_path)
    cases = [["fft", str(path), *options] for path, options in logs]
    console = [c for k, c in enumerate(cases) if k % CONSOLE_OF == 0]
    batch = [c for k, c in enumerate(cases) if k % CONSOLE_OF != 0]
    by_argv: dict[tuple[str, ...], dict[str, object]] = {}
    for via, results_of in (("console script", run_console(console, tmp_path, options=OPTIONS)),
                            ("batch", run_batch(batch, tmp_path, options=OPTIONS))):
        for r in results_of:
            by_argv[tuple(r["argv"])] = {**r, "via": via}  # type: ignore[arg-type]
    results = [by_argv[tuple(c)] for c in cases]
    distinct = len({case_key(path.read_bytes(), options) for path, options in logs})
    for (path, options), result in zip(logs, results, strict=True):
        problems = [] if names_the_file(result) else result["problems"]
        assert isinstance(problems, list)
        record("logs", case_key(path.read_bytes(), options),
               str(problems[0]).split(":", 1)[0] if problems else "ok",
               f"CLI ({result['via']})")
    bad = [(r["argv"], r["problems"], str(r["err"])[-300:]) for r in results
           if r["problems"] and not names_the_file(r)]
    assert not bad, bad[:5]
    codes = Counter(int(r["code"]) if r["code"] is not None else -1  # type: ignore[call-overload]
                    for r in results)
    assert set(codes) <= {0, 1, 2}, codes
    # Some logs must still be read and analysed, or the fuzz tests only the refusals.
    assert codes[0] >= 0.05 * N_LOGS, codes
    files = {hashlib.sha1(path.read_bytes()).hexdigest() for path, _ in logs}
    assert len(files) >= 0.5 * N_LOGS, len(files)  # 229 distinct files with this seed
    assert distinct >= 0.75 * N_LOGS, distinct  # 326 (file, options) cases with this seed
