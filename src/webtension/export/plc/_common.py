"""Pieces every exported controller shares: signals, status bits and the safeguards.

The Structured Text here is the transcription of :mod:`webtension.control.robust` (and of the
status word of :mod:`webtension.control.base`): dropout and stale-sample detection, rate and
output limits, the divergence detector, the status word. Each exported block pastes the
fragments it needs, in the order its kernel calls the helpers, so a block's statements follow
its kernel line by line.
"""

from __future__ import annotations

import math

from webtension.control.base import FLAG_DROPOUT, FLAG_SATURATED, FLAG_UNSTABLE
from webtension.export.plc._model import Var, real_literal

__all__ = ["FLAG_CONSTANTS", "SAFEGUARD_INTERNALS", "accept", "enable_input",
           "finish", "hold", "limit", "safeguard_inputs", "track", "watch"]

#: Status bits as ST constants (same values as ``webtension.control.base.FLAG_*``).
FLAG_CONSTANTS = (
    Var("FLAG_DROPOUT", "WORD", "status bit: measurement NaN/stale, command held",
        f"16#{FLAG_DROPOUT:04X}"),
    Var("FLAG_SATURATED", "WORD", "status bit: command clipped at a limit",
        f"16#{FLAG_SATURATED:04X}"),
    Var("FLAG_UNSTABLE", "WORD", "status bit: divergence detected (latched)",
        f"16#{FLAG_UNSTABLE:04X}"),
    Var("MAX_VALUE", "LREAL", "largest finite value: stands for 'unlimited'",
        real_literal(math.inf)),
)

STATUS_OUTPUT = Var("Status", "WORD", "status word: 1 dropout, 2 saturated, 4 unstable "
                    "(as the kernel's state[0])")


def enable_input() -> Var:
    """The ``Enable`` input (bumpless switch-on)."""
    return Var("Enable", "BOOL", "TRUE: controller on; FALSE: Command = Feedforward and the "
               "memory tracks, so switching on is bumpless")


def safeguard_inputs(common: list[float], unit: str) -> tuple[Var, ...]:
    """Parameter inputs of the common safeguards, with the kernel's values as defaults.

    Parameters
    ----------
    common : list of float
        The kernel's common parameter block (``Safeguards.common_params``).
    unit : str
        Unit of the command, for the comments.
    """
    (ts, u_min, u_max, rate, stale, window, ratio, windows, floor, error_limit,
     stale_tolerance) = common[:11]
    return (
        Var("SamplePeriod", "LREAL", "T_s, s: the block must be called every T_s",
            real_literal(ts)),
        Var("OutputMin", "LREAL", f"lower command limit, {unit}", real_literal(u_min)),
        Var("OutputMax", "LREAL", f"upper command limit, {unit}", real_literal(u_max)),
        Var("RateLimit", "LREAL", f"largest command change, {unit}/s (MAX_VALUE: none)",
            real_literal(rate)),
        Var("StaleSamples", "DINT", "this many repeats of one measurement = dropout (0: off)",
            str(int(stale))),
        Var("StaleTolerance", "LREAL", "a sample within this of the run's first value is a "
            "repeat (measurement units; 0: exact)", real_literal(stale_tolerance)),
        Var("DivergenceSamples", "DINT", "samples per divergence window (window / T_s)",
            str(int(window))),
        Var("DivergenceRatio", "LREAL", "growth of the error mean square per window that "
            "counts as growth", real_literal(ratio)),
        Var("DivergenceWindows", "DINT", "growing windows in a row that flag FLAG_UNSTABLE",
            str(int(windows))),
        Var("DivergenceFloor", "LREAL", "mean squares below this never count as growth, N^2",
            real_literal(floor)),
        Var("ErrorLimit", "LREAL", "|error| above this flags FLAG_UNSTABLE at once, N",
            real_literal(error_limit)),
    )


SAFEGUARD_INTERNALS = (
    Var("LastMeasurement", "LREAL", "first measurement of the current run (stale detection)"),
    Var("Repeats", "DINT", "repeats of the same measurement"),
    Var("WindowSum", "LREAL", "sum of error^2 in the current divergence window, N^2"),
    Var("WindowCount", "DINT", "samples in the current divergence window"),
    Var("PreviousMeanSquare", "LREAL", "error mean square of the previous window, N^2"),
    Var("Growth", "DINT", "growing windows in a row"),
    Var("Latch", "BOOL", "divergence seen: FLAG_UNSTABLE until the block is re-initialised"),
    Var("Usable", "BOOL", "this sample's measurement is finite and not stale"),
    Var("Raw", "LREAL", "unlimited command"),
    Var("Limited", "LREAL", "command after the rate and output limits"),
    Var("RateStep", "LREAL", "RateLimit * SamplePeriod"),
    Var("MeanSquare", "LREAL", "error mean square of the window just closed, N^2"),
)


