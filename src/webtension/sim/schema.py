"""Parse and validate a line description (TOML) into a :class:`~webtension.sim.line.Line`.

Every error is a :class:`~webtension.errors.ParameterError` whose source reads
``"<file>:<line> [<table>] <key>"``: the file, the line number (found by locating the key
inside its table in the raw text; ``tomllib`` itself gives none), the table and the key.
Quantities accept plain SI numbers or strings with units (``"1.2 m"``, ``"56 fpm"``,
``"40 psi"``). The schema is documented in ``docs/line-schema.md``.

>>> text = '''
... [line]
... name = "demo"
... topology = "endless"
... speed = "1 m/s"
... tension = "-5 N"
... '''
>>> try:
...     parse_line(text, filename="demo.toml")
... except ParameterError as exc:
...     print(exc)
demo.toml:6 [line] tension: tension = '-5 N' is not allowed: must be > 0 (force)
"""

from __future__ import annotations

import math
import re
from typing import Any

from webtension.errors import ParameterError
from webtension.sim._schema_table import GRAVITY, SourceMap, Table
from webtension.sim.elements import (
    ELEMENT_KINDS,
    ControlSpec,
    Dancer,
    Drive,
    ElectroHydraulic,
    ElectroMechanical,
    Element,
    LineSettings,
    LoadCell,
    Roll,
    Runout,
    Span,
    WebSpec,
)
from webtension.sim.schema_disturbance import parse_disturbance, parse_drive_disturbance
from webtension.sim.schema_event import parse_events
from webtension.sim.schema_friction import parse_friction
from webtension.sim.schema_slip import check_slip, parse_slip

__all__ = ["SourceMap", "Table", "parse_line"]

