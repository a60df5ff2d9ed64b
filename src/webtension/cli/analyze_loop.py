"""``webtension analyze loop``: sensitivity, margins and stability of a tension loop on a line.

The line's linear model, from the controlled actuator's command to its load cell:

- ``--model line`` (default): the simulator line (built-in name or TOML file) linearised about
  its operating point (:func:`webtension.analysis.closed_loop.line_plant`; the line's actuator
  and load-cell dynamics are part of it, other dancers locked);
- ``--model paper``: the paper's eq. (9) U → T2 on the built-in preset (``osu``/``fife``) with a
  first-order actuator lag of the preset's bandwidth;
- ``--model physical``: the same without the paper's X terms.

The output names its source (``"plant"`` in the JSON). Gains left out are auto-tuned
(:mod:`webtension.design.tuning`) for ``--max-sensitivity``.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any

import typer

from webtension.errors import ParameterError
from webtension.model.presets import FIFE_SPEEDS, OSU_DISTURBANCE_CIRCUMFERENCE

DEFAULT_FREQS = (0.5, 1.0, 2.0, 3.5, 5.5, 7.5, 13.5, 15.5, 20.0)


def analysable_controllers() -> tuple[str, ...]:
    """The registered controllers ``analyze loop`` takes: a linear part and a way to tune it.

    Returns
    -------
    tuple of str
        Names whose ``Capabilities`` are ``linear`` with a ``tuning``, in registration order.
    """
    from webtension.control.registry import capabilities, controller_names

    return tuple(n for n in controller_names()
                 if capabilities(n).linear and capabilities(n).tuning is not None)

#: The Fife line's disturbance fundamental at its first speed (1.52 m/s, 300 fpm), Hz (paper).
FIFE_DISTURBANCE_HZ = 5.5
#: Out-of-round roller circumference of each built-in line, m (OSU: 0.284 m/s at 0.74 Hz;
#: Fife: 1.52 m/s at 5.5 Hz).
CIRCUMFERENCE = {"osu": OSU_DISTURBANCE_CIRCUMFERENCE, "fife": FIFE_SPEEDS[0] / FIFE_DISTURBANCE_HZ}
#: Sample period of a built-in line's loop when --sample-period is not given, s.
DEFAULT_SAMPLE_PERIOD = 0.001
#: Lowest non-zero --freq, Hz (below it a record long enough to resolve it is days long).
MIN_FREQUENCY_HZ = 1e-4


def preset_plant(line: str, *, model: str = "paper", speed: Any = None) -> tuple[Any, Any, str]:
    """The paper's continuous U → T2 model of a preset, its :class:`DancerSection`, a label.

    Parameters
    ----------
    line : str
        ``"osu"`` or ``"fife"`` (built-in presets).
    model : str
        ``"paper"`` (eq. 9 with the X terms) or ``"physical"`` (without them).
    speed : float or str, optional
        Web speed override.
    """
    from webtension.model import presets
    from webtension.model.paper_active import active_transfer_functions

    if model not in ("paper", "physical"):
        raise ParameterError("--model", model, "paper or physical")
    builders = {"osu": presets.osu_section, "fife": presets.fife_section}
    key = line.lower()
    if key not in builders:
        raise ParameterError("--line", line, "a built-in preset, osu or fife, with --model "
                             "paper|physical (use --model line for a line file)")
    section = builders[key]() if speed is None else builders[key](speed=speed)
    x_terms = model == "paper"
    plant = active_transfer_functions(section, x_terms=x_terms)["U_to_T2"]
    label = (f"{'paper eq. (9)-(13)' if x_terms else 'physical (no X terms)'} U_to_T2 of the "
             f"{key} preset (speed {section.speed:g} m/s, L1 {section.L1:g} m, L2 "
             f"{section.L2:g} m)")
    return plant, section, label


def _num(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


def loop_command(
    line: Annotated[str, typer.Option(
        "--line", help="Built-in line (osu, fife) or a line TOML file.")] = "osu",
    controller: Annotated[str, typer.Option(
        "--controller", help="A registered controller with a linear part: pi, pi-industrial, "
        "imc, harmonic-imc, or one added to the registry.")] = "pi",
    kp: Annotated[float | None, typer.Option("--kp", help="Proportional gain.")] = None,
    ki: Annotated[float | None, typer.Option("--ki", help="Integral gain (PI).")] = None,
    kimc: Annotated[float | None, typer.Option("--kimc", help="IMC gain K_imc.")] = None,
    imc_freq: Annotated[float | None, typer.Option(
        "--imc-freq", help="Internal-model frequency, Hz (default: the line's fundamental).")
    ] = None,
    freq: Annotated[list[float] | None, typer.Option(
        "--freq", help="Frequency to report, Hz (repeatable).")] = None,
    model: Annotated[str, typer.Option(
        "--model", help="line (linearised simulator line), paper or physical.")] = "line",
    speed: Annotated[str | None, typer.Option(
        "--speed", help="Web speed (m/s or with a unit, '200 fpm').")] = None,
    sample_period: Annotated[float | None, typer.Option(
        "--sample-period", help="Controller sample period, s (default: the line's, or 1 ms).")
    ] = None,
    actuator_bandwidth: Annotated[float | None, typer.Option(
        "--actuator-bandwidth", help="Actuator bandwidth, Hz (default: the line's).")] = None,
    actuator_order: Annotated[int, typer.Option(
        "--actuator-order", help="Order of the actuator lag: 1 or 2.")] = 1,
    max_sensitivity: Annotated[float, typer.Option(
        "--max-sensitivity", help="Ms bound for auto-tuned gains.")] = 1.6,
    plot: Annotated[Path | None, typer.Option("--plot", help="Save |S| to a PNG.")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """Sensitivity |S|, margins and stability of a controller on a line's linear model."""
    from webtension.analysis.closed_loop import analyze_loop
    from webtension.design.tuning import MarginSpec

    caps = _capabilities(controller)
    _check_options(caps, kp=kp, ki=ki, kimc=kimc, imc_freq=imc_freq,
                   sample_period=sample_period, actuator_bandwidth=actuator_bandwidth,
                   actuator_order=actuator_order, max_sensitivity=max_sensitivity)
    setup = _setup(line, model=model, speed=speed, sample_period=sample_period,
                   actuator_bandwidth=actuator_bandwidth, actuator_order=actuator_order)
    ts = setup.sample_period
    nyq = 0.5 / ts
    freqs = list(freq) if freq else list(DEFAULT_FREQS)
    for f in freqs:
        if not (math.isfinite(f) and (f == 0 or MIN_FREQUENCY_HZ <= f) and f < nyq):
            raise ParameterError("--freq", f, f"0 or a frequency in [{MIN_FREQUENCY_HZ:g}, "
                                 f"{nyq:g}) Hz")
    margins = MarginSpec(max_sensitivity=max_sensitivity)
    f_imc = _imc_frequency(caps, imc_freq, setup)
    bandwidth_hz = setup.actuator.bandwidth_hz if setup.actuator is not None else None
    ctrl, gains, tuned = _controller(controller, setup.plant, ts, setup.actuator, margins,
                                     kp=kp, ki=ki, kimc=kimc, f_imc=f_imc,
                                     line_speed=setup.line_speed,
                                     time_scale_s=setup.time_scale_s)
    loop = analyze_loop(ctrl, setup.plant, freq_hz=freqs, actuator=setup.actuator,
                        plant_label=setup.label, line_speed=setup.line_speed,
                        time_scale_s=setup.time_scale_s)
    if plot is not None:
        _save_plot(loop, plot)
    if as_json:
        typer.echo(json.dumps({
            "freq_hz": [float(f) for f in loop.freq_hz],
            "sensitivity": [float(s) for s in loop.sensitivity],
            "gain_margin_db": _num(loop.gain_margin_db),
            "phase_margin_deg": _num(loop.phase_margin_deg),
            "stable": bool(loop.stable),
            "stability_note": loop.stability_note,
            "time_scale_s": setup.time_scale_s,
            "reduction_percent": [float(r) for r in loop.reduction_percent],
            "peak_sensitivity": float(loop.peak_sensitivity),
            "controller": controller,
            "gains": gains,
            "tuned": tuned,
            "plant": setup.label,
            "actuator_bandwidth_hz": bandwidth_hz,
            "sample_period": ts,
        }))
        return
    act = (f"{bandwidth_hz:g} Hz (order {actuator_order})"
           if bandwidth_hz is not None else
           "part of the line model" if model == "line" else "none")
    tuned_note = f" (auto-tuned, max|S| <= {max_sensitivity:g})" if tuned else ""
    _print_loop(loop, header=[f"plant: {setup.label}",
                              f"controller: {controller} {json.dumps(gains)}{tuned_note}; "
                              f"T_s {ts:g} s; actuator {act}"])


