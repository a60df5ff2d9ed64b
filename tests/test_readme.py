"""Every CLI example in the README is a tested command.

Lines of the README's ``console`` code blocks that start with ``$ webtension`` are run in order,
in one temporary folder holding a copy of ``examples/`` (so a later example may read what an
earlier one wrote), in-process
through :func:`webtension.cli.main.main`, and must exit 0.
Examples that need a server or a long run say so with a trailing ``# not run`` comment.
"""

from __future__ import annotations

import re
import shlex
import shutil
from pathlib import Path

import pytest

from webtension.cli.main import main

README = Path(__file__).resolve().parents[1] / "README.md"


def _examples() -> list[str]:
    text = README.read_text(encoding="utf-8")
    commands = []
    for block in re.findall(r"```console\n(.*?)```", text, flags=re.DOTALL):
        for line in block.splitlines():
            if line.startswith("$ webtension ") and "# not run" not in line:
                commands.append(line[2:].strip())
    return commands


def test_readme_has_cli_examples() -> None:
    assert len(_examples()) >= 5


def test_readme_examples_run(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                             capsys: pytest.CaptureFixture[str]) -> None:
    shutil.copytree(README.parent / "examples", tmp_path / "examples")
    monkeypatch.chdir(tmp_path)
    for command in _examples():
        argv = shlex.split(command)[1:]
        try:
            main(argv)
        except SystemExit as exc:
            assert exc.code in (0, None), f"{command!r} exited {exc.code}: {capsys.readouterr()}"


def test_readme_python_examples_run(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    text = README.read_text(encoding="utf-8")
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.DOTALL)
    assert blocks
    monkeypatch.chdir(tmp_path)
    for block in blocks:
        exec(compile(block, "README.md", "exec"), {})  # noqa: S102 - our own documentation