def parse_line(text: str, *, filename: str = "<line>", path: str = "") -> Any:
    """Parse a TOML line description into a validated :class:`~webtension.sim.line.Line`.

    Parameters
    ----------
    text : str
        The TOML text.
    filename : str
        Name used in error messages.
    path : str
        The file's path, recorded on the line.

    Returns
    -------
    Line
        The line.
    """
    from webtension.io.bounded import load_toml
    from webtension.sim.line import Line

    try:
        data = load_toml(text, "toml", filename)
    except ParameterError as exc:
        match = re.search(r"line (\d+)", str(exc.allowed))
        where = f"{filename}:{match.group(1)}" if match else filename
        raise ParameterError("toml", exc.value, exc.allowed, where) from None
    smap = SourceMap(text)
    root = Table(data, (), "top level", filename, smap)

    settings_t = root.sub("line", "line")
    if settings_t is None:
        raise ParameterError("line", None, "a [line] table", filename)
    # Deleting "tension" must blame "tension", not suggest that max_tension is its typo.
    settings_t.known = frozenset({"name", "description", "topology", "speed", "tension", "dt",
                                  "max_tension", "x_terms"})
    settings = LineSettings(
        name=settings_t.string("name"),
        description=settings_t.string("description", ""),
        topology=settings_t.string("topology", choices=("open", "endless")),
        speed=settings_t.quantity("speed", "speed", minimum=0.0, strict=True),
        tension=settings_t.quantity("tension", "force", minimum=0.0, strict=True),
        dt=settings_t.quantity("dt", "time", 1.0e-3, minimum=0.0, strict=True),
        max_tension=settings_t.quantity("max_tension", "force", math.inf, minimum=0.0,
                                        strict=True),
        x_terms=settings_t.boolean("x_terms", False),
    )
    settings_t.finish()
    _check_settings(settings, settings_t)

    web = _parse_web(root.sub("web", "web"), filename)
    elements_raw = root.raw("element", [])
    if not isinstance(elements_raw, list) or len(elements_raw) < 2:
        raise ParameterError("element", elements_raw, "at least two [[element]] tables",
                             filename)
    elements = []
    for i, item in enumerate(elements_raw):
        name = item.get("name", f"#{i + 1}") if isinstance(item, dict) else f"#{i + 1}"
        t = Table(item, ("element", i), f"element '{name}'", filename, smap)
        elements.append(_parse_element(t, web, settings))
    _check_unique(elements, smap, filename)  # before the spans that refer to the names
    _check_topology(settings, elements, smap, filename)
    spans_raw = root.raw("span", [])
    if not isinstance(spans_raw, list):
        raise ParameterError("span", spans_raw, "[[span]] tables", filename)
    spans = []
    element_names = [e.name for e in elements]
    n_el = len(elements)
    expected = n_el if settings.topology == "endless" else n_el - 1
    for i, item in enumerate(spans_raw):
        name = item.get("name", f"#{i + 1}") if isinstance(item, dict) else f"#{i + 1}"
        t = Table(item, ("span", i), f"span '{name}'", filename, smap)
        spans.append(_parse_span(t, i, element_names))
    if len(spans) != expected:
        raise ParameterError("span", len(spans),
                             f"{expected} [[span]] tables for {n_el} elements in an "
                             f"{settings.topology} line", filename)
    # Span i runs from element i to element i + 1 (the last back to the first when endless).
    ends = {s.name: (element_names[i], element_names[(i + 1) % n_el])
            for i, s in enumerate(spans)}
    cells = []
    cells_raw = root.raw("load_cell", [])
    if not isinstance(cells_raw, list):
        raise ParameterError("load_cell", cells_raw, "[[load_cell]] tables", filename)
    for i, item in enumerate(cells_raw):
        name = item.get("name", f"#{i + 1}") if isinstance(item, dict) else f"#{i + 1}"
        t = Table(item, ("load_cell", i), f"load_cell '{name}'", filename, smap)
        cells.append(_parse_load_cell(t, ends, element_names))
    disturbance = parse_disturbance(root.sub("disturbance", "disturbance"),
                                    [s.name for s in spans], settings.dt)
    events = parse_events(root.raw("event", []), filename, smap, web, elements,
                          settings.topology)
    check_slip(elements, events, smap, filename, settings.topology == "endless")
    control_t = root.sub("control", "control")
    control = _parse_control(control_t, elements, cells) if control_t else None
    if control is not None and control_t is not None:
        _check_control(control, settings, control_t)
    root.finish()
    _check_line(root, settings, elements, spans, cells, smap, filename)
    return Line(settings=settings, web=web, elements=tuple(elements), spans=tuple(spans),
                load_cells=tuple(cells), control=control, disturbance=disturbance,
                events=events, source=text, path=path)


def _parse_web(t: Table | None, filename: str) -> WebSpec:
    if t is None:
        raise ParameterError("web", None, "a [web] table", filename)
    width = t.quantity("width", "length", 0.0, minimum=0.0)
    thickness = t.quantity("thickness", "length", 0.0, minimum=0.0)
    if t.has("ea"):
        ea = t.quantity("ea", "force", minimum=0.0, strict=True)
        t.raw("modulus", None)
        if t.has("modulus"):
            raise t.error("modulus", t.data["modulus"], "absent when ea is given (one or the "
                          "other)")
    else:
        modulus = t.quantity("modulus", "modulus", minimum=0.0, strict=True)
        if width <= 0 or thickness <= 0:
            raise t.error("width" if width <= 0 else "thickness", t.data.get(
                "width" if width <= 0 else "thickness"), "> 0 when ea is computed from modulus")
        ea = modulus * width * thickness
    density = t.unit_quantity("density", "kg/m**3", 1390.0, minimum=0.0, strict=True)
    damping = 0.0
    if t.has("viscous_damping"):
        if width <= 0 or thickness <= 0:
            raise t.error("viscous_damping", t.data["viscous_damping"],
                          "given with width and thickness (c = eta_v * A)")
        eta = t.unit_quantity("viscous_damping", "Pa*s", minimum=0.0)
        damping = eta * width * thickness
    t.finish()
    return WebSpec(ea=ea, thickness=thickness, width=width, density=density, damping=damping)






