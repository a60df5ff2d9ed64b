"""The priors of the pre-registration and the sampled lines they describe.

Every prior of ``docs/reproduction.md`` ("Priors") is here, with its source, and the two
builders turn one sample (a mapping name -> SI value) into a simulator line: the primitives
are set, the dependent parameters derived (EA = E·w·h; the air spring k = n·p_abs·A²/V; the
load-cell noise from its share of full scale; the Coulomb force of the hydraulic seals from
its share of p_s·A) — never drawn independently.

Examples
--------
>>> params = nominal(OSU_PRIORS)
>>> line = osu_sample(params, speed=0.284)
>>> round(line.web.ea / (params["web_modulus"] * line.web.width * line.web.thickness), 6)
1.0
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from typing import Any

from webtension.design.study import Prior
from webtension.experiments import simtools

__all__ = [
    "AIR_GAMMA",
    "ATMOSPHERE_PA",
    "FIFE_PRIORS",
    "FULL_SCALE_N",
    "OSU_PRIORS",
    "PASSIVE_NAMES",
    "air_spring",
    "fife_sample",
    "nominal",
    "osu_sample",
    "passive_dancer",
    "stable_step",
    "with_drift",
]

#: Polytropic exponent of the dancer cylinder's air (adiabatic at the disturbance frequencies).
AIR_GAMMA = 1.4
#: Atmospheric pressure, Pa.
ATMOSPHERE_PA = 101_325.0
#: Full scale of the load cells (a 100 lbf cell, the class for an 8–20 lbf web), N.
FULL_SCALE_N = 444.8
#: The OSU passive dancer's bore (paper), m.
OSU_BORE_M = 0.0584

_FIELD = "field notes, 'Priors a reviewer would accept'"

OSU_PRIORS: tuple[Prior, ...] = (
    Prior("web_modulus", "uniform", 3.5e9, 5.0e9, (0.5e9, 10e9),
          f"BOPET datasheet class ({_FIELD}); EA = E·w·h", "modulus", "Pa"),
    Prior("runout", "loguniform", 0.05e-3, 0.3e-3, (0.005e-3, 2e-3),
          "not given by the paper; a decade around the line file's 0.15 mm", "length", "m"),
    Prior("passive_mass", "uniform", 1.5, 6.0, (0.2, 30.0),
          f"air-loaded dancer moving mass ({_FIELD})", "mass", "kg"),
    Prior("passive_damping", "loguniform", 2000.0, 12000.0, (1.0, 1e5),
          "an orifice-restricted Bellofram cylinder: the range that holds every damper "
          "reproducing the paper's 28 % in this model (3 700-6 600 N·s/m in the 128 draws of "
          "a --samples 32 run over 30-30 000; at 2 000 N·s/m 47-55 %, from 10 000 up at "
          "most 12.5 %, over the prior's masses and volumes), so the consistency stage "
          "keeps the same dampers as from a wider prior "
          "(docs/reproduction.md, changelog 2026-12-22)", "damping", "N*s/m"),
    Prior("air_volume", "loguniform", 0.1e-3, 1.0e-3, (0.01e-3, 20e-3),
          f"trapped air volume ({_FIELD}); k = n·p_abs·A²/V", "dimensionless", "m^3"),
    Prior("active_bandwidth", "uniform", 5.0, 10.0, (0.5, 200.0),
          f"electro-mechanical actuator 5-10 Hz ({_FIELD}; paper: about 7 Hz)", "frequency",
          "Hz"),
    Prior("active_mass", "uniform", 1.0, 4.0, (0.2, 30.0),
          "roller and carriage on a guide way (assumption; line file 2 kg)", "mass", "kg"),
    Prior("load_cell_bandwidth", "loguniform", 1.0, 50.0, (0.1, 1000.0),
          f"strain-gauge amplifier filter ({_FIELD})", "frequency", "Hz"),
    Prior("load_cell_noise", "loguniform", 0.0002, 0.002, (0.0, 0.05),
          f"noise 0.02-0.2 % of full scale ({_FIELD}); N = share × 444.8 N", "dimensionless",
          "1"),
    Prior("active_loop_length", "uniform", 1.6, 3.0, (0.4, 20.0),
          "L1 + L2 of the active dancer (line file 2.2 m ± 35 %); conclusion 3 only",
          "length", "m"),
    Prior("speed_drift", "loguniform", 0.0001, 0.001, (0.0, 0.05),
          f"drive speed regulation 0.01-0.1 % ({_FIELD}); the master drive's drift rms = "
          "share × speed (the runout's phase follows the integrated roller angle)",
          "dimensionless", "1"),
)

FIFE_PRIORS: tuple[Prior, ...] = (
    OSU_PRIORS[0],
    Prior("bulk_modulus", "uniform", 0.3e9, 1.2e9, (0.05e9, 2.2e9),
          f"effective bulk modulus of oil, air and hoses ({_FIELD})", "modulus", "Pa"),
    Prior("oil_volume", "loguniform", 0.2e-3, 0.8e-3, (0.01e-3, 10e-3),
          "cylinder and lines around the line file's 0.4 L (assumption)", "dimensionless",
          "m^3"),
    Prior("dancer_mass", "uniform", 3.0, 8.0, (0.2, 50.0),
          "roller, yoke and ram (line file 5 kg, assumption)", "mass", "kg"),
    Prior("seal_friction", "loguniform", 0.005, 0.03, (0.0, 0.1),
          f"hydraulic seal friction 0.5-3 % of the maximum force ({_FIELD})", "dimensionless",
          "1"),
    OSU_PRIORS[7],
    OSU_PRIORS[8],
    OSU_PRIORS[10],
)

#: The passive dancer's unknowns (carried from a kept OSU sample to the Fife line).
PASSIVE_NAMES: tuple[str, ...] = ("passive_mass", "passive_damping", "air_volume")


def nominal(priors: Sequence[Prior]) -> dict[str, float]:
    """The centre of each prior (the geometric centre for log-uniform), a nominal line.

    Parameters
    ----------
    priors : sequence of Prior
        The priors.

    Returns
    -------
    dict
        Name -> SI value.
    """
    out = {}
    for p in priors:
        out[p.name] = (math.sqrt(p.a * p.b) if p.shape == "loguniform"
                       else p.a if p.shape == "normal" else 0.5 * (p.a + p.b))
    return out


def air_spring(volume_m3: float, *, load_N: float, bore_m: float = OSU_BORE_M) -> float:
    """Air spring of a loaded cylinder: k = n·p_abs·A²/V, N/m.

    Parameters
    ----------
    volume_m3 : float
        Trapped air volume, m³.
    load_N : float
        Force the air pressure holds (2·T·wrap), N.
    bore_m : float
        Cylinder bore, m.

    Returns
    -------
    float

    Examples
    --------
    >>> round(air_spring(0.3e-3, load_N=73.0))  # OSU: about 1-13 kN/m over 1-0.1 L
    4305
    """
    area = math.pi * bore_m ** 2 / 4.0
    p_abs = load_N / area + ATMOSPHERE_PA
    return AIR_GAMMA * p_abs * area ** 2 / float(volume_m3)


def stable_step(line: Any) -> Any:
    """``line`` with the largest plant step that divides 1 ms and keeps every mode stable.

    A sampled heavy damper on a light dancer (b / M of thousands per second) has modes RK4
    cannot take at 1 ms; the step is a numerical setting, not a physical one (the runs keep
    the controller's 1 ms sample period).

    Parameters
    ----------
    line : webtension.sim.Line
        The line.

    Returns
    -------
    webtension.sim.Line
    """
    from webtension.sim.stability import check_step

    largest = check_step(line.compile(), 1e-9)
    base = 1e-3
    if largest >= line.settings.dt:
        return line
    return line.with_settings(dt=base / math.ceil(base / (0.9 * largest)))


def _web(line: Any, modulus: float) -> Any:
    return dataclasses.replace(line, web=dataclasses.replace(
        line.web, ea=float(modulus) * line.web.width * line.web.thickness))


def with_drift(line: Any, share: float, seed: int) -> Any:
    """``line`` with its master drive's speed drifting (rms ``share`` × speed), seeded.

    Parameters
    ----------
    line : webtension.sim.Line
        The line.
    share : float
        Rms of the drift as a share of the web speed.
    seed : int
        The run's noise seed (the drift's knots are drawn from it: a second seed, a second
        drift).

    Returns
    -------
    webtension.sim.Line
    """
    master = next((e for e in line.elements if e.drive is not None and e.drive.master), None)
    line = dataclasses.replace(line, disturbance=dataclasses.replace(
        line.disturbance, seed=int(seed) % (2**31)))
    if master is None or share <= 0:
        return line
    drive = dataclasses.replace(master.drive, drift=float(share) * float(line.settings.speed))
    return simtools.replace_element(line, master.name, drive=drive)


def _cells(line: Any, params: Mapping[str, float]) -> Any:
    noise = float(params["load_cell_noise"]) * FULL_SCALE_N
    cells = tuple(dataclasses.replace(c, bandwidth=float(params["load_cell_bandwidth"]),
                                      noise=noise) for c in line.load_cells)
    return dataclasses.replace(line, load_cells=cells)


def passive_dancer(template: Any, params: Mapping[str, float], *, load_N: float,
                   wrap: float) -> Any:
    """The passive dancer of a sample: its mass, damping and air spring.

    Parameters
    ----------
    template : webtension.sim.Dancer
        The dancer whose stroke and stops are kept (the OSU passive dancer's).
    params : mapping
        The sample (``passive_mass``, ``passive_damping``, ``air_volume``).
    load_N : float
        The air load, N.
    wrap : float
        Wrap factor of the dancer's position.

    Returns
    -------
    webtension.sim.Dancer
    """
    return dataclasses.replace(
        template, mass=float(params["passive_mass"]), damping=float(params["passive_damping"]),
        stiffness=air_spring(params["air_volume"], load_N=load_N), load=float(load_N),
        wrap=float(wrap), actuator=None)


def osu_sample(params: Mapping[str, float], *, speed: float, loop_length: bool = False,
               seed: int = 0) -> Any:
    """The OSU endless platform of one sample, at ``speed``.

    Parameters
    ----------
    params : mapping
        One sample of :data:`OSU_PRIORS` (SI).
    speed : float
        Web speed, m/s.
    loop_length : bool
        Conclusion 3: the active dancer's L1 + L2 is ``active_loop_length`` (the caller sets
        the split); otherwise the line file's spans.
    seed : int
        The run's noise seed (the speed drift's).

    Returns
    -------
    webtension.sim.Line
    """
    line = _cells(_web(simtools.load("osu").with_settings(speed=float(speed)),
                       params["web_modulus"]), params)
    names = simtools.endless_names(line)
    ecc = next(e for e in line.elements if e.runout is not None)
    first = ecc.runout.harmonics[0][1]
    runout = dataclasses.replace(ecc.runout, harmonics=tuple(
        (n, a * float(params["runout"]) / first, ph) for n, a, ph in ecc.runout.harmonics))
    line = simtools.replace_element(line, ecc.name, runout=runout)
    template = line.element(names.passive).dancer
    dancer = passive_dancer(template, params, load_N=template.load, wrap=template.wrap)
    line = simtools.replace_element(line, names.passive, dancer=dancer)
    line = simtools.with_dancer(line, names.active, mass=float(params["active_mass"]))
    line = simtools.with_actuator(line, names.active,
                                  bandwidth=float(params["active_bandwidth"]))
    if loop_length:
        half = 0.5 * float(params["active_loop_length"])
        line = simtools.with_span_length(simtools.with_span_length(
            line, names.l1_span, half), names.l2_span, half)
    return stable_step(with_drift(line, params.get("speed_drift", 0.0), seed))


def fife_sample(params: Mapping[str, float], line: Any, *, seed: int = 0) -> Any:
    """The Fife line ``line`` (at its point's speed and tension) with one sample's unknowns.

    Parameters
    ----------
    params : mapping
        One sample of :data:`FIFE_PRIORS` (SI).
    line : webtension.sim.Line
        The Fife line at the point (:func:`webtension.experiments.fife.fife_line`).
    seed : int
        The run's noise seed (the speed drift's).

    Returns
    -------
    webtension.sim.Line
    """
    line = _cells(_web(line, params["web_modulus"]), params)
    name = line.control.actuator
    actuator = line.element(name).dancer.actuator
    coulomb = float(params["seal_friction"]) * actuator.supply_pressure * actuator.area
    line = simtools.with_dancer(line, name, mass=float(params["dancer_mass"]), coulomb=coulomb)
    return stable_step(with_drift(simtools.with_actuator(
        line, name, bulk_modulus=float(params["bulk_modulus"]),
        volume=float(params["oil_volume"])), params.get("speed_drift", 0.0), seed))