def accept(measured: str) -> str:
    """Dropout and stale-sample test of ``measured`` (``accept_measurement``).

    Parameters
    ----------
    measured : str
        Name of the measured input.
    """
    return f"""
(* Dropout: a NaN or infinite measurement is not usable (ABS(x) <= MAX_VALUE is FALSE for
   NaN and +-inf); with StaleSamples > 0 a value that stays within StaleTolerance of the
   first value of its run (LastMeasurement) for that many samples is not either. *)
Usable := ABS({measured}) <= MAX_VALUE;
IF Usable THEN
    IF StaleSamples > 0 THEN
        IF ABS({measured} - LastMeasurement) <= StaleTolerance THEN
            Repeats := Repeats + 1;
        ELSE
            Repeats := 0;
            LastMeasurement := {measured};
        END_IF;
        IF Repeats >= StaleSamples THEN
            Usable := FALSE;
        END_IF;
    ELSE
        LastMeasurement := {measured};
    END_IF;
END_IF;
"""


def hold() -> str:
    """Hold the last command and flag the dropout, then leave (``hold_command``)."""
    return """
    Status := FLAG_DROPOUT;
    IF Latch THEN
        Status := Status OR FLAG_UNSTABLE;
    END_IF;
    RETURN; (* Command keeps the last applied value *)
"""


def track() -> str:
    """Before switch-on: output the feedforward (``track_feedforward``), then leave."""
    return """
    Status := 0;
    IF Latch THEN
        Status := Status OR FLAG_UNSTABLE;
    END_IF;
    Command := Feedforward;
    RETURN;
"""


def watch() -> str:
    """Divergence detector on ``Error`` (``watch_divergence``)."""
    return """
(* Divergence: |Error| not finite or above ErrorLimit, or the error mean square growing by
   more than DivergenceRatio for DivergenceWindows windows in a row, latches FLAG_UNSTABLE. *)
IF NOT (ABS(Error) <= MAX_VALUE) OR ABS(Error) > ErrorLimit THEN
    Latch := TRUE;
ELSE
    WindowSum := WindowSum + Error * Error;
    WindowCount := WindowCount + 1;
    IF WindowCount >= DivergenceSamples THEN
        MeanSquare := WindowSum / DINT_TO_LREAL(WindowCount);
        IF MeanSquare > DivergenceFloor AND MeanSquare > DivergenceRatio * PreviousMeanSquare THEN
            Growth := Growth + 1;
        ELSE
            Growth := 0;
        END_IF;
        IF Growth >= DivergenceWindows THEN
            Latch := TRUE;
        END_IF;
        PreviousMeanSquare := MeanSquare;
        WindowSum := 0.0;
        WindowCount := 0;
    END_IF;
END_IF;
"""


def limit(source: str = "Raw") -> str:
    """Rate limit, then clip ``source`` into ``Limited`` (``limit_command``).

    Parameters
    ----------
    source : str
        The ST expression to limit (default the unlimited command ``Raw``).
    """
    return f"""
(* Rate limit against the last applied command, then the output limits. *)
Limited := {source};
IF RateLimit < MAX_VALUE THEN
    RateStep := RateLimit * SamplePeriod;
    IF Limited > Command + RateStep THEN
        Limited := Command + RateStep;
    ELSIF Limited < Command - RateStep THEN
        Limited := Command - RateStep;
    END_IF;
END_IF;
IF Limited > OutputMax THEN
    Limited := OutputMax;
ELSIF Limited < OutputMin THEN
    Limited := OutputMin;
END_IF;
"""


def finish() -> str:
    """Apply ``Limited`` and set the status word (``finish_sample``)."""
    return """
Status := 0;
IF Limited <> Raw THEN
    Status := Status OR FLAG_SATURATED;
END_IF;
IF Latch THEN
    Status := Status OR FLAG_UNSTABLE;
END_IF;
Command := Limited;
"""


def unstable_hold() -> str:
    """A non-finite internal value: latch FLAG_UNSTABLE and hold (``mark_unstable``)."""
    return """
    Latch := TRUE;""" + hold()
