"""Physical guards: spans stay positive over the dancer stroke (issue 11 item 6)."""

from __future__ import annotations

import dataclasses
import re

import pytest

from webtension.errors import ParameterError
from webtension.sim import load_line
from webtension.sim.guards import MIN_SPAN_LENGTH_M, check_dancer_strokes
from webtension.sim.line import builtin_line_path


def _mutated(tmp_path, name: str, old: str, new: str):
    text = builtin_line_path(name).read_text(encoding="utf-8")
    assert old in text
    path = tmp_path / f"{name}_mutated.toml"
    path.write_text(text.replace(old, new, 1), encoding="utf-8")
    return path, text.replace(old, new, 1)


@pytest.mark.parametrize("name", ["osu", "fife"])
def test_builtin_lines_pass(name):
    line = load_line(name)
    assert check_dancer_strokes(line) is line


def test_fife_dancer_span_shorter_than_half_stroke_is_refused(tmp_path):
    # span10 is the span arriving on the Fife dancer (element 10, stroke 10 cm, wrap 1):
    # 4 cm < 5 cm half-stroke, so x = -5 cm would leave -1 cm.
    line = load_line("fife")
    dancer = line.elements[10]
    assert dancer.dancer is not None
    span = line.spans[9]
    text = builtin_line_path("fife").read_text(encoding="utf-8")
    path = tmp_path / "fife_mutated.toml"
    # replace the span's length in the file text (the first 'length =' after its name)
    start = text.index(f'name = "{span.name}"')
    stop = text.index("length =", start)
    end = text.index("\n", stop)
    text = text[:stop] + 'length = "4 cm"' + text[end:]
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ParameterError) as err:
        load_line(path)
    msg = str(err.value)
    assert "\n" not in msg
    stroke_line = text[:text.index("stroke =", text.index('name = "dancer"'))].count("\n") + 1
    span_line = text[:stop].count("\n") + 1
    assert msg.startswith(f"{path.name}:{stroke_line} [element 'dancer'.dancer] stroke")
    assert f"span '{span.name}' ({path.name}:{span_line} [span '{span.name}'] length" in msg
    assert re.search(r"it is -0\.01 m", msg), msg


def test_span_exactly_half_stroke_is_refused_and_just_longer_passes(tmp_path):
    line = load_line("osu")
    k = next(i for i, e in enumerate(line.elements) if e.dancer is not None)
    dn = line.elements[k].dancer
    assert dn is not None
    reach = -dn.wrap * dn.stroke_min
    spans = list(line.spans)
    spans[k] = dataclasses.replace(spans[k], length=reach)  # span leaving the dancer
    with pytest.raises(ParameterError, match=f"span '{spans[k].name}'"):
        check_dancer_strokes(dataclasses.replace(line, spans=tuple(spans)))
    spans[k] = dataclasses.replace(spans[k], length=reach + 10 * MIN_SPAN_LENGTH_M)
    check_dancer_strokes(dataclasses.replace(line, spans=tuple(spans)))


def test_stroke_min_max_keys_are_named(tmp_path):
    path, text = _mutated(tmp_path, "osu", 'stroke = "4.57 cm"',
                          'stroke_min = "-3 m"\nstroke_max = "1 cm"')
    with pytest.raises(ParameterError) as err:
        load_line(path)
    n = next(i for i, t in enumerate(text.splitlines(), 1) if t.startswith("stroke_min"))
    assert str(err.value).startswith(f"{path.name}:{n} [element 'passive'.dancer] stroke_min")


def test_infinite_stroke_is_checked_at_initial_position():
    line = load_line("osu")
    k = next(i for i, e in enumerate(line.elements) if e.dancer is not None)
    dn = line.elements[k].dancer
    assert dn is not None
    free = dataclasses.replace(dn, stroke_min=-float("inf"), stroke_max=float("inf"))
    els = list(line.elements)
    els[k] = dataclasses.replace(els[k], dancer=free)
    unbounded = dataclasses.replace(line, elements=tuple(els))
    check_dancer_strokes(unbounded)  # initial position 0: spans at full length
    spans = list(line.spans)
    spans[k] = dataclasses.replace(spans[k], length=0.01)
    els[k] = dataclasses.replace(els[k], dancer=dataclasses.replace(free, initial_position=-0.02))
    with pytest.raises(ParameterError, match="initial_position.*no stroke end"):
        check_dancer_strokes(dataclasses.replace(line, elements=tuple(els), spans=tuple(spans)))


def test_cli_refuses_with_exit_2(tmp_path):
    from webtension.cli.main import run

    path, _ = _mutated(tmp_path, "osu", 'stroke = "4.57 cm"', 'stroke = "400 cm"')
    assert run(["simulate", str(path), "--duration", "0.01"]) == 2
