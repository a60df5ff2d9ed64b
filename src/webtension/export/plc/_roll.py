"""Function blocks of the roll calculations: taper tension and diameter from v/omega."""

from __future__ import annotations

import math
from typing import Any

from webtension.export.plc._common import FLAG_CONSTANTS
from webtension.export.plc._model import FunctionBlock, Var, real_literal

__all__ = ["diameter_block", "taper_block"]

_MAX = FLAG_CONSTANTS[-1]


def taper_block(spec: Any) -> FunctionBlock:
    """Taper tension set point from the roll diameter (linear, hyperbolic or a profile).

    Parameters
    ----------
    spec : webtension.control.taper.TaperSpec
        The law.
    """
    if spec.kind == "profile":
        return _profile_block(spec)
    linear = spec.kind == "linear"
    inputs = [
        Var("Enable", "BOOL", "TRUE: taper on; FALSE: TensionSetpoint = CoreTension (constant "
            "tension)"),
        Var("Diameter", "LREAL", "roll diameter, m (from WT_DiameterCalc)"),
        Var("CoreTension", "LREAL", "tension at the core T0, N", real_literal(spec.reference)),
        Var("CoreDiameter", "LREAL", "core diameter d0, m", real_literal(spec.core_diameter)),
        Var("Taper", "LREAL", "taper k in [0, 1] (0: none, 1: full)", real_literal(spec.taper)),
    ]
    if linear:
        inputs.append(Var("MaxDiameter", "LREAL", "full-roll diameter d_max, m",
                          real_literal(spec.max_diameter)))
    internals = (Var("D", "LREAL", "diameter clipped to the law's range, m"),)
    law = ("TensionSetpoint := CoreTension * (1.0 - Taper * (D - CoreDiameter) / "
           "(MaxDiameter - CoreDiameter));" if linear else
           "TensionSetpoint := CoreTension * (1.0 - Taper * (1.0 - CoreDiameter / D));")
    clip = "IF D > MaxDiameter THEN\n    D := MaxDiameter;\nEND_IF;\n" if linear else ""
    body = f"""
IF NOT Enable THEN
    TensionSetpoint := CoreTension;
    RETURN;
END_IF;
(* A diameter that is not a finite number > 0 keeps the last set point. *)
IF NOT (ABS(Diameter) <= MAX_VALUE) OR Diameter <= 0.0 THEN
    Status := 16#0001;
    RETURN;
END_IF;
Status := 0;
D := Diameter;
IF D < CoreDiameter THEN
    D := CoreDiameter;
END_IF;
{clip}{law}
"""
    formula = ("T0 [1 - k (d - d0)/(d_max - d0)]" if linear
               else "T0 [1 - k (1 - d0/d)]   (k = 1: constant winding torque)")
    header = (
        f"WT_TaperTension - {spec.kind} taper of the winding tension set point:",
        f"    T(d) = {formula}",
        "with d clipped to the core" + (" and the full roll." if linear else "."),
        "Transcribes webtension.control.taper.taper_tension.",
    )
    return FunctionBlock("WT_TaperTension", "taper", header, tuple(inputs),
                         (Var("TensionSetpoint", "LREAL", "tension set point, N"),
                          Var("Status", "WORD", "1: diameter not usable, set point held")),
                         internals, (_MAX,), body)


