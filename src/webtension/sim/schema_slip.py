"""The ``[element.slip]`` table of a line file: the capstan limit of a roller.

``mu`` (> 0) and ``wrap_angle`` (> 0, at most 360°) are required; ``roughness`` turns on the
air film's loss of friction with speed, ``air_viscosity`` its air (see ``docs/physics.md``,
"Roller slip", and ``docs/line-schema.md``). Every bad value is named with file, line, table
and key.
"""

from __future__ import annotations

import math

from webtension.errors import ParameterError
from webtension.sim._schema_table import SourceMap, Table
from webtension.sim.elements import Element, Slip, Splice

__all__ = ["SLIP_KINDS", "check_slip", "parse_slip"]

#: Element types on which the web may slip.
SLIP_KINDS = ("idler", "driven")


def parse_slip(t: Table, kind: str) -> Slip:
    """The slip of one roller.

    Parameters
    ----------
    t : Table
        The ``[element.slip]`` table.
    kind : str
        The element's type (slip on :data:`SLIP_KINDS` only).

    Returns
    -------
    Slip
    """
    if kind not in SLIP_KINDS:
        raise ParameterError("slip", "...", f"only on an element of type {list(SLIP_KINDS)} "
                             "(not on a roll or a dancer)", t.where())
    mu = t.quantity("mu", "dimensionless", minimum=0.0, strict=True)
    wrap = t.quantity("wrap_angle", "angle", minimum=0.0, strict=True)
    if wrap > 2.0 * math.pi:
        raise t.error("wrap_angle", t.data["wrap_angle"], "<= 360 deg")
    slip = Slip(mu=mu, wrap_angle=wrap,
                roughness=t.quantity("roughness", "length", 0.0, minimum=0.0, strict=True)
                if t.has("roughness") else 0.0,
                air_viscosity=t.unit_quantity("air_viscosity", "Pa*s", 1.8e-5, minimum=0.0,
                                              strict=True))
    t.finish()
    return slip


def check_slip(elements: list[Element], events: tuple[Splice, ...], smap: SourceMap,
               filename: str, endless: bool) -> None:
    """Slip rollers that are each valid but not together: two next to one another (the
    spans between them would have two unknown flows), a span of changing length beside one
    (a dancer or a runout at its ends), or slip in a line with a splice.

    Parameters
    ----------
    elements : list of Element
        The path.
    events : tuple of Splice
        The line's splices.
    smap : SourceMap
        Line numbers of the file.
    filename : str
        File name for errors.
    endless : bool
        The last element is next to the first.
    """
    n = len(elements)
    for i, e in enumerate(elements):
        if e.slip is None:
            continue
        number = smap.line(("element", i, "slip"))
        where = (f"{filename}:{number} [element '{e.name}'.slip]" if number
                 else f"{filename} [element '{e.name}']")
        after = elements[(i + 1) % n] if endless or i + 1 < n else None
        before = elements[i - 1] if endless or i > 0 else None
        for other in (before, e, after):
            if other is not None and (other.dancer is not None or other.runout is not None):
                raise ParameterError("slip", other.name, "a slip roller whose two spans have "
                                     "fixed lengths (no dancer or runout on it or its "
                                     "neighbours)", where)
        if after is not None and after.slip is not None:
            raise ParameterError("slip", after.name, "not on two rollers next to one another "
                                 "(one slip roller per span)", where)
        if events:
            raise ParameterError("slip", e.name, "absent in a line with a splice [[event]] "
                                 "(not modelled together)", where)
