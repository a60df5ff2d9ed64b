"""``webtension compare LINE``: bad input exits 2 with one line; a small run writes its files."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from webtension.cli.main import main

_CAPS: list[pytest.CaptureFixture[str]] = []


@pytest.fixture(autouse=True)
def _capture(capsys: pytest.CaptureFixture[str]) -> None:
    _CAPS[:] = [capsys]


def _run(args: list[str]) -> tuple[int, str]:
    """Run ``webtension compare`` as the console script does; (exit code, stderr + stdout)."""
    code: int | str | None = 0
    try:
        main(["compare", *args])
    except SystemExit as exc:
        code = exc.code
    captured = _CAPS[0].readouterr()
    return int(code or 0), captured.err + captured.out


@pytest.mark.parametrize(("args", "word"), [
    (["fife", "--samples", "0"], "--samples"),
    (["fife", "--prior", "nonsense=uniform(1,2)"], "nonsense"),
    (["fife", "--prior", "passive_damping=uniform(1,1e9)"], "physical range"),
    (["fife", "--prior", "passive_damping=loguniform(5000,30)"], "low < high"),
    (["fife", "--prior", "passive_damping=exp(1,2)"], "one of"),
    (["fife", "--prior", "passive_damping=uniform(1, __import__('os'))"], "passive_damping"),
    (["fife", "--log", "x.csv"], "--log/--column"),
])
def test_bad_input_exits_2_with_one_line(args: list[str], word: str, tmp_path: Path) -> None:
    code, output = _run([*args, "--out", str(tmp_path / "o")])
    assert code == 2, output
    lines = [line for line in output.strip().splitlines() if line.strip()]
    assert len(lines) == 1 and word in lines[0], output
    assert not (tmp_path / "o").exists()  # nothing written


def test_a_log_without_the_column_exits_2(tmp_path: Path) -> None:
    log = tmp_path / "log.csv"
    t = np.arange(0, 10, 0.01)
    log.write_text("time,tension\n" + "\n".join(f"{a:.3f},{66.7 + np.sin(2 * np.pi * 5 * a):.4f}"
                                                  for a in t) + "\n")
    code, output = _run(["fife", "--log", str(log), "--column", "force", "--out",
                         str(tmp_path / "o")])
    assert code == 2 and "--column" in output and "tension" in output, output


def test_log_fundamental_reads_the_tone(tmp_path: Path) -> None:
    from webtension.cli.compare import log_fundamental

    log = tmp_path / "log.csv"
    t = np.arange(0, 10, 0.004)
    log.write_text("time,tension\n" + "\n".join(
        f"{a:.4f},{66.7 + 2 * np.sin(2 * np.pi * 6.3 * a):.5f}" for a in t) + "\n")
    assert abs(log_fundamental(log, "tension") - 6.3) < 0.05


def test_a_line_without_an_active_dancer_exits_2(tmp_path: Path) -> None:
    from webtension.errors import ParameterError
    from webtension.experiments.compare_line import line_priors
    from webtension.experiments.simtools import load

    line = load("fife")
    import dataclasses

    with pytest.raises(ParameterError, match="active dancer"):
        line_priors(dataclasses.replace(line, control=None))


@pytest.mark.slow
def test_a_small_comparison_writes_its_files(tmp_path: Path) -> None:
    code, output = _run(["fife", "--quick", "--samples", "2", "--out", str(tmp_path)])
    assert code == 0, output
    summary = json.loads((tmp_path / "summary.json").read_text())
    rec = summary["recommendation"]
    assert rec["dancer"] in ("active", "passive", "depends on unknowns")
    assert rec["controller"] in ("pi", "imc", "stc") and "Recommendation" in rec["text"]
    row = summary["conclusions"][0]
    assert row["verdict"] in ("holds", "does not hold", "depends on unknowns", "untestable")
    assert row["indicative"] is True and row["n_samples"] == 2
    assert (tmp_path / "samples.csv").exists() and (tmp_path / "report.html").exists()
