"""Function block of the speed-following harmonic IMC (internal models that follow v)."""

from __future__ import annotations

import math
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
    watch,
)
from webtension.export.plc._model import FunctionBlock, Var, real_literal

__all__ = ["harmonic_imc_block"]


def _array(values: Any) -> str:
    return "[" + ", ".join(real_literal(float(x)) for x in values) + "]"


def harmonic_imc_block(ctrl: Any, unit: str = "m/s") -> FunctionBlock:
    """The harmonic IMC whose internal models follow the measured line speed.

    Parameters
    ----------
    ctrl : webtension.control.harmonic_imc.HarmonicIMC
        The controller whose kernel the block transcribes.
    unit : str
        Unit of the command.
    """
    p = [float(x) for x in ctrl.kernel().params]
    nh, ng = len(ctrl.harmonics), int(ctrl.table_freq.size)
    harr, garr = f"ARRAY[0..{nh - 1}] OF LREAL", f"ARRAY[0..{ng - 1}] OF LREAL"
    inputs = (
        enable_input(),
        Var("Measurement", "LREAL", "measured tension (load cell), N; NaN on dropout"),
        Var("TensionReference", "LREAL",
        "reference tension, N (REFERENCE is a CODESYS/TwinCAT keyword)"),
        Var("Feedforward", "LREAL", f"feedforward added to the command, {unit}"),
        Var("LineSpeed", "LREAL", "measured line speed, m/s (sets the harmonics' frequencies)"),
        Var("Kp", "LREAL", f"proportional gain, {unit} per N", real_literal(ctrl.kp)),
        Var("Circumference", "LREAL", "circumference C of the out-of-round roller, m",
            real_literal(ctrl.circumference)),
        Var("Leakage", "LREAL", "forgetting of the amplitudes per sample, in [0, 1)",
            real_literal(ctrl.leakage)),
        Var("Harmonics", harr, "harmonic numbers h (1 = once per revolution)",
            _array(ctrl.harmonics)),
        Var("Gains", harr, "adaptation gain g_h per harmonic, per sample", _array(ctrl.gains)),
        Var("TableFrequency", garr, "frequencies of the response table T, Hz (increasing)",
            _array(ctrl.table_freq)),
        Var("TablePhase", garr, "phase of T at TableFrequency, rad",
            _array(ctrl.table_phase)),
        Var("TableGain", garr, "magnitude of T at TableFrequency (> 0)",
            _array(ctrl.table_gain)),
        *safeguard_inputs(p[:N_COMMON_PARAMS], unit),
    )
    internals = (
        *SAFEGUARD_INTERNALS,
        Var("A", harr, f"cosine amplitude a_h of each internal model, {unit}"),
        Var("B", harr, f"sine amplitude b_h of each internal model, {unit}"),
        Var("Angle", "LREAL", "roller angle theta_r in [0, 2 pi), rad"),
        Var("Proportional", "LREAL", f"proportional path V_p (velocity form), {unit}"),
        Var("PreviousError", "LREAL", "E(k-1), N"),
        Var("Error", "LREAL", "E(k) = TensionReference - Measurement, N"),
        Var("Speed", "LREAL", "line speed used (0 when not finite), m/s"),
        Var("V", "LREAL", f"U - feedforward, {unit}"),
        Var("Theta", "LREAL", "phase of one harmonic, rad"),
        Var("Freq", "LREAL", "frequency of one harmonic, Hz"),
        Var("Phase", "LREAL", "interpolated phase of T, rad"),
        Var("Gain", "LREAL", "g_h / |T| at the harmonic"),
        Var("Keep", "LREAL", "1 - Leakage"),
        Var("W", "LREAL", "interpolation weight"),
        Var("NextAngle", "LREAL", "angle before wrapping, rad"),
        Var("Wraps", "DINT", "floor(NextAngle / 2 pi)"),
        Var("I", "DINT", "harmonic index"),
        Var("J", "DINT", "table index"),
        Var("Lo", "DINT", "table segment"),
    )
    consts = (*FLAG_CONSTANTS,
              Var("TWO_PI", "LREAL", "2 pi", real_literal(2.0 * math.pi)),
              Var("NH", "DINT", "number of harmonics", str(nh)),
              Var("NG", "DINT", "points of the response table", str(ng)))
    # The roller angle advances on every path (also on a dropout and before switch-on).
    advance = """    NextAngle := Angle + TWO_PI * Speed * SamplePeriod / Circumference;
    Wraps := TRUNC(NextAngle / TWO_PI);
    IF DINT_TO_LREAL(Wraps) > NextAngle / TWO_PI THEN
        Wraps := Wraps - 1; (* TRUNC rounds toward zero: this makes it floor *)
    END_IF;
    Angle := NextAngle - TWO_PI * DINT_TO_LREAL(Wraps);
"""
    body = ("""
Speed := LineSpeed;
IF NOT (ABS(Speed) <= MAX_VALUE) THEN
    Speed := 0.0;
END_IF;
""" + accept("Measurement") + "IF NOT Usable THEN\n" + advance + hold() + "END_IF;\n"
            + """IF NOT Enable THEN
    FOR I := 0 TO NH - 1 DO
        A[I] := 0.0;
        B[I] := 0.0;
    END_FOR;
    Proportional := 0.0;
    PreviousError := TensionReference - Measurement;
""" + advance + track() + "END_IF;\n"
            + "Error := TensionReference - Measurement;\n" + watch() + """
(* u_h = a_h cos(h theta_r) + b_h sin(h theta_r);  U = V_p + sum_h u_h + feedforward *)
Proportional := Proportional + Kp * (Error - PreviousError);
PreviousError := Error;
V := Proportional;
FOR I := 0 TO NH - 1 DO
    Theta := Harmonics[I] * Angle;
    V := V + (A[I] * COS(Theta) + B[I] * SIN(Theta));
END_FOR;
IF NOT (ABS(V) <= MAX_VALUE) THEN
    Latch := TRUE;
""" + advance + hold() + "END_IF;\n" + "Raw := V + Feedforward;\n" + limit() + """
IF Limited = Raw THEN
    (* Adapt only while unclipped (anti-windup), inside the table and below Nyquist:
       a_h += g_h/|T| E cos(theta_h + angle(T)),  b_h += g_h/|T| E sin(theta_h + angle(T)) *)
    Keep := 1.0 - Leakage;
    FOR I := 0 TO NH - 1 DO
        Freq := Harmonics[I] * ABS(Speed) / Circumference;
        IF NOT (Freq < TableFrequency[0] OR Freq > TableFrequency[NG - 1]
                OR Freq >= 0.5 / SamplePeriod) THEN
            IF Freq <= TableFrequency[0] THEN
                Phase := TablePhase[0];
                Gain := Gains[I] / TableGain[0];
            ELSIF Freq >= TableFrequency[NG - 1] THEN
                Phase := TablePhase[NG - 1];
                Gain := Gains[I] / TableGain[NG - 1];
            ELSE
                Lo := 0;
                FOR J := 0 TO NG - 2 DO
                    IF TableFrequency[J] <= Freq THEN
                        Lo := J;
                    END_IF;
                END_FOR;
                W := (Freq - TableFrequency[Lo]) / (TableFrequency[Lo + 1] - TableFrequency[Lo]);
                Phase := TablePhase[Lo] * (1.0 - W) + TablePhase[Lo + 1] * W;
                Gain := Gains[I] / (TableGain[Lo] * (1.0 - W) + TableGain[Lo + 1] * W);
            END_IF;
            Theta := Harmonics[I] * Angle + Phase;
            A[I] := Keep * A[I] + Gain * Error * COS(Theta);
            B[I] := Keep * B[I] + Gain * Error * SIN(Theta);
        END_IF;
    END_FOR;
END_IF;
""" + advance.replace("    ", "", 1).replace("\n    ", "\n") + finish())
    header = (
        "WT_HarmonicIMC - internal models at harmonics of an out-of-round roller that follow",
        "the line speed (beyond the paper's fixed-frequency IMC, eqs. 26-27): one quadrature",
        "oscillator per harmonic h, phase h theta_r, theta_r(k+1) = theta_r(k) + 2 pi v T_s / C,",
        "amplitudes adapted along the response table T = P/(1 + Kp P). At constant speed",
        "each harmonic is the resonator g/|T| (z cos(W - phi) - cos phi)/(z^2 - 2z cos W + 1).",
        "Transcribes webtension.control.harmonic_imc.harmonic_imc_step.",
    )
    return FunctionBlock("WT_HarmonicIMC", "harmonic-imc", header, inputs,
                         (Var("Command", "LREAL", f"command U + feedforward, {unit}"),
                          STATUS_OUTPUT), internals, consts, body)
