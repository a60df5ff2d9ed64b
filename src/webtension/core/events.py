"""The kinds of event a simulation reports, and what each means in words.

A :class:`webtension.sim.SimEvent` names its kind with an :class:`EventKind`; :data:`MESSAGES`
says what it means (as scipy's ``solve_ivp`` keeps a table of its status messages), and
:data:`VERDICTS` how the working-loop check (:mod:`webtension.analysis.working_loop`) words it.
``EventKind`` is a :class:`enum.StrEnum`: ``EventKind.SLACK == "slack"``, so events compare,
print and serialise (JSON, CSV) as the strings they always were.

The compiled loop keeps integer status codes (``webtension.sim.loop.ST_*``: numba has no
enums in its kernels); the engine turns them into events at the Python edge.

Examples
--------
>>> EventKind("end_stop") is EventKind.END_STOP, EventKind.SLACK == "slack"
(True, True)
>>> MESSAGES[EventKind.SHORT_SPAN]
'a span at or below its minimum length (the dancers moved its rollers together)'
"""

from __future__ import annotations

from enum import StrEnum

__all__ = ["FATAL", "MESSAGES", "SCHEDULED", "VERDICTS", "EventKind"]


class EventKind(StrEnum):
    """What happened (the ``kind`` of a :class:`webtension.sim.SimEvent`)."""

    #: A span's tension reached zero (the web went slack); the run goes on.
    SLACK = "slack"
    #: A dancer reached an end stop of its stroke; the run goes on.
    END_STOP = "end_stop"
    #: A state or the controller's command stopped being finite; the run stops.
    NAN = "nan"
    #: A span's tension passed the line's runaway limit; the run stops.
    RUNAWAY_TENSION = "runaway_tension"
    #: A span got at or below its minimum length; the run stops.
    SHORT_SPAN = "short_span"
    #: The web slipped on a roller (its capstan limit was reached); the run goes on.
    SLIP = "slip"
    #: A splice was made at the unwind (a line-file ``[[event]]``); the run goes on.
    SPLICE = "splice"
    #: A splice's front entered a span; the run goes on.
    SPLICE_ARRIVAL = "splice_arrival"


#: Kind -> what it means, in one line (without the element and time the event names).
MESSAGES: dict[EventKind, str] = {
    EventKind.SLACK: "web slack (tension 0)",
    EventKind.END_STOP: "dancer on its end stop",
    EventKind.NAN: "not finite (a state or the controller's command)",
    EventKind.RUNAWAY_TENSION: "tension above the runaway limit",
    EventKind.SHORT_SPAN: "a span at or below its minimum length (the dancers moved its "
                          "rollers together)",
    EventKind.SLIP: "web slipping on the roller (capstan limit reached)",
    EventKind.SPLICE: "splice at the unwind (a new web from here on)",
    EventKind.SPLICE_ARRIVAL: "the splice's front entered the span",
}

#: Kind -> how the working-loop check words it after the element's name.
VERDICTS: dict[EventKind, str] = {
    EventKind.SLACK: "slack",
    EventKind.END_STOP: "on its end stop",
    EventKind.NAN: "diverged (not finite)",
    EventKind.RUNAWAY_TENSION: "diverged (runaway tension)",
    EventKind.SHORT_SPAN: "diverged (span too short)",
    EventKind.SLIP: "slipping",
    EventKind.SPLICE: "spliced",
    EventKind.SPLICE_ARRIVAL: "reached by the splice",
}

#: Kinds that stop the run (the simulator truncates its result there).
FATAL = frozenset({EventKind.NAN, EventKind.RUNAWAY_TENSION, EventKind.SHORT_SPAN})

#: Kinds the line file asked for (a splice and its front): reported, never a warning, a
#: strict failure or a reason for the working-loop check to call a loop broken.
SCHEDULED = frozenset({EventKind.SPLICE, EventKind.SPLICE_ARRIVAL})
