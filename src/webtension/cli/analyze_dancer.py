"""``webtension analyze passive`` and ``webtension analyze active``: the paper's dancer models.

Every option defaults to the OSU endless platform preset (:func:`webtension.model.presets.
osu_section`), so ``webtension analyze passive`` alone analyses the paper's passive dancer. A
plain number is SI; a string with a unit (``--speed "56 fpm"``) is converted. ``--json`` prints
one JSON object (the public contract of the keys is in ``docs/paper-models.md``).
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import numpy as np
import typer
from numpy.typing import NDArray

from webtension.errors import ParameterError
from webtension.model.params import DancerSection, PassiveDancer, Roller, Web

if TYPE_CHECKING:
    from webtension.analysis.dancer_analysis import ActiveAnalysis, PassiveAnalysis

__all__ = ["register", "passive_command", "active_command", "build_section", "passive_report",
           "active_report"]

#: Parameter fields of the model objects and the CLI option that sets each.
OPTION_OF_FIELD: dict[str, str] = {
    "ea": "--EA", "L1": "--L1", "L2": "--L2", "speed": "--speed", "inertia": "--inertia",
    "radius": "--radius", "bearing_friction": "--bearing-friction", "mass": "--mass",
    "spring": "--spring", "damping": "--damping", "tension": "--tension", "model": "--model",
    "freq_hz": "--freq",
}

EAOpt = Annotated[str | None, typer.Option(
    "--EA", help="Web axial stiffness E·A, N (default: OSU preset, PET 6 in × 2 mil, 30968 N).")]
L1Opt = Annotated[str | None, typer.Option(
    "--L1", help="Span before the dancer, m (default 1.2).")]
L2Opt = Annotated[str | None, typer.Option(
    "--L2", help="Span after the dancer, m (default 1.0).")]
SpeedOpt = Annotated[str | None, typer.Option(
    "--speed", help="Web speed, m/s or e.g. '56 fpm' (default 0.284).")]
InertiaOpt = Annotated[str | None, typer.Option(
    "--inertia", help="Roller inertia J, kg·m² (default 2.5e-3).")]
RadiusOpt = Annotated[str | None, typer.Option(
    "--radius", help="Roller radius R, m (default 0.0508).")]
FrictionOpt = Annotated[str, typer.Option(
    "--bearing-friction",
    help="Roller bearing friction B_f, N·m·s; > 0 uses the state-space model with γ.")]
TensionOpt = Annotated[str | None, typer.Option(
    "--tension", help="Reference tension t_r, N (default 36.5).")]
FreqOpt = Annotated[list[str] | None, typer.Option(
    "--freq", help="Frequency, Hz (repeatable; default 31 points from 0.05 to 50 Hz).")]
ModelOpt = Annotated[str, typer.Option(
    "--model", help="'paper' (eqs 1-6 as published) or 'physical' (without the X terms).")]
PlotOpt = Annotated[Path | None, typer.Option(
    "--plot", help="Save the magnitude plots (Hz axis) to this PNG file.")]
JsonOpt = Annotated[bool, typer.Option("--json", help="Print one JSON object on stdout.")]


def _number(raw: str | float | None, default: float, dimension: str, option: str, *,
            allow_zero: bool = False) -> float:
    from webtension.units import to_si

    if raw is None:
        return default
    number = to_si(raw, dimension, option)
    if allow_zero and number < 0:
        raise ParameterError(option, raw, f">= 0 (a {dimension} in SI or with a unit)")
    if not allow_zero and not number > 0:
        raise ParameterError(option, raw, f"> 0 (a {dimension} in SI or with a unit)")
    return number


def _frequencies(raw: Sequence[str] | None) -> NDArray[np.float64]:
    from webtension.analysis.frequency import default_frequency_grid

    if not raw:
        return default_frequency_grid()
    from webtension.model.params import in_range

    # Each frequency in the finite physical range: 1e300 Hz would print inf as a response.
    return np.asarray([in_range("--freq", _number(v, 0.0, "frequency", "--freq"), "frequency")
                       for v in raw], dtype=float)


def build_section(*, ea: str | None = None, L1: str | None = None, L2: str | None = None,
                  speed: str | None = None, inertia: str | None = None,
                  radius: str | None = None, bearing_friction: str | None = "0",
                  tension: str | None = None, mass: str | None = None,
                  spring: str | None = None, damping: str | None = None) -> DancerSection:
    """The OSU preset with the given options replaced; errors name the CLI option.

    Examples
    --------
    >>> s = build_section(L1="4 ft", speed="200 fpm")
    >>> round(s.L1, 4), round(s.speed, 3), s.L2
    (1.2192, 1.016, 1.0)
    """
    from webtension.model.presets import osu_section

    base = osu_section()
    assert base.dancer is not None
    try:
        web = Web(ea=_number(ea, base.EA, "force", "--EA"))
        roller = Roller(radius=_number(radius, base.roller.radius, "length", "--radius"),
                        inertia=_number(inertia, base.roller.inertia, "inertia", "--inertia"),
                        bearing_friction=_number(bearing_friction, 0.0, "rotary_damping",
                                                 "--bearing-friction", allow_zero=True))
        dancer = PassiveDancer(
            mass=_number(mass, base.dancer.mass, "mass", "--mass"),
            spring=_number(spring, base.dancer.spring, "stiffness", "--spring", allow_zero=True),
            damping=_number(damping, base.dancer.damping, "damping", "--damping",
                            allow_zero=True))
        return base.replace(web=web, roller=roller, dancer=dancer,
                            L1=_number(L1, base.L1, "length", "--L1"),
                            L2=_number(L2, base.L2, "length", "--L2"),
                            speed=_number(speed, base.speed, "speed", "--speed"),
                            tension=_number(tension, base.tension, "tension", "--tension"))
    except ParameterError as exc:
        if exc.field in OPTION_OF_FIELD:
            raise ParameterError(OPTION_OF_FIELD[exc.field], exc.value, exc.allowed,
                                 exc.source) from None
        raise


def _check_model(model: str) -> bool:
    from webtension.analysis.frequency import x_terms_of

    try:
        return x_terms_of(model)
    except ParameterError as exc:
        raise ParameterError("--model", model, exc.allowed) from None


def passive_report(section: DancerSection, freq_hz: NDArray[np.float64], *,
                   model: str = "paper") -> dict[str, Any]:
    """The ``analyze passive --json`` object: the serialised
    :func:`webtension.analysis.dancer_analysis.analyze_passive`.

    Keys: ``freq_hz``, ``simplified_attenuation`` (eq 22), ``low_frequency_ratio``,
    ``resonance_hz``, ``full_T2_over_T0``, ``full_T2_over_T3`` (|·| of eq 18).

    Examples
    --------
    >>> from webtension.model.presets import osu_section
    >>> sorted(passive_report(osu_section(), np.array([1.0])))  # doctest: +NORMALIZE_WHITESPACE
    ['freq_hz', 'full_T2_over_T0', 'full_T2_over_T3', 'low_frequency_ratio', 'resonance_hz',
     'simplified_attenuation']
    """
    from webtension.analysis.dancer_analysis import analyze_passive

    _check_model(model)
    return analyze_passive(section, freq_hz, model=model).as_dict()


def active_report(section: DancerSection, freq_hz: NDArray[np.float64], *,
                  model: str = "paper") -> dict[str, Any]:
    """The ``analyze active --json`` object: the serialised
    :func:`webtension.analysis.dancer_analysis.analyze_active`.

    Keys: ``freq_hz``, ``zeros`` ([real, imag] rad/s, roots of D_ad), ``non_minimum_phase``,
    ``U_to_T2``, ``T0_to_T2``, ``T3_to_T2`` (|·| of eq 9).

    Examples
    --------
    >>> from webtension.model.presets import osu_section
    >>> r = active_report(osu_section(), np.array([1.0]))
    >>> r["non_minimum_phase"], len(r["zeros"])
    (False, 3)
    """
    from webtension.analysis.dancer_analysis import analyze_active

    _check_model(model)
    return analyze_active(section, freq_hz, model=model).as_dict()


def _plot_path(plot: Path | None) -> Path | None:
    if plot is None:
        return None
    parent = plot.expanduser().resolve().parent
    if not parent.is_dir():
        raise ParameterError("--plot", str(plot), "a file path in an existing directory")
    if plot.suffix.lower() != ".png":
        raise ParameterError("--plot", str(plot), "a .png file name")
    return plot


def _dense_grid(freq_hz: NDArray[np.float64]) -> NDArray[np.float64]:
    lo, hi = float(freq_hz.min()), float(freq_hz.max())
    if hi / lo < 10:
        lo, hi = lo / math.sqrt(10), hi * math.sqrt(10)
    return np.asarray(np.logspace(math.log10(lo), math.log10(hi), 400), dtype=float)


def _save_figure(fig: Any, path: Path) -> None:
    """Write atomically (:func:`webtension.io.atomic.save_figure_atomic`) and close."""
    import matplotlib.pyplot as plt

    from webtension.io.atomic import save_figure_atomic

    try:
        save_figure_atomic(fig, path.expanduser(), dpi=120)
    finally:
        plt.close(fig)


def _plot_passive(section: DancerSection, freq_hz: NDArray[np.float64], model: str,
                  path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    from webtension.analysis.dancer_analysis import analyze_passive

    ax = analyze_passive(section, _dense_grid(freq_hz), model=model).plot()
    ax.figure.tight_layout()
    _save_figure(ax.figure, path)


def _plot_active(section: DancerSection, freq_hz: NDArray[np.float64], model: str,
                 path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    from webtension.analysis.dancer_analysis import analyze_active

    axes = analyze_active(section, _dense_grid(freq_hz), model=model).plot()
    axes[0].figure.tight_layout()
    _save_figure(axes[0].figure, path)


def _fmt(v: float | None) -> str:
    return "inf" if v is None else f"{v:.4g}"


def _print_passive(section: DancerSection, result: PassiveAnalysis) -> None:
    from rich.console import Console
    from rich.table import Table

    assert section.dancer is not None
    d = section.dancer
    report = result.as_dict()
    console = Console(soft_wrap=True)
    table = Table(title=f"Passive dancer: M = {d.mass:g} kg, k = {d.spring:g} N/m, "
                        f"b = {d.damping:g} N·s/m; EA = {section.EA:.5g} N, L1 = {section.L1:g} m, "
                        f"L2 = {section.L2:g} m, v = {section.speed:.4g} m/s "
                        f"({result.model} model)")
    for name in ("f (Hz)", "r simplified eq (22)", "reduction (%)", "|T2/T0| eq (18)",
                 "|T2/T3| eq (18)"):
        table.add_column(name, justify="right")
    for f, r, t0, t3 in zip(report["freq_hz"], report["simplified_attenuation"],
                            report["full_T2_over_T0"], report["full_T2_over_T3"], strict=True):
        table.add_row(f"{f:.4g}", _fmt(r), "-inf" if r is None else f"{100 * (1 - r):.1f}",
                      _fmt(t0), _fmt(t3))
    console.print(table)
    console.print(f"low-frequency ratio k/(k+K1+K2): {result.low_frequency_ratio:.4g}")
    console.print(f"resonance √((k+K1+K2)/M): {result.resonance_hz:.4g} Hz "
                  "(no attenuation near and above it)")
    console.print(f"eq (21): gravity alone gives t1 + t2 = {result.equilibrium_tension_sum:.4g} "
                  f"N; 2·t_r = {2 * result.tension:.4g} N needs M = {result.required_mass:.4g} "
                  "kg with this spring (or the cylinder's force)")


def _print_active(section: DancerSection, result: ActiveAnalysis) -> None:
    from rich.console import Console
    from rich.table import Table

    report = result.as_dict()
    console = Console(soft_wrap=True)
    table = Table(title=f"Active dancer: EA = {section.EA:.5g} N, L1 = {section.L1:g} m, "
                        f"L2 = {section.L2:g} m, v = {section.speed:.4g} m/s "
                        f"({result.model} model)")
    for name in ("f (Hz)", "|T2/U| (N per m/s)", "|T2/T0| (N/N)", "|T2/T3| (N/N)"):
        table.add_column(name, justify="right")
    for row in zip(report["freq_hz"], report["U_to_T2"], report["T0_to_T2"], report["T3_to_T2"],
                   strict=True):
        table.add_row(f"{row[0]:.4g}", *(_fmt(v) for v in row[1:]))
    console.print(table)
    zeros = ", ".join(f"{re:.4g}{im:+.4g}j" for re, im in report["zeros"])
    console.print(f"zeros of D_ad (rad/s): {zeros}")
    verdict = "NON-MINIMUM PHASE" if report["non_minimum_phase"] else "minimum phase"
    console.print(f"U → T2 is {verdict}. {result.explanation}")


def passive_command(
    ea: EAOpt = None, L1: L1Opt = None, L2: L2Opt = None, speed: SpeedOpt = None,  # noqa: N803
    inertia: InertiaOpt = None, radius: RadiusOpt = None, bearing_friction: FrictionOpt = "0",
    mass: Annotated[str | None, typer.Option(
        "--mass", help="Dancer moving mass M, kg (default 3.0).")] = None,
    spring: Annotated[str | None, typer.Option(
        "--spring", help="Dancer spring k, N/m (default 400; 0 = inertia compensated).")] = None,
    damping: Annotated[str | None, typer.Option(
        "--damping", help="Dancer damping b, N·s/m (default 60).")] = None,
    tension: TensionOpt = None, freq: FreqOpt = None, model: ModelOpt = "paper",
    plot: PlotOpt = None, as_json: JsonOpt = False,
) -> None:
    """Passive dancer: attenuation ratio r(ω) (eq 22), resonance, full responses (eq 18)."""
    section = build_section(ea=ea, L1=L1, L2=L2, speed=speed, inertia=inertia, radius=radius,
                            bearing_friction=bearing_friction, tension=tension, mass=mass,
                            spring=spring, damping=damping)
    _check_model(model)
    f = _frequencies(freq)
    path = _plot_path(plot)
    from webtension.analysis.dancer_analysis import analyze_passive

    result = analyze_passive(section, f, model=model)
    if path is not None:
        _plot_passive(section, f, model, path)
    if as_json:
        typer.echo(json.dumps(result.as_dict()))
        return
    _print_passive(section, result)
    if path is not None:
        typer.echo(f"plot written: {path}")


def active_command(
    ea: EAOpt = None, L1: L1Opt = None, L2: L2Opt = None, speed: SpeedOpt = None,  # noqa: N803
    inertia: InertiaOpt = None, radius: RadiusOpt = None, bearing_friction: FrictionOpt = "0",
    tension: TensionOpt = None, freq: FreqOpt = None, model: ModelOpt = "paper",
    plot: PlotOpt = None, as_json: JsonOpt = False,
) -> None:
    """Active dancer: U→T2, T0→T2, T3→T2 (eq 9), zeros of D_ad and the L2 < 2·L1 verdict."""
    section = build_section(ea=ea, L1=L1, L2=L2, speed=speed, inertia=inertia, radius=radius,
                            bearing_friction=bearing_friction, tension=tension)
    _check_model(model)
    f = _frequencies(freq)
    path = _plot_path(plot)
    from webtension.analysis.dancer_analysis import analyze_active

    result = analyze_active(section, f, model=model)
    if path is not None:
        _plot_active(section, f, model, path)
    if as_json:
        typer.echo(json.dumps(result.as_dict()))
        return
    _print_active(section, result)
    if path is not None:
        typer.echo(f"plot written: {path}")


def register(app: typer.Typer) -> None:
    """Add ``passive`` and ``active`` to the ``analyze`` group."""
    app.command("passive")(passive_command)
    app.command("active")(active_command)
