"""The test toolchain is pinned, and CI runs exactly the README's test command with it.

A fresh clone once failed its own tests because nothing pinned mypy (2.5.0 arrived and found an
error numpy's new stubs exposed): the versions the tests check against now come from
``constraints/test.txt``, which the README's command and ``.ci/run`` both use.
"""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
CI = ROOT / ".ci" / "run"
CONSTRAINTS = ROOT / "constraints" / "test.txt"

pytestmark = pytest.mark.skipif(not (README.exists() and CI.exists() and CONSTRAINTS.exists()),
                                reason="not a checkout (installed package)")


def _pins() -> dict[str, str]:
    pins: dict[str, str] = {}
    for line in CONSTRAINTS.read_text(encoding="utf-8").splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            name, sep, version = line.partition("==")
            assert sep and version, f"constraints/test.txt: {line!r} is not NAME==VERSION"
            pins[re.sub(r"[-_.]+", "-", name).lower()] = version
    return pins


def _test_command() -> str:
    blocks = re.findall(r"```bash\n(.*?)\n```", README.read_text(encoding="utf-8"), re.S)
    commands = [b.strip() for b in blocks if "pytest" in b]
    assert len(commands) == 1, commands
    return commands[0]


def test_the_readme_test_command_uses_the_constraints() -> None:
    assert "-c constraints/test.txt" in _test_command()


def test_ci_runs_the_readme_test_command_verbatim() -> None:
    lines = [ln.strip() for ln in CI.read_text(encoding="utf-8").splitlines()]
    assert _test_command() in lines


def test_every_test_dependency_is_pinned() -> None:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    pins = _pins()
    wanted = [*project["dependencies"], *project["optional-dependencies"]["test"]]
    for requirement in wanted:
        name = re.split(r"[\[<>=!~ ;]", requirement, maxsplit=1)[0]
        assert re.sub(r"[-_.]+", "-", name).lower() in pins, f"{name} is not pinned"
    for tool in ("mypy", "ruff", "pytest", "pytest-xdist", "hypothesis", "numpy"):
        assert tool in pins, tool


def test_the_lint_tests_are_marked() -> None:
    # CI's run against the newest runtime releases selects -m "not lint": the linters' verdicts
    # belong to the pinned tools.
    for name in ("test_quality.py", "test_api_docs.py"):
        assert "pytestmark = pytest.mark.lint" in (ROOT / "tests" / name).read_text()


def test_the_newest_releases_run_is_a_bounded_report() -> None:
    # Main is judged by the pinned run; the run against the newest runtime releases may print
    # a warning but neither fails CI (set -e does not stop inside an if) nor outlasts its hour.
    newest = CI.read_text(encoding="utf-8").split("python3 -m venv .venv-newest", 1)[1]
    calls = [ln.strip() for ln in newest.splitlines() if "python -m pytest" in ln]
    assert calls and all(c.startswith("if timeout ") for c in calls), calls
