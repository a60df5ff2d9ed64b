"""Shared machinery of the fuzz tests (``tests/test_fuzz_*.py``): run one case, judge it.

A case is an argument list for ``webtension`` run in process (``webtension.cli.main.run``) with
a time limit. Its outcome is judged by the contract of the guide and issue 11:

- exit 0 or 1: stdout and every file written hold finite numbers only (no ``nan``/``inf``);
- exit 2: one line on stderr (``error: ...`` or click's usage error) naming an option or key
  the case set, never a traceback;
- never exit 70 (internal error), never a traceback, never past the time limit (a hang).

Every fuzz test notes each case it runs (:func:`record`); a pytest run that executed them
ends with the counts table (tests/conftest.py), and ``python tests/fuzzing.py [pytest args]``
runs the counted tests and prints it: executed and distinct cases per area, tracebacks, hangs,
kills, wrong successes and other failures.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import re
import signal
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

from fuzz_counts import COUNTS_ENV, read_counts, table
from webtension.cli.main import run

NON_FINITE = re.compile(r"(?<![A-Za-z_])(nan|[+-]?inf(inity)?)(?![A-Za-z_])", re.IGNORECASE)

#: Time limits of one case: CPU seconds (the measure of work, whatever the machine's load)
#: and wall-clock seconds (a case blocked on nothing would use no CPU).
TIME_LIMIT = 20.0
WALL_LIMIT = 180.0


class Hang(BaseException):
    """Raised by the alarm when a case passes its time limit (not caught by the CLI)."""


@dataclass
class Outcome:
    """What one case did and what is wrong with it (``problems`` empty: the case passes)."""

    argv: list[str]
    code: int | None
    out: str
    err: str
    elapsed: float
    problems: list[str] = field(default_factory=list)

    @property
    def category(self) -> str:
        """``ok``, ``traceback``, ``hang``, ``internal``, ``non-finite``, ``bad-error``."""
        if not self.problems:
            return "ok"
        return self.problems[0].split(":", 1)[0]


def _on_alarm(_signum: int, _frame: object) -> None:
    raise Hang


def run_case(argv: list[str], *, written: Path | list[Path] | None = None,
             options: tuple[str, ...] = (), time_limit: float = TIME_LIMIT) -> Outcome:
    """Run ``webtension argv`` in process and judge it.

    Parameters
    ----------
    argv : list of str
        Arguments after ``webtension``.
    written : Path or list of Path, optional
        Files the case may write, or a folder (every file below it after the case); each is
        checked for non-finite numbers.
    options : tuple of str
        Every option of the command (an error may name one the case left out: a missing
        ``--param``).
    time_limit : float
        CPU seconds before the case counts as a hang.

    Returns
    -------
    Outcome
    """
    out, err = io.StringIO(), io.StringIO()
    previous = signal.signal(signal.SIGALRM, _on_alarm)
    previous_prof = signal.signal(signal.SIGPROF, _on_alarm)
    signal.setitimer(signal.ITIMER_REAL, WALL_LIMIT)
    signal.setitimer(signal.ITIMER_PROF, time_limit)
    start = time.perf_counter()
    code: int | None
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = run(argv)
    except Hang:
        code = None
    except SystemExit as exc:  # pragma: no cover - run() returns, it does not exit
        code = exc.code if isinstance(exc.code, int) else 1
    except BaseException as exc:  # noqa: BLE001 - anything escaping run() is a traceback
        code = -1
        err.write(f"Traceback (escaped run): {type(exc).__name__}: {exc}\n")
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.setitimer(signal.ITIMER_PROF, 0)
        signal.signal(signal.SIGALRM, previous)
        signal.signal(signal.SIGPROF, previous_prof)
    outcome = Outcome(argv, code, out.getvalue(), err.getvalue(), time.perf_counter() - start)
    files = sorted(written.rglob("*")) if isinstance(written, Path) else (written or [])
    outcome.problems = judge(outcome, files, options)
    return outcome


def _error_lines(err: str) -> list[str]:
    # Warnings a command may print beside its result are not the error line.
    return [ln for ln in err.splitlines() if ln.strip() and "Warning" not in ln
            and not ln.startswith("  ")]


def judge(outcome: Outcome, written: list[Path], options: tuple[str, ...] = ()) -> list[str]:
    """The contract violations of ``outcome`` (empty when it passes).

    Parameters
    ----------
    outcome : Outcome
        The case's result.
    written : list of Path
        Files to check for non-finite numbers.
    options : tuple of str
        Every option of the command.

    Returns
    -------
    list of str
        ``"category: detail"`` for each violation.
    """
    problems: list[str] = []
    if outcome.code is None:
        return [f"hang: over {TIME_LIMIT:g} s of CPU or {WALL_LIMIT:g} s"]
    if outcome.code < -1:  # a real process killed by a signal (-1 is an escaped exception)
        return [f"kill: killed by signal {-outcome.code}"]
    if "Traceback" in outcome.err or outcome.code == -1:
        return [f"traceback: {outcome.err.strip().splitlines()[-1:]}"]
    if outcome.code == 70:
        return [f"internal: {outcome.err.strip()}"]
    if outcome.code in (0, 1):
        match = NON_FINITE.search(outcome.out)
        if match:
            context = outcome.out[max(0, match.start() - 60):match.end() + 20]
            problems.append(f"non-finite: stdout {context!r}")
        for path in written:
            if path.is_file() and path.suffix in (".csv", ".json", ".toml", ".txt"):
                text = path.read_text(encoding="utf-8", errors="replace")
                if NON_FINITE.search(text):
                    problems.append(f"non-finite: in {path.name}")
        return problems
    if outcome.code == 2:
        lines = _error_lines(outcome.err)
        if not lines:
            return ["bad-error: exit 2 with nothing on stderr"]
        if lines[0].startswith("Usage:"):  # click: usage, hint, one error line
            return []
        if len(lines) != 1:
            return [f"bad-error: {len(lines)} lines: {lines[:3]}"]
        if not lines[0].startswith("error: "):
            return [f"bad-error: {lines[0]!r}"]
        if not names_a_field(lines[0], [*outcome.argv, *options]):
            return [f"bad-error: names no option or value of the case: {lines[0]!r}"]
        return []
    return [f"bad-exit: exit code {outcome.code}"]


def names_a_field(line: str, argv: list[str]) -> bool:
    """Whether the error ``line`` names an option, key or value the case gave.

    Parameters
    ----------
    line : str
        The error line.
    argv : list of str
        The case.

    Returns
    -------
    bool
    """
    text = line.lower()
    for arg in argv:
        word = arg.lstrip("-").lower()
        if arg.startswith("--") and any(re.search(rf"(?<![a-z_-]){re.escape(w)}(?![a-z_])", text)
                                        for w in (word, word.replace("-", "_"))):
            return True
    return any(len(arg) > 2 and arg.lower() in text for arg in argv[1:])


def summarize(outcomes: list[Outcome]) -> Counter[str]:
    """Counts per category, plus ``cases`` and the exit codes.

    Parameters
    ----------
    outcomes : list of Outcome
        Judged cases.

    Returns
    -------
    collections.Counter
    """
    counts: Counter[str] = Counter()
    for o in outcomes:
        counts["cases"] += 1
        counts[o.category] += 1
        counts[f"exit {o.code}"] += 1
    return counts


def finite_json(text: str) -> bool:
    """Whether ``text`` is JSON whose numbers are all finite.

    Parameters
    ----------
    text : str
        A JSON document.

    Returns
    -------
    bool
    """
    def walk(obj: object) -> bool:
        if isinstance(obj, float):
            return math.isfinite(obj)
        if isinstance(obj, dict):
            return all(walk(v) for v in obj.values())
        if isinstance(obj, list):
            return all(walk(v) for v in obj)
        return True

    return walk(json.loads(text))


#: The test files whose cases are counted (``python tests/fuzzing.py`` runs them).
COUNTED_TESTS = ("test_fuzz_cli.py", "test_fuzz_lines.py", "test_fuzz_line_cli.py",
                 "test_fuzz_logs_cli.py", "test_fuzz_sweeps.py", "test_fuzz_http.py", "test_environment_cli.py",
                 "test_interrupt_moments.py")


if __name__ == "__main__":
    # Runs the counted fuzz tests (extra arguments go to pytest, e.g. ``-n 2`` or ``-k cli``)
    # and prints the table; the same table ends every pytest run that executed them.
    import os
    import subprocess
    import sys
    import tempfile

    here = Path(__file__).parent
    folder = Path(tempfile.mkdtemp(prefix="webtension-fuzz-counts-"))
    env = {**os.environ, COUNTS_ENV: str(folder)}
    done = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                           *(str(here / name) for name in COUNTED_TESTS), *sys.argv[1:]],
                          env=env, cwd=here.parent)
    print(table(read_counts(folder)))
    sys.exit(done.returncode)
