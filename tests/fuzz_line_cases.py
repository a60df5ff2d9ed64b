"""Structural mutations of the built-in line files (osu, fife) for the fuzz tests.

A mutation picks one key path in the parsed TOML and deletes it, retypes it (a number becomes
the string ``"no"``, a string a number, a boolean a string, a table a number), rescales it to
an extreme (0, -1, 1e300, 1e-300, ``"inf"``, ``"1e300 s"``), duplicates a name, or dangles a
reference (a span's ``from``/``to``, a load cell's ``span``, the controller's ``sensor``/
``actuator`` naming nothing). The result is written back as TOML by :func:`dumps` (nested
tables inline), one to three mutations per file.
"""

from __future__ import annotations

import copy
import json
import tomllib
from typing import Any

from hypothesis import strategies as st

from webtension.sim import builtin_line_path

BASES = {name: tomllib.loads(builtin_line_path(name).read_text(encoding="utf-8"))
         for name in ("osu", "fife")}

EXTREMES: list[Any] = [0, -1, 1e300, 1e-300, -1e300, "inf", "nan", "1e300 s", "1e-300 s",
                       "1e300 m", "-5 N", "1e6 N", "0 m", 1e6, 1e-9]
RETYPES: list[Any] = ["no", "yes", 3, True, [], {}, [1, 2], "", "3 kg"]
REFERENCE_KEYS = ("from", "to", "span", "sensor", "actuator", "dancer", "load_cell")


def paths(data: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    """Every key path of ``data`` (dict keys and list indices), leaves and tables alike."""
    out: list[tuple[Any, ...]] = []
    if isinstance(data, dict):
        for key, value in data.items():
            out.append((*prefix, key))
            out += paths(value, (*prefix, key))
    elif isinstance(data, list) and all(isinstance(v, dict) for v in data):
        for i, value in enumerate(data):
            out += paths(value, (*prefix, i))
    return out


def parent_of(data: Any, path: tuple[Any, ...]) -> Any:
    """The container holding the last element of ``path`` (shared by the sweep-spec fuzz)."""
    for key in path[:-1]:
        data = data[key]
    return data


@st.composite
def mutated_lines(draw: st.DrawFn) -> tuple[str, list[str]]:
    """A mutated built-in line as TOML text, and the mutations done (for the report).

    Parameters
    ----------
    draw : callable
        Hypothesis' draw.

    Returns
    -------
    text : str
    mutations : list of str
    """
    data = copy.deepcopy(BASES[draw(st.sampled_from(sorted(BASES)))])
    done: list[str] = []
    for _ in range(draw(st.integers(1, 3))):
        candidates = paths(data)
        if not candidates:
            break
        path = draw(st.sampled_from(candidates))
        parent = parent_of(data, path)
        key = path[-1]
        value = parent[key]
        kind = draw(st.sampled_from(["delete", "retype", "extreme", "duplicate", "dangle"]))
        if kind == "delete":
            if isinstance(parent, list):
                parent.pop(key)
            else:
                del parent[key]
        elif kind == "retype":
            # A copy: RETYPES holds lists and tables, and a later mutation of this case must not
            # change the module's list (hypothesis then replays a different strategy: flaky).
            parent[key] = copy.deepcopy(
                draw(st.sampled_from([r for r in RETYPES if type(r) is not type(value)])))
        elif kind == "extreme":
            if isinstance(value, int | float | str) and not isinstance(value, bool):
                parent[key] = draw(st.sampled_from(EXTREMES))
            else:
                kind = "skip"
        elif kind == "duplicate":
            tables = [p for p in candidates if p[-1] == "name"]
            if len(tables) >= 2:
                a, b = draw(st.sampled_from(tables)), draw(st.sampled_from(tables))
                parent_of(data, b)["name"] = parent_of(data, a)["name"]
                path = b
            else:
                kind = "skip"
        else:  # dangle
            refs = [p for p in candidates if p[-1] in REFERENCE_KEYS
                    and isinstance(parent_of(data, p)[p[-1]], str)]
            if refs:
                path = draw(st.sampled_from(refs))
                parent_of(data, path)[path[-1]] = "nowhere"
            else:
                kind = "skip"
        done.append(f"{kind} {'.'.join(map(str, path))}")
    return dumps(data), done


def _value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | float):
        return repr(float(value)) if isinstance(value, float) else str(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list):
        return "[" + ", ".join(_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{_key(k)} = {_value(v)}" for k, v in value.items()) + " }"
    raise TypeError(type(value))


def _key(key: str) -> str:
    return key if key.replace("_", "").replace("-", "").isalnum() else json.dumps(key)


def dumps(data: dict[str, Any]) -> str:
    """TOML text of ``data``: top-level tables and arrays of tables; nested tables inline.

    Parameters
    ----------
    data : dict
        Parsed TOML.

    Returns
    -------
    str
    """
    lines: list[str] = []
    scalars = {k: v for k, v in data.items() if not isinstance(v, dict)
               and not (isinstance(v, list) and v and all(isinstance(i, dict) for i in v))}
    for key, value in scalars.items():
        lines.append(f"{_key(key)} = {_value(value)}")
    for key, value in data.items():
        if key in scalars:
            continue
        items = value if isinstance(value, list) else [value]
        for item in items:
            lines.append(f"\n[[{_key(key)}]]" if isinstance(value, list) else f"\n[{_key(key)}]")
            for k, v in item.items():
                lines.append(f"{_key(k)} = {_value(v)}")
    return "\n".join(lines) + "\n"
