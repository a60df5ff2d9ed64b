"""Every quantity a user types is parsed, never evaluated, never misread (issue 21 item 4).

One parser (:func:`webtension.units.parse_number` and :func:`webtension.units.unit_terms`)
reads CLI options, ``--param`` values, line and sweep TOML values and the page's fields. Here:
its table of readings; then every quantity option of every command gets ``9**9**9``, a
3 000-term unit chain, deep parentheses, ``1_5`` and ``1,500`` (exit 2, one line naming the
option, in well under the time limit) and ``1,5`` / ``1,5 cm`` (the same result as ``1.5`` /
``1.5 cm``, or exit 2 for both). The many cases run in one subprocess (tests/cli_batch.py);
one option per command also goes through the installed console script.
"""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

from cli_batch import run_batch
from fuzz_cli_cases import COMMANDS
from test_exit_codes import env, script
from webtension.errors import ParameterError
from webtension.units import parse_number, to_si

HERE = Path(__file__).parent

CHAIN = "1 " + "m/" * 3000 + "m"
PARENS = "(" * 500 + "1" + ")" * 500
REFUSED = ["9**9**9", CHAIN, PARENS, "1_5", "1,500", "2*3", "1e5**2", "0x10", "(1)"]
COMMA_PAIRS = [("1,5", "1.5"), ("1,5 cm", "1.5 cm")]

#: Options of the fuzz tables that are not a quantity (names, choices, lists, integers).
NOT_QUANTITY = {"--model", "--line", "--controller", "--lock", "--format", "--signals",
                "--param", "--speed-profile", "--preset", "--band", "--seed", "--record-every",
                "--cylinders", "--actuator-order"}
#: Commands that take seconds per run: their comma pairs are checked on two options only
#: (design active on none: one design takes 20 s; its options are read by the same parser).
SLOW = {"analyze loop", "simulate", "design passive", "design active", "reproduce"}


@pytest.mark.parametrize(("text", "expected"), [
    ("1.5", (1.5, "")), ("1,5", (1.5, "")), (" 1,5 cm ", (1.5, "cm")), ("0,250", (0.25, "")),
    ("-2,5e-3 m", (-2.5e-3, "m")), ("1,5cm", (1.5, "cm")), ("56 fpm", (56.0, "fpm")),
    (".5", (0.5, "")), (",5", (0.5, "")), ("3 N*s/m", (3.0, "N*s/m")),
])
def test_numbers_are_read_as_typed(text: str, expected: tuple[float, str]) -> None:
    assert parse_number(text, "x") == expected


@pytest.mark.parametrize("text", [*REFUSED, "inf", "nan", "", " ", "1e400", "1,2,3", "1.234,5",
                                  "1,234.5", "1 500", "--1", "1..5", "1e99999"])
def test_anything_else_is_refused_naming_the_field(text: str) -> None:
    with pytest.raises(ParameterError, match="^--bore = "):
        to_si(text, "length", "--bore")


@pytest.mark.parametrize("text", ["1,500", "12,345", "1,234.5", "1.234,5"])
def test_a_comma_that_may_group_thousands_asks_for_a_decimal_point(text: str) -> None:
    with pytest.raises(ParameterError, match="use a decimal point"):
        to_si(text, "length", "L1")


@pytest.mark.parametrize(("text", "metres"), [
    ("1,5 cm", 0.015), ("2 mil", 5.08e-05), ("1 yard", 0.9144), ("36 in", 0.9144),
    ("1,5 km", 1500.0), ("3 ft", 0.9144),
])
def test_units_convert(text: str, metres: float) -> None:
    assert to_si(text, "length", "L1") == pytest.approx(metres)


@pytest.mark.parametrize(("text", "unit", "value"), [
    ("2e-12 m^3/(s*Pa)", "m**3/(s*Pa)", 2e-12), ("160 1/m", "1/m", 160.0),
    ("3 1/(m*s)", "1/(m*s)", 3.0), ("1390 kg/m^3", "kg/m**3", 1390.0),
])
def test_the_builtin_lines_unit_spellings_still_convert(text: str, unit: str,
                                                        value: float) -> None:
    from webtension.units import convert

    assert convert(text, unit) == pytest.approx(value)


@pytest.mark.parametrize("unit", ["m/" * 6 + "m", "((m))", "m/(s*(kg))", "m**99", "m^1.5",
                                  "m**(9**9)", "__import__", "m m m m m m m"])
def test_unit_chains_nesting_and_powers_are_bounded(unit: str) -> None:
    with pytest.raises(ParameterError, match="L1"):
        to_si(f"1 {unit}", "length", "L1")


