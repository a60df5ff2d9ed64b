"""The FMU's variables: outputs named as the simulator's result columns, inputs, parameters.

Each :class:`FmuVariable` says where its value lives in the C model (``kind`` and ``index``
into the compiled line's tables, state or auxiliary outputs) and how the modelDescription
declares it. The outputs are exactly the columns :func:`webtension.sim.simulate` records for
the line (read from a one-step run, so a column the simulator gains shows up here, and a
column the FMU cannot reproduce stops the export).

Examples
--------
>>> unit_of("span1.tension_N"), unit_of("active.velocity_cmd_m_s"), unit_of("control.flags")
('N', 'm/s', None)
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np

from webtension.export.fmu.ckinds import TranslationError
from webtension.sim import actuators as act
from webtension.sim import physics as ph
from webtension.sim.line import CompiledLine, Line
from webtension.sim.loop import LoopConfig

__all__ = ["UNITS", "FmuVariable", "line_variables", "unit_of"]

#: Name suffix -> (unit, SI base-unit exponents) for <UnitDefinitions>; longest suffix first.
UNITS: dict[str, tuple[str, dict[str, int]]] = {
    "_N_s_m": ("N.s/m", {"kg": 1, "s": -1}),
    "_rad_s": ("rad/s", {"rad": 1, "s": -1}),
    "_N_m": ("N/m", {"kg": 1, "s": -2}),
    "_N_s": ("N.s", {"kg": 1, "m": 1, "s": -1}),
    "_m_s": ("m/s", {"m": 1, "s": -1}),
    "_Nm": ("N.m", {"kg": 1, "m": 2, "s": -2}),
    "_Pa": ("Pa", {"kg": 1, "m": -1, "s": -2}),
    "_kg": ("kg", {"kg": 1}),
    "_rad": ("rad", {"rad": 1}),
    "_N": ("N", {"kg": 1, "m": 1, "s": -2}),
    "_m": ("m", {"m": 1}),
    "_s": ("s", {"s": 1}),
}


def unit_of(name: str) -> str | None:
    """The unit a variable's name ends with (``"span1.tension_N"`` -> ``"N"``), or None.

    Parameters
    ----------
    name : str
        Variable name.

    Returns
    -------
    str or None
    """
    for suffix, (unit, _) in sorted(UNITS.items(), key=lambda kv: -len(kv[0])):
        if name.endswith(suffix):
            return unit
    return None


@dataclass(frozen=True)
class FmuVariable:
    """One Float64 variable of the FMU.

    Parameters
    ----------
    name : str
        Variable name (a result column for outputs).
    causality : str
        ``independent``, ``output``, ``input`` or ``parameter``.
    variability : str
        ``continuous``, ``discrete``, ``fixed`` or ``tunable``.
    kind : str
        Where the C model finds it (``K_AUX``, ``K_X``, ``K_P_PE``, ...).
    index : int
        Index into that array (flat for tables).
    description : str
        One line for the modelDescription.
    inverse : int
        Flat index of the table entry that holds ``1 / value`` (-1: none).
    start : float or None
        Start value (inputs and parameters).
    """

    name: str
    causality: str
    variability: str
    kind: str
    index: int
    description: str
    inverse: int = -1
    start: float | None = None

    @property
    def unit(self) -> str | None:
        """The variable's unit, from its name."""
        return unit_of(self.name)


def _outputs(line: Line, plant: CompiledLine, controller: Any, dt: float) -> list[FmuVariable]:
    from webtension.sim import SimOptions, simulate

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        columns = simulate(line, controller, duration=dt,
                           options=SimOptions(dt=dt, on_divergence="flag")).columns
    out = []
    for name in columns:
        owner = name.rsplit(".", 1)[0]
        if name in plant.aux_names:
            kind, index = "K_AUX", plant.aux_names.index(name)
        elif name in plant.state_names:
            kind, index = "K_X", plant.state_names.index(name)
        elif name in ("control.measurement_N", "control.command_m_s", "control.flags"):
            kind, index = {"control.measurement_N": "K_MEAS", "control.command_m_s": "K_CMD",
                           "control.flags": "K_FLAGS"}[name], 0
        elif name.endswith(".slack") and owner in plant.span_names:
            kind, index = "K_SLACK", plant.span_names.index(owner)
        elif name.endswith(".end_stop") and owner in plant.element_names:
            kind, index = "K_STOP", plant.element_names.index(owner)
        else:
            raise TranslationError(f"the simulator's result column {name!r} has no FMU "
                                   "output (webtension.export.fmu.variables knows aux, state, "
                                   "control, slack and end-stop columns)")
        discrete = kind in ("K_MEAS", "K_CMD", "K_FLAGS", "K_SLACK", "K_STOP")
        out.append(FmuVariable(name, "output", "discrete" if discrete else "continuous", kind,
                               index, _describe(name)))
    out.append(FmuVariable("diverged", "output", "discrete", "K_DIVERGED", 0,
                           "1 once the run diverged (NaN state, runaway tension, non-finite "
                           "command): doStep then returns an error"))
    return out


def _describe(name: str) -> str:
    what = {"tension_N": "span tension", "speed_m_s": "web speed on the roller",
            "length_m": "span length", "torque_Nm": "drive torque",
            "actuator_force_N": "actuator force on the dancer", "omega_rad_s": "roller speed",
            "position_m": "dancer position", "velocity_m_s": "dancer velocity",
            "filtered_N": "load-cell reading (filtered tension)", "slack": "1 while slack",
            "end_stop": "+1/-1 on the upper/lower end stop", "angle_rad": "roller angle",
            "measurement_N": "the controller's measured tension (noise, quantization)",
            "command_m_s": "the command applied (dancer velocity or speed trim)",
            "flags": "the controller's status word"}
    for key, text in what.items():
        if name.endswith(key):
            return f"{text} ({name})"
    return name


