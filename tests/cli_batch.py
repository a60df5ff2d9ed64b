"""Test-only entry: run many ``webtension`` argument sets in ONE process, judge each one.

``python tests/cli_batch.py CASES.json`` reads a JSON list of argument lists, runs each with
:func:`fuzzing.run_case` (the CLI's own ``run``, a CPU and a wall-clock limit per case, in a
fresh working folder) and prints one JSON object per case: ``argv``, ``code``, ``out``,
``err``, ``problems``. Starting the interpreter and importing the commands costs about 1 s;
paid once for hundreds of cases, the fuzz and quantity tests stay fast, and they still run
in a process of their own (a hang or a crash there cannot take pytest down). A smaller set
of the same cases goes through the installed console script (tests/test_quantity_input.py).
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
import warnings
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

from fuzzing import run_case  # noqa: E402


def run_batch(cases: list[list[str]], folder: Path, *, timeout: float = 2400
              ) -> list[dict[str, object]]:
    """Run ``cases`` in one child process of this script; the judged outcome of each.

    Parameters
    ----------
    cases : list of list of str
        Argument lists after ``webtension``.
    folder : Path
        Where the case list is written.
    timeout : float
        Seconds for the whole batch.

    Returns
    -------
    list of dict
        One per case, in order (see the module docstring).
    """
    import subprocess

    from test_exit_codes import env

    spec = folder / "cases.json"
    spec.write_text(json.dumps(cases), encoding="utf-8")
    done = subprocess.run([sys.executable, str(Path(__file__)), str(spec)],
                          capture_output=True, text=True, env=env(), timeout=timeout)
    results = [json.loads(line) for line in done.stdout.splitlines() if line.startswith("{")]
    assert len(results) == len(cases), done.stderr[-2000:]
    return results


def main(path: str) -> None:
    """Run the cases of the JSON file at ``path``; print one JSON line per case."""
    cases = json.loads(Path(path).read_text(encoding="utf-8"))
    start = os.getcwd()
    for argv in cases:
        with tempfile.TemporaryDirectory(prefix="webtension-batch-") as folder:
            os.chdir(folder)
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    outcome = run_case(list(argv), options=tuple(a for a in argv
                                                                 if a.startswith("--")),
                                       written=Path(folder), time_limit=20.0)
            finally:
                os.chdir(start)
        print(json.dumps({"argv": argv, "code": outcome.code, "out": outcome.out[-4000:],
                          "err": outcome.err[-2000:], "problems": outcome.problems,
                          "elapsed": round(outcome.elapsed, 3)}),
              flush=True)


if __name__ == "__main__":
    main(sys.argv[1])
