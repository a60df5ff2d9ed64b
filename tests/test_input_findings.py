"""The findings of issue 21 item 3, each answered: exit 2 naming the option, exit 1 for a
computation that fails, never a wrong success. Through the CLI's ``run`` in process (fast);
tests/test_quantity_input.py and tests/test_environment_cli.py go through the console script.
"""

from __future__ import annotations

import contextlib
import io
from pathlib import Path

import numpy as np
import pytest
from scipy import signal

from webtension.cli.main import run


def _cli(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = run(argv)
    return code, out.getvalue(), err.getvalue()


def _one_line(err: str, *words: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, lines
    for word in words:
        assert word.lower() in lines[0].lower(), (word, lines[0])
    return lines[0]


def _identify_log(folder: Path, *, flip: bool = False, noise_only: bool = False,
                  constant: bool = False) -> Path:
    fs, n = 400.0, 4000
    t = np.arange(n) / fs
    rng = np.random.default_rng(3)
    w = sum(np.sin(2 * np.pi * f * t + rng.uniform(0, 6)) for f in (1.1, 3.7, 6.9, 11.3))
    plant = signal.lti([-1.0], [2.0, 15.0, 4800.0])
    _, x, _ = signal.lsim(plant, w, t)
    e = 4000.0 * x + w
    if noise_only:
        x = rng.standard_normal(n) * 1e-4
    if constant:
        x = np.full(n, 0.01)
    rows = [f"{a:.6f},{(-b if flip else b):.9g},{c:.9g},{d:.9g}" for a, b, c, d in
            zip(t, w, x, e, strict=True)]
    path = folder / "ident.csv"
    path.write_text("time,force,position,tension\n" + "\n".join(rows) + "\n", encoding="utf-8")
    return path


def _identify(path: Path, *extra: str) -> list[str]:
    return ["design", "identify", str(path), "--time-column", "time", "--excitation", "force",
            "--position", "position", *extra]


@pytest.mark.parametrize("l1", ["1e300", "5 parsecs", "1e-300", "9**9**9"])
def test_identify_refuses_an_absurd_span_length(tmp_path: Path, l1: str) -> None:
    code, out, err = _cli(_identify(_identify_log(tmp_path), "--L1", l1, "--L2", "1"))
    assert code == 2 and out == ""
    _one_line(err, "--L1")


def test_identify_without_tension_prints_no_nan(tmp_path: Path) -> None:
    code, out, err = _cli(_identify(_identify_log(tmp_path), "--L1", "1", "--L2", "1"))
    assert code == 0, err
    assert "nan" not in out.lower() and "EA       not identified" in out


def test_identify_with_tension_gives_finite_intervals(tmp_path: Path) -> None:
    code, out, err = _cli(_identify(_identify_log(tmp_path), "--L1", "1", "--L2", "1",
                                    "--tension", "tension"))
    assert code == 0, err
    assert "nan" not in out.lower() and out.count("95 % CI") == 4


@pytest.mark.parametrize("case", ["flip", "noise_only"])
def test_identify_of_a_log_it_cannot_fit_is_no_result(tmp_path: Path, case: str) -> None:
    path = _identify_log(tmp_path, **{case: True})
    code, out, err = _cli(_identify(path, "--L1", "1", "--L2", "1", "--tension", "tension"))
    # Either a fit with finite intervals, or exit 1 with one line: never "CI nan .. nan".
    assert "nan" not in out.lower()
    if code != 0:
        assert code == 1
        _one_line(err, "identification failed")


def test_identify_of_a_constant_position_names_it(tmp_path: Path) -> None:
    code, _, err = _cli(_identify(_identify_log(tmp_path, constant=True), "--L1", "1",
                                  "--L2", "1"))
    assert code == 2
    _one_line(err, "position", "constant")


def test_design_active_that_misses_its_tolerance_exits_1(
        monkeypatch: pytest.MonkeyPatch) -> None:
    # The real miss (--tolerance 0.001 --line 2.7:1) searches for minutes; the same design
    # result with meets_tolerance False is what that search returns (design/active.py).
    import dataclasses

    import webtension.design.active as active

    real = active.design_active

    def missing(*args: object, **kwargs: object) -> object:
        return dataclasses.replace(real(*args, **kwargs), meets_tolerance=False)

    monkeypatch.setattr(active, "design_active", missing)
    code, out, err = _cli(["design", "active", "--tolerance", "1", "--line", "2.7:1"])
    assert code == 1 and "meets tolerance" not in out
    _one_line(err, "--tolerance")