def line_variables(line: Line, plant: CompiledLine, cfg: LoopConfig, controller: Any,
                   gains: dict[str, int], inside: bool) -> list[FmuVariable]:
    """Every variable of the FMU of ``line``, value reference = position in the list.

    Parameters
    ----------
    line : Line
        The line.
    plant : CompiledLine
        Its compiled form (the start values are read from its tables).
    cfg : LoopConfig
        The loop's wiring (:func:`webtension.sim.engine.loop_config`).
    controller : object or None
        The controller inside the FMU (its result columns are recorded the same way).
    gains : dict
        Controller option -> index of ``kernel.params`` that holds it (tunable).
    inside : bool
        The controller runs inside the FMU (its command is no input).

    Returns
    -------
    list of FmuVariable
    """
    ie, pe, isp, psp, ilc, plc, g = plant.tables
    out = [FmuVariable("time", "independent", "continuous", "K_TIME", 0, "simulated time")]
    out += _outputs(line, plant, controller if inside else None, cfg.dt)
    out.append(FmuVariable("line.speed_setpoint_m_s", "input", "continuous", "K_IN_SPEED", 0,
                           "line speed: every speed drive's reference scales with it",
                           start=cfg.line_speed))
    if line.control is not None:
        out.append(FmuVariable("control.reference_N", "input", "continuous", "K_IN_REF", 0,
                               "tension reference of the control loop", start=cfg.reference))
        out.append(FmuVariable("control.measurement_noise_N", "input", "continuous",
                               "K_IN_NOISE", 0, "added to the control load cell's reading "
                               "at each sample (before quantization)", start=0.0))
    for k, name in enumerate(plant.input_names):
        if inside and k == cfg.command_input:
            continue
        out.append(FmuVariable(name, "input", "continuous", "K_IN_U", k,
                               "dancer velocity command" if "velocity_cmd" in name else
                               "speed trim added to the drive's reference (disturbance)",
                               start=float(plant.u0[k])))

    def par(name: str, kind: str, index: int, text: str, inverse: int = -1,
            tunable: bool = False) -> None:
        table = {"K_P_PE": pe, "K_P_PSP": psp, "K_P_G": g, "K_P_PLC": plc}.get(kind)
        start = float(np.ravel(table)[index]) if table is not None else 0.0
        out.append(FmuVariable(name, "parameter", "tunable" if tunable else "fixed", kind,
                               index, text, inverse, start))

    n_pe, n_ps = pe.shape[1], psp.shape[1]
    par("web.EA_N", "K_P_G", ph.G_EA, "axial stiffness E*A of the web", ph.G_INV_EA)
    par("web.damping_N_s", "K_P_G", ph.G_VISC, "visco-elastic coefficient c = eta_v*A")
    for i, span in enumerate(plant.span_names):
        par(f"{span}.nominal_length_m", "K_P_PSP", i * n_ps + ph.PS_L,
            "length with every dancer at x = 0", i * n_ps + ph.PS_INVL)
    for e in plant.dancer_elements:
        name = plant.element_names[e]
        for key, col, text in (("mass_kg", ph.PE_M, "moving mass"),
                               ("stiffness_N_m", ph.PE_K, "spring"),
                               ("damping_N_s_m", ph.PE_BD, "viscous damping"),
                               ("load_N", ph.PE_FAIR, "constant (air-cylinder) load along +x"),
                               ("coulomb_N", ph.PE_FCOUL, "Coulomb friction of the guide"),
                               ("stroke_min_m", ph.PE_XMIN, "lower end stop"),
                               ("stroke_max_m", ph.PE_XMAX, "upper end stop")):
            par(f"{name}.{key}", "K_P_PE", e * n_pe + col, f"dancer {text}")
        base = e * n_pe + ph.PE_ACT
        if ie[e, ph.IE_ACT] == ph.ACT_ELECTRO_MECHANICAL:
            par(f"{name}.actuator_max_velocity_m_s", "K_P_PE", base + act.AEM_VMAX,
                "carriage velocity limit of the electro-mechanical actuator", tunable=True)
            par(f"{name}.actuator_max_force_N", "K_P_PE", base + act.AEM_FMAX,
                "force limit of the electro-mechanical actuator", tunable=True)
        elif ie[e, ph.IE_ACT] == ph.ACT_ELECTRO_HYDRAULIC:
            par(f"{name}.actuator_supply_pressure_Pa", "K_P_PE", base + act.AEH_PS,
                "supply pressure (load-pressure limit) of the hydraulic actuator",
                tunable=True)
    for e, name in enumerate(plant.element_names):
        if ie[e, ph.IE_DRIVE] in (ph.DRIVE_SPEED, ph.DRIVE_TENSION) and \
                math.isfinite(pe[e, ph.PE_TMAX]):
            par(f"{name}.torque_limit_Nm", "K_P_PE", e * n_pe + ph.PE_TMAX,
                "torque limit of the drive", tunable=True)
    for key, j in gains.items():
        out.append(FmuVariable(f"controller.{key}", "parameter", "tunable", "K_P_CP", j,
                               f"controller parameter {key} (as --param {key}=...)",
                               start=float(controller.kernel().params[j])))
    if line.control is not None:
        out.append(FmuVariable("control.switch_on_s", "parameter", "fixed", "K_P_SWITCH", 0,
                               "time the controller is enabled (before: it tracks)", start=0.0))
    out.append(FmuVariable("line.max_tension_N", "parameter", "fixed", "K_P_MAXT", 0,
                           "runaway limit: a span tension above it ends the run (error)",
                           start=cfg.max_tension))
    return out