def _profile_block(spec: Any) -> FunctionBlock:
    points = [(float(d), float(t)) for d, t in spec.profile]
    n = len(points)
    arr = f"ARRAY[0..{n - 1}] OF LREAL"

    def values(i: int) -> str:
        return "[" + ", ".join(real_literal(p[i]) for p in points) + "]"

    inputs = (
        Var("Enable", "BOOL", "TRUE: taper on; FALSE: TensionSetpoint = ProfileTension[0]"),
        Var("Diameter", "LREAL", "roll diameter, m (from WT_DiameterCalc)"),
        Var("ProfileDiameter", arr, "diameters of the table, m (increasing)", values(0)),
        Var("ProfileTension", arr, "tension set points at ProfileDiameter, N", values(1)),
    )
    internals = (
        Var("J", "DINT", "table index"),
        Var("Lo", "DINT", "table segment"),
        Var("Slope", "LREAL", "tension per diameter on the segment, N/m"),
    )
    consts = (_MAX, Var("NP", "DINT", "points of the table", str(n)))
    body = """
IF NOT Enable THEN
    TensionSetpoint := ProfileTension[0];
    RETURN;
END_IF;
(* A diameter that is not a finite number > 0 keeps the last set point. *)
IF NOT (ABS(Diameter) <= MAX_VALUE) OR Diameter <= 0.0 THEN
    Status := 16#0001;
    RETURN;
END_IF;
Status := 0;
(* Linear interpolation in the table, held beyond its ends (numpy.interp). *)
IF Diameter <= ProfileDiameter[0] THEN
    TensionSetpoint := ProfileTension[0];
ELSIF Diameter >= ProfileDiameter[NP - 1] THEN
    TensionSetpoint := ProfileTension[NP - 1];
ELSE
    Lo := 0;
    FOR J := 0 TO NP - 2 DO
        IF ProfileDiameter[J] <= Diameter THEN
            Lo := J;
        END_IF;
    END_FOR;
    Slope := (ProfileTension[Lo + 1] - ProfileTension[Lo])
             / (ProfileDiameter[Lo + 1] - ProfileDiameter[Lo]);
    TensionSetpoint := Slope * (Diameter - ProfileDiameter[Lo]) + ProfileTension[Lo];
END_IF;
"""
    header = (
        "WT_TaperTension - taper of the winding tension set point from a table of",
        "(diameter, tension) points, interpolated linearly and held beyond its ends.",
        "Transcribes webtension.control.taper.taper_tension (kind = profile).",
    )
    return FunctionBlock("WT_TaperTension", "taper", header, inputs,
                         (Var("TensionSetpoint", "LREAL", "tension set point, N"),
                          Var("Status", "WORD", "1: diameter not usable, set point held")),
                         internals, consts, body)


