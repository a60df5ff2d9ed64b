"""A web line: its description (:class:`Line`) and its compiler (:meth:`Line.compile`).

>>> from webtension.sim import load_line
>>> line = load_line("osu")
>>> [e.name for e in line.elements][:3]
['master', 'ecc', 'idler1']
>>> plant = line.compile()
>>> plant.state_names[0]
'span1.elastic_tension_N'
>>> dx, aux = plant.rhs(0.0, plant.x0, plant.u0)
>>> round(float(aux[plant.aux_index("span6.tension_N")]), 6)
36.5
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np

from webtension.errors import ParameterError
from webtension.sim import physics as ph
from webtension.sim import slip as sl
from webtension.sim import splice as spl
from webtension.sim.actuators import (
    AEH_AREA,
    AEH_CH,
    AEH_KI,
    AEH_KP,
    AEH_LEAK,
    AEH_OMEGA_S,
    AEH_PS,
    AEH_QMAX,
    AEM_BACKLASH,
    AEM_BC,
    AEM_FMAX,
    AEM_KC,
    AEM_OMEGA,
    AEM_VMAX,
    N_AEH_STATES,
    N_AEM_STATES,
)
from webtension.sim.compiled import CompiledLine
from webtension.sim.elements import (
    ControlSpec,
    Disturbance,
    ElectroHydraulic,
    ElectroMechanical,
    Element,
    LineSettings,
    LoadCell,
    Span,
    Splice,
    WebSpec,
)
from webtension.sim.xterms import fill_x_terms

__all__ = ["CompiledLine", "Line", "builtin_line_path", "list_lines"]

GRAVITY = 9.80665


@dataclass(frozen=True)
class Line:
    """A web line: web, path of elements, spans, load cells, control wiring and settings.

    Parameters
    ----------
    settings : LineSettings
        Name, topology, operating speed and tension, default step.
    web : WebSpec
        The web.
    elements : tuple of Element
        The path, in the direction of web travel.
    spans : tuple of Span
        Span i runs from element i to element i + 1 (endless: the last to the first).
    load_cells : tuple of LoadCell
        Load cells.
    control : ControlSpec or None
        Sensor and actuator of the outer controller.
    disturbance : Disturbance
        Seed and broadband tension noise (``[disturbance]``).
    events : tuple of Splice
        Splices (``[[event]]``, at most one; :mod:`webtension.sim.splice`).
    source : str
        The TOML text the line was read from ("" when built in Python).
    path : str
        The file it was read from ("" when built in Python).
    """

    settings: LineSettings
    web: WebSpec
    elements: tuple[Element, ...]
    spans: tuple[Span, ...]
    load_cells: tuple[LoadCell, ...] = ()
    control: ControlSpec | None = None
    disturbance: Disturbance = field(default_factory=Disturbance)
    events: tuple[Splice, ...] = ()
    source: str = field(default="", repr=False, compare=False)
    path: str = ""

    @property
    def name(self) -> str:
        """The line's name."""
        return self.settings.name

    def element(self, name: str) -> Element:
        """The element called ``name``.

        Parameters
        ----------
        name : str
            Element name.
        """
        for e in self.elements:
            if e.name == name:
                return e
        raise ParameterError("element", name, f"one of {[e.name for e in self.elements]}")

    def span_tension(self, i: int) -> float:
        """Operating tension of span ``i``, N.

        Parameters
        ----------
        i : int
            Span index.
        """
        t = self.spans[i].tension
        return self.settings.tension if t is None else t

    def with_locked(self, *names: str, locked: bool = True) -> Line:
        """A copy with the named dancers locked (or unlocked with ``locked=False``).

        Parameters
        ----------
        *names : str
            Dancer names; none means every dancer.
        locked : bool
            Lock (True) or release (False).

        Examples
        --------
        >>> from webtension.sim import load_line
        >>> line = load_line("osu").with_locked()
        >>> all(e.dancer.locked for e in line.elements if e.dancer)
        True
        """
        targets = set(names) if names else {e.name for e in self.elements if e.dancer}
        for name in targets:
            if self.element(name).dancer is None:
                raise ParameterError("dancer", name, "the name of a dancer element")
        new = []
        for e in self.elements:
            if e.name in targets and e.dancer is not None:
                e = dataclasses.replace(e, dancer=dataclasses.replace(e.dancer, locked=locked))
            new.append(e)
        return dataclasses.replace(self, elements=tuple(new))

    def with_settings(self, **changes: float | str) -> Line:
        """A copy with changed settings (``speed``, ``tension``, ``dt``...).

        Parameters
        ----------
        **changes : float or str
            Fields of :class:`LineSettings`.
        """
        return dataclasses.replace(self, settings=dataclasses.replace(self.settings,
                                                                      **changes))  # type: ignore[arg-type]

    def with_events(self, *events: Splice) -> Line:
        """A copy with these splices added to the file's (``simulate --event``).

        Parameters
        ----------
        *events : Splice
            Splices (:func:`webtension.sim.schema_event.parse_event_option`).

        Returns
        -------
        Line
            The line with the events (at most one splice in all).

        Examples
        --------
        >>> from webtension.sim import load_line
        >>> from webtension.sim.schema_event import parse_event_option
        >>> line = load_line("fife")
        >>> s = parse_event_option("type = splice; time = 1 s", line.web, line.elements, "open")
        >>> len(line.with_events(s).events)
        1
        """
        every = self.events + tuple(events)
        if len(every) > 1:
            raise ParameterError("event", len(every), "at most one splice per line (the "
                                 "splice's front is one state)",
                                 every[-1].source or self.path or self.name)
        return dataclasses.replace(self, events=every)

    def to_toml(self) -> str:
        """The TOML text of the line (the file it came from)."""
        if not self.source:
            raise ParameterError("source", self.name, "a line read from a TOML file")
        return self.source

    # ------------------------------------------------------------------ compile
    def compile(self) -> CompiledLine:
        """Compile the line into kernel tables and its operating point.

        Returns
        -------
        CompiledLine
            Tables, steady-state initial state ``x0`` and the names of states, inputs and
            outputs. States, in order: one elastic tension per span; then per element its
            angular speed (and angle if out-of-round, radius if a roll, drive integral if a
            PI drive, position/velocity and actuator states if a dancer); then one filtered
            tension per load cell.
        """
        return _compile(self)