def _parse_element(t: Table, web: WebSpec, settings: LineSettings) -> Element:
    name = t.string("name")
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_\-]*", name):
        raise t.error("name", name, "a name of letters, digits, '_' or '-'")
    kind = t.string("type", choices=ELEMENT_KINDS)
    roll = None
    if kind in ("unwind", "rewind"):
        rt = t.sub("roll")
        if rt is None:
            raise ParameterError("roll", None, f"an [element.roll] table for an {kind}",
                                 t.where())
        if web.thickness <= 0:
            raise ParameterError("thickness", web.thickness,
                                 "> 0 in [web] for a line with a wound roll", t.where())
        core = rt.quantity("core_radius", "length", minimum=0.0, strict=True)
        radius0 = rt.quantity("radius", "length", minimum=core)
        wound = rt.quantity("wound_tension", "force", 0.0, minimum=0.0)
        roll = Roll(core_radius=core,
                    core_inertia=rt.quantity("core_inertia", "inertia", minimum=0.0,
                                             strict=True),
                    radius=radius0, wound_strain=wound / web.ea)
        rt.finish()
        radius = core
        inertia = roll.core_inertia
    else:
        radius = t.quantity("radius", "length", minimum=0.0, strict=True)
        inertia = t.quantity("inertia", "inertia", minimum=0.0, strict=True)
    friction = t.quantity("friction", "rotary_damping", 0.0, minimum=0.0)
    bearing = parse_friction(t, "coulomb_torque", torque=True)
    nip = t.boolean("nip", False)
    nip_inertia = t.quantity("nip_inertia", "inertia", 0.0, minimum=0.0)
    if nip_inertia > 0 and not nip:
        raise t.error("nip_inertia", t.data["nip_inertia"], "given only with nip = true")
    inertia += nip_inertia

    drive = None
    dt = t.sub("drive")
    if dt is not None:
        if kind in ("idler", "dancer"):
            raise ParameterError("drive", "...", f"absent on an {kind} (use type = "
                                 "'driven')", dt.where())
        drive = _parse_drive(dt, inertia, settings)
    elif kind in ("driven",):
        raise ParameterError("drive", None, "an [element.drive] table for a driven roller",
                             t.where())
    runout = None
    rt2 = t.sub("runout")
    if rt2 is not None:
        runout = _parse_runout(rt2, radius)
    dancer = None
    dnt = t.sub("dancer")
    act_t = t.sub("actuator")
    if kind == "dancer":
        if dnt is None:
            raise ParameterError("dancer", None, "an [element.dancer] table", t.where())
        dancer = _parse_dancer(dnt, act_t)
    elif dnt is not None or act_t is not None:
        raise ParameterError("dancer", "...", "only on an element of type = 'dancer'",
                             (dnt or act_t).where())  # type: ignore[union-attr]
    slip_t = t.sub("slip")
    slip = parse_slip(slip_t, kind) if slip_t is not None else None
    t.finish()
    return Element(name=name, kind=kind, radius=radius, inertia=inertia, friction=friction,
                   coulomb_torque=bearing.kinetic, coulomb_torque_static=bearing.static,
                   stribeck_velocity=bearing.stribeck_velocity, stick_band=bearing.stick_band,
                   nip=nip, drive=drive, roll=roll, runout=runout, dancer=dancer, slip=slip)


