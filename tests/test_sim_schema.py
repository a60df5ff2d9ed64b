"""The line description: TOML schema, validation messages (file, line, table, key), built-ins."""

from __future__ import annotations

import math
import re
import tomllib

import pytest
from hypothesis import given
from hypothesis import strategies as st

from webtension.errors import ParameterError
from webtension.sim import builtin_line_path, list_lines, load_line, parse_line
from webtension.sim.schema import SourceMap

SMALL = """
[line]
name = "small"
topology = "endless"
speed = "{speed}"
tension = "{tension}"

[web]
ea = "{ea}"

[[element]]
name = "master"
type = "driven"
radius = "0.05 m"
inertia = "2e-3 kg*m^2"
[element.drive]
mode = "speed"
master = true
bandwidth = "5 Hz"

[[element]]
name = "idler"
type = "idler"
radius = "0.05 m"
inertia = "2e-3 kg*m^2"

[[element]]
name = "dancer"
type = "dancer"
radius = "0.05 m"
inertia = "2e-3 kg*m^2"
[element.dancer]
mass = "2 kg"
stiffness = "0 N/m"
damping = "20 N*s/m"
stroke = "10 cm"
bore = "5 cm"
pressure = "{pressure}"

[[span]]
name = "a"
length = "{la}"
[[span]]
name = "b"
length = "{lb}"
[[span]]
name = "c"
length = "{lc}"

[[load_cell]]
name = "lc"
span = "b"
bandwidth = "50 Hz"
"""


def small(**kw: object) -> str:
    values: dict[str, object] = dict(speed="1 m/s", tension="50 N", ea="30000 N",
                                     pressure="25.4648 kPa", la="1 m", lb="1 m", lc="1 m")
    values.update(kw)
    return SMALL.format(**values)


def line_of(text: str, pattern: str) -> int:
    """1-based number of the first line of ``text`` matching ``pattern``."""
    for number, line in enumerate(text.splitlines(), start=1):
        if re.search(pattern, line):
            return number
    raise AssertionError(pattern)


def test_builtin_lines_are_listed_and_parse() -> None:
    assert {"osu", "fife"} <= set(list_lines())
    for name in list_lines():
        line = load_line(name)
        assert line.name == name
        text = builtin_line_path(name).read_text()
        assert tomllib.loads(text)["line"]["name"] == name
        assert line.to_toml() == text


def test_osu_line_matches_the_paper_and_the_shared_presets() -> None:
    line = load_line("osu")
    assert line.settings.topology == "endless"
    assert line.web.ea == pytest.approx(30968, rel=1e-4)
    assert line.settings.tension == pytest.approx(36.5)
    passive, active = line.element("passive"), line.element("active")
    assert passive.dancer is not None and passive.dancer.actuator is None
    # the air load p * bore area sets the reference tension: 2 * 36.5 N
    assert passive.dancer.load == pytest.approx(2 * 36.5, rel=1e-5)
    assert passive.dancer.stroke_max - passive.dancer.stroke_min == pytest.approx(0.0457)
    assert (passive.dancer.mass, passive.dancer.stiffness, passive.dancer.damping) == (
        3.0, 400.0, 60.0)
    assert active.dancer is not None and active.dancer.actuator is not None
    assert active.dancer.actuator.bandwidth == pytest.approx(7.0)  # type: ignore[union-attr]
    ecc = line.element("ecc")
    assert 2 * math.pi * ecc.radius == pytest.approx(0.38, rel=1e-4)
    masters = [e for e in line.elements if e.drive and e.drive.master]
    assert [e.name for e in masters] == ["master"] and masters[0].nip
    assert {c.name for c in line.load_cells} == {"lcA", "lcB"}
    spans = {s.name: s.length for s in line.spans}
    assert spans["span5"] == pytest.approx(1.2) and spans["span6"] == pytest.approx(1.0)
    assert line.control is not None and line.control.sensor == "lcB"


def test_fife_line_matches_section_5() -> None:
    line = load_line("fife")
    kinds = [e.kind for e in line.elements]
    assert kinds[0] == "unwind" and kinds[-1] == "rewind"
    assert len(line.elements) - 2 == 17  # rollers between the rolls
    assert "passive" not in {e.name for e in line.elements}
    dancers = [e for e in line.elements if e.dancer is not None]
    assert len(dancers) == 1 and type(dancers[0].dancer.actuator).__name__ == "ElectroHydraulic"  # type: ignore[union-attr]
    unwind = line.elements[0]
    assert unwind.drive is not None and unwind.drive.mode == "tension" and unwind.drive.brake
    assert unwind.drive.load_cell == "lc_unwind"
    assert line.elements[-1].drive is not None and line.elements[-1].drive.mode == "torque"
    assert line.settings.speed == pytest.approx(1.52)
    assert line.control is not None and line.control.reference == pytest.approx(66.7)
    # the load cell of the loop is immediately downstream of the dancer
    i = [e.name for e in line.elements].index("dancer")
    cell = next(c for c in line.load_cells if c.name == line.control.sensor)
    assert cell.span == line.spans[i].name
    # the paper's constraint for an active dancer: L2 < 2 L1
    assert line.spans[i].length < 2 * line.spans[i - 1].length