def diameter_block(options: Any, sample_period: float | None,
                   initial: float | None) -> FunctionBlock:
    """Rate-limited, monotone roll diameter from the web speed and the roll's angular speed.

    Parameters
    ----------
    options : webtension.control.diameter.DiameterOptions
        Limits and filtering.
    sample_period : float
        Sample period dt, s.
    initial : float, optional
        Starting estimate, m (default: the core for a winder, the maximum for an unwinder).
    """
    from webtension.control.base import check_sample_period
    from webtension.errors import ParameterError

    if sample_period is None:
        raise ParameterError("--sample-period", None, "the sample period of the diameter "
                             "calculation, s")
    dt = check_sample_period(sample_period)
    if initial is None:
        initial = options.core_diameter if options.winding else options.max_diameter
    initial = float(initial)
    if not options.core_diameter <= initial <= options.max_diameter:
        raise ParameterError("initial", initial, f"within [{options.core_diameter:g}, "
                             f"{options.max_diameter:g}] m")
    p = options.params()
    inputs = (
        Var("Enable", "BOOL", "TRUE: estimate; FALSE: Diameter = InitialDiameter (preset)"),
        Var("LineSpeed", "LREAL", "web speed at the roll, m/s"),
        Var("AngularSpeed", "LREAL", "roll angular speed, rad/s"),
        Var("InitialDiameter", "LREAL", "diameter preset while Enable is FALSE, m",
            real_literal(initial)),
        Var("CoreDiameter", "LREAL", "smallest diameter (the core), m", real_literal(p[0])),
        Var("MaxDiameter", "LREAL", "largest diameter, m", real_literal(p[1])),
        Var("Thickness", "LREAL", "web thickness h, m", real_literal(p[2])),
        Var("Winding", "BOOL", "TRUE: winder (never shrinks); FALSE: unwinder (never grows)",
            "TRUE" if p[3] > 0 else "FALSE"),
        Var("LayersPerRevMargin", "LREAL", "allowed layers per revolution (>= 1)",
            real_literal(p[4])),
        Var("MinAngularSpeed", "LREAL", "below this |omega| the estimate is held, rad/s",
            real_literal(p[5])),
        Var("FilterTime", "LREAL", "first-order filter on v/omega, s (0: none)",
            real_literal(p[6])),
        Var("SamplePeriod", "LREAL", "dt, s: the block must be called every dt",
            real_literal(dt)),
    )
    internals = (
        Var("Started", "BOOL", "the estimate has been initialised"),
        Var("RawFiltered", "LREAL", "filtered v/omega, m"),
        Var("W", "LREAL", "|omega|, rad/s"),
        Var("V", "LREAL", "|v|, m/s"),
        Var("Sign", "LREAL", "+1 winder, -1 unwinder"),
        Var("Alpha", "LREAL", "exp(-dt/FilterTime), 0 without filter"),
        Var("RawD", "LREAL", "2 v / omega, m"),
        Var("StepMax", "LREAL", "largest change this sample, m"),
        Var("Change", "LREAL", "change of the estimate this sample, m"),
    )
    consts = (_MAX, Var("PI", "LREAL", "pi", real_literal(math.pi)))
    body = """
IF NOT Enable OR NOT Started THEN
    Diameter := InitialDiameter;
    RawFiltered := InitialDiameter;
    Started := TRUE;
    IF NOT Enable THEN
        RETURN;
    END_IF;
END_IF;
W := ABS(AngularSpeed);
V := ABS(LineSpeed);
Sign := 1.0;
IF NOT Winding THEN
    Sign := -1.0;
END_IF;
Alpha := 0.0;
IF FilterTime > 0.0 THEN
    Alpha := EXP(-SamplePeriod / FilterTime);
END_IF;
Held := TRUE;
IF W >= MinAngularSpeed AND W > 0.0 AND ABS(V) <= MAX_VALUE AND ABS(W) <= MAX_VALUE THEN
    Held := FALSE;
    RawD := 2.0 * V / W;
    RawFiltered := Alpha * RawFiltered + (1.0 - Alpha) * RawD;
    (* Largest change: LayersPerRevMargin layers of 2 h per revolution, in the allowed sense. *)
    StepMax := 2.0 * Thickness * LayersPerRevMargin * W * SamplePeriod / (2.0 * PI);
    Change := RawFiltered - Diameter;
    IF Sign * Change < 0.0 THEN
        Change := 0.0; (* monotone: never move the wrong way *)
    END_IF;
    IF Change > StepMax THEN
        Change := StepMax;
    ELSIF Change < -StepMax THEN
        Change := -StepMax;
    END_IF;
    Diameter := Diameter + Change;
    IF Diameter < CoreDiameter THEN
        Diameter := CoreDiameter;
    ELSIF Diameter > MaxDiameter THEN
        Diameter := MaxDiameter;
    END_IF;
END_IF;
"""
    header = (
        "WT_DiameterCalc - roll diameter d = 2 v / |omega|, filtered, rate limited to",
        "LayersPerRevMargin * 2 h per revolution, monotone (a winder's roll never shrinks,",
        "an unwinder's never grows), held below MinAngularSpeed, clipped to [core, max].",
        "Transcribes webtension.control.diameter.estimate_diameter_kernel (one sample).",
    )
    return FunctionBlock("WT_DiameterCalc", "diameter", header, inputs,
                         (Var("Diameter", "LREAL", "diameter estimate, m"),
                          Var("Held", "BOOL", "TRUE: |omega| too small or an input not "
                              "finite, estimate held")),
                         internals, consts, body)