def _parse_drive(t: Table, inertia: float, settings: LineSettings) -> Drive:
    mode = t.string("mode", choices=("speed", "torque", "tension"))
    master = t.boolean("master", False)
    if master and mode != "speed":
        raise t.error("master", True, "only on a drive with mode = 'speed'")
    kp = t.quantity("kp", "dimensionless", 0.0, minimum=0.0)
    ki = t.quantity("ki", "dimensionless", 0.0, minimum=0.0)
    if mode == "speed":
        if t.has("bandwidth"):
            if t.has("kp") or t.has("ki"):
                raise t.error("bandwidth", t.data["bandwidth"], "absent when kp/ki are given")
            wn = 2.0 * math.pi * t.quantity("bandwidth", "frequency", minimum=0.0, strict=True)
            kp, ki = 2.0 * inertia * wn, inertia * wn * wn
        elif not t.has("kp"):
            t.raw("bandwidth")  # required when kp/ki are not given (names a typo's line)
    tension = t.optional_quantity("tension", "force", minimum=0.0, strict=True)
    load_cell = t.raw("load_cell", None)
    if mode == "tension":
        if load_cell is None:
            raise ParameterError("load_cell", None, "the name of a load cell for a tension "
                                 "loop", t.where())
        if not t.has("kp") and not t.has("ki"):
            raise ParameterError("kp", None, "given (kp and/or ki) for a tension loop",
                                 t.where())
    elif load_cell is not None:
        raise t.error("load_cell", load_cell, "only with mode = 'tension'")
    torque = None
    if t.has("torque"):
        torque = t.unit_quantity("torque", "N*m")
    ripple, drift, drift_time = parse_drive_disturbance(t, mode, settings.speed, settings.dt)
    drive = Drive(mode=mode, speed=t.optional_quantity("speed", "speed", minimum=0.0),
                  kp=kp, ki=ki,
                  torque_limit=t.unit_quantity("torque_limit", "N*m", math.inf,
                                               minimum=0.0, strict=True),
                  torque=torque, tension=tension,
                  load_cell=None if load_cell is None else str(load_cell),
                  brake=t.boolean("brake", False), master=master, ripple=ripple,
                  drift=drift, drift_time=drift_time)
    t.finish()
    return drive




def _parse_runout(t: Table, radius: float) -> Runout:
    harmonics: list[tuple[float, float, float]] = []
    if t.has("eccentricity"):
        ecc = t.quantity("eccentricity", "length", minimum=0.0)
        phase = t.quantity("phase", "angle", 0.0)
        harmonics.append((1.0, ecc, phase))
    extra = t.raw("harmonics", [])
    if not isinstance(extra, list):
        raise t.error("harmonics", extra, "a list of {order, amplitude, phase} tables")
    for k, item in enumerate(extra):
        ht = Table(item, (*t.path, "harmonics"), f"{t.label}.harmonics[{k}]", t.filename,
                   t.map)
        order = ht.quantity("order", "dimensionless", minimum=1.0)
        if order != int(order):
            raise ht.error("order", ht.data["order"], "a whole number >= 1")
        harmonics.append((order, ht.quantity("amplitude", "length", minimum=0.0),
                          ht.quantity("phase", "angle", 0.0)))
        ht.finish()
    if not harmonics:
        raise ParameterError("eccentricity", None, "given (or harmonics)", t.where())
    from webtension.sim.physics import N_HARM_MAX

    if len(harmonics) > N_HARM_MAX:
        raise t.error("harmonics", extra, f"at most {N_HARM_MAX} terms in all")
    total = sum(a for _, a, _ in harmonics)
    if total >= 0.5 * radius:
        raise t.error("eccentricity", total, f"a total runout < R/2 = {0.5 * radius:g} m")
    length_factor = t.quantity("length_factor", "dimensionless", 1.0, minimum=0.0)
    t.finish()
    return Runout(harmonics=tuple(harmonics), length_factor=length_factor)