def _log(folder: Path) -> Path:
    t = np.arange(0, 20, 0.01)
    path = folder / "log.csv"
    rows = [f"{a:.4f},{36.5 + np.sin(2 * np.pi * 0.74 * a):.6f}" for a in t]
    path.write_text("time,tension\n" + "\n".join(rows) + "\n", encoding="utf-8")
    return path


def _table(log: Path) -> dict[str, tuple[list[str], list[str]]]:
    """Command -> (base arguments, its quantity options)."""
    table = {name: (base, [o for o in options if o not in NOT_QUANTITY])
             for name, (base, options) in COMMANDS.items() if name != "reproduce"}
    table["fft"] = (["fft", str(log), "--column", "tension", "--fs", "100"],
                    ["--fs", "--switch-on", "--settle", "--fundamental", "--fmin", "--fmax"])
    table["design identify"] = (["design", "identify", str(log), "--time-column", "time",
                                 "--excitation", "tension", "--position", "tension",
                                 "--L1", "1", "--L2", "1"], ["--L1", "--L2"])
    table["export plc"] = (["export", "plc", "--controller", "pi", "--out", "plc"],
                           ["--sample-period"])
    return table


def _set(base: list[str], option: str, value: str) -> list[str]:
    argv = list(base)
    if option in argv:
        i = argv.index(option)
        del argv[i:i + 2]
    return [*argv, option, value]


def _batch(cases: list[list[str]], folder: Path) -> list[dict[str, object]]:
    return run_batch(cases, folder, timeout=1500)


def _untimed(out: object) -> str:
    """Output without the wall-clock figures (``simulated in 0.0056 s (268x real time)``)."""
    return re.sub(r"in [\d.e+-]+ s \([^)]*\)", "in - s", str(out))


def _refused_in_one_line(result: dict[str, object], option: str) -> None:
    err = str(result["err"])
    assert result["code"] == 2 and not result["problems"], (result["argv"], result)
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and option.lstrip("-").lower() in lines[0].lower(), lines


def test_every_quantity_option_refuses_expressions_and_reads_commas(tmp_path: Path) -> None:
    table = _table(_log(tmp_path))
    refused: list[tuple[list[str], str]] = []
    pairs: list[tuple[list[str], list[str]]] = []
    for command, (base, options) in sorted(table.items()):
        for k, option in enumerate(options):
            refused += [(_set(base, option, value), option) for value in REFUSED]
            if command != "design active" and (command not in SLOW or k < 2):
                pairs += [(_set(base, option, comma), _set(base, option, dot))
                          for comma, dot in COMMA_PAIRS]
    cases = [argv for argv, _ in refused] + [argv for pair in pairs for argv in pair]
    results = _batch(cases, tmp_path)
    for (_argv, option), result in zip(refused, results, strict=False):
        _refused_in_one_line(result, option)
    paired = results[len(refused):]
    for k, (comma, dot) in enumerate(pairs):
        a, b = paired[2 * k], paired[2 * k + 1]
        assert not a["problems"] and not b["problems"], (comma, a, b)
        assert a["code"] == b["code"], (comma, a["err"], b["err"])
        if a["code"] == 0:
            assert _untimed(a["out"]) == _untimed(b["out"]), (comma, dot)
    assert len(refused) >= 500 and len(pairs) >= 80


@pytest.mark.parametrize("command", ["analyze passive", "design loading", "simulate", "fft",
                                     "design identify", "export plc"])
def test_the_console_script_refuses_an_expression_and_reads_a_comma(command: str,
                                                                     tmp_path: Path) -> None:
    base, options = _table(_log(tmp_path))[command]
    option = options[0]
    runs = {value: subprocess.run([*script(), *_set(base, option, value)], capture_output=True,
                                  text=True, env=env(), cwd=tmp_path, timeout=300)
            for value in ("9**9**9", CHAIN)}
    for value, done in runs.items():
        lines = done.stderr.strip().splitlines()
        assert done.returncode == 2 and len(lines) == 1, (value[:20], done.stderr[-500:])
        assert option.lstrip("-").lower() in lines[0].lower()
    if command not in SLOW:
        comma, dot = (subprocess.run([*script(), *_set(base, option, v)], capture_output=True,
                                     text=True, env=env(), cwd=tmp_path, timeout=300)
                      for v in ("1,5", "1.5"))
        assert (comma.returncode, _untimed(comma.stdout)) == (dot.returncode,
                                                              _untimed(dot.stdout))
