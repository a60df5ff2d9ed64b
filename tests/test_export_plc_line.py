"""Exported blocks closing the loop on the nonlinear line simulator, against the kernels."""

from __future__ import annotations

import math

import numpy as np

from webtension.export.plc import make_exported
from webtension.export.plc.verify import compare_on_line
from webtension.sim import load_line
from webtension.sim.line import builtin_line_path
from webtension.sim.schema import parse_line


def test_imc_block_on_the_osu_line_equals_the_kernel_in_the_simulator() -> None:
    obj = make_exported("imc", {"kp": 0.002, "kimc": 0.002, "frequency": 0.747,
                                "output_min": -0.05, "output_max": 0.05}, sample_period=0.001)
    report = compare_on_line(load_line("osu"), obj, duration=2.0, switch_on=0.5)
    print(f"{report.block} on osu: {report.samples} samples, max |command diff| = "
          f"{report.max_command_difference:.3g} m/s, max |tension diff| = "
          f"{report.max_tension_difference:.3g} N")
    assert report.max_command_difference <= 1e-9
    assert report.max_tension_difference <= 1e-6
    assert report.status_mismatches == 0
    after = report.time > 0.5 + 1e-3
    assert np.all(report.command[~after][:-1] == 0.0)  # tracking: the feedforward (0)
    assert np.max(np.abs(report.command[after])) > 1e-4  # the loop acts


def _trim_line() -> str:
    """Fife with a passive dancer under-loaded by its cylinder: the pull nip trims (see
    tests/test_industrial_trim_on_line.py)."""
    text = builtin_line_path("fife").read_text(encoding="utf-8")
    start = text.index('[element.actuator]\ntype = "electro-hydraulic"')
    end = text.index('[[element]]\nname = "r11"')
    pressure = 0.8 * 2 * 66.7 / (math.pi * 0.0584**2 / 4)
    passive = f'bore = "5.84 cm"\npressure = "{pressure:.6g} Pa"\ncylinders = 1\n\n'
    text = text[:start] + passive + text[end:]
    return text.replace('[control]\nsensor = "lc_dancer"\nactuator = "dancer"',
                        '[control]\nsensor = "lc_dancer"\nactuator = "pull"\ndancer = "dancer"')


def test_dancer_trim_block_on_a_line_equals_the_kernel_in_the_simulator() -> None:
    line = parse_line(_trim_line(), filename="trim.toml")
    obj = make_exported("dancer-trim", {"kp": 2.0, "ki": 2.0, "kd": 0.0, "direction": -1,
                                        "trim_limit": 0.1}, sample_period=0.001)
    report = compare_on_line(line, obj, duration=1.0)
    print(f"{report.block} on the trim line: max |command diff| = "
          f"{report.max_command_difference:.3g} m/s, max |tension diff| = "
          f"{report.max_tension_difference:.3g} N")
    assert report.max_command_difference <= 1e-9
    assert report.max_tension_difference <= 1e-6
    assert report.status_mismatches == 0
    assert np.max(np.abs(report.command)) > 1e-5
