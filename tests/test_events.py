"""Event kinds are one enum with a message table (webtension.core.events), used by the engine,
the guards and the working-loop check; integer status codes stay inside the compiled loop."""

from __future__ import annotations

import json
import warnings

import pytest

from test_sim_engine import constant_step, kernel, slack_line
from webtension.analysis.working_loop import assess_loop
from webtension.core.events import FATAL, MESSAGES, VERDICTS, EventKind
from webtension.sim import parse_line, simulate
from webtension.sim.result import SimulationWarning


def test_every_kind_has_a_message_and_a_verdict() -> None:
    assert set(MESSAGES) == set(VERDICTS) == set(EventKind)
    assert FATAL < set(EventKind) and EventKind.SLACK not in FATAL
    assert all(m and m == m.strip() for m in MESSAGES.values())


def test_kinds_are_the_strings_they_were() -> None:
    assert [str(k) for k in EventKind] == ["slack", "end_stop", "nan", "runaway_tension",
                                           "short_span", "slip", "splice",
                                           "splice_arrival"]
    assert json.dumps({"kind": EventKind.END_STOP}) == '{"kind": "end_stop"}'
    assert f"{EventKind.NAN}" == "nan" and EventKind("short_span") is EventKind.SHORT_SPAN


def test_the_engine_reports_enum_kinds_and_the_check_words_them() -> None:
    line = parse_line(slack_line())
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SimulationWarning)
        result = simulate(line, kernel(constant_step, value=0.01), duration=0.5)
    slack = [e for e in result.events if e.kind == "slack"]
    assert slack and all(type(e.kind) is EventKind for e in result.events)
    # the working-loop check words an event the same from the engine and from a tuple
    from_engine = assess_loop(result, reference_N=40.0)
    from_tuple = assess_loop({"time_s": result.time, "s.tension_N": result["s.tension_N"]},
                             reference_N=40.0, events=[("s", "slack", slack[0].time)])
    assert not from_engine.working and not from_tuple.working
    said = [r for r in from_engine.events if VERDICTS[EventKind.SLACK] in r]
    assert said and said == [r for r in from_tuple.events if VERDICTS[EventKind.SLACK] in r]


@pytest.mark.parametrize("kind", list(EventKind))
def test_a_kind_by_its_string(kind: EventKind) -> None:
    assert EventKind(str(kind)) is kind and MESSAGES[EventKind(str(kind))] == MESSAGES[kind]