class _Tables:
    """The tables, states and inputs of a line being compiled, filled element by element."""

    def __init__(self, line: Line) -> None:
        self.line = line
        n_el, n_sp, n_lc = len(line.elements), len(line.spans), len(line.load_cells)
        ea = line.web.ea
        self.ie = np.full((n_el, ph.N_IE), -1, dtype=np.int64)
        self.pe = np.zeros((n_el, ph.N_PE))
        self.isp = np.zeros((n_sp, ph.N_IS), dtype=np.int64)
        self.psp = np.zeros((n_sp, ph.N_PS))
        self.ilc = np.zeros((n_lc, ph.N_ILC), dtype=np.int64)
        self.plc = np.zeros((n_lc, ph.N_PLC))
        self.g = np.zeros(ph.N_G)
        self.g[ph.G_EA] = ea
        self.g[ph.G_VISC] = line.web.damping
        self.g[ph.G_INV_EA] = 1.0 / ea
        self.g[ph.G_SEED] = float(line.disturbance.seed)
        self.state_names: list[str] = []
        self.owner: list[str] = []
        self.x0: list[float] = []
        self.inputs: list[str] = []
        self.dancers: list[int] = []
        self.tensions = [line.span_tension(i) for i in range(n_sp)]
        self.strains = [t / ea for t in self.tensions]
        self.span_names = [sp.name for sp in line.spans]
        self.lc_names = [c.name for c in line.load_cells]

    def add_state(self, name: str, who: str, value: float) -> int:
        self.state_names.append(f"{who}.{name}")
        self.owner.append(who)
        self.x0.append(value)
        return len(self.x0) - 1

    def add_input(self, name: str) -> int:
        self.inputs.append(name)
        return len(self.inputs) - 1

    def strain_on(self, e_idx: int) -> float:
        """Strain of the web arriving on element ``e_idx`` (a roll: its wound-in strain)."""
        s_in = int(self.ie[e_idx, ph.IE_SPAN_IN])
        if s_in >= 0:
            return self.strains[s_in]
        roll = self.line.elements[e_idx].roll
        return roll.wound_strain if roll is not None else 0.0

    def tension_of(self, span: int) -> float:
        return self.tensions[span] if span >= 0 else 0.0