def test_units_are_converted() -> None:
    line = parse_line(small(speed="200 fpm", tension="8.2 lbf", la="36 in"))
    assert line.settings.speed == pytest.approx(1.016)
    assert line.settings.tension == pytest.approx(36.475, rel=1e-4)
    assert line.spans[0].length == pytest.approx(0.9144)


@pytest.mark.parametrize(("change", "key", "table", "pattern"), [
    ({"la": "-1 m"}, "length", "span 'a'", r'length = "-1 m"'),
    ({"lb": "3 kg"}, "length", "span 'b'", r'length = "3 kg"'),
    ({"speed": "fast"}, "speed", "line", r'^speed = "fast"'),
    ({"ea": "0 N"}, "ea", "web", r'^ea = '),
    ({"pressure": "-2 bar"}, "pressure", "element 'dancer'.dancer", r"^pressure"),
])
def test_errors_name_file_line_table_and_key(change: dict[str, str], key: str, table: str,
                                             pattern: str) -> None:
    text = small(**change)
    with pytest.raises(ParameterError) as info:
        parse_line(text, filename="my.toml")
    number = line_of(text, pattern)
    assert info.value.source == f"my.toml:{number} [{table}] {key}"
    assert info.value.field == key
    assert str(info.value).startswith(f"my.toml:{number} [{table}] {key}: ")


def test_unknown_key_is_rejected_with_its_line() -> None:
    text = small().replace('bandwidth = "5 Hz"', 'bandwith = "5 Hz"')
    with pytest.raises(ParameterError) as info:
        parse_line(text, filename="typo.toml")
    assert info.value.field == "bandwith"
    assert info.value.source == f"typo.toml:{line_of(text, 'bandwith')} [element 'master'.drive] bandwith"


@pytest.mark.parametrize(("mutate", "field"), [
    (lambda t: t.replace('[[span]]\nname = "c"\nlength = "1 m"\n', ""), "span"),
    (lambda t: t.replace('span = "b"', 'span = "zz"'), "span"),
    (lambda t: t.replace('master = true\n', ""), "master"),
    (lambda t: t.replace('name = "idler"', 'name = "master"'), "name"),
    (lambda t: t.replace('topology = "endless"', 'topology = "open"'), "topology"),
    (lambda t: t.replace('stroke = "10 cm"', 'stroke = "10 cm"\nstroke_max = "3 cm"'),
     "stroke_max"),
    (lambda t: t + '\n[control]\nsensor = "lc"\nactuator = "idler"\nreference = "5 N"\n',
     "actuator"),
    (lambda t: t.replace("[web]", "[web\n"), "toml"),
])
def test_invalid_lines_raise_parameter_errors(mutate: object, field: str) -> None:
    with pytest.raises(ParameterError) as info:
        parse_line(mutate(small()), filename="bad.toml")  # type: ignore[operator]
    assert info.value.field == field
    assert "bad.toml" in str(info.value)


def test_load_line_errors_for_missing_files_and_names(tmp_path: object) -> None:
    with pytest.raises(ParameterError, match="built-in"):
        load_line("no-such-line")
    with pytest.raises(ParameterError):
        builtin_line_path("nope")


def test_source_map_finds_keys_in_arrays_of_tables() -> None:
    text = small()
    smap = SourceMap(text)
    assert smap.line(("span", 2), "length") == [i for i, ln in enumerate(text.splitlines(), 1)
                                                if ln.startswith("length")][2]
    assert smap.line(("element", 2, "dancer"), "mass") == line_of(text, r"^mass")
    assert smap.line(("element", 0, "drive")) == line_of(text, r"^\[element\.drive\]")


@given(st.lists(st.floats(min_value=0.05, max_value=20.0), min_size=3, max_size=3),
       st.floats(min_value=1.0, max_value=500.0))
def test_parsed_values_reach_the_compiled_tables(lengths: list[float], tension: float) -> None:
    line = parse_line(small(la=lengths[0], lb=lengths[1], lc=lengths[2], tension=tension))
    plant = line.compile()
    _, _, _, psp, _, _, _ = plant.tables
    assert list(psp[:, 0]) == pytest.approx(lengths)
    assert plant.x0[:3] == pytest.approx([tension] * 3)


@pytest.mark.parametrize(("find", "replace", "key", "allowed"), [
    # Found by the line-file fuzz: > 0 passed, EA ~ 1e-306 N, a non-finite Jacobian.
    (re.compile(r'^modulus = .*$', re.M), "modulus = 1e-300", "modulus", "[1000, 1e+13] Pa"),
    (re.compile(r'^modulus = .*$', re.M), 'modulus = "1e300 Pa"', "modulus", "[1000, 1e+13] Pa"),
    (re.compile(r'^length = "0.8 m"$', re.M), 'length = "1e300 m"', "length",
     "[1e-06, 10000] m"),
])
def test_values_outside_the_physical_range_name_the_key(find: re.Pattern[str], replace: str,
                                                        key: str, allowed: str) -> None:
    text = builtin_line_path("fife").read_text()
    changed = find.sub(replace, text, count=1)
    assert changed != text
    with pytest.raises(ParameterError) as info:
        parse_line(changed, filename="fife.toml")
    message = str(info.value)
    assert f"] {key}:" in message and allowed in message and "fife.toml:" in message, message
