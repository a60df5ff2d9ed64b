"""A line TOML as the page draws it, and edits of its values that keep the file's layout.

:func:`describe_line` reads a line description (the simulator's schema, ``docs/line-schema.md``)
through :func:`webtension.sim.load_line` — so a bad file gets the schema's own error,
``file.toml:LINE [table] key: ...`` — and returns the web path: the elements in the direction of
web travel (unwind, idlers, driven rollers with their nips, dancers, rewind), the spans between
them with their lengths, the load cells and the control wiring, plus each table's keys as
written in the file, for the page to show and edit.

:func:`edit_line` changes one value in the TOML *text* (comments and order kept), then reads
the result through the same schema: an edit the schema refuses is refused with its message, and
the text the page keeps is always a line that loads.

Examples
--------
>>> view = describe_line(builtin_text("osu"), "osu.toml")
>>> view["topology"], [e["kind"] for e in view["elements"]][:3]
('endless', ['driven', 'idler', 'idler'])
>>> text = edit_line(builtin_text("osu"), "osu.toml", "element", "passive", "dancer.mass", "4 kg")
>>> describe_line(text, "osu.toml")["elements"][3]["tables"]["dancer"]["mass"]
'4 kg'
"""

from __future__ import annotations

import json
import math
import re
import tempfile
import tomllib
from pathlib import Path
from typing import Any

from webtension.errors import ParameterError
from webtension.sim.line import builtin_line_path, list_lines
from webtension.sim.loading import load_line
from webtension.sim.stability import check_step

__all__ = ["ARRAY_TABLES", "SECTION_FIELDS", "builtin_text", "describe_line", "design_fields",
           "edit_line", "list_lines", "load_text", "stable_step", "with_stable_step"]

#: The schema's arrays of tables, by the name the page uses for them.
ARRAY_TABLES = ("element", "span", "load_cell")
#: The schema's single tables.
SINGLE_TABLES = ("line", "web", "control")
#: Longest line TOML accepted from the page, characters.
MAX_TEXT = 200_000
_SAFE_NAME = re.compile(r"^[A-Za-z0-9_.-]{1,80}\.toml$")


def builtin_text(name: str) -> str:
    """The TOML text of a built-in line (``osu``, ``fife``).

    Parameters
    ----------
    name : str
        One of :func:`webtension.sim.list_lines`.
    """
    if name not in list_lines():
        raise ParameterError("line", name, f"one of {list_lines()}")
    return builtin_line_path(name).read_text(encoding="utf-8")


def _filename(filename: str) -> str:
    name = Path(str(filename)).name or "line.toml"
    if not name.endswith(".toml"):
        name += ".toml"
    if not _SAFE_NAME.match(name):
        name = "line.toml"
    return name


def load_text(text: str, filename: str) -> Any:
    """Read a line TOML text through the schema as the file ``filename``.

    Parameters
    ----------
    text : str
        The line description.
    filename : str
        The file name its errors carry (``osu.toml:66 [element 'passive'.dancer] mass``).

    Returns
    -------
    Line
        As :func:`webtension.sim.load_line` returns it.
    """
    if not isinstance(text, str) or not text.strip():
        raise ParameterError("text", "", "the text of a line TOML file")
    if len(text) > MAX_TEXT:
        raise ParameterError("text", f"{len(text)} characters", f"at most {MAX_TEXT}")
    with tempfile.TemporaryDirectory(prefix="webtension-line-") as folder:
        path = Path(folder) / _filename(filename)
        path.write_text(text, encoding="utf-8")
        try:
            return load_line(str(path))
        except ParameterError as exc:
            # The page names the file as the user knows it, never the temporary folder.
            raise _without_folder(exc, folder) from None


def _without_folder(exc: ParameterError, folder: str) -> ParameterError:
    """The schema's error with the temporary folder cut out of its source and its text."""
    def cut(text: Any) -> Any:
        return text.replace(folder + "/", "").replace(folder, "") if isinstance(text, str) \
            else text
    return ParameterError(exc.field, cut(exc.value), cut(exc.allowed), cut(exc.source))


def stable_step(line: Any) -> float:
    """The largest plant step (s) with which every mode of ``line`` integrates stably.

    Parameters
    ----------
    line : Line
        As :func:`load_text` returns it.

    Returns
    -------
    float
        ``webtension.sim.stability.check_step``'s bisection bound, s.
    """
    return check_step(line.compile(), 1e-12)