def _compile(line: Line) -> CompiledLine:
    b = _Tables(line)
    els = line.elements
    n_sp = len(line.spans)
    for i, sp in enumerate(line.spans):
        b.add_state("elastic_tension_N", sp.name, b.tensions[i])
        b.isp[i, ph.IS_UP] = i
        b.isp[i, ph.IS_DN] = (i + 1) % len(els)
        b.psp[i, ph.PS_L] = sp.length
        b.psp[i, ph.PS_INVL] = 1.0 / sp.length
        dist = line.disturbance
        if dist.tension_noise > 0.0 and (not dist.spans or sp.name in dist.spans):
            b.psp[i, ph.PS_NOISE] = dist.tension_noise
            b.psp[i, ph.PS_NOISE_HOLD] = 0.5 / dist.noise_bandwidth
    endless = line.settings.topology == "endless"
    for e_idx in range(len(els)):
        b.ie[e_idx, ph.IE_SPAN_IN] = e_idx - 1 if e_idx > 0 else (n_sp - 1 if endless else -1)
        b.ie[e_idx, ph.IE_SPAN_OUT] = e_idx if e_idx < n_sp else -1
    # mass flow through the line, set by the master roller
    master = [i for i, e in enumerate(els) if e.drive is not None and e.drive.master]
    flow = line.settings.speed / (1.0 + b.strain_on(master[0] if master else 0))
    for e_idx, e in enumerate(els):
        web_speed, radius, steady_torque = _roller(b, e_idx, e, flow)
        if e.drive is not None:
            _drive(b, e_idx, e, web_speed, radius, steady_torque)
        if e.dancer is not None:
            _dancer(b, e_idx, e)
    for c_idx, cell in enumerate(line.load_cells):
        s_idx = b.span_names.index(cell.span)
        b.ilc[c_idx, ph.ILC_SPAN] = s_idx
        b.ilc[c_idx, ph.ILC_STATE] = b.add_state("filtered_N", cell.name, b.tensions[s_idx])
        b.plc[c_idx, ph.PLC_OMEGA] = 2.0 * math.pi * cell.bandwidth
        b.plc[c_idx, ph.PLC_NOISE] = cell.noise
        b.plc[c_idx, ph.PLC_RES] = cell.resolution
    for e_idx, e in enumerate(els):
        b.pe[e_idx, ph.PE_INVJ] = 1.0 / b.pe[e_idx, ph.PE_J]
        b.ie[e_idx, ph.IE_SIMPLE] = int(e.kind == "idler" and e.runout is None
                                        and e.drive is None and e.dancer is None
                                        and e.coulomb_torque == 0.0)
        if e.coulomb_torque > 0.0:
            b.ie[e_idx, ph.IE_STICK_W] = b.ie[e_idx, ph.IE_OMEGA]
        if e.slip is not None:
            _slip(b, e_idx, e)
        dn = e.dancer
        if dn is not None and dn.coulomb > 0.0 and not dn.locked:
            b.ie[e_idx, ph.IE_STICK_V] = b.ie[e_idx, ph.IE_V]
    b.g[ph.G_NOISE] = float(bool((b.psp[:, ph.PS_NOISE] > 0.0).any()))
    b.g[ph.G_DRIVE_DIST] = float(any(e.drive is not None and e.drive.mode == "speed"
                                     and (e.drive.ripple or e.drive.drift > 0.0)
                                     for e in els))
    b.g[ph.G_STICK] = float(bool((b.ie[:, ph.IE_STICK_V] >= 0).any()
                                 or (b.ie[:, ph.IE_STICK_W] >= 0).any()))
    for i in range(n_sp):
        ends = (int(b.isp[i, ph.IS_UP]), int(b.isp[i, ph.IS_DN]))
        b.isp[i, ph.IS_MOVING] = int(any(els[k].dancer is not None or els[k].runout is not None
                                         for k in ends))
    if line.events:
        _splice(b, line.events[0])
    if line.settings.x_terms:
        fill_x_terms(b.ie, b.pe, b.isp, b.psp, b.x0, line.settings.speed)
    names = [e.name for e in els]
    aux_names = ([f"{sp}.tension_N" for sp in b.span_names]
                 + [f"{n}.speed_m_s" for n in names]
                 + [f"{sp}.length_m" for sp in b.span_names]
                 + [f"{n}.torque_Nm" for n in names]
                 + [f"{n}.actuator_force_N" for n in names])
    return CompiledLine(
        tables=ph.LineTables(b.ie, b.pe, b.isp, b.psp, b.ilc, b.plc, b.g),
        x0=np.array(b.x0, dtype=float),
        u0=np.zeros(len(b.inputs)),
        state_names=tuple(b.state_names),
        input_names=tuple(b.inputs),
        aux_names=tuple(aux_names),
        state_owner=tuple(b.owner),
        element_names=tuple(names),
        span_names=tuple(b.span_names),
        load_cell_names=tuple(b.lc_names),
        dancer_elements=tuple(b.dancers),
    )