def _parse_dancer(t: Table, act_t: Table | None) -> Dancer:
    mass = t.quantity("mass", "mass", minimum=0.0, strict=True)
    stiffness = t.quantity("stiffness", "stiffness", 0.0, minimum=0.0)
    damping = t.quantity("damping", "damping", 0.0, minimum=0.0)
    if t.has("wrap") and t.has("wrap_angle"):
        raise t.error("wrap_angle", t.data["wrap_angle"], "absent when wrap is given")
    if t.has("wrap_angle"):
        angle = t.quantity("wrap_angle", "angle", minimum=0.0, strict=True)
        if angle > math.pi:
            raise t.error("wrap_angle", t.data["wrap_angle"], "<= 180 deg")
        wrap = math.sin(0.5 * angle)
    else:
        wrap = t.quantity("wrap", "dimensionless", 1.0, minimum=0.0, strict=True)
    if t.has("stroke"):
        stroke = t.quantity("stroke", "length", minimum=0.0, strict=True)
        lo, hi = -0.5 * stroke, 0.5 * stroke
        for k in ("stroke_min", "stroke_max"):
            if t.has(k):
                raise t.error(k, t.data[k], "absent when stroke is given")
    else:
        lo = t.quantity("stroke_min", "length", -math.inf)
        hi = t.quantity("stroke_max", "length", math.inf)
    if not lo < 0.0 < hi:
        raise t.error("stroke_min", lo, f"< 0 < stroke_max = {hi:g} m (x = 0 lies inside "
                      "the stroke)")
    load = t.quantity("load", "force", 0.0)
    if t.has("pressure"):
        if t.has("load"):
            raise t.error("pressure", t.data["pressure"], "absent when load is given")
        bore = t.quantity("bore", "length", minimum=0.0, strict=True)
        cylinders = t.quantity("cylinders", "dimensionless", 1.0, minimum=1.0)
        if cylinders != int(cylinders) or cylinders > 64:
            raise t.error("cylinders", t.data["cylinders"], "a whole number of cylinders "
                          "from 1 to 64")
        load = (t.quantity("pressure", "pressure", minimum=0.0, strict=True)
                * math.pi * bore * bore / 4.0 * cylinders)
    else:
        for k in ("bore", "cylinders"):
            t.raw(k, None)
    balance = t.boolean("balanced_load", not t.has("pressure") and not t.has("load")
                        and act_t is None)
    incline = t.quantity("incline", "angle", 0.0)
    gravity = mass * GRAVITY * math.sin(incline)
    locked = t.boolean("locked", False)
    x0 = t.quantity("initial_position", "length", 0.0)
    if not lo <= x0 <= hi:
        raise t.error("initial_position", x0, f"inside the stroke [{lo:g}, {hi:g}] m")
    actuator: ElectroMechanical | ElectroHydraulic | None = None
    fr = parse_friction(t, "coulomb", torque=False)
    if act_t is not None:
        # the friction of the actuator's seals and gearing acts on the same motion as the
        # guide's: the levels add
        fr = parse_friction(act_t, "coulomb", torque=False, base=fr)
        actuator = _parse_actuator(act_t)
    dancer = Dancer(mass=mass, stiffness=stiffness, damping=damping, wrap=wrap,
                    stroke_min=lo, stroke_max=hi, load=load, gravity=gravity,
                    coulomb=fr.kinetic, coulomb_static=fr.static,
                    stribeck_velocity=fr.stribeck_velocity, stick_band=fr.stick_band,
                    linear_velocity=t.quantity("linear_velocity", "speed", 4.0e-3 / math.pi,
                                               minimum=0.0, strict=True),
                    stop_stiffness=t.quantity("stop_stiffness", "stiffness", 1.0e5,
                                              minimum=0.0, strict=True),
                    stop_damping=t.quantity("stop_damping", "damping", 500.0, minimum=0.0),
                    locked=locked, initial_position=x0, actuator=actuator)
    t.finish()
    if balance:
        # the load is set later from the operating tensions (see Line compile): mark it NaN
        dancer = Dancer(**{**dancer.__dict__, "load": math.nan})
    return dancer


