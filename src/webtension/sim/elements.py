"""The parts of a web line as small frozen dataclasses (SI units, already validated).

They are built by :mod:`webtension.sim.schema` from a TOML file (which converts units and
checks ranges, naming the file, table and key) and compiled by
:meth:`webtension.sim.line.Line.compile`. The TOML keys and their meaning are documented in
``docs/line-schema.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = [
    "ControlSpec",
    "Dancer",
    "Disturbance",
    "Drive",
    "Element",
    "ElectroHydraulic",
    "ElectroMechanical",
    "LineSettings",
    "LoadCell",
    "Roll",
    "Runout",
    "Slip",
    "Span",
    "Splice",
    "WebSpec",
    "ELEMENT_KINDS",
]

#: Element types a line's path may contain.
ELEMENT_KINDS = ("idler", "driven", "unwind", "rewind", "dancer")


@dataclass(frozen=True)
class WebSpec:
    """The web.

    Parameters
    ----------
    ea : float
        Axial stiffness E·A, N.
    thickness : float
        Thickness, m (for wound rolls; 0 when only EA was given and no roll needs it).
    width : float
        Width, m.
    density : float
        Density, kg/m³ (inertia of wound rolls).
    damping : float
        Visco-elastic coefficient c = η_v·A, N·s: tension t = EA ε + c dε/dt.
    """

    ea: float
    thickness: float = 0.0
    width: float = 0.0
    density: float = 1390.0
    damping: float = 0.0


@dataclass(frozen=True)
class Drive:
    """A motor, brake or clutch on a roller.

    Parameters
    ----------
    mode : str
        ``"speed"`` (PI speed loop on a web-speed reference), ``"torque"`` (open-loop torque,
        or a clutch/brake whose torque is ``tension · R``) or ``"tension"`` (PI on a load
        cell's filtered tension, feedforward ``tension · R``).
    speed : float or None
        Web-speed reference of a speed loop, m/s (None: the line speed, consistent with the
        span strains).
    kp, ki : float
        PI gains: speed loop in N·m/(rad/s) and N·m/rad; tension loop in N·m/N and N·m/(N·s).
    torque_limit : float
        Torque limit, N·m (inf: none).
    torque : float or None
        Constant torque of a torque drive, N·m (None: the steady-state torque at t = 0).
    tension : float or None
        Tension setpoint, N (tension loop, or the clutch/brake of a torque drive).
    load_cell : str or None
        Load cell read by a tension loop.
    brake : bool
        The torque may only oppose the web's motion (a brake).
    master : bool
        This roller sets the line speed (the master speed roller).
    ripple : tuple of (float, float, float)
        Speed ripple of a speed drive: ``(frequency Hz, amplitude m/s, phase rad)`` terms
        added to its web-speed reference (:mod:`webtension.sim.disturbances`).
    drift : float
        Rms of the random drift of its web-speed reference, m/s (0: none).
    drift_time : float
        Spacing of the drift's random knots, s.
    """

    mode: str
    speed: float | None = None
    kp: float = 0.0
    ki: float = 0.0
    torque_limit: float = float("inf")
    torque: float | None = None
    tension: float | None = None
    load_cell: str | None = None
    brake: bool = False
    master: bool = False
    ripple: tuple[tuple[float, float, float], ...] = ()
    drift: float = 0.0
    drift_time: float = 10.0


@dataclass(frozen=True)
class Runout:
    """An out-of-round roller: radius ``R + Σ a_h sin(n_h θ + φ_h)``.

    Parameters
    ----------
    harmonics : tuple of (float, float, float)
        ``(order n_h, amplitude a_h in m, phase φ_h in rad)``; order 1 is the eccentricity.
    length_factor : float
        Fraction of the runout that lengthens each adjacent span (0: speed effect only).
    """

    harmonics: tuple[tuple[float, float, float], ...]
    length_factor: float = 1.0


@dataclass(frozen=True)
class Roll:
    """A wound roll (unwind or rewind) whose radius and inertia change.

    Parameters
    ----------
    core_radius : float
        Core radius, m.
    core_inertia : float
        Inertia of core and shaft, kg·m².
    radius : float
        Radius at t = 0, m.
    wound_strain : float
        Strain of the web wound on an unwind roll (its wound-in tension / EA).
    """

    core_radius: float
    core_inertia: float
    radius: float
    wound_strain: float = 0.0


@dataclass(frozen=True)
class Slip:
    """Slip of the web on a roller (:mod:`webtension.sim.slip`): the capstan limit.

    Parameters
    ----------
    mu : float
        Friction coefficient between web and roller (> 0).
    wrap_angle : float
        Wrap angle of the web on the roller, rad (> 0).
    roughness : float
        Combined roughness of web and roller, m, for the air film's loss of friction with
        speed (0: no air film).
    air_viscosity : float
        Viscosity of the entrained air, Pa·s.
    """

    mu: float
    wrap_angle: float
    roughness: float = 0.0
    air_viscosity: float = 1.8e-5


@dataclass(frozen=True)
class ElectroMechanical:
    """Electro-mechanical actuator of an active dancer (see :mod:`webtension.sim.actuators`).

    Parameters
    ----------
    bandwidth : float
        Position-servo bandwidth, Hz.
    max_velocity : float
        Carriage velocity limit, m/s.
    stiffness, damping : float
        Coupling stiffness (N/m) and damping (N·s/m) between carriage and dancer roller.
    backlash : float
        Total backlash gap, m.
    max_force : float
        Force limit, N.
    """

    bandwidth: float
    max_velocity: float = float("inf")
    stiffness: float = 2.0e5
    damping: float = 200.0
    backlash: float = 0.0
    max_force: float = float("inf")


@dataclass(frozen=True)
class ElectroHydraulic:
    """Electro-hydraulic cylinder with its inner PI position loop (paper's Fig. 6).

    Parameters
    ----------
    area : float
        Piston area, m².
    bulk_modulus : float
        Effective bulk modulus of the oil, Pa.
    volume : float
        Total trapped volume V_t, m³.
    max_flow : float
        Valve flow at full opening, m³/s.
    leakage : float
        Leakage coefficient, m³/(s·Pa).
    supply_pressure : float
        Supply pressure, Pa (load pressure limit).
    kp, ki : float
        Inner PI gains on the ram position, 1/m and 1/(m·s) (valve opening in [-1, 1]).
    sensor_bandwidth : float
        Ram-position sensor bandwidth, Hz (0: ideal).
    """

    area: float
    bulk_modulus: float
    volume: float
    max_flow: float
    leakage: float
    supply_pressure: float
    kp: float
    ki: float
    sensor_bandwidth: float = 0.0


@dataclass(frozen=True)
class Dancer:
    """A dancer roller that translates (passive: spring/damper/air load; active: actuator).

    Parameters
    ----------
    mass : float
        Moving mass M, kg.
    stiffness : float
        Spring k, N/m (about x = 0, mid-stroke).
    damping : float
        Viscous damping b, N·s/m.
    wrap : float
        Wrap factor w: each adjacent span lengthens by ``w·x``; the web pulls ``w (t_in+t_out)``.
    stroke_min, stroke_max : float
        End stops, m (x = 0 is mid-stroke).
    load : float
        Constant load pushing +x (air cylinder pressure × bore area × cylinders), N.
    gravity : float
        Component of M·g along +x, N.
    coulomb : float
        Kinetic Coulomb friction of guide, seals and actuator gearing, N (stick-slip:
        :mod:`webtension.sim.friction`).
    coulomb_static : float or None
        Static (breakaway) friction level, N, ``>= coulomb`` (None: equal to ``coulomb``).
    stribeck_velocity : float
        Stribeck velocity, m/s (0: none; the level falls from static to kinetic over it).
    stick_band : float
        Stick-band tolerance of the stick-slip model, m/s (not a smoothing width).
    linear_velocity : float
        Velocity amplitude V at which linear models replace the friction by its describing
        function, a damper ``4 coulomb / (pi V)``, m/s (default 4/π mm/s: the damping
        ``coulomb / (1 mm/s)`` the old smoothing had at rest).
    stop_stiffness, stop_damping : float
        End-stop contact stiffness (N/m) and damping (N·s/m).
    locked : bool
        The dancer is held at its initial position.
    initial_position : float
        Position at t = 0, m.
    actuator : ElectroMechanical or ElectroHydraulic or None
        The actuator of an active dancer.
    """

    mass: float
    stiffness: float = 0.0
    damping: float = 0.0
    wrap: float = 1.0
    stroke_min: float = -float("inf")
    stroke_max: float = float("inf")
    load: float = 0.0
    gravity: float = 0.0
    coulomb: float = 0.0
    coulomb_static: float | None = None
    stribeck_velocity: float = 0.0
    stick_band: float = 1.0e-6
    linear_velocity: float = 4.0e-3 / math.pi
    stop_stiffness: float = 1.0e5
    stop_damping: float = 500.0
    locked: bool = False
    initial_position: float = 0.0
    actuator: ElectroMechanical | ElectroHydraulic | None = None


@dataclass(frozen=True)
class Element:
    """One roller of the path (its kind says which of the optional parts it has).

    Parameters
    ----------
    name : str
        Unique name (used in result columns: ``"<name>.speed_m_s"``).
    kind : str
        One of :data:`ELEMENT_KINDS`.
    radius : float
        Radius, m (for rolls: the core radius; see ``roll``).
    inertia : float
        Inertia, kg·m² (for rolls: see ``roll``).
    friction : float
        Bearing (viscous) friction B_f, N·m·s.
    coulomb_torque : float
        Kinetic Coulomb friction torque of the bearings, N·m (stick-slip).
    coulomb_torque_static : float or None
        Static (breakaway) bearing torque, N·m, ``>= coulomb_torque`` (None: equal to it).
    stribeck_velocity : float
        Stribeck velocity of the bearing friction at the roller's surface, m/s (0: none).
    stick_band : float
        Stick-band tolerance at the roller's surface, m/s (not a smoothing width).
    nip : bool
        A nip holds the web on this roller (no slip is assumed on every roller; the nip
        adds ``nip_inertia``).
    drive : Drive or None
        Motor, brake or clutch.
    roll : Roll or None
        Wound roll of an unwind or rewind.
    runout : Runout or None
        Out-of-round surface.
    dancer : Dancer or None
        Translating dancer roller.
    slip : Slip or None
        The web may slip on this roller (None: no slip, the default).
    """

    name: str
    kind: str
    radius: float
    inertia: float
    friction: float = 0.0
    coulomb_torque: float = 0.0
    coulomb_torque_static: float | None = None
    stribeck_velocity: float = 0.0
    stick_band: float = 1.0e-6
    nip: bool = False
    drive: Drive | None = None
    roll: Roll | None = None
    runout: Runout | None = None
    dancer: Dancer | None = None
    slip: Slip | None = None


@dataclass(frozen=True)
class Span:
    """A free span between two consecutive elements of the path.

    Parameters
    ----------
    name : str
        Unique name (result columns ``"<name>.tension_N"``).
    length : float
        Length with every dancer at x = 0, m.
    tension : float or None
        Operating tension, N (None: the line's tension).
    """

    name: str
    length: float
    tension: float | None = None


@dataclass(frozen=True)
class LoadCell:
    """A load cell measuring the tension of a span.

    Parameters
    ----------
    name : str
        Unique name (result columns ``"<name>.measured_N"``).
    span : str
        The span whose tension it measures.
    bandwidth : float
        First-order bandwidth, Hz.
    noise : float
        Gaussian noise (rms), N, added at each controller sample.
    resolution : float
        Quantization step, N (0: none).
    roller : str or None
        The roller it is mounted on (documentation; the measurement is the span tension).
    """

    name: str
    span: str
    bandwidth: float
    noise: float = 0.0
    resolution: float = 0.0
    roller: str | None = None


@dataclass(frozen=True)
class ControlSpec:
    """What an outer controller reads and drives.

    Parameters
    ----------
    sensor : str
        Load cell the controller reads.
    actuator : str
        Active dancer (its velocity command) or speed-driven roller (its speed trim, m/s).
    reference : float
        Reference tension, N.
    sample_period : float
        Sample period of the outer loop when the controller does not give one, s.
    dancer : str, optional
        Dancer whose position the controller reads (``signals[DANCER_POSITION]``) when the
        actuator is a roller's speed trim: the industrial dancer-position trim. Default: the
        actuator itself when it is a dancer, else none.
    """

    sensor: str
    actuator: str
    reference: float
    sample_period: float = 1.0e-3
    dancer: str | None = None


@dataclass(frozen=True)
class Disturbance:
    """The line's random disturbances (``[disturbance]``; the drives' ripple and drift are
    keys of their ``[element.drive]``).

    Parameters
    ----------
    seed : int
        Seed of every random disturbance of the line (drift, tension noise).
    tension_noise : float
        Rms of the broadband tension noise added to each listed span, N.
    noise_bandwidth : float
        Its bandwidth B, Hz (a new value every 1 / (2 B) s).
    spans : tuple of str
        The spans it acts on (every span when the file lists none).
    """

    seed: int = 0
    tension_noise: float = 0.0
    noise_bandwidth: float = 50.0
    spans: tuple[str, ...] = ()


@dataclass(frozen=True)
class Splice:
    """A splice at the unwind (``[[event]]`` of ``type = "splice"`` or ``"flying_splice"``):
    from ``time`` on the web leaving the unwind is a new one (:mod:`webtension.sim.splice`).

    Parameters
    ----------
    time : float
        When the splice is made, s (> 0).
    ea : float
        E·A of the new web, N.
    thickness, width : float
        Thickness and width of the new web, m.
    density : float
        Density of the new web, kg/m³.
    wound_strain : float
        Strain of the new web wound on the unwind (the roll's wound-in tension / EA).
    flying : bool
        A flying splice: the unwind roll is replaced by a new one at ``time``.
    radius : float
        Radius of the new roll, m (flying; otherwise the roll goes on at its radius).
    core_radius, core_inertia : float
        Core radius (m) and core inertia (kg·m²) of the roll after the splice.
    speed_mismatch : float
        Relative surface-speed error of the new roll when it is pasted (flying).
    source : str
        Where the event was given (``"<file>:<line> [event 1]"``), for error messages.
    """

    time: float
    ea: float
    thickness: float
    width: float
    density: float
    wound_strain: float
    flying: bool = False
    radius: float = 0.0
    core_radius: float = 0.0
    core_inertia: float = 0.0
    speed_mismatch: float = 0.0
    source: str = ""


@dataclass(frozen=True)
class LineSettings:
    """Whole-line settings.

    Parameters
    ----------
    name : str
        Name of the line.
    description : str
        One paragraph about it.
    topology : str
        ``"open"`` (unwind → rewind) or ``"endless"`` (the last span feeds the first roller).
    speed : float
        Line speed, m/s (web speed on the master roller).
    tension : float
        Operating tension, N.
    dt : float
        Default plant step, s.
    max_tension : float
        Tension above which the run is declared diverged, N.
    x_terms : bool
        Add the paper's X terms (eqs. 2 and 4) to the spans at each dancer
        (:mod:`webtension.sim.xterms`); False: conservation of mass alone.
    """

    name: str
    description: str
    topology: str
    speed: float
    tension: float
    dt: float = 1.0e-3
    max_tension: float = float("inf")
    x_terms: bool = False