def _slip(b: _Tables, e_idx: int, e: Element) -> None:
    """A roller the web may slip on: its capstan columns and its slip distance (slip.py)."""
    assert e.slip is not None
    row = b.pe[e_idx]
    row[sl.PE_SLIP_MU] = e.slip.mu
    row[sl.PE_SLIP_WRAP] = e.slip.wrap_angle
    row[sl.PE_SLIP_ROUGH] = e.slip.roughness
    row[sl.PE_SLIP_AIR] = 12.0 * e.slip.air_viscosity * b.line.web.width
    b.ie[e_idx, sl.IE_SLIP] = b.add_state("slip_m", e.name, 0.0)
    b.g[sl.G_SLIP] = 1.0


def _splice(b: _Tables, sp: Splice) -> None:
    """The splice's slots of ``g`` and its state: the new web paid out (splice.py)."""
    g = b.g
    unwind = b.line.elements[0]
    g[spl.G_SPLICE] = 1.0
    g[spl.G_SPL_T] = sp.time
    g[spl.G_SPL_STATE] = b.add_state("splice_front_m", unwind.name, 0.0)
    g[spl.G_SPL_RATIO] = b.line.web.ea / sp.ea - 1.0
    g[spl.G_SPL_INV_EA] = 1.0 / sp.ea
    g[spl.G_SPL_EPS_W] = sp.wound_strain
    g[spl.G_SPL_THICK] = sp.thickness
    g[spl.G_SPL_RHOW] = sp.density * sp.width
    g[spl.G_SPL_CORE_R] = sp.core_radius
    g[spl.G_SPL_CORE_J] = sp.core_inertia
    g[spl.G_SPL_FLYING] = 1.0 if sp.flying else 0.0
    g[spl.G_SPL_RADIUS] = sp.radius
    g[spl.G_SPL_MISMATCH] = sp.speed_mismatch
    g[spl.G_SPL_KR] = float(b.ie[0, ph.IE_RADIUS])
    g[spl.G_SPL_KW] = float(b.ie[0, ph.IE_OMEGA])


def _roller(b: _Tables, e_idx: int, e: Element, flow: float) -> tuple[float, float, float]:
    """Rotation of element ``e_idx`` (speed, runout, roll); returns its web speed, radius and
    the torque that holds it steady."""
    row = b.pe[e_idx]
    who = e.name
    b.ie[e_idx, ph.IE_KIND] = {"idler": ph.KIND_IDLER, "driven": ph.KIND_DRIVEN,
                               "unwind": ph.KIND_UNWIND, "rewind": ph.KIND_REWIND,
                               "dancer": ph.KIND_DANCER}[e.kind]
    web_speed = flow * (1.0 + b.strain_on(e_idx))
    radius = e.roll.radius if e.roll is not None else e.radius
    omega = web_speed / radius
    b.ie[e_idx, ph.IE_OMEGA] = b.add_state("omega_rad_s", who, omega)
    row[ph.PE_R] = e.roll.core_radius if e.roll is not None else e.radius
    row[ph.PE_J] = e.roll.core_inertia if e.roll is not None else e.inertia
    row[ph.PE_B] = e.friction
    row[ph.PE_TCOUL] = e.coulomb_torque
    row[ph.PE_TSTAT] = (e.coulomb_torque if e.coulomb_torque_static is None
                        else e.coulomb_torque_static)
    row[ph.PE_WSTRIB] = e.stribeck_velocity / e.radius
    row[ph.PE_WSTICK] = e.stick_band / e.radius
    b.ie[e_idx, ph.IE_NHARM] = 0
    b.ie[e_idx, ph.IE_NRIPPLE] = 0
    if e.runout is not None:
        b.ie[e_idx, ph.IE_THETA] = b.add_state("angle_rad", who, 0.0)
        b.ie[e_idx, ph.IE_NHARM] = len(e.runout.harmonics)
        for h, (order, amp, phase) in enumerate(e.runout.harmonics):
            c = ph.PE_HARM + 3 * h
            row[c:c + 3] = (order, amp, phase)
        row[ph.PE_RUNOUT] = e.runout.length_factor
    if e.roll is not None:
        web = b.line.web
        b.ie[e_idx, ph.IE_RADIUS] = b.add_state("radius_m", who, e.roll.radius)
        row[ph.PE_THICK] = web.thickness
        row[ph.PE_RHOW] = web.density * web.width
        row[ph.PE_ROLLDIR] = -1.0 if e.kind == "unwind" else 1.0
        row[ph.PE_EPS_IN] = e.roll.wound_strain
    t_in = b.tension_of(int(b.ie[e_idx, ph.IE_SPAN_IN]))
    t_out = b.tension_of(int(b.ie[e_idx, ph.IE_SPAN_OUT]))
    b.ie[e_idx, ph.IE_DRIVE] = ph.DRIVE_NONE
    # the bearings' kinetic Coulomb torque is part of the torque that keeps it turning
    return web_speed, radius, (-radius * (t_out - t_in) + e.friction * omega
                               + math.copysign(e.coulomb_torque, omega))


