"""Structural mutations of sweep specs for the fuzz tests (issue 11 item 5).

The bases are the specs the documentation shows (``docs/sweeps.md``, ``examples/``): a passive
grid, an active PI and an active IMC sweep (one with ``linear = true``), and line sweeps of
the OSU and Fife lines. A mutation picks one key path of the parsed TOML and

- **deletes** it (a key, a table, an axis' ``num``, an element of a value list);
- **retypes** it (a number becomes ``"no"``, a list, a table; a table a number...);
- **rescales** it to an extreme (0, -1, ±1e300, 1e-300, inf, nan, ``"1e300 s"``, 10**12...);
- **duplicates** it: a base parameter also as an axis, an axis also in ``[base]``, a
  controller option also as a ``controller.<option>`` axis, a TOML line twice in the text;
- **dangles** a reference: the controller, line, measured column, preset, metric, model or
  baseline names nothing, or a parameter's path names an element, span, load cell or field
  the line does not have.

One to three mutations per spec; :func:`dumps` of ``fuzz_line_cases`` writes it back as TOML.
"""

from __future__ import annotations

import copy
from typing import Any

from hypothesis import strategies as st

from fuzz_line_cases import dumps, parent_of

#: The documented specs, as parsed TOML.
BASES: dict[str, dict[str, Any]] = {
    "passive": {
        "sweep": {"model": "passive", "preset": "osu", "name": "osu-passive-mass-spring",
                  "metric": "reduction_percent"},
        "base": {"disturbance.frequency_hz": 0.74},
        "axes": {"dancer.mass": {"start": 1.0, "stop": 20.0, "num": 4},
                 "dancer.spring": {"start": 10.0, "stop": 1.0e5, "num": 3, "log": True}},
    },
    "active-pi": {
        "sweep": {"model": "active", "preset": "osu", "duration": 12.0, "settle_time": 8.0,
                  "sample_period": 0.001, "metric": "reduction_percent"},
        "base": {"section.speed": 0.284, "disturbance.amplitude": 1.0,
                 "disturbance.circumference": 0.38},
        "controller": {"name": "pi", "kp": 0.001, "ki": 0.02},
        "axes": {"controller.ki": {"start": 0.005, "stop": 0.05, "num": 3},
                 "section.L2": [0.6, 1.2, 1.8, 2.4]},
    },
    "active-imc": {
        "sweep": {"model": "active", "preset": "fife", "name": "fife-imc", "duration": 4.0,
                  "settle_time": 2.0, "linear": True, "x_terms": False, "compiled": True},
        "base": {"disturbance.amplitude": "1 N", "disturbance.frequency_hz": 1.0},
        "controller": {"name": "imc", "frequency": 1.0},
        "axes": {"controller.kp": [0.0, 0.0005], "controller.kimc": [0.0005, 0.002]},
    },
    "line-osu": {
        "sweep": {"model": "line", "line": "osu", "duration": 12.0, "settle_time": 6.0,
                  "measure": "lcA.filtered_N", "baseline": "locked"},
        "controller": {"name": "imc", "kp": 0.0003},
        "axes": {"controller.kimc": [0.0, 0.001],
                 "line.element.active.dancer.actuator.bandwidth": [3.0, 7.0],
                 "line.span.span4.length": [0.5]},
    },
    "line-fife": {
        "sweep": {"model": "line", "line": "fife", "duration": 6.0, "settle_time": 3.0,
                  "baseline": "none"},
        "base": {"line.settings.speed": 1.0, "line.web.ea": 4.0e5},
        "axes": {"line.element.dancer.dancer.mass": [2.0, 8.0],
                 "line.element.dancer.dancer.locked": [0, 1],
                 "line.span.span5.length": [0.9]},
    },
}

EXTREMES: list[Any] = [0, -1, 1e300, -1e300, 1e-300, float("inf"), float("-inf"),
                       float("nan"), "inf", "nan", "1e300 s", "1e-300 s", "-5 N", "1e300 m",
                       10**12, 10**18, 1e6, 1e-9, 2**63 - 1, -(2**63)]
RETYPES: list[Any] = ["no", "yes", 3, 2.5, True, [], {}, [1, 2], [[1.0]], "", "3 kg",
                      {"start": 1}]
REFERENCES = {"name": "nowhere", "line": "nowhere", "measure": "nowhere.filtered_N",
              "preset": "nowhere", "metric": "nowhere", "model": "nowhere",
              "baseline": "nowhere"}
DANGLING_PARAMETERS = ["line.element.nowhere.dancer.mass", "line.span.nowhere.length",
                       "line.load_cell.nowhere.gain", "line.settings.nowhere",
                       "line.element.active.nowhere", "line.element.ecc.runout.nowhere",
                       "line.control.nowhere", "controller.nowhere", "dancer.nowhere",
                       "line.element.master.drive", "line.web", "line.span.span4.length.x",
                       "line.element.passive.dancer.actuator.bandwidth", "controller."]


