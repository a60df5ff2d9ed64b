"""The ``[[event]]`` tables of a line file and the ``simulate --event`` option: splices.

``type = "splice"`` changes the web leaving the unwind at ``time``; ``type = "flying_splice"``
also replaces the unwind roll (new ``radius``, optional ``core_radius``, ``core_inertia``,
``speed_mismatch``). The new web's ``thickness``, ``modulus``, ``width``, ``density`` (or its
``ea``) default to the old web's; ``wound_tension`` to the unwind's. Every value is checked and
a bad one named with file, line, table and key (see ``docs/line-schema.md``). The option's text
(``"type = splice; time = 20 s; modulus = 5 GPa"``) is split into keys and values and read by
the same table reader: parsed, never evaluated.
"""

from __future__ import annotations

import json
from typing import Any

from webtension.errors import ParameterError
from webtension.sim._schema_table import SourceMap, Table
from webtension.sim.elements import Element, Splice, WebSpec

__all__ = ["EVENT_TYPES", "MAX_SPEED_MISMATCH", "event_toml", "parse_event_option",
           "parse_events"]

#: The kinds of ``[[event]]``.
EVENT_TYPES = ("splice", "flying_splice")
#: Largest relative surface-speed error of a flying splice's new roll.
MAX_SPEED_MISMATCH = 0.2
_FLYING_KEYS = ("radius", "core_radius", "core_inertia", "speed_mismatch")


def parse_events(raw: Any, filename: str, smap: SourceMap, web: WebSpec,
                 elements: list[Element], topology: str) -> tuple[Splice, ...]:
    """The splices of a line file's ``[[event]]`` tables.

    Parameters
    ----------
    raw : object
        The ``event`` value of the parsed TOML (a list of tables, or absent: ``[]``).
    filename : str
        File name for errors.
    smap : SourceMap
        Line numbers of the file.
    web : WebSpec
        The line's (old) web.
    elements : list of Element
        The path (the unwind's roll gives the defaults).
    topology : str
        ``"open"`` or ``"endless"`` (a splice needs an unwind).

    Returns
    -------
    tuple of Splice
        At most one.
    """
    if not isinstance(raw, list):
        raise ParameterError("event", raw, "[[event]] tables", filename)
    out = []
    for i, item in enumerate(raw):
        t = Table(item, ("event", i), f"event {i + 1}", filename, smap)
        out.append(_parse_splice(t, web, elements, topology))
        if len(out) > 1:
            raise t.error("type", t.data.get("type"), "at most one splice per line (the "
                          "splice's front is one state)")
    return tuple(out)


def parse_event_option(text: str, web: WebSpec, elements: tuple[Element, ...],
                       topology: str, number: int = 1) -> Splice:
    """One splice from the text of ``simulate --event``.

    Parameters
    ----------
    text : str
        ``"key = value"`` pairs separated by ``;`` (``"type = splice; time = 20 s"``).
    web : WebSpec
        The line's web.
    elements : tuple of Element
        The line's path.
    topology : str
        The line's topology.
    number : int
        Which ``--event`` it is (for errors).

    Returns
    -------
    Splice

    Examples
    --------
    >>> from webtension.sim import load_line
    >>> line = load_line("fife")
    >>> s = parse_event_option("type = splice; time = 2 s; thickness = 30 um", line.web,
    ...                        line.elements, "open")
    >>> s.time, round(s.ea / line.web.ea * line.web.thickness / 30e-6, 6)  # EA scales with h
    (2.0, 1.0)
    """
    label = f"event {number}"
    return _parse_splice(Table(_pairs(text, label), (), label, "--event", SourceMap("")), web,
                         list(elements), topology)