def _drive(b: _Tables, e_idx: int, e: Element, web_speed: float, radius: float,
           steady_torque: float) -> None:
    """The drive of element ``e_idx``: speed loop, torque (clutch/brake) or tension loop."""
    d = e.drive
    assert d is not None
    row = b.pe[e_idx]
    who = e.name
    row[ph.PE_TMAX] = d.torque_limit
    row[ph.PE_BRAKE] = 1.0 if d.brake else 0.0
    row[ph.PE_KP] = d.kp
    row[ph.PE_KI] = d.ki
    b.ie[e_idx, ph.IE_NRIPPLE] = 0
    if d.mode == "speed":
        b.ie[e_idx, ph.IE_DRIVE] = ph.DRIVE_SPEED
        b.ie[e_idx, ph.IE_NRIPPLE] = len(d.ripple)
        for h, (freq, amp, phase) in enumerate(d.ripple):
            c = ph.PE_RIPPLE + 3 * h
            row[c:c + 3] = (2.0 * math.pi * freq, amp, phase)
        row[ph.PE_DRIFT] = d.drift
        row[ph.PE_DRIFT_T] = d.drift_time
        row[ph.PE_VREF] = web_speed if d.speed is None or d.master else d.speed
        if d.master:
            row[ph.PE_VREF] = b.line.settings.speed
        b.ie[e_idx, ph.IE_DRIVE_INT] = b.add_state("drive_integral_Nm", who, steady_torque)
        b.ie[e_idx, ph.IE_DRIVE_INPUT] = b.add_input(f"{who}.speed_trim_m_s")
    elif d.mode == "torque":
        b.ie[e_idx, ph.IE_DRIVE] = ph.DRIVE_TORQUE
        row[ph.PE_SIGN] = _tension_sign(e)
        if d.tension is not None:
            row[ph.PE_TENSION] = d.tension
            row[ph.PE_TORQUE] = 0.0 if d.torque is None else d.torque
        else:
            row[ph.PE_TORQUE] = steady_torque if d.torque is None else d.torque
    else:  # tension loop
        b.ie[e_idx, ph.IE_DRIVE] = ph.DRIVE_TENSION
        assert d.load_cell is not None
        lc = b.lc_names.index(d.load_cell)
        b.ie[e_idx, ph.IE_DRIVE_LC] = lc
        lc_span = b.span_names.index(b.line.load_cells[lc].span)
        sign = -1.0 if lc_span >= e_idx else 1.0
        row[ph.PE_SIGN] = sign
        t_ref = b.tensions[lc_span] if d.tension is None else d.tension
        row[ph.PE_TENSION] = t_ref
        z0 = sign * steady_torque - t_ref * radius
        b.ie[e_idx, ph.IE_DRIVE_INT] = b.add_state("drive_integral_Nm", who, z0)


