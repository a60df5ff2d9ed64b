"""Shared machinery of the fuzz tests (``tests/test_fuzz_*.py``): run one case, judge it.

A case is an argument list for ``webtension`` run in process (``webtension.cli.main.run``) with
a time limit. Its outcome is judged by the contract of the guide and issue 11:

- exit 0 or 1: stdout and every file written hold finite numbers only (no ``nan``/``inf``);
- exit 2: one line on stderr (``error: ...`` or click's usage error) naming an option or key
  the case set, never a traceback;
- never exit 70 (internal error), never a traceback, never past the time limit (a hang).

``python tests/fuzzing.py [scale]`` runs the fuzz suites (argument sets, line files, sweep
specs) and prints the counts per category (the numbers in ``/work/notes/robust.md`` came
from it).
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


def _count_cli(per_command: dict[str, int]) -> Counter[str]:
    import warnings

    from hypothesis import HealthCheck, given, settings

    from fuzz_cli_cases import COMMANDS, argument_sets

    counts: Counter[str] = Counter()
    for command, n in per_command.items():
        options = (*COMMANDS[command][1], *(a for a in COMMANDS[command][0] if a[:2] == "--"))
        outcomes: list[Outcome] = []

        @settings(max_examples=n, deadline=None, database=None,
                  suppress_health_check=list(HealthCheck))
        @given(argv=argument_sets(command))
        def case(argv: list[str]) -> None:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                outcomes.append(run_case(argv, options=options))  # noqa: B023

        case()
        counts.update(summarize(outcomes))
        for o in outcomes:
            if o.problems:
                print(f"  {command}: {o.argv} -> {o.problems[0][:200]}")
    return counts


def _count_lines(n: int) -> Counter[str]:
    from hypothesis import HealthCheck, given, settings

    from fuzz_line_cases import mutated_lines
    from test_fuzz_lines import check_line_text

    counts: Counter[str] = Counter()

    @settings(max_examples=n, deadline=None, database=None,
              suppress_health_check=list(HealthCheck))
    @given(case=mutated_lines())
    def case(case: tuple[str, list[str]]) -> None:
        counts["cases"] += 1
        try:
            counts[check_line_text(*case)] += 1
        except AssertionError as exc:
            counts["wrong"] += 1
            print(f"  line: {exc}"[:300])
        except Exception as exc:  # noqa: BLE001 - a traceback of the parser or simulator
            counts["traceback"] += 1
            print(f"  line: {case[1]} -> {type(exc).__name__}: {exc}"[:300])

    case()
    return counts


def _count_sweeps(n: int) -> Counter[str]:
    import tempfile

    from hypothesis import HealthCheck, given, settings

    from fuzz_sweep_cases import mutated_specs
    from test_fuzz_sweeps import check_spec_text

    counts: Counter[str] = Counter()
    folder = Path(tempfile.mkdtemp(prefix="webtension-fuzz-"))

    @settings(max_examples=n, deadline=None, database=None,
              suppress_health_check=list(HealthCheck))
    @given(case=mutated_specs())
    def case(case: tuple[str, list[str], float]) -> None:
        counts["cases"] += 1
        try:
            counts[check_spec_text(*case, folder=folder)] += 1
        except AssertionError as exc:
            counts["wrong"] += 1
            print(f"  sweep: {exc}"[:300])
        except Hang:
            counts["hang"] += 1
            print(f"  sweep: {case[1]} -> hang")
        except Exception as exc:  # noqa: BLE001 - a traceback of the spec reader or a model
            counts["traceback"] += 1
            print(f"  sweep: {case[1]} -> {type(exc).__name__}: {exc}"[:300])

    case()
    return counts


def _count_line_cli(n: int) -> Counter[str]:
    """Mutated line files through ``webtension simulate`` (one batch process), counted."""
    import hashlib
    import tempfile

    from test_fuzz_line_cli import draw_files, run_files

    folder = Path(tempfile.mkdtemp(prefix="webtension-fuzz-lines-"))
    paths = draw_files(n, folder)
    counts: Counter[str] = Counter()
    counts["distinct"] = len({hashlib.sha1(p.read_bytes()).hexdigest() for p in paths})
    for result in run_files(paths, folder):
        problems = [str(p) for p in result["problems"]]  # type: ignore[attr-defined]
        name = Path(str(result["argv"][1])).name  # type: ignore[index]
        problems = [p for p in problems if not (p.startswith("bad-error: names no option")
                                                 and name in p)]
        counts["cases"] += 1
        counts[problems[0].split(":", 1)[0] if problems else "ok"] += 1
        counts[f"exit {result['code']}"] += 1
        for problem in problems:
            print(f"  line (CLI): {name} -> {problem[:200]}")
    return counts


if __name__ == "__main__":
    import sys

    sys.path.insert(0, str(Path(__file__).parent))
    scale = float(sys.argv[1]) if len(sys.argv) > 1 else 1.0
    from test_fuzz_cli import EXAMPLES
    from test_fuzz_lines import PER_SHARD, SHARDS

    cli = _count_cli({k: max(1, int(v * scale)) for k, v in EXAMPLES.items()})
    print("argument sets:", dict(sorted(cli.items())))
    lines = _count_lines(max(1, int(SHARDS * PER_SHARD * scale)))
    print("line files:", dict(sorted(lines.items())))
    from test_fuzz_sweeps import PER_SHARD as SPEC_PER_SHARD
    from test_fuzz_sweeps import SHARDS as SPEC_SHARDS

    specs = _count_sweeps(max(1, int(SPEC_SHARDS * SPEC_PER_SHARD * scale)))
    print("sweep specs:", dict(sorted(specs.items())))
    print("line files through the CLI:", dict(sorted(_count_line_cli(
        max(1, int(500 * scale))).items())))