def event_toml(text: str) -> str:
    """The ``[[event]]`` table of an ``--event`` text (for the ``line.toml`` of a run).

    Parameters
    ----------
    text : str
        What :func:`parse_event_option` read.

    Returns
    -------
    str
        TOML, every value a string (the quantities keep their units).

    Examples
    --------
    >>> print(event_toml("type = splice; time = 2 s"))
    [[event]]
    type = "splice"
    time = "2 s"
    <BLANKLINE>
    """
    lines = ["[[event]]"] + [f"{key} = {json.dumps(value)}"
                             for key, value in _pairs(text, "event").items()]
    return "\n".join(lines) + "\n"


def _pairs(text: str, label: str) -> dict[str, str]:
    data: dict[str, str] = {}
    for part in str(text).split(";"):
        if not part.strip():
            continue
        key, sep, value = part.partition("=")
        key = key.strip()
        if not sep or not key or not value.strip():
            raise ParameterError("event", text, "'key = value' pairs separated by ';' "
                                 "(e.g. 'type = splice; time = 20 s; modulus = 5 GPa')",
                                 label)
        if key in data:
            raise ParameterError(key, value.strip(), "given once", label)
        data[key] = value.strip().strip("\"'")
    return data


def _parse_splice(t: Table, web: WebSpec, elements: list[Element], topology: str) -> Splice:
    kind = t.string("type", choices=EVENT_TYPES)
    if topology != "open" or elements[0].roll is None:
        raise t.error("type", kind, "an event of an open line (the splice is made at its "
                      "unwind)")
    roll = elements[0].roll
    time = t.quantity("time", "time", minimum=0.0, strict=True)
    thickness = t.quantity("thickness", "length", web.thickness, minimum=0.0, strict=True)
    width = t.quantity("width", "length", web.width, minimum=0.0, strict=True) if t.has(
        "width") else web.width
    if t.has("ea"):
        if t.has("modulus"):
            raise t.error("modulus", t.data["modulus"], "absent when ea is given (one or the "
                          "other)")
        ea = t.quantity("ea", "force", minimum=0.0, strict=True)
    elif t.has("modulus"):
        modulus = t.quantity("modulus", "modulus", minimum=0.0, strict=True)
        if width <= 0.0:
            raise t.error("modulus", t.data["modulus"], "given with a width (in [web] or "
                          "here): EA = E w h")
        ea = modulus * width * thickness
    else:
        # the old modulus: EA scales with the cross-section
        if t.has("width") and web.width <= 0.0:
            raise t.error("width", t.data["width"], "given with modulus or ea when [web] "
                          "has no width")
        ea = web.ea * thickness / web.thickness * (width / web.width if web.width > 0 else 1.0)
    density = t.unit_quantity("density", "kg/m**3", web.density, minimum=0.0, strict=True)
    wound = t.quantity("wound_tension", "force", roll.wound_strain * web.ea, minimum=0.0)
    flying = kind == "flying_splice"
    if not flying:
        for key in _FLYING_KEYS:
            if t.has(key):
                raise t.error(key, t.data[key], "given only with type = 'flying_splice'")
        splice = Splice(time=time, ea=ea, thickness=thickness, width=width, density=density,
                        wound_strain=wound / ea, core_radius=roll.core_radius,
                        core_inertia=roll.core_inertia, source=t.where("time"))
    else:
        core = t.quantity("core_radius", "length", roll.core_radius, minimum=0.0, strict=True)
        radius = t.quantity("radius", "length", minimum=core, strict=True)
        mismatch = t.quantity("speed_mismatch", "dimensionless", 0.0)
        if abs(mismatch) > MAX_SPEED_MISMATCH:
            raise t.error("speed_mismatch", t.data["speed_mismatch"],
                          f"within ±{MAX_SPEED_MISMATCH:g} (a relative speed error)")
        splice = Splice(time=time, ea=ea, thickness=thickness, width=width, density=density,
                        wound_strain=wound / ea, flying=True, radius=radius, core_radius=core,
                        core_inertia=t.quantity("core_inertia", "inertia", roll.core_inertia,
                                                minimum=0.0, strict=True),
                        speed_mismatch=mismatch, source=t.where("time"))
    t.finish()
    return splice
