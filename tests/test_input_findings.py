"""The findings of issue 21 item 3, each answered: exit 2 naming the option, exit 1 for a
computation that fails, never a wrong success. Through the CLI's ``run`` in process (fast);
tests/test_quantity_input.py and tests/test_environment_cli.py go through the console script.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
from pathlib import Path
from typing import Any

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


def _sine_log(folder: Path) -> Path:
    t = np.arange(0, 20, 0.01)
    path = folder / "sine.csv"
    path.write_text("t,y\n" + "\n".join(f"{a:.2f},{36.5 + np.sin(2 * np.pi * 0.74 * a):.6f}"
                                        for a in t), encoding="utf-8")
    return path


SIM = ["simulate", "osu", "--duration", "0.05", "--no-progress"]


@pytest.mark.parametrize(("argv", "option"), [
    ([*SIM, "--speed-profile", "-1:1"], "--speed-profile"),
    ([*SIM, "--speed-profile", "0:1,1e300:2"], "--speed-profile"),
    ([*SIM, "--speed-profile", "0:1e-300 m/s"], "--speed-profile"),
    ([*SIM, "--speed-profile", "0:1:2"], "--speed-profile"),
    ([*SIM, "--speed-profile", "0:1,0:2"], "--speed-profile"),
    ([*SIM, "--out", ""], "--out"),
    ([*SIM, "--out", "."], "--out"),
    ([*SIM, "--record-every", "1.0"], "--record-every"),
    ([*SIM, "--record-every", "1_0"], "--record-every"),
    ([*SIM, "--seed", "1e3"], "--seed"),
    (["analyze", "loop", "--freq", "1e-300"], "--freq"),
    (["reproduce", "--quick", "--seed", "18446744073709551616"], "--seed"),
    (["reproduce", "--quick", "--seed", "-1"], "--seed"),
    (["opcua", "serve", "osu", "--duration", "1e300"], "--duration"),
    (["opcua", "record", "opc.tcp://127.0.0.1:9/x", "--node", "a", "--duration", "1",
      "--out", "x.csv", "--security", "garbage"], "--security"),
    (["opcua", "record", "opc.tcp://127.0.0.1:9/x", "--node", "a", "--duration", "1e300",
      "--out", "x.csv"], "--duration"),
    (["design", "loading", "--bore", "5 cm", "--pressure", "4 bar", "--cylinders", "1.5"],
     "--cylinders"),
    (["analyze", "passive", "--mass", "1_5"], "--mass"),
    (["analyze", "passive", "--freq", "1,5,0"], "--freq"),
])
def test_meaningless_options_are_refused_naming_them(argv: list[str], option: str,
                                                     tmp_path: Path,
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    code, _, err = _cli(argv)
    assert code == 2, err
    _one_line(err, option)
    assert not list(tmp_path.iterdir())  # nothing written


@pytest.mark.parametrize(("extra", "option"), [
    (["--fmin", "-1"], "--fmin"), (["--fmin", "2", "--fmax", "1"], "--fmin"),
    (["--fundamental", "3", "--fmin", "0.5", "--fmax", "1"], "--fundamental"),
])
def test_fft_band_options_are_checked(tmp_path: Path, extra: list[str], option: str) -> None:
    code, _, err = _cli(["fft", str(_sine_log(tmp_path)), "--column", "y", "--fs", "100",
                         *extra])
    assert code == 2
    _one_line(err, option)


def test_a_decimal_comma_option_gives_the_decimal_point_result() -> None:
    a = _cli(["analyze", "passive", "--mass", "1,5", "--json"])
    b = _cli(["analyze", "passive", "--mass", "1.5", "--json"])
    c = _cli(["analyze", "passive", "--mass", "15", "--json"])
    assert a[0] == 0 and a[1] == b[1] != c[1]


def test_the_sweep_metric_may_not_be_empty(tmp_path: Path, monkeypatch:
                                           pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    spec = Path(__file__).parent.parent / "examples" / "sweep-passive.toml"
    code, _, err = _cli(["sweep", str(spec), "--metric", "", "--no-progress"])
    assert code == 2
    _one_line(err, "--metric")


def test_a_scheduler_where_nothing_answers_is_a_connection_error(tmp_path: Path) -> None:
    import socket

    with socket.socket() as probe:  # a port on loopback that nothing listens on
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    spec = Path(__file__).parent.parent / "examples" / "sweep-passive.toml"
    code, _, err = _cli(["sweep", str(spec), "--scheduler", f"tcp://127.0.0.1:{port}",
                         "--no-progress"])
    assert code == 2
    _one_line(err, "--scheduler", "running Dask scheduler")


def _osu(folder: Path, old: str, new: str) -> Path:
    from webtension.sim.line import builtin_line_path

    text = builtin_line_path("osu").read_text(encoding="utf-8")
    assert old in text
    path = folder / "line.toml"
    path.write_text(text.replace(old, new, 1), encoding="utf-8")
    return path


@pytest.mark.parametrize(("old", "new", "key"), [
    ("cylinders = 1", "cylinders = 1.5", "cylinders"),
    ("cylinders = 1", "cylinders = 1e9", "cylinders"),
    ('roller = "idlerA"', 'roller = "idlerB"', "roller"),
    ('bore = "5.84 cm"', 'bore = "9**9**9"', "bore"),
    ('bore = "5.84 cm"', 'bore = "5,84 cm,"', "bore"),
    ('bore = "5.84 cm"', 'bore = "5,840 cm"', "bore"),
])
def test_line_values_that_mean_nothing_are_refused_with_file_and_line(
        tmp_path: Path, old: str, new: str, key: str) -> None:
    path = _osu(tmp_path, old, new)
    code, _, err = _cli(["simulate", str(path), "--duration", "0.01", "--no-progress",
                         "--out", str(tmp_path / "out")])
    assert code == 2
    line = _one_line(err, key, "line.toml:")
    assert not (tmp_path / "out").exists(), line


def test_a_decimal_comma_in_a_line_value_is_a_decimal_point(tmp_path: Path) -> None:
    from webtension.sim import load_line

    comma = load_line(_osu(tmp_path, 'bore = "5.84 cm"', 'bore = "5,84 cm"'))
    assert comma == load_line("osu").__class__(**{**load_line("osu").__dict__,
                                                  "source": comma.source,
                                                  "path": comma.path})


def _rows(folder: Path, name: str, change: dict[int, str], *, delimiter: str = ",",
          comma: bool = False) -> Path:
    rows = []
    for i in range(2000):
        a = i / 100
        row = f"{a:.2f}{delimiter}{36.5 + np.sin(2 * np.pi * 0.74 * a):.5f}"
        rows.append(row.replace(".", ",") if comma else row)
    for i, text in change.items():
        rows[i] = text
    path = folder / name
    path.write_text(f"t{delimiter}y\n" + "\n".join(rows) + "\n", encoding="utf-8")
    return path


@pytest.mark.parametrize(("name", "change", "kw", "words"), [
    ("text.csv", {500: "5.00,abc"}, {}, ["y", ":502"]),
    ("inf.csv", {500: "inf,36.5"}, {}, ["t = inf", ":502"]),
    ("short.csv", {500: "5.00"}, {}, [":502"]),
    ("mixed.csv", {500: "5.00;36.5"}, {"delimiter": ";", "comma": True}, [":502", "mixed"]),
])
def test_a_log_with_a_bad_row_names_file_and_line(tmp_path: Path, name: str,
                                                  change: dict[int, str], kw: dict[str, Any],
                                                  words: list[str]) -> None:
    path = _rows(tmp_path, name, change, **kw)
    code, out, err = _cli(["fft", str(path), "--column", "y", "--time-column", "t"])
    assert code == 2 and out == ""
    _one_line(err, name, *words)


def test_a_decimal_comma_log_reads_as_its_decimal_point_twin(tmp_path: Path) -> None:
    comma = _rows(tmp_path, "comma.csv", {}, delimiter=";", comma=True)
    point = _rows(tmp_path, "point.csv", {}, delimiter=";")
    a = _cli(["fft", str(comma), "--column", "y", "--time-column", "t", "--json"])
    b = _cli(["fft", str(point), "--column", "y", "--time-column", "t", "--json"])
    assert a[0] == b[0] == 0
    assert json.loads(a[1])["harmonics"] == json.loads(b[1])["harmonics"]


def test_staging_folders_of_a_killed_run_are_removed_by_the_next(tmp_path: Path) -> None:
    import subprocess
    import sys

    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    stale = [tmp_path / f".out.new-{dead.pid}-k1ll", tmp_path / f".out.old-{dead.pid}-k1ll"]
    live = tmp_path / f".out.new-{os.getpid()}-live"  # this process: kept
    other = tmp_path / ".other.new-1-x"  # another output's: kept
    for folder in [*stale, live, other]:
        folder.mkdir()
        (folder / "result.csv").write_text("t\n", encoding="utf-8")
    code, _, err = _cli(["simulate", "osu", "--duration", "0.02", "--no-progress", "--format",
                         "csv", "--out", str(tmp_path / "out")])
    assert code == 0, err
    assert not any(f.exists() for f in stale) and live.exists() and other.exists()
    assert (tmp_path / "out" / "result.csv").exists()


EXAMPLE_SWEEP = Path(__file__).parent.parent / "examples" / "sweep-passive.toml"


@pytest.mark.parametrize(("old", "new", "key"), [
    ('"disturbance.frequency_hz" = 0.74', '"disturbance.frequency_hz" = 0.74\n'
     '"dancer.mass" = 3', "base.dancer.mass"),
    ("log = true", 'log = "yes"', "axes.dancer.spring.log"),
    ("[base]", '[controller]\nname = "pi"\nkp = 1e300\nki = 0.01\n\n[base]', "controller.kp"),
    ('"disturbance.frequency_hz" = 0.74', '"disturbance.frequency_hz" = "9**9**9"',
     "disturbance.frequency_hz"),
])
def test_sweep_specs_that_mean_nothing_are_refused(tmp_path: Path, old: str, new: str,
                                                   key: str) -> None:
    text = EXAMPLE_SWEEP.read_text(encoding="utf-8")
    assert old in text
    path = tmp_path / "spec.toml"
    path.write_text(text.replace(old, new, 1), encoding="utf-8")
    code, _, err = _cli(["sweep", str(path), "--no-progress", "--csv", str(tmp_path / "o.csv")])
    assert code == 2
    _one_line(err, key, "spec.toml")
    assert not (tmp_path / "o.csv").exists()


def test_a_decimal_comma_in_a_sweep_value_is_a_decimal_point(tmp_path: Path) -> None:
    from webtension.sweep.spec import load_spec

    text = EXAMPLE_SWEEP.read_text(encoding="utf-8")
    path = tmp_path / "spec.toml"
    path.write_text(text.replace('"disturbance.frequency_hz" = 0.74',
                                 '"disturbance.frequency_hz" = "0,74 Hz"'), encoding="utf-8")
    assert load_spec(path).base == load_spec(EXAMPLE_SWEEP).base


# ------------------------------------------------------------- sweep line files, gain ranges

@pytest.mark.parametrize("line", ["/dev/zero", "/dev/urandom", "fifo"])
def test_a_sweep_whose_line_file_is_a_device_or_fifo_is_refused(line: str,
                                                                 tmp_path: Path) -> None:
    # The line model loads the line file of the spec: never read whole, never waited on.
    if line == "fifo":
        os.mkfifo(tmp_path / "fifo")
        line = str(tmp_path / "fifo")
    spec = tmp_path / "zero.toml"
    spec.write_text(f'[sweep]\nmodel = "line"\nline = "{line}"\nduration = 10\n\n'
                    '[axes]\n"line.settings.speed" = [1.0, 1.5]\n', encoding="utf-8")
    code, _, err = _cli(["sweep", str(spec), "--csv", str(tmp_path / "out.csv"),
                         "--no-progress"])
    assert code == 2, err
    _one_line(err, "sweep.line", line, "zero.toml", "not a" if "dev" in line else "FIFO")
    assert not (tmp_path / "out.csv").exists()


@pytest.mark.parametrize(("value", "argv_extra"), [
    ("1e9", ["--param", "ki=1"]), ("-1", ["--param", "ki=1"]), ("1e300", [])])
def test_simulate_gains_outside_the_declared_range_are_refused(value: str,
                                                               argv_extra: list[str]) -> None:
    from webtension.control.registry import capabilities

    low, high = capabilities("pi").ranges["kp"]
    code, _, err = _cli(["simulate", "osu", "--duration", "0.05", "--no-progress",
                         "--controller", "pi", "--param", f"kp={value}", *argv_extra])
    assert code == 2, err
    _one_line(err, "--param kp", f"[{low:g}, {high:g}]")


def test_a_sweep_controller_gain_outside_its_range_names_the_key(tmp_path: Path) -> None:
    spec = tmp_path / "kp.toml"
    spec.write_text('[sweep]\nmodel = "active"\nduration = 2.0\nsettle_time = 1.0\n\n'
                    '[controller]\nname = "imc"\nkp = 0.5\nkimc = 1e9\nfrequency = 2.7\n\n'
                    '[axes]\n"section.speed" = [1.0, 1.5]\n', encoding="utf-8")
    code, _, err = _cli(["sweep", str(spec), "--csv", str(tmp_path / "kp.csv"),
                         "--no-progress"])
    assert code == 2, err
    from webtension.control.registry import capabilities

    low, high = capabilities("imc").ranges["kimc"]
    _one_line(err, "controller.kimc", "kp.toml", f"[{low:g}, {high:g}]")


def test_every_declared_range_is_enforced_by_make_controller() -> None:
    from webtension.control.registry import capabilities, controller_names, make_controller
    from webtension.errors import ParameterError

    checked = 0
    for name in controller_names():
        for option, (low, high) in capabilities(name).ranges.items():
            for bad in (high * 10 + 1.0, low - 1.0, float("nan")):
                with pytest.raises(ParameterError) as caught:
                    make_controller(name, **{option: bad}, sample_period=1e-3)
                assert caught.value.field == option, (name, option, caught.value)
                checked += 1
    assert checked >= 15  # pi, imc, industrial-pi, repetitive, harmonic-imc at least


@pytest.mark.parametrize(("option", "value"), [
    ("--scheduler", "tcp://127.0.0.1:1"), ("--scheduler", "garbage"), ("--seed", "-1"),
    ("--samples", "0"), ("--out", "/dev/null")])
def test_reproduce_refuses_bad_options_before_any_experiment(option: str, value: str,
                                                             monkeypatch: pytest.MonkeyPatch
                                                             ) -> None:
    # Checked before the experiments are imported: an unreachable scheduler was found only
    # after every experiment had run (minutes). The reproduction must not even start.
    import webtension.experiments.reproduce as repro

    def never(*_args: object, **_kwargs: object) -> None:
        raise AssertionError("the reproduction started")

    monkeypatch.setattr(repro, "reproduce", never)
    code, _, err = _cli(["reproduce", "--quick", option, value])
    assert code == 2, err
    _one_line(err, option)