def paths(data: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    """Every key path of ``data``: table keys, and the elements of value lists.

    Parameters
    ----------
    data : dict or list
        Parsed TOML.
    prefix : tuple
        Path so far.

    Returns
    -------
    list of tuple
    """
    out: list[tuple[Any, ...]] = []
    if isinstance(data, dict):
        for key, value in data.items():
            out.append((*prefix, key))
            out += paths(value, (*prefix, key))
    elif isinstance(data, list):
        for i, value in enumerate(data):
            out.append((*prefix, i))
            out += paths(value, (*prefix, i))
    return out


def _duplicate(draw: st.DrawFn, data: dict[str, Any]) -> str:
    """Put one parameter in two places; the mutation done (``skip`` when there is none)."""
    base, axes = data.get("base"), data.get("axes")
    controller = data.get("controller")
    moves = []
    if isinstance(base, dict) and base and isinstance(axes, dict):
        moves.append("base->axes")
    if isinstance(axes, dict) and axes:
        moves.append("axes->base")
        moves.append("axis-twice")
    if isinstance(controller, dict) and len(controller) > 1 and isinstance(axes, dict):
        moves.append("controller->axes")
    if not moves:
        return "skip duplicate"
    move = draw(st.sampled_from(moves))
    if move == "base->axes":
        key = draw(st.sampled_from(sorted(base)))
        axes[key] = [base[key], base[key]]
        return f"duplicate base.{key} as an axis"
    if move == "axes->base":
        key = draw(st.sampled_from(sorted(axes)))
        first = axes[key]
        first = first[0] if isinstance(first, list) and first else first
        if not isinstance(data.get("base"), dict):
            data["base"] = {}
        data["base"][key] = first
        return f"duplicate axes.{key} in base"
    if move == "axis-twice":
        key = draw(st.sampled_from(sorted(axes)))
        value = axes[key]
        axes[key] = (value + value) if isinstance(value, list) else [value, value]
        return f"duplicate the values of axes.{key}"
    key = draw(st.sampled_from(sorted(k for k in controller if k != "name") or ["name"]))
    axes[f"controller.{key}"] = [controller[key]]
    return f"duplicate controller.{key} as an axis"


def _dangle(draw: st.DrawFn, data: dict[str, Any], candidates: list[tuple[Any, ...]]) -> str:
    """Make a name point at nothing: a reference value, or a parameter's path."""
    refs = [p for p in candidates if len(p) == 2 and p[0] in ("sweep", "controller")
            and p[-1] in REFERENCES and isinstance(parent_of(data, p)[p[-1]], str)]
    if refs and draw(st.booleans()):
        path = draw(st.sampled_from(refs))
        parent_of(data, path)[path[-1]] = REFERENCES[path[-1]]
        return f"dangle {'.'.join(map(str, path))}"
    table = draw(st.sampled_from(["base", "axes"]))
    if not isinstance(data.get(table), dict):
        data[table] = {}
    name = draw(st.sampled_from(DANGLING_PARAMETERS))
    data[table][name] = 1.0 if table == "base" else [1.0]
    return f"dangle {table}.{name}"


def mutate(draw: st.DrawFn, data: dict[str, Any]) -> str:
    """Apply one drawn mutation to ``data`` in place; the mutation done, for the report.

    Parameters
    ----------
    draw : callable
        Hypothesis' draw.
    data : dict
        A parsed spec.

    Returns
    -------
    str
    """
    candidates = paths(data)
    kind = draw(st.sampled_from(["delete", "retype", "extreme", "duplicate", "dangle"]))
    if kind == "duplicate":
        return _duplicate(draw, data)
    if kind == "dangle":
        return _dangle(draw, data, candidates)
    if not candidates:
        return "skip"
    path = draw(st.sampled_from(candidates))
    parent, key = parent_of(data, path), path[-1]
    value = parent[key]
    where = ".".join(map(str, path))
    if kind == "delete":
        parent.pop(key) if isinstance(parent, list) else parent.pop(key)
    elif kind == "retype":
        # A copy: RETYPES holds lists and tables, and a later mutation of this case must not
        # change the module's list (hypothesis then replays a different strategy: flaky).
        parent[key] = copy.deepcopy(
            draw(st.sampled_from([r for r in RETYPES if type(r) is not type(value)])))
    elif isinstance(value, int | float | str) and not isinstance(value, bool):
        parent[key] = draw(st.sampled_from(EXTREMES))
    else:
        return f"skip extreme {where}"
    return f"{kind} {where}"


@st.composite
def mutated_specs(draw: st.DrawFn) -> tuple[str, list[str], float]:
    """A mutated documented spec as TOML text, the mutations done and a point selector.

    Parameters
    ----------
    draw : callable
        Hypothesis' draw.

    Returns
    -------
    text : str
        The spec file's content.
    mutations : list of str
        What was done, for the report.
    where : float
        In [0, 1): which grid point to evaluate (its fraction of the grid).
    """
    base = draw(st.sampled_from(sorted(BASES)))
    data = copy.deepcopy(BASES[base])
    done = [base]
    for _ in range(draw(st.integers(1, 3))):
        done.append(mutate(draw, data))
    text = dumps(data)
    if draw(st.integers(0, 19)) == 0:  # now and then a key written twice: invalid TOML
        lines = [ln for ln in text.splitlines() if "=" in ln]
        if lines:
            twice = draw(st.sampled_from(lines))
            text = text.replace(twice, f"{twice}\n{twice}", 1)
            done.append(f"duplicate the line {twice!r}")
    return text, done, draw(st.floats(0.0, 1.0, exclude_max=True))
