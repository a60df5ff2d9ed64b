"""Function block of the plug-in repetitive controller (ring buffers of one period)."""

from __future__ import annotations

from typing import Any

from webtension.control.robust import N_COMMON_PARAMS
from webtension.export.plc._common import (
    FLAG_CONSTANTS,
    SAFEGUARD_INTERNALS,
    STATUS_OUTPUT,
    accept,
    enable_input,
    finish,
    hold,
    limit,
    safeguard_inputs,
    track,
    unstable_hold,
    watch,
)
from webtension.export.plc._model import FunctionBlock, Var, real_literal

__all__ = ["repetitive_block"]


def _array(values: Any) -> str:
    return "[" + ", ".join(real_literal(float(x)) for x in values) + "]"


def repetitive_block(ctrl: Any, unit: str = "m/s") -> FunctionBlock:
    """The repetitive controller on a velocity-form PI base.

    Parameters
    ----------
    ctrl : webtension.control.repetitive.RepetitiveController
        The controller whose kernel the block transcribes.
    unit : str
        Unit of the command.
    """
    p = [float(x) for x in ctrl.kernel().params]
    n, half = ctrl.period_samples, ctrl.q_taps.size // 2
    size = n + half + 1
    nb, na = ctrl.learning_b.size, ctrl.learning_a.size
    ring = f"ARRAY[0..{size - 1}] OF LREAL"
    inputs = (
        enable_input(),
        Var("Measurement", "LREAL", "measured tension (load cell), N; NaN on dropout"),
        Var("TensionReference", "LREAL",
            "reference tension, N (REFERENCE is a CODESYS/TwinCAT keyword)"),
        Var("Feedforward", "LREAL", f"feedforward added to the command, {unit}"),
        Var("Kp", "LREAL", f"base proportional gain, {unit} per N", real_literal(ctrl.kp)),
        Var("Ki", "LREAL", f"base integral gain, {unit} per N*s", real_literal(ctrl.ki)),
        Var("Gain", "LREAL", "learning gain k_r", real_literal(ctrl.gain)),
        Var("Lead", "DINT", f"phase lead m, samples (0..{n - 1 - max(half, 1)})",
            str(ctrl.lead)),
        Var("QTaps", f"ARRAY[0..{2 * half}] OF LREAL", "zero-phase robustness filter Q, taps "
            "q_-M..q_M (symmetric, sum 1)", _array(ctrl.q_taps)),
        Var("LearningB", f"ARRAY[0..{nb - 1}] OF LREAL", "learning filter L numerator b, "
            "powers of z^-1", _array(ctrl.learning_b)),
        Var("LearningA", f"ARRAY[0..{na - 1}] OF LREAL", "learning filter L denominator a "
            "(a[0] = 1), powers of z^-1", _array(ctrl.learning_a)),
        *safeguard_inputs(p[:N_COMMON_PARAMS], unit),
    )
    internals = (
        *SAFEGUARD_INTERNALS,
        Var("RingU", ring, f"learned output U_r of the last {size} samples, {unit}"),
        Var("RingE", ring, f"filtered error E_L of the last {size} samples, N"),
        Var("HistIn", f"ARRAY[0..{nb - 1}] OF LREAL", "E(k), E(k-1), ... of the learning "
            "filter, N"),
        Var("HistOut", f"ARRAY[0..{na - 1}] OF LREAL", "E_L(k), E_L(k-1), ... of the "
            "learning filter, N"),
        Var("Now", "DINT", f"k MOD {size}: this sample's slot in the rings"),
        Var("V", "LREAL", f"base (velocity-form PI) output, {unit}"),
        Var("PreviousError", "LREAL", "E(k-1), N"),
        Var("Error", "LREAL", "E(k) = TensionReference - Measurement, N"),
        Var("Base", "LREAL", f"base output of this sample, {unit}"),
        Var("Memory", "LREAL", f"sum of q_i U_r(k-N+i), {unit}"),
        Var("Learned", "LREAL", f"sum of q_i k_r E_L(k-N+m+i), {unit}"),
        Var("Learning", "LREAL", f"U_r(k) = Memory + Learned, {unit}"),
        Var("Acc", "LREAL", "learning filter output being summed, N"),
        Var("I", "DINT", "tap index"),
        Var("J", "DINT", "history index"),
        Var("IU", "DINT", "ring slot of U_r(k-N+i)"),
        Var("IE", "DINT", "ring slot of E_L(k-N+m+i)"),
    )
    consts = (*FLAG_CONSTANTS,
              Var("N", "DINT", "disturbance period, samples", str(n)),
              Var("HALF", "DINT", "half-width M of Q", str(half)),
              Var("RING", "DINT", "ring length N + M + 1", str(size)),
              Var("NB", "DINT", "coefficients of b", str(nb)),
              Var("NA", "DINT", "coefficients of a", str(na)))
    advance = """Now := Now + 1;
IF Now >= RING THEN
    Now := 0;
END_IF;
"""
    body = (accept("Measurement") + "IF NOT Usable THEN" + hold() + "END_IF;\n"
            + "Error := TensionReference - Measurement;\n" + """IF NOT Enable THEN
    V := 0.0;
    PreviousError := Error;
    RingU[Now] := 0.0;
    RingE[Now] := 0.0;
    FOR J := 0 TO NB - 1 DO
        HistIn[J] := 0.0;
    END_FOR;
    FOR J := 0 TO NA - 1 DO
        HistOut[J] := 0.0;
    END_FOR;
""" + "    " + advance.replace("\n", "\n    ").rstrip() + "\n" + track() + "END_IF;\n"
            + watch() + """
(* U_r(k) = sum_i q_i [U_r(k-N+i) + k_r E_L(k-N+m+i)]: the ring slots are taken modulo RING
   (k - N + i + RING >= 0, so MOD sees no negative number). *)
Memory := 0.0;
Learned := 0.0;
FOR I := 0 - HALF TO HALF DO
    IF QTaps[HALF + I] <> 0.0 THEN
        IU := (Now - N + I + RING) MOD RING;
        IE := (Now - N + Lead + I + RING) MOD RING;
        Memory := Memory + QTaps[HALF + I] * RingU[IU];
        Learned := Learned + QTaps[HALF + I] * Gain * RingE[IE];
    END_IF;
END_FOR;
Learning := Memory + Learned;
(* Base: V(k) = V(k-1) + Kp [E(k) - E(k-1)] + Ki T_s E(k), velocity form. *)
Base := V + Kp * (Error - PreviousError) + Ki * SamplePeriod * Error;
Raw := Base + Learning + Feedforward;
IF NOT (ABS(Raw) <= MAX_VALUE) THEN""" + unstable_hold() + "END_IF;\n" + limit() + """
IF Limited = Raw THEN
    RingU[Now] := Learning;
    V := Base;
ELSE
    (* Learning is suspended while clipped; the base takes up what is applied. *)
    RingU[Now] := Memory;
    V := Limited - Feedforward - Memory;
END_IF;
(* Learning filter E_L = L(z) E: shift the histories, then sum. *)
FOR J := 1 TO NB - 1 DO
    HistIn[NB - J] := HistIn[NB - J - 1];
END_FOR;
HistIn[0] := Error;
Acc := 0.0;
FOR J := 0 TO NB - 1 DO
    Acc := Acc + LearningB[J] * HistIn[J];
END_FOR;
FOR J := 1 TO NA - 1 DO
    HistOut[NA - J] := HistOut[NA - J - 1];
END_FOR;
FOR J := 1 TO NA - 1 DO
    Acc := Acc - LearningA[J] * HistOut[J];
END_FOR;
HistOut[0] := Acc;
RingE[Now] := Acc;
PreviousError := Error;
""" + advance + finish())
    header = (
        "WT_RepetitiveController - plug-in repetitive controller on a velocity-form PI base:",
        "    V(k)   = V(k-1) + Kp dE(k) + Ki T_s E(k)",
        "    U_r(k) = sum_{i=-M..M} q_i [U_r(k-N+i) + k_r E_L(k-N+m+i)],  E_L = L(z) E",
        "    Command = limits(V + U_r + Feedforward); learning suspended while clipped.",
        "Transcribes webtension.control.repetitive.repetitive_step.",
    )
    return FunctionBlock("WT_RepetitiveController", "repetitive", header, inputs,
                         (Var("Command", "LREAL", f"command U + feedforward, {unit}"),
                          STATUS_OUTPUT), internals, consts, body)