def _parse_actuator(t: Table) -> ElectroMechanical | ElectroHydraulic:
    kind = t.string("type", choices=("electro-mechanical", "electro-hydraulic"))
    if kind == "electro-mechanical":
        act: ElectroMechanical | ElectroHydraulic = ElectroMechanical(
            bandwidth=t.quantity("bandwidth", "frequency", minimum=0.0, strict=True),
            max_velocity=t.quantity("max_velocity", "speed", math.inf, minimum=0.0,
                                    strict=True),
            stiffness=t.quantity("stiffness", "stiffness", 2.0e5, minimum=0.0, strict=True),
            damping=t.quantity("damping", "damping", 200.0, minimum=0.0),
            backlash=t.quantity("backlash", "length", 0.0, minimum=0.0),
            max_force=t.quantity("max_force", "force", math.inf, minimum=0.0, strict=True),
        )
    else:
        act = ElectroHydraulic(
            area=t.quantity("area", "area", minimum=0.0, strict=True),
            bulk_modulus=t.quantity("bulk_modulus", "pressure", minimum=0.0, strict=True),
            volume=t.unit_quantity("volume", "m**3", minimum=0.0, strict=True),
            max_flow=t.unit_quantity("max_flow", "m**3/s", minimum=0.0, strict=True),
            leakage=t.unit_quantity("leakage", "m**3/(s*Pa)", 0.0, minimum=0.0),
            supply_pressure=t.quantity("supply_pressure", "pressure", minimum=0.0,
                                       strict=True),
            kp=t.unit_quantity("kp", "1/m", minimum=0.0, strict=True),
            ki=t.unit_quantity("ki", "1/(m*s)", 0.0, minimum=0.0),
            sensor_bandwidth=t.quantity("sensor_bandwidth", "frequency", 0.0, minimum=0.0),
        )
    t.finish()
    return act






def _parse_span(t: Table, i: int, element_names: list[str]) -> Span:
    name = t.string("name")
    n = len(element_names)
    for key, expected in (("from", element_names[i % n]), ("to", element_names[(i + 1) % n])):
        if t.has(key):
            value = t.string(key)
            if value != expected:
                raise t.error(key, value, f"'{expected}' (span {i + 1} runs from element "
                              f"{i + 1} to the next one in path order)")
    span = Span(name=name, length=t.quantity("length", "length", minimum=0.0, strict=True),
                tension=t.optional_quantity("tension", "force", minimum=0.0, strict=True))
    t.finish()
    return span


def _parse_load_cell(t: Table, ends: dict[str, tuple[str, str]],
                     element_names: list[str]) -> LoadCell:
    name = t.string("name")
    span = t.string("span")
    if span not in ends:
        raise t.error("span", span, f"one of the spans {list(ends)}")
    roller = t.raw("roller", None)
    if roller is not None and roller not in element_names:
        raise t.error("roller", roller, f"one of the elements {element_names}")
    if roller is not None and roller not in ends[span]:
        # The cell measures the span through the roller it sits on: one at either end.
        raise t.error("roller", roller, f"a roller at an end of {span!r}: "
                      f"{ends[span][0]!r} or {ends[span][1]!r}")
    cell = LoadCell(name=name, span=span,
                    bandwidth=t.quantity("bandwidth", "frequency", minimum=0.0, strict=True),
                    noise=t.quantity("noise", "force", 0.0, minimum=0.0),
                    resolution=t.quantity("resolution", "force", 0.0, minimum=0.0),
                    roller=roller)
    t.finish()
    return cell


def _parse_control(t: Table, elements: list[Element], cells: list[LoadCell]) -> ControlSpec:
    sensor = t.string("sensor")
    if sensor not in [c.name for c in cells]:
        raise t.error("sensor", sensor, f"one of the load cells {[c.name for c in cells]}")
    actuator = t.string("actuator")
    allowed = [e.name for e in elements
               if (e.dancer is not None and e.dancer.actuator is not None)
               or (e.drive is not None and e.drive.mode == "speed")]
    if actuator not in allowed:
        raise t.error("actuator", actuator, f"an active dancer or a speed-driven roller: "
                      f"one of {allowed}")
    dancer = t.string("dancer") if t.has("dancer") else None
    dancers = [e.name for e in elements if e.dancer is not None]
    if dancer is not None and dancer not in dancers:
        raise t.error("dancer", dancer, f"one of the dancers {dancers}")
    spec = ControlSpec(sensor=sensor, actuator=actuator,
                       reference=t.quantity("reference", "force", minimum=0.0, strict=True),
                       sample_period=t.quantity("sample_period", "time", 1.0e-3, minimum=0.0,
                                                strict=True),
                       dancer=dancer)
    t.finish()
    return spec


