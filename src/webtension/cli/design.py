"""``webtension design``: dancer loading, passive and active dancer sizing."""

from __future__ import annotations

import json
from typing import Annotated, Any

import typer

from webtension.errors import ParameterError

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
        DancerLoading,
        pressure_for_tension,
        tension_for_pressure,
    )

    if (pressure is None) == (tension is None):
        raise ParameterError("--pressure/--tension", None, "exactly one of --pressure or --tension")
    loading = DancerLoading(bore=_num(bore), cylinders=cylinders,
                            cylinder_arm=None if cylinder_arm is None else _num(cylinder_arm),
                            roll_arm=None if roll_arm is None else _num(roll_arm),
                            wrap_angle_deg=wrap_angle, dancer_weight=_num(dancer_weight),
                            arm_angle_deg=arm_angle,
                            weight_sense="opposes" if weight_opposes else "adds")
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


def _num(text: str) -> Any:
    try:
        return float(text)
    except ValueError:
        return text


def _tension(text: str) -> float:
    from webtension.units import to_si

    return to_si(_num(text), "force", "--tension")


def _pressure(text: str | None) -> float:
    from webtension.units import to_si

    return to_si(_num(text or ""), "pressure", "--pressure")


def register(app: typer.Typer) -> None:
    """Add the ``design`` group to the ``webtension`` app."""
    app.add_typer(design_app, name="design")


__all__ = ["design_app", "register"]
