"""A web line: its description (:class:`Line`) and its compiled form (:class:`CompiledLine`).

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
from collections.abc import Callable
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np

from webtension.core.types import FloatArray
from webtension.errors import ParameterError
from webtension.sim import physics as ph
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
from webtension.sim.elements import (
    ControlSpec,
    ElectroHydraulic,
    ElectroMechanical,
    Element,
    LineSettings,
    LoadCell,
    Span,
    WebSpec,
)

__all__ = ["CompiledLine", "Line", "builtin_line_path", "list_lines", "load_line"]

GRAVITY = 9.80665


@dataclass(frozen=True)
class CompiledLine:
    """A line as flat tables for the compiled kernels, with the names of everything.

    Parameters
    ----------
    tables : tuple of ndarray
        ``(ie, pe, isp, psp, ilc, plc, g)``: the integer/float tables of elements, spans,
        load cells and the whole line (layouts: constants of :mod:`webtension.sim.physics`).
    x0 : ndarray
        Operating point (steady state at the line's speed and tensions).
    u0 : ndarray
        Inputs at the operating point (all zero).
    state_names : tuple of str
        Name of each state, with its unit (``"span1.elastic_tension_N"``, ...).
    input_names : tuple of str
        Name of each input (``"<dancer>.velocity_cmd_m_s"``, ``"<roller>.speed_trim_m_s"``).
    aux_names : tuple of str
        Names of the auxiliary outputs the kernel fills (tensions, speeds, lengths...).
    state_owner : tuple of str
        Element, span or load cell each state belongs to.
    element_names, span_names, load_cell_names : tuple of str
        Names in path order.
    dancer_elements : tuple of int
        Indices of the dancer elements.
    """

    tables: tuple[np.ndarray, ...]
    x0: FloatArray
    u0: FloatArray
    state_names: tuple[str, ...]
    input_names: tuple[str, ...]
    aux_names: tuple[str, ...]
    state_owner: tuple[str, ...]
    element_names: tuple[str, ...]
    span_names: tuple[str, ...]
    load_cell_names: tuple[str, ...]
    dancer_elements: tuple[int, ...]

    @property
    def n_states(self) -> int:
        """Number of states."""
        return int(self.x0.shape[0])

    @property
    def n_aux(self) -> int:
        """Length of the auxiliary output vector."""
        return len(self.aux_names)

    def rhs(self, t: float, x: FloatArray, u: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Continuous right-hand side: ``(dx/dt, aux)`` at time ``t``, state ``x``, input ``u``.

        Parameters
        ----------
        t : float
            Time, s.
        x : ndarray
            State, laid out as :attr:`state_names`.
        u : ndarray
            Input, laid out as :attr:`input_names`.
        """
        return ph.line_rhs_python(t, np.asarray(x, dtype=float), np.asarray(u, dtype=float),
                                  self.tables)

    def derivative(self) -> Callable[[float, FloatArray, FloatArray], FloatArray]:
        """``f(t, x, u) -> dx/dt`` for linearization and ``scipy.integrate.solve_ivp``."""

        def f(t: float, x: FloatArray, u: FloatArray) -> FloatArray:
            return self.rhs(t, x, u)[0]

        return f

    def steady_state(self, x0: FloatArray | None = None, u: FloatArray | None = None, *,
                     tol: float = 1e-10) -> FloatArray:
        """An equilibrium near ``x0`` (default :attr:`x0`): ``dx/dt = 0`` for every state but
        the angles of out-of-round rollers and the radii of rolls (which move by design), with
        every roller round (the runout is a disturbance, not part of the equilibrium).

        Useful for linearizing a line with bearing friction, whose operating point ``x0``
        (uniform tension) is not exactly at rest. Solved by least squares (the web mass of an
        endless loop is conserved: the solution nearest ``x0`` is returned).

        Parameters
        ----------
        x0 : ndarray, optional
            Starting point.
        u : ndarray, optional
            Inputs (default zero).
        tol : float
            Tolerance on the scaled residual.

        Returns
        -------
        ndarray
            The equilibrium state.

        Examples
        --------
        The Fife rewind's bearing friction (1e-4 N m s at 25 rad/s, R = 0.06 m) needs the last
        span B ω / R = 0.042 N below the clutch's 66.7 N:

        >>> plant = load_line("fife").compile()
        >>> x = plant.steady_state()
        >>> k = plant.index("span18.elastic_tension_N")
        >>> round(float(x[k] - plant.x0[k]), 3)
        -0.042
        """
        from scipy.optimize import least_squares

        start = self.x0 if x0 is None else np.asarray(x0, dtype=float)
        uu = self.u0 if u is None else np.asarray(u, dtype=float)
        free = np.array([i for i, n in enumerate(self.state_names)
                         if not n.endswith(("angle_rad", "radius_m"))])
        scale = np.maximum(np.abs(start[free]), 1e-3)

        ie, pe, *rest = self.tables
        pe_round = pe.copy()  # the equilibrium of the line with round rollers
        for h in range(ph.N_HARM_MAX):
            pe_round[:, ph.PE_HARM + 3 * h + 1] = 0.0
        tables = (ie, pe_round, *rest)

        def residual(z: FloatArray) -> FloatArray:
            x = start.copy()
            x[free] = z * scale
            return ph.line_rhs_python(0.0, x, uu, tables)[0][free] / scale

        sol = least_squares(residual, start[free] / scale, xtol=tol, ftol=tol, gtol=tol,
                            method="trf")
        out = start.copy()
        out[free] = sol.x * scale
        return out

    def index(self, name: str) -> int:
        """Index of a state by name.

        Parameters
        ----------
        name : str
            A name of :attr:`state_names`.
        """
        try:
            return self.state_names.index(name)
        except ValueError:
            raise ParameterError("state", name, f"one of {list(self.state_names)}") from None

    def input_index(self, name: str) -> int:
        """Index of an input by name.

        Parameters
        ----------
        name : str
            A name of :attr:`input_names`.
        """
        try:
            return self.input_names.index(name)
        except ValueError:
            raise ParameterError("input", name, f"one of {list(self.input_names)}") from None

    def aux_index(self, name: str) -> int:
        """Index of an auxiliary output by name.

        Parameters
        ----------
        name : str
            A name of :attr:`aux_names`.
        """
        try:
            return self.aux_names.index(name)
        except ValueError:
            raise ParameterError("output", name, f"one of {list(self.aux_names)}") from None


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


def _compile(line: Line) -> CompiledLine:
    els = line.elements
    n_el = len(els)
    n_sp = len(line.spans)
    ea = line.web.ea
    names = [e.name for e in els]
    lc_names = [c.name for c in line.load_cells]
    span_names = [s.name for s in line.spans]
    endless = line.settings.topology == "endless"

    ie = np.full((n_el, ph.N_IE), -1, dtype=np.int64)
    pe = np.zeros((n_el, ph.N_PE))
    isp = np.zeros((n_sp, ph.N_IS), dtype=np.int64)
    psp = np.zeros((n_sp, ph.N_PS))
    ilc = np.zeros((len(line.load_cells), ph.N_ILC), dtype=np.int64)
    plc = np.zeros((len(line.load_cells), ph.N_PLC))
    g = np.array([ea, line.web.damping, 1.0 / ea])

    state_names: list[str] = []
    owner: list[str] = []
    x0: list[float] = []
    inputs: list[str] = []

    def add_state(name: str, who: str, value: float) -> int:
        state_names.append(f"{who}.{name}")
        owner.append(who)
        x0.append(value)
        return len(x0) - 1

    tensions = [line.span_tension(i) for i in range(n_sp)]
    strains = [t / ea for t in tensions]
    for i, s in enumerate(line.spans):
        add_state("elastic_tension_N", s.name, tensions[i])
        isp[i, ph.IS_UP] = i
        isp[i, ph.IS_DN] = (i + 1) % n_el
        psp[i, ph.PS_L] = s.length
        psp[i, ph.PS_INVL] = 1.0 / s.length

    for e_idx in range(n_el):
        span_in = e_idx - 1 if e_idx > 0 else (n_sp - 1 if endless else -1)
        span_out = e_idx if e_idx < n_sp else -1
        ie[e_idx, ph.IE_SPAN_IN] = span_in
        ie[e_idx, ph.IE_SPAN_OUT] = span_out

    # mass flow through the line, set by the master roller
    master = [i for i, e in enumerate(els) if e.drive is not None and e.drive.master]
    m_idx = master[0] if master else 0

    def strain_on(e_idx: int) -> float:
        s_in = int(ie[e_idx, ph.IE_SPAN_IN])
        if s_in >= 0:
            return strains[s_in]
        roll = els[e_idx].roll
        return roll.wound_strain if roll is not None else 0.0

    flow = line.settings.speed / (1.0 + strain_on(m_idx))

    def tension_of(span: int) -> float:
        return tensions[span] if span >= 0 else 0.0

    dancers: list[int] = []
    for e_idx, e in enumerate(els):
        row = pe[e_idx]
        who = e.name
        kind = {"idler": ph.KIND_IDLER, "driven": ph.KIND_DRIVEN, "unwind": ph.KIND_UNWIND,
                "rewind": ph.KIND_REWIND, "dancer": ph.KIND_DANCER}[e.kind]
        ie[e_idx, ph.IE_KIND] = kind
        web_speed = flow * (1.0 + strain_on(e_idx))
        radius = e.roll.radius if e.roll is not None else e.radius
        omega = web_speed / radius
        ie[e_idx, ph.IE_OMEGA] = add_state("omega_rad_s", who, omega)
        row[ph.PE_R] = e.roll.core_radius if e.roll is not None else e.radius
        row[ph.PE_J] = e.roll.core_inertia if e.roll is not None else e.inertia
        row[ph.PE_B] = e.friction
        ie[e_idx, ph.IE_NHARM] = 0
        if e.runout is not None:
            ie[e_idx, ph.IE_THETA] = add_state("angle_rad", who, 0.0)
            ie[e_idx, ph.IE_NHARM] = len(e.runout.harmonics)
            for h, (order, amp, phase) in enumerate(e.runout.harmonics):
                c = ph.PE_HARM + 3 * h
                row[c:c + 3] = (order, amp, phase)
            row[ph.PE_RUNOUT] = e.runout.length_factor
        if e.roll is not None:
            ie[e_idx, ph.IE_RADIUS] = add_state("radius_m", who, e.roll.radius)
            row[ph.PE_THICK] = line.web.thickness
            row[ph.PE_RHOW] = line.web.density * line.web.width
            row[ph.PE_ROLLDIR] = -1.0 if e.kind == "unwind" else 1.0
            row[ph.PE_EPS_IN] = e.roll.wound_strain
        inertia = row[ph.PE_J]
        if e.roll is not None:
            inertia += 0.5 * math.pi * row[ph.PE_RHOW] * (radius ** 4 - row[ph.PE_R] ** 4)
        t_in = tension_of(int(ie[e_idx, ph.IE_SPAN_IN]))
        t_out = tension_of(int(ie[e_idx, ph.IE_SPAN_OUT]))
        steady_torque = -radius * (t_out - t_in) + e.friction * omega
        del inertia

        d = e.drive
        ie[e_idx, ph.IE_DRIVE] = ph.DRIVE_NONE
        if d is not None:
            row[ph.PE_TMAX] = d.torque_limit
            row[ph.PE_BRAKE] = 1.0 if d.brake else 0.0
            row[ph.PE_KP] = d.kp
            row[ph.PE_KI] = d.ki
            if d.mode == "speed":
                ie[e_idx, ph.IE_DRIVE] = ph.DRIVE_SPEED
                row[ph.PE_VREF] = web_speed if d.speed is None or d.master else d.speed
                if d.master:
                    row[ph.PE_VREF] = line.settings.speed
                ie[e_idx, ph.IE_DRIVE_INT] = add_state("drive_integral_Nm", who, steady_torque)
                ie[e_idx, ph.IE_DRIVE_INPUT] = len(inputs)
                inputs.append(f"{who}.speed_trim_m_s")
            elif d.mode == "torque":
                ie[e_idx, ph.IE_DRIVE] = ph.DRIVE_TORQUE
                sign = _tension_sign(e)
                row[ph.PE_SIGN] = sign
                if d.tension is not None:
                    row[ph.PE_TENSION] = d.tension
                    row[ph.PE_TORQUE] = 0.0 if d.torque is None else d.torque
                else:
                    row[ph.PE_TORQUE] = steady_torque if d.torque is None else d.torque
            else:  # tension loop
                ie[e_idx, ph.IE_DRIVE] = ph.DRIVE_TENSION
                assert d.load_cell is not None
                lc = lc_names.index(d.load_cell)
                ie[e_idx, ph.IE_DRIVE_LC] = lc
                lc_span = span_names.index(line.load_cells[lc].span)
                sign = -1.0 if lc_span >= e_idx else 1.0
                row[ph.PE_SIGN] = sign
                t_ref = tensions[lc_span] if d.tension is None else d.tension
                row[ph.PE_TENSION] = t_ref
                z0 = sign * steady_torque - t_ref * radius
                ie[e_idx, ph.IE_DRIVE_INT] = add_state("drive_integral_Nm", who, z0)

        if e.dancer is not None:
            dn = e.dancer
            dancers.append(e_idx)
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
            row[ph.PE_VEPS] = 1.0e-3
            ie[e_idx, ph.IE_LOCKED] = 1 if dn.locked else 0
            pos0 = dn.initial_position
            web_load = dn.wrap * (t_in + t_out)
            load = dn.load
            if math.isnan(load):  # balanced_load: the load that holds x0 at equilibrium
                load = web_load + dn.stiffness * pos0 - dn.gravity
            elif dn.actuator is None and dn.stiffness > 0.0 and not dn.locked:
                pos0 = (load + dn.gravity - web_load) / dn.stiffness
                pos0 = min(max(pos0, dn.stroke_min), dn.stroke_max)
            row[ph.PE_FAIR] = load
            ie[e_idx, ph.IE_X] = add_state("position_m", who, pos0)
            ie[e_idx, ph.IE_V] = add_state("velocity_m_s", who, 0.0)
            need = web_load + dn.stiffness * pos0 - load - dn.gravity  # actuator force
            act = dn.actuator
            ie[e_idx, ph.IE_ACT] = ph.ACT_NONE
            a = row[ph.PE_ACT:]
            if isinstance(act, ElectroMechanical):
                ie[e_idx, ph.IE_ACT] = ph.ACT_ELECTRO_MECHANICAL
                a[AEM_OMEGA] = 2.0 * math.pi * act.bandwidth
                a[AEM_VMAX] = act.max_velocity
                a[AEM_KC] = act.stiffness
                a[AEM_BC] = act.damping
                a[AEM_BACKLASH] = 0.5 * act.backlash
                a[AEM_FMAX] = act.max_force
                offset = need / act.stiffness + math.copysign(0.5 * act.backlash, need)
                k0 = add_state("position_ref_m", who, pos0 + offset)
                add_state("carriage_m", who, pos0 + offset)
                assert N_AEM_STATES == 2
                ie[e_idx, ph.IE_ACT_STATE] = k0
                ie[e_idx, ph.IE_ACT_INPUT] = len(inputs)
                inputs.append(f"{who}.velocity_cmd_m_s")
            elif isinstance(act, ElectroHydraulic):
                ie[e_idx, ph.IE_ACT] = ph.ACT_ELECTRO_HYDRAULIC
                a[AEH_AREA] = act.area
                a[AEH_CH] = 4.0 * act.bulk_modulus / act.volume
                a[AEH_QMAX] = act.max_flow
                a[AEH_LEAK] = act.leakage
                a[AEH_PS] = act.supply_pressure
                a[AEH_KP] = act.kp
                a[AEH_KI] = act.ki
                a[AEH_OMEGA_S] = 2.0 * math.pi * act.sensor_bandwidth
                p0 = need / act.area
                k0 = add_state("position_ref_m", who, pos0)
                add_state("pressure_Pa", who, p0)
                add_state("valve_integral", who, act.leakage * p0 / act.max_flow)
                add_state("sensed_position_m", who, pos0)
                assert N_AEH_STATES == 4
                ie[e_idx, ph.IE_ACT_STATE] = k0
                ie[e_idx, ph.IE_ACT_INPUT] = len(inputs)
                inputs.append(f"{who}.velocity_cmd_m_s")

    for c_idx, cell in enumerate(line.load_cells):
        s_idx = span_names.index(cell.span)
        ilc[c_idx, ph.ILC_SPAN] = s_idx
        ilc[c_idx, ph.ILC_STATE] = add_state("filtered_N", cell.name, tensions[s_idx])
        plc[c_idx, ph.PLC_OMEGA] = 2.0 * math.pi * cell.bandwidth
        plc[c_idx, ph.PLC_NOISE] = cell.noise
        plc[c_idx, ph.PLC_RES] = cell.resolution

    for e_idx, e in enumerate(els):
        pe[e_idx, ph.PE_INVJ] = 1.0 / pe[e_idx, ph.PE_J]
        ie[e_idx, ph.IE_SIMPLE] = int(e.kind == "idler" and e.runout is None
                                      and e.drive is None and e.dancer is None)
    for i in range(n_sp):
        ends = (int(isp[i, ph.IS_UP]), int(isp[i, ph.IS_DN]))
        isp[i, ph.IS_MOVING] = int(any(els[k].dancer is not None or els[k].runout is not None
                                       for k in ends))

    aux_names = ([f"{s}.tension_N" for s in span_names]
                 + [f"{n}.speed_m_s" for n in names]
                 + [f"{s}.length_m" for s in span_names]
                 + [f"{n}.torque_Nm" for n in names]
                 + [f"{n}.actuator_force_N" for n in names])
    return CompiledLine(
        tables=(ie, pe, isp, psp, ilc, plc, g),
        x0=np.array(x0, dtype=float),
        u0=np.zeros(len(inputs)),
        state_names=tuple(state_names),
        input_names=tuple(inputs),
        aux_names=tuple(aux_names),
        state_owner=tuple(owner),
        element_names=tuple(names),
        span_names=tuple(span_names),
        load_cell_names=tuple(lc_names),
        dancer_elements=tuple(dancers),
    )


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


def load_line(name_or_path: str | Path) -> Line:
    """Read a line from a TOML file, or a built-in line by name.

    Parameters
    ----------
    name_or_path : str or Path
        A path to a ``.toml`` file, or the name of a built-in line (``"osu"``, ``"fife"``).

    Returns
    -------
    Line
        The validated line.
    """
    from webtension.sim.schema import parse_line

    text_name = str(name_or_path)
    path = Path(text_name)
    if not path.suffix and not path.exists() and text_name in list_lines():
        path = builtin_line_path(text_name)
    if not path.exists():
        raise ParameterError("line", text_name, f"an existing TOML file or one of the built-in "
                             f"lines {list_lines()}")
    return parse_line(path.read_text(encoding="utf-8"), filename=path.name, path=str(path))
