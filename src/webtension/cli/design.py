"""``webtension design``: dancer loading, passive and active dancer sizing."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import typer

from webtension.cli._options import option_names
from webtension.errors import ParameterError

#: Library field -> option of ``design passive``/``design active`` (errors name the option).
_DESIGN_NAMES = {
    "mass_range": "--mass-min/--mass-max", "spring_range": "--spring-max",
    "band_hz": "--band", "spectrum": "--spectrum/--line", "amplitude": "--amplitude",
    "resonance_margin": "--resonance-margin", "min_damping_ratio": "--min-damping-ratio",
    "stroke": "--stroke", "max_pressure": "--max-pressure", "tolerance": "--tolerance",
    "sample_period": "--sample-period", "max_sensitivity": "--max-sensitivity",
    "frequency_tolerance": "--frequency-tolerance", "moving_mass": "--moving-mass",
    "safety_factor": "--safety-factor", "bandwidth_factor": "--bandwidth-factor",
}
#: Library field -> option of ``design loading``.
_LOADING_NAMES = {
    "bore": "--bore", "cylinders": "--cylinders", "cylinder_arm": "--cylinder-arm",
    "roll_arm": "--roll-arm", "wrap_angle_deg": "--wrap-angle", "dancer_weight":
    "--dancer-weight", "arm_angle_deg": "--arm-angle", "tension": "--tension",
    "pressure": "--pressure",
}


def _check_cylinders(cylinders: int, wrap_angle: float) -> None:
    if not 1 <= cylinders <= 100:
        raise ParameterError("--cylinders", cylinders, "an integer in [1, 100]")
    if not (math.isfinite(wrap_angle) and 0 < wrap_angle <= 360):
        raise ParameterError("--wrap-angle", wrap_angle, "an angle in (0, 360] degrees")


def _loading(bore: str, cylinders: int, cylinder_arm: str | None, roll_arm: str | None,
             wrap_angle: float, dancer_weight: str | None = None, arm_angle: float = 0.0,
             weight_opposes: bool = False) -> Any:
    """A :class:`DancerLoading` from the options, every length and force in its range."""
    from webtension.design.loading import DancerLoading
    from webtension.model.params import in_range

    def length(option: str, text: str | None) -> float | None:
        return None if text is None else in_range(option, text, "length")

    weight = 0.0 if dancer_weight is None else in_range("--dancer-weight", dancer_weight,
                                                        "force", lo=0.0)
    bore_m = in_range("--bore", bore, "length")
    return DancerLoading(bore=bore_m, cylinders=cylinders,
                         cylinder_arm=length("--cylinder-arm", cylinder_arm),
                         roll_arm=length("--roll-arm", roll_arm), wrap_angle_deg=wrap_angle,
                         dancer_weight=weight, arm_angle_deg=arm_angle,
                         weight_sense="opposes" if weight_opposes else "adds")

design_app = typer.Typer(help="Size dancers: air pressure vs tension, passive and active design.",
                         no_args_is_help=True)


def _emit(data: dict[str, Any], as_json: bool, lines: list[str]) -> None:
    if as_json:
        typer.echo(json.dumps(data, indent=2))
    else:
        for line in lines:
            typer.echo(line)


@design_app.command("loading")
def loading_command(
    bore: Annotated[str, typer.Option("--bore", help="Cylinder bore, m (or '5.84 cm').")],
    cylinders: Annotated[int, typer.Option("--cylinders", help="Number of cylinders.")] = 1,
    cylinder_arm: Annotated[str | None, typer.Option(
        "--cylinder-arm", help="Pivot to cylinder, m (pivoted dancer).")] = None,
    roll_arm: Annotated[str | None, typer.Option(
        "--roll-arm", help="Pivot to roll axis, m (pivoted dancer).")] = None,
    wrap_angle: Annotated[float, typer.Option(
        "--wrap-angle", help="Web wrap angle on the dancer roll, degrees.")] = 180.0,
    dancer_weight: Annotated[str, typer.Option(
        "--dancer-weight", help="Weight of the moving parts at the roll, N.")] = "0",
    arm_angle: Annotated[float, typer.Option(
        "--arm-angle", help="Pivoted arm angle from horizontal, degrees.")] = 0.0,
    weight_opposes: Annotated[bool, typer.Option(
        "--weight-opposes", help="Gravity works against the cylinder (roll pushed up into "
        "the web); default: it adds (roll hanging in a web loop).")] = False,
    pressure: Annotated[str | None, typer.Option(
        "--pressure", help="Gauge pressure, Pa or with a unit ('2 bar', '40 psi').")] = None,
    tension: Annotated[str | None, typer.Option(
        "--tension", help="Web tension, N or with a unit ('8.2 lbf').")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """Air pressure for a tension, or the tension a pressure gives."""
    from webtension.design.loading import (
        pressure_for_tension,
        tension_for_pressure,
    )

    if (pressure is None) == (tension is None):
        raise ParameterError("--pressure/--tension", None, "exactly one of --pressure or --tension")
    _check_cylinders(cylinders, wrap_angle)
    if not (math.isfinite(arm_angle) and -90.0 <= arm_angle <= 90.0):
        raise ParameterError("--arm-angle", arm_angle, "an angle in [-90, 90] degrees")
    with option_names(_LOADING_NAMES):
        loading = _loading(bore, cylinders, cylinder_arm, roll_arm, wrap_angle, dancer_weight,
                           arm_angle, weight_opposes)
        if tension is not None:
            tension_n = _tension(tension)
            pressure_pa = pressure_for_tension(loading, tension_n)
        else:
            pressure_pa = _pressure(pressure)
            tension_n = tension_for_pressure(loading, pressure_pa)
    data = {
        "tension_N": tension_n,
        "pressure_Pa": pressure_pa,
        "pressure_bar": pressure_pa / 1e5,
        "pressure_psi": pressure_pa / 6894.757293168361,
        "cylinder_force_N": pressure_pa * loading.cylinders * loading.piston_area,
        "lever_ratio": loading.lever_ratio,
        "web_resultant_N": tension_n * loading.wrap_factor,
        "kind": "linear" if loading.cylinder_arm is None else "pivoted",
    }
    _emit(data, as_json, [
        f"tension  {tension_n:.4g} N",
        f"pressure {pressure_pa:.5g} Pa gauge ({data['pressure_bar']:.4g} bar, "
        f"{data['pressure_psi']:.4g} psi)",
        f"{data['kind']} dancer, cylinder force {data['cylinder_force_N']:.4g} N, "
        f"web resultant {data['web_resultant_N']:.4g} N",
    ])


def _section(preset: str, ea: str | None, l1: str | None, l2: str | None,
             tension: str | None, speed: str | None) -> Any:
    from webtension.model import presets
    from webtension.model.params import Web

    if preset not in ("osu", "fife"):
        raise ParameterError("--preset", preset, "'osu' or 'fife'")
    base = presets.osu_section() if preset == "osu" else presets.fife_section()
    changes: dict[str, Any] = {}
    with option_names({"ea": "--ea", "L1": "--L1", "L2": "--L2", "tension": "--tension",
                       "speed": "--speed"}):
        if ea is not None:
            changes["web"] = Web(ea=ea)  # type: ignore[arg-type]  # Web parses a string with units
        for key, value in (("L1", l1), ("L2", l2), ("tension", tension), ("speed", speed)):
            if value is not None:
                changes[key] = value
        return base.replace(**changes) if changes else base


def _spectrum(path: Path | None, lines: list[str] | None) -> list[tuple[float, float]] | None:
    """Disturbance lines from ``webtension fft --json`` output, a CSV of freq,amp, or F:A.

    A harmonic that ``fft`` reports below the model's force floor (``in_range``'s 1 mN) is
    left out: it cannot move the design, and refusing the whole file for it would refuse
    what ``fft --json`` writes for a real log.
    """
    from webtension.model.params import PHYSICAL_RANGES, in_range

    floor = PHYSICAL_RANGES["force"][0]
    pairs: list[tuple[float, float]] = []
    if path is not None:
        pairs = [(f, a) for f, a in _spectrum_file(path) if not 0 <= a < floor]
        if not pairs:
            raise ParameterError("--spectrum", str(path), "at least one line freq_hz,amplitude "
                                 f"with an amplitude of {floor:g} N or more")
    from webtension.units import to_si

    for item in lines or []:
        f, sep, a = item.partition(":")
        if not sep or ":" in a:
            raise ParameterError("--line", item, "FREQ_HZ:AMPLITUDE, e.g. 0.74:2.0")
        pairs.append((to_si(f, "frequency", "--line"), to_si(a, "force", "--line")))
    where = "--spectrum" if path is not None else "--line"
    for freq_hz, amplitude in pairs:
        in_range(where, freq_hz, "frequency")
        in_range(where, amplitude, "force")
    return pairs or None


def _spectrum_file(path: Path) -> list[tuple[float, float]]:
    """The (freq_hz, amplitude) pairs of a ``--spectrum`` file, read within bounds."""
    from webtension.io.bounded import load_json, read_input_text
    from webtension.units import parse_number

    text = read_input_text(path, "--spectrum")  # no /dev/zero, FIFO or binary file
    if path.suffix.lower() == ".json":
        data = load_json(text, "--spectrum", str(path))
        try:
            return [(float(h["freq_hz"]), float(h["amplitude"])) for h in data["harmonics"]]
        except (ValueError, KeyError, TypeError) as exc:
            raise ParameterError("--spectrum", str(path), "JSON with 'harmonics' of "
                                 f"freq_hz/amplitude (webtension fft --json) ({exc})") from None
    pairs = []
    for number, line in enumerate(text.splitlines(), start=1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        # "0,74;2,0" is a pair with decimal commas, never four numbers.
        fields = line.split(";") if ";" in line else line.split(",")
        try:
            if len(fields) != 2:
                raise ParameterError("--spectrum", line.strip(), "two fields")
            pair = tuple(parse_number(v, "--spectrum", f"{path}:{number}") for v in fields)
            if pair[0][1] or pair[1][1]:
                raise ParameterError("--spectrum", line.strip(), "numbers without units")
            pairs.append((pair[0][0], pair[1][0]))
        except ParameterError:
            if number == 1 and not any(c.isdigit() for c in line):
                continue  # a header
            raise ParameterError("--spectrum", line.strip()[:60], "freq_hz,amplitude (or "
                                 "freq_hz;amplitude with decimal commas)",
                                 f"{path}:{number}") from None
    return pairs


PresetOpt = Annotated[str, typer.Option("--preset", help="Base section: osu or fife.")]
EaOpt = Annotated[str | None, typer.Option("--ea", help="Web axial stiffness EA, N.")]
L1Opt = Annotated[str | None, typer.Option("--L1", help="Span upstream of the dancer, m.")]
L2Opt = Annotated[str | None, typer.Option("--L2", help="Span downstream of the dancer, m.")]
TensionOpt = Annotated[str | None, typer.Option("--tension", help="Reference tension, N.")]
SpeedOpt = Annotated[str | None, typer.Option("--speed", help="Web speed, m/s.")]
SpectrumOpt = Annotated[Path | None, typer.Option(
    "--spectrum", help="Disturbance lines: fft --json output or CSV freq_hz,amplitude.")]
LineOpt = Annotated[list[str] | None, typer.Option(
    "--line", help="A disturbance line FREQ_HZ:AMPLITUDE_N (repeatable).")]


@design_app.command("passive")
def passive_command(
    preset: PresetOpt = "osu", ea: EaOpt = None, l1: L1Opt = None, l2: L2Opt = None,
    tension: TensionOpt = None, speed: SpeedOpt = None,
    band: Annotated[tuple[float, float] | None, typer.Option(
        "--band", help="Disturbance band LOW HIGH, Hz.")] = None,
    spectrum: SpectrumOpt = None, line: LineOpt = None,
    amplitude: Annotated[float, typer.Option(
        "--amplitude", help="Disturbance amplitude on the band, N.")] = 1.0,
    resonance_margin: Annotated[float, typer.Option(
        "--resonance-margin", help="Resonance / highest disturbance frequency.")] = 2.0,
    min_damping_ratio: Annotated[float, typer.Option(
        "--min-damping-ratio", help="Smallest damping ratio.")] = 0.05,
    mass_min: Annotated[float, typer.Option("--mass-min", help="Smallest mass, kg.")] = 0.5,
    mass_max: Annotated[float, typer.Option("--mass-max", help="Largest mass, kg.")] = 50.0,
    spring_max: Annotated[float, typer.Option("--spring-max", help="Largest k, N/m.")] = 2e4,
    stroke: Annotated[str, typer.Option("--stroke", help="Dancer travel, m.")] = "0.0457",
    bore: Annotated[str | None, typer.Option(
        "--bore", help="Cylinder bore, m (omit: weight-loaded dancer).")] = None,
    cylinders: Annotated[int, typer.Option("--cylinders", help="Number of cylinders.")] = 1,
    cylinder_arm: Annotated[str | None, typer.Option("--cylinder-arm", help="m.")] = None,
    roll_arm: Annotated[str | None, typer.Option("--roll-arm", help="m.")] = None,
    wrap_angle: Annotated[float, typer.Option("--wrap-angle", help="Degrees.")] = 180.0,
    max_pressure: Annotated[str, typer.Option(
        "--max-pressure", help="Supply pressure limit, Pa or with unit.")] = "6 bar",
    plot: Annotated[Path | None, typer.Option("--plot", help="Save the trade-off plot.")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """M, k, b and air pressure of a passive dancer for a disturbance band or spectrum."""
    from webtension.design.passive import PassiveDesignOptions, design_passive, plot_tradeoff
    from webtension.model.params import in_range

    in_range("--amplitude", amplitude, "force")
    in_range("--resonance-margin", resonance_margin, "dimensionless", lo=1.0, hi=1e3)
    in_range("--min-damping-ratio", min_damping_ratio, "dimensionless", lo=0.0, hi=10.0)
    in_range("--mass-min", mass_min, "mass")
    in_range("--mass-max", mass_max, "mass", lo=mass_min)
    in_range("--spring-max", spring_max, "stiffness")
    if band is not None:
        in_range("--band", band[0], "frequency")
        in_range("--band", band[1], "frequency", lo=band[0])
    _check_cylinders(cylinders, wrap_angle)
    section = _section(preset, ea, l1, l2, tension, speed)
    lines = _spectrum(spectrum, line)
    loading = None
    if bore is not None:
        with option_names(_LOADING_NAMES):
            loading = _loading(bore, cylinders, cylinder_arm, roll_arm, wrap_angle)
    with option_names(_DESIGN_NAMES):
        options = PassiveDesignOptions(
            resonance_margin=resonance_margin, min_damping_ratio=min_damping_ratio,
            mass_range=(mass_min, mass_max), spring_range=(0.0, spring_max),
            stroke=in_range("--stroke", stroke, "length"), loading=loading,
            max_pressure=in_range("--max-pressure", max_pressure, "pressure"))
        design = design_passive(section, band_hz=band, spectrum=lines, amplitude=amplitude,
                                options=options)
    data = design.as_dict()
    if plot is not None:
        plot_tradeoff(design, plot)
        data["plot"] = str(plot)
    pressure = ("weight-loaded (no cylinder)" if data["pressure_Pa"] is None
                else f"pressure {data['pressure_Pa']:.5g} Pa gauge")
    _emit(data, as_json, [
        f"M = {design.mass:.4g} kg, k = {design.spring:.4g} N/m, b = {design.damping:.4g} N s/m;"
        f" {pressure}",
        f"r = {design.objective:.4g} ({100 * (1 - design.objective):.1f} % reduction), "
        f"resonance {design.resonance_hz:.4g} Hz, zeta {design.damping_ratio:.3g}, "
        f"travel {design.travel_pp * 1e3:.3g} mm pp",
    ])


@design_app.command("active")
def active_command(
    tolerance: Annotated[str, typer.Option(
        "--tolerance", help="Allowed peak tension deviation, N (or '0.1 lbf').")],
    preset: PresetOpt = "osu", ea: EaOpt = None, l1: L1Opt = None, l2: L2Opt = None,
    tension: TensionOpt = None, speed: SpeedOpt = None,
    spectrum: SpectrumOpt = None, line: LineOpt = None,
    sample_period: Annotated[float, typer.Option(
        "--sample-period", help="Controller sample period, s.")] = 1e-3,
    max_sensitivity: Annotated[float, typer.Option(
        "--max-sensitivity", help="Robustness bound max|S|.")] = 1.6,
    frequency_tolerance: Annotated[float, typer.Option(
        "--frequency-tolerance", help="Relative frequency uncertainty of each line.")] = 0.05,
    moving_mass: Annotated[float | None, typer.Option(
        "--moving-mass", help="Moving mass of dancer and actuator, kg.")] = None,
    safety_factor: Annotated[float, typer.Option(
        "--safety-factor", help="On stroke, velocity, force.")] = 1.5,
    bandwidth_factor: Annotated[float, typer.Option(
        "--bandwidth-factor", help="Bandwidth >= this x highest line.")] = 3.0,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """Actuator bandwidth, stroke, velocity, force and a tuned controller for an active dancer."""
    from webtension.design.active import ActiveDesignOptions, design_active
    from webtension.model.params import in_range

    in_range("--sample-period", sample_period, "time", lo=1e-6, hi=1.0)
    in_range("--max-sensitivity", max_sensitivity, "dimensionless", lo=1.0 + 1e-6, hi=100.0)
    in_range("--frequency-tolerance", frequency_tolerance, "dimensionless", lo=0.0, hi=0.9)
    if moving_mass is not None:
        in_range("--moving-mass", moving_mass, "mass")
    in_range("--safety-factor", safety_factor, "dimensionless", lo=1.0, hi=100.0)
    in_range("--bandwidth-factor", bandwidth_factor, "dimensionless", lo=1.0, hi=1e3)
    tolerance_n = in_range("--tolerance", tolerance, "force")
    section = _section(preset, ea, l1, l2, tension, speed)
    lines = _spectrum(spectrum, line)
    if lines is None:
        raise ParameterError("--spectrum/--line", None, "the disturbance lines (one is enough)")
    with option_names(_DESIGN_NAMES):
        options = ActiveDesignOptions(sample_period=sample_period,
                                      max_sensitivity=max_sensitivity,
                                      frequency_tolerance=frequency_tolerance,
                                      moving_mass=moving_mass, safety_factor=safety_factor,
                                      bandwidth_factor=bandwidth_factor)
        design = design_active(section, tolerance=tolerance_n, spectrum=lines, options=options)
    data = design.as_dict()
    bw = "none found" if data["bandwidth_hz"] is None else f"{design.bandwidth_hz:.3g} Hz"
    if not design.meets_tolerance or data["bandwidth_hz"] is None:
        # No design meets the request: a failure (exit 1), not a result printed as success.
        from webtension.errors import ComputationFailedError

        raise ComputationFailedError(
            f"no active dancer meets --tolerance {tolerance_n:.4g} N (actuator bandwidth {bw}, "
            f"required ratio {design.required_ratio:.3g}); relax --tolerance or the lines")
    _emit(data, as_json, [
        f"L2 < 2 L1: {'yes' if design.constraint_ok else 'NO'}; required ratio "
        f"{design.required_ratio:.3g}; meets tolerance: {design.meets_tolerance}",
        f"actuator: bandwidth {bw}, stroke {design.stroke * 1e3:.3g} mm pp, velocity "
        f"{design.velocity:.3g} m/s, force {design.force:.4g} N",
        f"controller: {design.controller or 'none'} "
        + ", ".join(f"{k}={v:.4g}" for k, v in design.gains.items()),
        *[f"note: {n}" for n in design.notes],
    ])


@design_app.command("identify")
def identify_command(
    log: Annotated[Path, typer.Argument(help="CSV log with excitation, position (and tension).")],
    time_column: Annotated[str, typer.Option("--time-column", help="Time stamps, s.")],
    excitation: Annotated[str, typer.Option("--excitation", help="Known force column, N.")],
    position: Annotated[str, typer.Option("--position", help="Dancer position column, m.")],
    l1: Annotated[str, typer.Option("--L1", help="Span upstream of the dancer, m.")],
    l2: Annotated[str, typer.Option("--L2", help="Span downstream of the dancer, m.")],
    tension: Annotated[str | None, typer.Option(
        "--tension", help="Tension-sum deviation column, N (separates EA from k).")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """Fit EA, M, b, k (with 95 % confidence intervals) from a log with known excitation."""
    from webtension.design.identify import identify_passive
    from webtension.io.logs import read_log, uniform_signal
    from webtension.model.params import in_range

    data_log = read_log(log)
    columns = [excitation, position] + ([tension] if tension is not None else [])
    signals = [uniform_signal(data_log, c, time_column=time_column) for c in columns]
    n = min(sig.values.size for sig in signals)
    t = signals[0].t0 + np.arange(n) / signals[0].fs
    fit = identify_passive(t, signals[0].values[:n], signals[1].values[:n],
                           None if tension is None else signals[2].values[:n],
                           L1=in_range("--L1", l1, "length"),
                           L2=in_range("--L2", l2, "length"))
    data = fit.as_dict()
    units = {"EA": "N", "mass": "kg", "damping": "N s/m", "spring": "N/m"}
    lines = []
    for key, value in fit.values.items():
        if key == "EA" and tension is None:
            lines.append("EA       not identified (give --tension: the tension column "
                         "separates EA from k)")
            continue
        lo, hi = fit.ci95[key]
        label = "k + K" if key == "spring" and tension is None else key
        lines.append(f"{label:8s} {value:.5g} {units[key]}  (95 % CI {lo:.5g} .. {hi:.5g})")
    _emit(data, as_json, lines)


def _tension(text: str) -> float:
    from webtension.units import to_si

    return to_si(text, "force", "--tension")


def _pressure(text: str | None) -> float:
    from webtension.units import to_si

    return to_si(text or "", "pressure", "--pressure")


def register(app: typer.Typer) -> None:
    """Add the ``design`` group to the ``webtension`` app."""
    app.add_typer(design_app, name="design")


__all__ = ["design_app", "register"]