def with_stable_step(text: str, filename: str) -> tuple[str, str]:
    """``text`` with its ``[line] dt`` lowered to a stable step when the file's is not.

    The controller's sample period (``[control] sample_period``) is kept; the plant step
    becomes the largest ``sample_period / k`` (whole k) below 0.9 × the stability bound, so the
    controller still runs on whole plant steps.

    Parameters
    ----------
    text : str
        A line TOML.
    filename : str
        Its name, for errors.

    Returns
    -------
    tuple of (str, str)
        The (possibly edited) text and a sentence saying what changed (empty when nothing).
    """
    line = load_text(text, filename)
    dt = float(line.settings.dt)
    bound = stable_step(line)
    if dt <= bound:
        return text, ""
    period = float(line.control.sample_period) if line.control is not None else dt
    new_dt = period / math.ceil(period / (0.9 * bound))
    new_text = edit_line(text, filename, "line", "", "dt", f'"{new_dt:.12g} s"')
    return new_text, (f"plant step [line] dt = {new_dt:.3g} s (the line's {dt:.3g} s is above "
                      f"its stability limit {bound:.3g} s)")


#: Form fields of the designer that a line's dancer section defines, with where they live.
SECTION_FIELDS = ("L1", "L2", "speed", "tension", "ea", "radius", "inertia", "mass", "spring",
                  "damping", "stroke", "bandwidth_hz", "max_velocity")


def _section_dancer(line: Any) -> int | None:
    """Index of the dancer the designer's section is about: the controlled one, else the first."""
    wanted = getattr(line.control, "actuator", None) if line.control is not None else None
    dancers = [i for i, e in enumerate(line.elements) if e.kind == "dancer"]
    for i in dancers:
        if line.elements[i].name == wanted:
            return i
    return dancers[0] if dancers else None


def design_fields(line: Any) -> dict[str, Any]:
    """The designer's form values of the line's dancer section, and where each one lives.

    The section is the dancer (the controlled one when there is a ``[control]`` table, else the
    first), its upstream span (L1) and downstream span (L2), the line's speed and tension, the
    web's E·A and the dancer roller's radius and inertia.

    Parameters
    ----------
    line : Line
        As :func:`load_text` returns it.

    Returns
    -------
    dict
        ``values`` (form field → SI number as text), ``keys`` (form field → ``{"table",
        "name", "key", "unit"}`` of the line TOML), ``dancer`` (its name) and ``sensor``
        (the load cell on L2, or the control sensor); empty ``values`` without a dancer.
    """
    i = _section_dancer(line)
    if i is None:
        return {"values": {}, "keys": {}, "dancer": None, "sensor": None}
    n = len(line.elements)
    e = line.elements[i]
    d = e.dancer
    up, down = line.spans[(i - 1) % n], line.spans[i % n]
    g = "{:.6g}".format
    values: dict[str, str] = {
        "L1": g(up.length), "L2": g(down.length), "speed": g(line.settings.speed),
        "tension": g(line.settings.tension), "ea": g(line.web.ea), "web_input": "ea",
        "radius": g(e.radius), "inertia": g(e.inertia), "mass": g(d.mass),
        "spring": g(d.stiffness), "damping": g(d.damping),
        "stroke": g(d.stroke_max - d.stroke_min),
        "dancer": "active" if d.actuator is not None else "passive",
    }
    keys: dict[str, dict[str, str]] = {
        "L1": {"table": "span", "name": up.name, "key": "length", "unit": "m"},
        "L2": {"table": "span", "name": down.name, "key": "length", "unit": "m"},
        "speed": {"table": "line", "name": "", "key": "speed", "unit": "m/s"},
        "tension": {"table": "line", "name": "", "key": "tension", "unit": "N"},
        "radius": {"table": "element", "name": e.name, "key": "radius", "unit": "m"},
        "inertia": {"table": "element", "name": e.name, "key": "inertia", "unit": "kg*m^2"},
        "mass": {"table": "element", "name": e.name, "key": "dancer.mass", "unit": "kg"},
    }
    if d.actuator is None:
        keys["spring"] = {"table": "element", "name": e.name, "key": "dancer.stiffness",
                          "unit": "N/m"}
        keys["damping"] = {"table": "element", "name": e.name, "key": "dancer.damping",
                           "unit": "N*s/m"}
    else:
        for field, key, unit in (("bandwidth_hz", "bandwidth", "Hz"),
                                 ("max_velocity", "max_velocity", "m/s")):
            value = getattr(d.actuator, key, None)
            if isinstance(value, (int, float)) and math.isfinite(value):
                values[field] = g(value)
                keys[field] = {"table": "element", "name": e.name, "key": f"actuator.{key}",
                               "unit": unit}
    if line.control is not None:
        values["sample_period"] = g(line.control.sample_period)
    sensor = getattr(line.control, "sensor", None) if line.control is not None else None
    if sensor is None:
        on_l2 = [c.name for c in line.load_cells if c.span == down.name]
        sensor = on_l2[0] if on_l2 else (line.load_cells[0].name if line.load_cells else None)
    return {"values": values, "keys": keys, "dancer": e.name, "sensor": sensor}


