"""Span lengths watched at run time (issue 11 item 6): a span at or below the minimum length
stops the run as diverged, with an event naming the span and the time.

The line: the OSU line's passive dancer with no stroke ends (the load-time guard checks it at
its initial position only), no spring, and a constant load of -200 N that drives its roller
towards its neighbours: span4 (1.0 m) closes in about 0.35 s. Before the watch the run went on
to 0.39 s with span4 at -0.14 m in the records and ended as "tension above the runaway limit".
"""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import numpy as np
import pytest

from fuzzing import run_case
from webtension.errors import SimulationDivergedError
from webtension.sim import SimOptions, builtin_line_path, simulate
from webtension.sim.guards import MIN_SPAN_LENGTH_M
from webtension.sim.loading import load_line


def closing_line_text() -> str:
    """The OSU line with a passive dancer that pulls span4 shut (see the module doc)."""
    text = builtin_line_path("osu").read_text(encoding="utf-8")
    text = text.replace('stroke = "4.57 cm"           # Bellofram stroke (paper)\n', "", 1)
    text = text.replace('stiffness = "400 N/m"\n', "", 1)
    text, n = re.subn(r'bore = "5.84 cm".*\npressure = .*\ncylinders = 1\n',
                      'load = "-200 N"\n', text, count=1)
    assert n == 1
    return text


@pytest.fixture
def closing_line(tmp_path: Path) -> Path:
    path = tmp_path / "closing.toml"
    path.write_text(closing_line_text(), encoding="utf-8")
    return path


def test_a_closing_span_stops_the_run_naming_the_span_and_time(closing_line: Path) -> None:
    line = load_line(closing_line)  # passes the load-time guard: no stroke end to check
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = simulate(line, duration=1.0, options=SimOptions(on_divergence="warn"))
    event = result.diverged
    assert event is not None and event.kind == "short_span", event
    assert event.element == "span4" and 0.3 < event.time < 0.39, event
    assert "span length" in event.message and f"{MIN_SPAN_LENGTH_M:g} m" in event.message
    assert any("span4" in str(w.message) and "truncated" in str(w.message) for w in caught)
    # The records stop before the span closed: every recorded length is still positive.
    lengths = np.asarray(result["span4.length_m"])
    assert lengths.size and (lengths > MIN_SPAN_LENGTH_M).all()
    assert np.isfinite(result.to_pandas().to_numpy(dtype=float)).all()
    assert result.simulated_time == pytest.approx(event.time)
    assert result.time[-1] < event.time


def test_raise_mode_raises_naming_the_span(closing_line: Path) -> None:
    with pytest.raises(SimulationDivergedError) as excinfo:
        simulate(load_line(closing_line), duration=1.0,
                 options=SimOptions(on_divergence="raise"))
    assert excinfo.value.element == "span4" and 0.3 < excinfo.value.time < 0.39


def test_without_recorded_lengths_the_chunk_end_state_is_watched(closing_line: Path) -> None:
    # Only a tension recorded: the watch computes the lengths from the dancer positions.
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = simulate(load_line(closing_line), duration=0.5,
                          options=SimOptions(on_divergence="warn",
                                             signals=("span1.tension_N",)))
    # The loop stops on the runaway tension the closed span causes (0.39 s); the watch names
    # the cause, at that time (it sees the state, not the records, of the chunk).
    event = result.diverged
    assert event is not None and event.kind == "short_span", event
    assert event.element == "span4" and 0.3 < event.time <= 0.5, event


def test_the_cli_exits_1_with_the_event(closing_line: Path) -> None:
    outcome = run_case(["simulate", str(closing_line), "--duration", "1"])
    assert outcome.code == 1, (outcome.code, outcome.err)
    assert re.search(r"diverged: t = 0\.3\d* s, span4: span length", outcome.out), outcome.out


def test_an_ordinary_run_is_not_stopped() -> None:
    result = simulate(load_line("osu"), duration=0.5)
    assert result.diverged is None and result.simulated_time == pytest.approx(0.5)