def _dancer(b: _Tables, e_idx: int, e: Element) -> None:
    """The dancer of element ``e_idx``: its carriage and, if active, its actuator."""
    dn = e.dancer
    assert dn is not None
    row = b.pe[e_idx]
    who = e.name
    b.dancers.append(e_idx)
    row[ph.PE_M] = dn.mass
    row[ph.PE_K] = dn.stiffness
    row[ph.PE_BD] = dn.damping
    row[ph.PE_WRAP] = dn.wrap
    row[ph.PE_FG] = dn.gravity
    row[ph.PE_XMIN] = dn.stroke_min
    row[ph.PE_XMAX] = dn.stroke_max
    row[ph.PE_KSTOP] = dn.stop_stiffness
    row[ph.PE_BSTOP] = dn.stop_damping
    row[ph.PE_FCOUL] = dn.coulomb
    row[ph.PE_FSTAT] = dn.coulomb if dn.coulomb_static is None else dn.coulomb_static
    row[ph.PE_VSTRIB] = dn.stribeck_velocity
    row[ph.PE_VSTICK] = dn.stick_band
    row[ph.PE_VLIN] = dn.linear_velocity
    b.ie[e_idx, ph.IE_LOCKED] = 1 if dn.locked else 0
    pos0 = dn.initial_position
    t_in = b.tension_of(int(b.ie[e_idx, ph.IE_SPAN_IN]))
    t_out = b.tension_of(int(b.ie[e_idx, ph.IE_SPAN_OUT]))
    web_load = dn.wrap * (t_in + t_out)
    load = dn.load
    if math.isnan(load):  # balanced_load: the load that holds x0 at equilibrium
        load = web_load + dn.stiffness * pos0 - dn.gravity
    elif dn.actuator is None and dn.stiffness > 0.0 and not dn.locked:
        pos0 = (load + dn.gravity - web_load) / dn.stiffness
        pos0 = min(max(pos0, dn.stroke_min), dn.stroke_max)
    row[ph.PE_FAIR] = load
    b.ie[e_idx, ph.IE_X] = b.add_state("position_m", who, pos0)
    b.ie[e_idx, ph.IE_V] = b.add_state("velocity_m_s", who, 0.0)
    need = web_load + dn.stiffness * pos0 - load - dn.gravity  # actuator force
    act = dn.actuator
    b.ie[e_idx, ph.IE_ACT] = ph.ACT_NONE
    a = row[ph.PE_ACT:]
    if isinstance(act, ElectroMechanical):
        b.ie[e_idx, ph.IE_ACT] = ph.ACT_ELECTRO_MECHANICAL
        a[AEM_OMEGA] = 2.0 * math.pi * act.bandwidth
        a[AEM_VMAX] = act.max_velocity
        a[AEM_KC] = act.stiffness
        a[AEM_BC] = act.damping
        a[AEM_BACKLASH] = 0.5 * act.backlash
        a[AEM_FMAX] = act.max_force
        offset = need / act.stiffness + math.copysign(0.5 * act.backlash, need)
        k0 = b.add_state("position_ref_m", who, pos0 + offset)
        b.add_state("carriage_m", who, pos0 + offset)
        assert N_AEM_STATES == 2
    elif isinstance(act, ElectroHydraulic):
        b.ie[e_idx, ph.IE_ACT] = ph.ACT_ELECTRO_HYDRAULIC
        a[AEH_AREA] = act.area
        a[AEH_CH] = 4.0 * act.bulk_modulus / act.volume
        a[AEH_QMAX] = act.max_flow
        a[AEH_LEAK] = act.leakage
        a[AEH_PS] = act.supply_pressure
        a[AEH_KP] = act.kp
        a[AEH_KI] = act.ki
        a[AEH_OMEGA_S] = 2.0 * math.pi * act.sensor_bandwidth
        p0 = need / act.area
        k0 = b.add_state("position_ref_m", who, pos0)
        b.add_state("pressure_Pa", who, p0)
        b.add_state("valve_integral", who, act.leakage * p0 / act.max_flow)
        b.add_state("sensed_position_m", who, pos0)
        assert N_AEH_STATES == 4
    else:
        return
    b.ie[e_idx, ph.IE_ACT_STATE] = k0
    b.ie[e_idx, ph.IE_ACT_INPUT] = b.add_input(f"{who}.velocity_cmd_m_s")


def _tension_sign(e: Element) -> float:
    """-1 for an unwind (holds the web back), +1 otherwise (pulls the web forward)."""
    if e.kind == "unwind":
        return -1.0
    return 1.0


# ---------------------------------------------------------------------- loading


def list_lines() -> list[str]:
    """Names of the built-in lines.

    Examples
    --------
    >>> {"osu", "fife"} <= set(list_lines())
    True
    """
    folder = resources.files("webtension") / "lines"
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml"))


def builtin_line_path(name: str) -> Path:
    """Path of the built-in line ``name``.

    Parameters
    ----------
    name : str
        One of :func:`list_lines`.
    """
    if name not in list_lines():
        raise ParameterError("line", name, f"a TOML file or one of the built-in lines "
                             f"{list_lines()}")
    return Path(str(resources.files("webtension") / "lines" / f"{name}.toml"))