def _display(value: Any) -> Any:
    """A TOML value as the page shows it: strings as written, other scalars as TOML."""
    if isinstance(value, str):
        return value
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, dict):
        return {k: _display(v) for k, v in value.items()}
    return json.dumps(value, default=str)


def _tables(raw: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """One table's keys by sub-table: ``""`` for its own keys, ``"dancer"`` for ``.dancer``."""
    out: dict[str, dict[str, Any]] = {"": {}}
    for key, value in raw.items():
        if isinstance(value, dict):
            out[key] = {k: _display(v) for k, v in value.items() if not isinstance(v, dict)}
        else:
            out[""][key] = _display(value)
    return out


def describe_line(text: str, filename: str = "line.toml") -> dict[str, Any]:
    """The web path of a line TOML, validated by the simulator's schema.

    Parameters
    ----------
    text : str
        The line description (TOML).
    filename : str
        The file name the errors should carry (``osu.toml``).

    Returns
    -------
    dict
        JSON-ready: ``name``, ``topology``, ``filename``, ``text``, ``elements`` (``name``,
        ``kind``, ``nip``, ``radius_m``, ``dancer`` kind, ``tables``), ``spans`` (``name``,
        ``from``, ``to``, ``length_m``, ``tables``), ``load_cells``, ``control`` and ``tables``
        of the single tables (``line``, ``web``, ``control``).

    Raises
    ------
    ParameterError
        The schema's error (``file.toml:LINE [table] key: ...``).
    """
    line = load_text(text, filename)
    raw = tomllib.loads(text)
    raw_elements = {str(t.get("name")): t for t in raw.get("element", [])}
    raw_spans = {str(t.get("name")): t for t in raw.get("span", [])}
    raw_cells = {str(t.get("name")): t for t in raw.get("load_cell", [])}
    n = len(line.elements)
    elements = []
    for e in line.elements:
        dancer = getattr(e, "dancer", None)
        actuator = getattr(dancer, "actuator", None) if dancer is not None else None
        elements.append({
            "name": e.name, "kind": e.kind, "radius_m": float(e.radius),
            "nip": bool(getattr(e, "nip", False)),
            "dancer": (None if dancer is None else
                       "active" if actuator is not None else "passive"),
            "tables": _tables(raw_elements.get(e.name, {})),
        })
    spans = []
    for i, s in enumerate(line.spans):
        spans.append({"name": s.name, "from": line.elements[i].name,
                      "to": line.elements[(i + 1) % n].name, "length_m": float(s.length),
                      "tables": _tables(raw_spans.get(s.name, {}))})
    cells = [{"name": c.name, "span": c.span, "roller": c.roller,
              "tables": _tables(raw_cells.get(c.name, {}))} for c in line.load_cells]
    control = None
    if line.control is not None:
        control = {"sensor": getattr(line.control, "sensor", None),
                   "actuator": getattr(line.control, "actuator", None)}
    return {
        "ok": True, "name": line.name, "topology": line.settings.topology,
        "filename": _filename(filename), "text": text, "elements": elements, "spans": spans,
        "load_cells": cells, "control": control,
        "tables": {name: _tables(raw[name]) for name in SINGLE_TABLES if name in raw},
        "design_fields": design_fields(line),
    }


# ------------------------------------------------------------------------------ editing

_HEADER = re.compile(r"^\s*\[(\[)?\s*([A-Za-z0-9_.\-\"' ]+?)\s*\]?\]\s*(#.*)?$")
_KEY = r"^(\s*{key}\s*=\s*)(.*)$"


def _headers(lines: list[str]) -> list[tuple[int, bool, str]]:
    """(line index, is an array-of-tables header, table path) of every table header."""
    out = []
    for i, text in enumerate(lines):
        m = _HEADER.match(text)
        if m:
            out.append((i, m.group(1) is not None, m.group(2).replace(" ", "")))
    return out


def _value_text(value: str) -> str:
    """``value`` as a TOML value: as typed when it is one (``3``, ``true``, ``"3 kg"``), else
    quoted as a string (``3 kg`` → ``"3 kg"``)."""
    if not isinstance(value, str) or "\n" in value or "\r" in value or len(value) > 200:
        raise ParameterError("value", str(value)[:40], "one line of at most 200 characters")
    text = value.strip()
    if not text:
        raise ParameterError("value", value, "a value (it is empty)")
    try:
        parsed = tomllib.loads(f"v = {text}")["v"]
        if not isinstance(parsed, (dict, list)):
            return text
    except tomllib.TOMLDecodeError:
        pass
    return json.dumps(text, ensure_ascii=False)


def _replace_value(line: str, key: str, value: str) -> str:
    m = re.match(_KEY.format(key=re.escape(key)), line)
    assert m is not None
    rest = m.group(2)
    comment = ""
    # Keep a trailing comment: it starts at the first # outside a quoted string.
    quote: str | None = None
    for j, ch in enumerate(rest):
        if quote:
            if ch == quote:
                quote = None
        elif ch in "\"'":
            quote = ch
        elif ch == "#":
            comment = "  " + rest[j:].lstrip() if rest[:j].strip() else rest[j:]
            break
    return f"{m.group(1)}{value}{comment}"


def edit_line(text: str, filename: str, table: str, name: str, key: str, value: str) -> str:
    """Set one key of a line TOML and return the new text, validated by the schema.

    Parameters
    ----------
    text : str
        The line description (TOML).
    filename : str
        The file name the schema's errors should carry.
    table : str
        ``"element"``, ``"span"`` or ``"load_cell"`` (with ``name``), or ``"line"``,
        ``"web"``, ``"control"``.
    name : str
        The element's, span's or load cell's name (ignored for single tables).
    key : str
        The key; ``"dancer.mass"`` for a key of the sub-table ``[element.dancer]``.
    value : str
        The new value as the user typed it (``4 kg``, ``0.3``, ``true``).

    Returns
    -------
    str
        The edited text (only that value changed; comments kept).

    Raises
    ------
    ParameterError
        An unknown table, name or key, or the schema's error for the edited file.
    """
    if table not in ARRAY_TABLES + SINGLE_TABLES:
        raise ParameterError("table", table, f"one of {list(ARRAY_TABLES + SINGLE_TABLES)}")
    if not isinstance(key, str) or not re.fullmatch(r"[A-Za-z0-9_]+(\.[A-Za-z0-9_]+)?", key):
        raise ParameterError("key", key, "a key such as 'length' or 'dancer.mass'")
    lines = text.splitlines()
    headers = _headers(lines) + [(len(lines), False, "")]
    sub, leaf = key.split(".", 1) if "." in key else ("", key)
    # The block of the table (for arrays: the one with that name) and its sub-tables.
    start = end = None
    for h, (i, is_array, path) in enumerate(headers[:-1]):
        if path != table or is_array != (table in ARRAY_TABLES):
            continue
        stop = next(j for j, arr, p in headers[h + 1:] if arr or not p.startswith(table + "."))
        if table in SINGLE_TABLES or any(
                re.match(r'^\s*name\s*=\s*["\']' + re.escape(name) + r'["\']', lines[k])
                for k in range(i + 1, stop)):
            start, end = i, stop
            break
    if start is None or end is None:
        raise ParameterError("name", name, f"the name of a [[{table}]] in {filename}"
                             if table in ARRAY_TABLES else f"a [{table}] table in {filename}")
    if sub:
        inner = [(i, p) for i, arr, p in headers if start < i < end and p == f"{table}.{sub}"]
        if not inner:
            raise ParameterError("key", key, f"a key of an existing [{table}.{sub}] table")
        first = inner[0][0]
        last = next(i for i, _, _ in headers if i > first)
        first, last = first, min(last, end)
    else:
        first = start
        last = next((i for i, _, p in headers if start < i < end), end)
    new_value = _value_text(value)
    pattern = re.compile(_KEY.format(key=re.escape(leaf)))
    for k in range(first + 1, last):
        if pattern.match(lines[k]):
            lines[k] = _replace_value(lines[k], leaf, new_value)
            break
    else:
        lines.insert(first + 1, f"{leaf} = {new_value}")
    new_text = "\n".join(lines) + ("\n" if text.endswith("\n") else "")
    load_text(new_text, filename)  # the schema decides; its error names file:line [table] key
    return new_text