#: The plant step a line file may ask for, s (the same limits as sim.engine.MIN_DT/MAX_DT).
DT_RANGE = (1e-7, 1.0)


def _check_settings(settings: LineSettings, t: Table) -> None:
    """[line] values that are each valid but not together, or outside a finite range."""
    if not DT_RANGE[0] <= settings.dt <= DT_RANGE[1]:
        raise t.error("dt", t.data.get("dt"), f"a step in [{DT_RANGE[0]:g}, {DT_RANGE[1]:g}] s")
    if settings.max_tension <= settings.tension:
        raise t.error("max_tension", t.data.get("max_tension"),
                      f"above the operating tension {settings.tension:g} N (the runaway limit)")


def _check_control(control: ControlSpec, settings: LineSettings, t: Table) -> None:
    if not settings.dt <= control.sample_period <= 1.0:
        raise t.error("sample_period", t.data.get("sample_period"),
                      f"a period in [dt = {settings.dt:g} s, 1 s]")


def _check_unique(elements: list[Element], smap: SourceMap, filename: str) -> None:
    """A duplicate element name is blamed on the second ``name`` key, not on a span."""
    seen: set[str] = set()
    for i, e in enumerate(elements):
        if e.name in seen:
            number = smap.line(("element", i), "name")
            where = (f"{filename}:{number} [element '{e.name}'] name" if number
                     else f"{filename} [element '{e.name}']")
            raise ParameterError("name", e.name, "unique (already used by an element)", where)
        seen.add(e.name)


def _check_topology(settings: LineSettings, elements: list[Element], smap: SourceMap,
                    filename: str) -> None:
    number = smap.line(("line",), "topology")
    where = f"{filename}:{number} [line] topology" if number else f"{filename} [line]"
    kinds = [e.kind for e in elements]
    if settings.topology == "open":
        if kinds[0] != "unwind" or kinds[-1] != "rewind":
            raise ParameterError("topology", "open", "a path that starts with an unwind and "
                                 "ends with a rewind", where)
        if kinds.count("unwind") != 1 or kinds.count("rewind") != 1:
            raise ParameterError("topology", "open", "one unwind and one rewind", where)
    elif "unwind" in kinds or "rewind" in kinds:
        raise ParameterError("topology", "endless", "no unwind or rewind in an endless line",
                             where)


def _check_line(root: Table, settings: LineSettings, elements: list[Element],
                spans: list[Span], cells: list[LoadCell], smap: SourceMap,
                filename: str) -> None:
    def where(table: tuple[Any, ...], label: str, key: str) -> str:
        number = smap.line(table, key)
        return f"{filename}:{number} [{label}] {key}" if number else f"{filename} [{label}]"

    seen: dict[str, str] = {}
    groups: tuple[tuple[str, list[str]], ...] = (
        ("element", [e.name for e in elements]), ("span", [s.name for s in spans]),
        ("load_cell", [c.name for c in cells]))
    for kind, item_names in groups:
        for i, name in enumerate(item_names):
            if name in seen:
                raise ParameterError("name", name, f"unique (already used by a {seen[name]})",
                                     where((kind, i), f"{kind} '{name}'", "name"))
            seen[name] = kind
    masters = [i for i, e in enumerate(elements) if e.drive is not None and e.drive.master]
    if len(masters) != 1:
        raise ParameterError("master", len(masters), "exactly one drive with master = true "
                             "(the master speed roller)", filename)
    names = [c.name for c in cells]
    for i, e in enumerate(elements):
        if e.drive is not None and e.drive.load_cell is not None \
                and e.drive.load_cell not in names:
            raise ParameterError("load_cell", e.drive.load_cell, f"one of the load cells "
                                 f"{names}", where(("element", i, "drive"),
                                                   f"element '{e.name}'.drive", "load_cell"))
