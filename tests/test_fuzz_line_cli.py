"""Mutated line files through the command line (issue 21 item 6): ``webtension simulate FILE``.

tests/test_fuzz_lines.py sends its 1 000 mutated files to the library (``parse_line`` and
``simulate``); here 500 more, drawn with their own seed, go through the CLI the way a user
runs them: each file on disk, ``simulate FILE --duration 0.02 --out DIR``; one in five
through the installed console script (a process per file), the others in one subprocess of
tests/cli_batch.py (the CLI's own ``run``, a time limit per case). Each must end
in exit 0/1 with finite output, or exit 2 with one line -- never a traceback, an internal
error, a hang, or an exit 2 that names nothing. Distinct files are counted.
"""

from __future__ import annotations

import hashlib
from collections import Counter
from pathlib import Path

from hypothesis import HealthCheck, given, seed, settings

from cli_batch import names_the_file, run_batch, run_console
from fuzz_counts import case_key, record
from fuzz_line_cases import mutated_lines

N_FILES = 500


def draw_files(n: int, folder: Path, start_seed: int = 21_500) -> list[Path]:
    """``n`` mutated line files written to ``folder`` (the same ones in every run)."""
    texts: list[str] = []

    @settings(max_examples=n, deadline=None, database=None,
              suppress_health_check=list(HealthCheck))
    @given(case=mutated_lines())
    def collect(case: tuple[str, list[str]]) -> None:
        texts.append(case[0])

    seed(start_seed)(collect)()
    paths = []
    for k, text in enumerate(texts):
        path = folder / f"line{k:04d}.toml"
        path.write_text(text, encoding="utf-8")
        paths.append(path)
    return paths


#: One file in ``CONSOLE_OF`` goes through the installed console script (a process per file,
#: about 1 s of CPU each for the start-up); the others through one batch process.
CONSOLE_OF = 5


def run_files(paths: list[Path], folder: Path) -> list[dict[str, object]]:
    """Each file through ``webtension simulate``; the judged outcomes, in order of ``paths``.

    Every :data:`CONSOLE_OF`-th file runs through the console script, the rest in one batch
    process (tests/cli_batch.py); each result's ``via`` says which.
    """
    cases = [["simulate", str(p), "--duration", "0.02", "--no-progress", "--format", "csv",
              "--out", "out"] for p in paths]
    console = [c for k, c in enumerate(cases) if k % CONSOLE_OF == 0]
    batch = [c for k, c in enumerate(cases) if k % CONSOLE_OF != 0]
    by_argv = {tuple(r["argv"]): {**r, "via": "console script"}  # type: ignore[arg-type]
               for r in run_console(console, folder)}
    by_argv.update({tuple(r["argv"]): {**r, "via": "batch"}  # type: ignore[arg-type]
                    for r in run_batch(batch, folder)})
    return [by_argv[tuple(c)] for c in cases]


def test_mutated_line_files_through_the_cli(tmp_path: Path) -> None:
    paths = draw_files(N_FILES, tmp_path)
    distinct = len({hashlib.sha1(p.read_bytes()).hexdigest() for p in paths})
    results = run_files(paths, tmp_path)
    for path, result in zip(paths, results, strict=True):
        problems = [] if names_the_file(result) else result["problems"]
        assert isinstance(problems, list)
        record("line files", case_key(path.read_text(encoding="utf-8")),
               str(problems[0]).split(":", 1)[0] if problems else "ok",
               f"CLI ({result['via']})")
    codes = Counter(int(r["code"]) if r["code"] is not None else -1 for r in results)
    bad = [(r["argv"][1], r["problems"]) for r in results
           if r["problems"] and not names_the_file(r)]
    assert not bad, bad[:5]
    assert distinct >= 0.8 * N_FILES, distinct  # 436 of 500 with this seed
    assert set(codes) <= {0, 1, 2}, codes
