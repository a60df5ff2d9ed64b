"""Test-only entry: run many ``webtension`` argument sets in ONE process, judge each one.

``python tests/cli_batch.py CASES.json`` reads a JSON list of argument lists, runs each with
:func:`fuzzing.run_case` (the CLI's own ``run``, a CPU and a wall-clock limit per case, in a
fresh working folder) and prints one JSON object per case: ``argv``, ``code``, ``out``,
``err``, ``problems``. Starting the interpreter and importing the commands costs about 1 s;
paid once for hundreds of cases, the fuzz and quantity tests stay fast, and they still run
in a process of their own (a hang or a crash there cannot take pytest down).
:func:`run_console` runs cases through the installed console script instead, one process per
case (what a user types; the fuzz tests send a large share of their cases that way).
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
import warnings
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

from fuzzing import WALL_LIMIT, Outcome, judge, run_case  # noqa: E402


def run_batch(cases: list[list[str]], folder: Path, *, timeout: float = 2400,
              options: tuple[str, ...] = ()) -> list[dict[str, object]]:
    """Run ``cases`` in one child process of this script; the judged outcome of each.

    A case that kills the child (the kernel's OOM killer, a crash of a compiled library) is
    judged ``kill: ...`` and the cases after it run in a new child.

    Parameters
    ----------
    cases : list of list of str
        Argument lists after ``webtension``.
    folder : Path
        Where the case list is written.
    timeout : float
        Seconds for the whole batch.
    options : tuple of str
        Every option of the command (an error may name one the case left out).

    Returns
    -------
    list of dict
        One per case, in order (see the module docstring).
    """
    import subprocess

    from test_exit_codes import env

    results: list[dict[str, object]] = []
    while len(results) < len(cases):
        rest = cases[len(results):]
        spec = folder / "cases.json"
        spec.write_text(json.dumps({"cases": rest, "options": list(options)}),
                        encoding="utf-8")
        done = subprocess.run([sys.executable, str(Path(__file__)), str(spec)],
                              capture_output=True, text=True, env=env(), timeout=timeout)
        got = [json.loads(line) for line in done.stdout.splitlines() if line.startswith("{")]
        results += got
        if len(got) < len(rest):
            assert done.returncode != 0, done.stderr[-2000:]  # stopped early: it died
            results.append({"argv": rest[len(got)], "code": done.returncode, "out": "",
                            "err": done.stderr[-2000:], "elapsed": None,
                            "problems": [f"kill: the batch process ended with "
                                         f"{done.returncode} on this case"]})
    return results


def names_the_file(result: dict[str, object]) -> bool:
    """Whether a judged exit 2 is one line naming the case's file by its name.

    The judge (``fuzzing.judge``) looks for an option or the full path the case gave; the CLI
    names a file it read by its name (``line0004.toml:66 [element '#9'] ...``), which is as
    clear. ``argv[1]`` is the file.
    """
    problems = result["problems"]
    assert isinstance(problems, list)
    name = Path(str(result["argv"][1])).name  # type: ignore[index]
    return (result["code"] == 2 and len(problems) == 1
            and problems[0].startswith("bad-error: names no option") and name in problems[0])


def run_console(cases: list[list[str]], folder: Path, *, timeout: float = WALL_LIMIT,
                options: tuple[str, ...] = ()) -> list[dict[str, object]]:
    """Run each case through the installed console script, one process per case; judged.

    The same judge as :func:`run_batch` (``fuzzing.judge``), plus what only a real process
    shows: death by a signal (``kill``), a wall-clock hang, a traceback Python itself prints.

    Parameters
    ----------
    cases : list of list of str
        Argument lists after ``webtension``.
    folder : Path
        Each case runs in a fresh folder below it (what it writes is checked).
    timeout : float
        Wall-clock seconds per case.
    options : tuple of str
        Every option of the command (an error may name one the case left out).

    Returns
    -------
    list of dict
        One per case, in order: ``argv``, ``code``, ``out``, ``err``, ``problems``,
        ``elapsed``.
    """
    import subprocess
    import time

    from test_exit_codes import env, script

    results: list[dict[str, object]] = []
    for k, argv in enumerate(cases):
        work = Path(tempfile.mkdtemp(prefix=f"console{k:04d}-", dir=folder))
        start = time.perf_counter()
        try:
            done = subprocess.run([*script(), *argv], capture_output=True, text=True,
                                  env=env(), cwd=work, timeout=timeout, stdin=subprocess.DEVNULL)
            code: int | None = done.returncode
            out, err = done.stdout, done.stderr
        except subprocess.TimeoutExpired as exc:
            code = None
            out = exc.stdout.decode() if isinstance(exc.stdout, bytes) else (exc.stdout or "")
            err = exc.stderr.decode() if isinstance(exc.stderr, bytes) else (exc.stderr or "")
        outcome = Outcome(list(argv), code, out, err, time.perf_counter() - start)
        if code is not None and code < 0:
            outcome.problems = [f"kill: killed by signal {-code}"]
        else:
            outcome.problems = judge(outcome, sorted(work.rglob("*")),
                                     (*options, *(a for a in argv if a.startswith("--"))))
        results.append({"argv": argv, "code": code, "out": out[-4000:], "err": err[-2000:],
                        "problems": outcome.problems, "elapsed": round(outcome.elapsed, 3)})
    return results


def main(path: str) -> None:
    """Run the cases of the JSON file at ``path``; print one JSON line per case."""
    spec = json.loads(Path(path).read_text(encoding="utf-8"))
    cases, options = (spec["cases"], tuple(spec["options"])) if isinstance(spec, dict) else (
        spec, ())
    start = os.getcwd()
    for argv in cases:
        with tempfile.TemporaryDirectory(prefix="webtension-batch-") as folder:
            os.chdir(folder)
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    outcome = run_case(list(argv), options=(*options, *(
                                           a for a in argv if a.startswith("--"))),
                                       written=Path(folder), time_limit=20.0)
            finally:
                os.chdir(start)
        print(json.dumps({"argv": argv, "code": outcome.code, "out": outcome.out[-4000:],
                          "err": outcome.err[-2000:], "problems": outcome.problems,
                          "elapsed": round(outcome.elapsed, 3)}),
              flush=True)


if __name__ == "__main__":
    main(sys.argv[1])