@dataclass(frozen=True)
class _Setup:
    """The linear model the command analyses, and what it knows of the line."""

    plant: Any  # continuous SISO plant, command -> load cell
    label: str  # where the plant comes from (printed, "plant" in the JSON)
    line_speed: float  # web speed, m/s
    time_scale_s: float | None  # the settling rule's transport time, s
    sample_period: float  # controller T_s, s
    actuator: Any  # ActuatorLag in front of the plant, or None (part of the line model)
    circumference: float | None  # out-of-round roller, m (None: not known)


def _setup(line: str, *, model: str, speed: str | None, sample_period: float | None,
           actuator_bandwidth: float | None, actuator_order: int) -> _Setup:
    from webtension.analysis.closed_loop import ActuatorLag

    if model not in ("line", "paper", "physical"):
        raise ParameterError("--model", model, "line, paper or physical")
    if model == "line":
        from webtension.analysis.closed_loop import line_plant

        for opt, value in (("--speed", speed), ("--actuator-bandwidth", actuator_bandwidth)):
            if value is not None:
                raise ParameterError(opt, value, "left out with --model line (the line file sets "
                                     "it; use --model paper to change it)")
        lp = line_plant(line)
        ts = sample_period if sample_period is not None else lp.sample_period
        setup = _Setup(lp.system, lp.label, lp.speed, lp.time_scale_s, ts, None,
                       CIRCUMFERENCE.get(lp.line.lower()))
    else:
        plant, section, label = preset_plant(line, model=model, speed=speed)
        bw = actuator_bandwidth if actuator_bandwidth is not None else (
            section.actuator.bandwidth_hz if section.actuator is not None else None)
        setup = _Setup(plant, label, section.speed, section.time_scale_s,
                       sample_period if sample_period is not None else DEFAULT_SAMPLE_PERIOD,
                       ActuatorLag(bw, order=actuator_order) if bw is not None else None,
                       CIRCUMFERENCE[line.lower()])
    if not setup.sample_period > 0:
        raise ParameterError("--sample-period", setup.sample_period, "> 0 s")
    return setup


