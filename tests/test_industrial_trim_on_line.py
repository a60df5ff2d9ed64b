"""The dancer-position trim (Kang et al. 2011 "hybrid" dancer) in the nonlinear line simulator.

A variant of the built-in Fife line whose dancer is passive, loaded by an air cylinder set for
less than the line's tension: the web strain in the dancer's spans then differs from the
line's, mass balance needs a speed difference between the nips, and the dancer drifts. The
industrial fix is to trim the adjacent pull nip's speed from the dancer position
(``[control] actuator = "pull"``, ``dancer = "dancer"``).
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from webtension.control.dancer_control import DancerPositionTrim
from webtension.errors import ParameterError
from webtension.sim import SimOptions, load_line, simulate
from webtension.sim.line import builtin_line_path
from webtension.sim.schema import parse_line


def _trim_line(tension_fraction: float, dancer: str = "dancer") -> str:
    text = builtin_line_path("fife").read_text(encoding="utf-8")
    start = text.index('[element.actuator]\ntype = "electro-hydraulic"')
    end = text.index('[[element]]\nname = "r11"')
    pressure = tension_fraction * 2 * 66.7 / (math.pi * 0.0584**2 / 4)
    passive = f'bore = "5.84 cm"\npressure = "{pressure:.6g} Pa"\ncylinders = 1\n\n'
    text = text[:start] + passive + text[end:]
    return text.replace('[control]\nsensor = "lc_dancer"\nactuator = "dancer"',
                        f'[control]\nsensor = "lc_dancer"\nactuator = "pull"\ndancer = "{dancer}"')


def _final_position(line_text: str, controller: DancerPositionTrim | None) -> tuple[float, list]:
    line = parse_line(line_text, filename="trim.toml")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = simulate(line, controller, duration=8.0,
                          options=SimOptions(on_divergence="warn"))
    position = result.to_pandas(columns="csv")["dancer.position_m"].to_numpy()
    return float(position[-1]), list(result.events)


def test_trim_holds_the_dancer_that_drifts_without_it() -> None:
    text = _trim_line(0.8)
    drift, events = _final_position(text, None)
    assert abs(drift) > 2e-3  # the untrimmed dancer walks away
    trim = DancerPositionTrim(kp=2.0, ki=2.0, kd=0.0, sample_period=1e-3, direction=-1,
                              trim_limit=0.1)
    held, events = _final_position(text, trim)
    assert abs(held) < abs(drift) / 20
    assert not [e for e in events if e.kind == "end_stop"]


def test_wrong_trim_direction_runs_to_the_end_stop() -> None:
    trim = DancerPositionTrim(kp=2.0, ki=2.0, kd=0.0, sample_period=1e-3, direction=+1,
                              trim_limit=0.1)
    _, events = _final_position(_trim_line(0.8), trim)
    assert any(e.kind == "end_stop" and e.element == "dancer" for e in events)


def test_control_dancer_must_name_a_dancer() -> None:
    with pytest.raises(ParameterError, match=r"trim.toml:\d+ \[control\] dancer"):
        parse_line(_trim_line(0.8, dancer="r11"), filename="trim.toml")


def test_builtin_lines_have_no_separate_trim_dancer() -> None:
    assert load_line("fife").control is not None
    assert load_line("fife").control.dancer is None  # type: ignore[union-attr]
    assert np.isfinite(load_line("osu").control.reference)  # type: ignore[union-attr]