def _capabilities(controller: str) -> Any:
    """What ``--controller`` declares; refused unless it has a linear part and a tuning."""
    from webtension.control.registry import capabilities, controller_names

    allowed = analysable_controllers()
    caps = capabilities(controller) if controller in controller_names() else None
    if caps is None or controller not in allowed:
        hint = (f" ({controller} has no fixed linear part: simulate it instead)"
                if caps is not None and not caps.linear else "")
        raise ParameterError("--controller", controller, "one of " + ", ".join(allowed) + hint)
    return caps


def _imc_frequency(caps: Any, imc_freq: float | None, setup: _Setup) -> float:
    """``--imc-freq``, else the line's fundamental (speed / circumference), else NaN."""
    if imc_freq is not None:
        return imc_freq
    if setup.circumference is not None:
        return setup.line_speed / setup.circumference
    if caps.needs_disturbance:
        raise ParameterError("--imc-freq", None, "the disturbance frequency, Hz (the line's "
                             "out-of-round roller is not known)")
    return math.nan


def _save_plot(loop: Any, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    loop.plot(ax)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _print_loop(loop: Any, *, header: list[str]) -> None:
    for text in header:
        typer.echo(text)
    typer.echo(f"{'freq [Hz]':>10} {'|S|':>10} {'reduction %':>12}")
    for f, s, r in zip(loop.freq_hz, loop.sensitivity, loop.reduction_percent, strict=True):
        typer.echo(f"{f:10.3g} {s:10.4f} {r:12.1f}")
    # An infinite margin is a loop whose |L| or phase never crosses its limit: said in words.
    gm = ("none (no phase crossover)" if not math.isfinite(loop.gain_margin_db)
          else f"{loop.gain_margin_db:.2f} dB")
    pm = ("none (no gain crossover)" if not math.isfinite(loop.phase_margin_deg)
          else f"{loop.phase_margin_deg:.1f} deg")
    typer.echo(f"gain margin {gm}, phase margin {pm}, max|S| {loop.peak_sensitivity:.3f} at "
               f"{loop.peak_sensitivity_hz:.3g} Hz, {'stable' if loop.stable else 'UNSTABLE'}")
    if loop.stability_note:
        typer.echo(f"not stable: {loop.stability_note}")


def _check_options(caps: Any, *, kp: float | None, ki: float | None, kimc: float | None,
                   imc_freq: float | None, sample_period: float | None,
                   actuator_bandwidth: float | None, actuator_order: int,
                   max_sensitivity: float) -> None:
    """Every number of the command in its finite range, before anything is computed.

    The gains' ranges are the controller's declared ``Capabilities.ranges``; a gain the
    controller does not take is refused by the tuning step (:func:`_controller`).
    """
    from webtension.model.params import in_range

    for opt, value in (("kp", kp), ("ki", ki), ("kimc", kimc)):
        if value is not None and opt in caps.ranges:
            lo, hi = caps.ranges[opt]
            in_range(f"--{opt}", value, "dimensionless", lo=lo, hi=hi)
    if imc_freq is not None:
        in_range("--imc-freq", imc_freq, "frequency", lo=1e-3, hi=1e4)
    if sample_period is not None:
        in_range("--sample-period", sample_period, "time", lo=1e-6, hi=1.0)
    if actuator_bandwidth is not None:
        in_range("--actuator-bandwidth", actuator_bandwidth, "frequency", lo=1e-3, hi=1e5)
    if actuator_order not in (1, 2):
        raise ParameterError("--actuator-order", actuator_order, "1 or 2")
    in_range("--max-sensitivity", max_sensitivity, "dimensionless", lo=1.0 + 1e-6, hi=100.0)


def _controller(name: str, plant: Any, ts: float, actuator: Any, margins: Any, *,
                kp: float | None, ki: float | None, kimc: float | None, f_imc: float,
                line_speed: float, time_scale_s: float | None = None
                ) -> tuple[Any, dict[str, float], bool]:
    """Check which gains were given for the declared tuning; tune the rest
    (:func:`webtension.design.declared_tuning.tune_declared`)."""
    from webtension.control.registry import capabilities, make_controller
    from webtension.design.declared_tuning import tune_declared

    caps = capabilities(name)
    if caps.tuning == "pi":
        if kimc is not None:
            raise ParameterError("--kimc", kimc, "given only with --controller imc")
        if (kp is None) != (ki is None):
            raise ParameterError("--kp/--ki", (kp, ki), "both given, or both left out "
                                 "(auto-tuned)")
        if kp is not None and ki is not None:
            return (make_controller(name, kp=kp, ki=ki, sample_period=ts),
                    {"kp": kp, "ki": ki}, False)
    elif caps.tuning == "imc":
        if ki is not None:
            raise ParameterError("--ki", ki, "given only with --controller pi")
        if kimc is not None:
            kp = 0.0 if kp is None else kp
            return (make_controller(name, kp=kp, kimc=kimc, sample_period=ts,
                                    **caps.disturbance_options(f_imc, line_speed)),
                    {"kp": kp, "kimc": kimc, "imc_freq_hz": f_imc}, False)
    elif caps.tuning == "harmonic":
        if ki is not None or kimc is not None:
            raise ParameterError("--ki/--kimc", (ki, kimc), "left out for harmonic-imc "
                                 "(its adaptation gain is auto-tuned)")
    else:
        raise ParameterError("--controller", name, ", ".join(analysable_controllers()))
    tuned = tune_declared(name, plant, sample_period=ts, margins=margins, actuator=actuator,
                          frequency_hz=f_imc, line_speed=line_speed, kp=kp,
                          time_scale_s=time_scale_s)
    return tuned.controller, tuned.gains, True


def register(app: typer.Typer) -> None:
    """Add ``loop`` to the ``webtension analyze`` group."""
    app.command("loop")(loop_command)
