"""Every case issue 11 lists (and the fuzzers found) as a regression test.

Each was a traceback, an internal error or a nonsense result with exit 0; each must now be
exit 2 with one line naming the option or key at fault (or, for the runaway PI, exit 1).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from fuzzing import run_case

TRACEBACKS = [
    *[["analyze", cmd, opt, value] for cmd in ("passive", "active")
      for opt in ("--EA", "--L1", "--speed", "--radius") for value in ("1e300", "1e-300")],
    ["simulate", "osu", "--duration", "1e300"],
    ["simulate", "osu", "--duration", "0.1", "--dt", "1e-300"],
    ["simulate", "osu", "--duration", "0.1", "--record-every", "100000000000000000000000"],
    ["simulate", "osu", "--duration", "0.1", "--switch-on", "1e300"],
    ["design", "loading", "--pressure", "40 psi", "--bore", "1e300"],
]
NONSENSE_WITH_EXIT_0 = [
    (["analyze", "passive", "--mass", "1e300"], "--mass"),
    (["analyze", "loop", "--sample-period", "1e-300"], "--sample-period"),
    (["design", "passive", "--band", "0.5", "5", "--spring-max", "1e300"], "--spring-max"),
    (["design", "active", "--tolerance", "1", "--line", "2.7:1", "--safety-factor", "inf"],
     "--safety-factor"),
    (["simulate", "osu", "--duration", "0.1", "--speed", "-1"], "--speed"),
]
FOUND_BY_FUZZING = [
    (["simulate", "osu", "--duration", "0.1", "--seed", "-1"], "--seed"),
    (["simulate", "osu", "--duration", "0.1", "--lock", ""], "--lock"),
    (["simulate", "osu", "--duration", "0.1", "--speed", "1e6"], "--speed"),
    (["design", "passive", "--band", "0", "1"], "--band"),
    (["design", "passive", "--band", "0.5", "5", "--mass-min", "1e3"], "--mass-max"),
    (["analyze", "loop", "--kp", "1e300", "--ki", "0"], "--kp"),
    (["analyze", "loop", "--sample-period", "inf"], "--sample-period"),
]


def _option_of(argv: list[str]) -> str:
    return next(a for a in reversed(argv) if a.startswith("--"))


@pytest.mark.parametrize("argv", TRACEBACKS, ids=" ".join)
def test_former_tracebacks_are_one_line(argv: list[str]) -> None:
    outcome = run_case(argv)
    assert outcome.code == 2, outcome.err
    assert not outcome.problems, outcome.problems
    assert _option_of(argv) in outcome.err


@pytest.mark.parametrize(("argv", "option"), NONSENSE_WITH_EXIT_0 + FOUND_BY_FUZZING,
                         ids=lambda v: " ".join(v) if isinstance(v, list) else v)
def test_former_nonsense_is_refused(argv: list[str], option: str) -> None:
    outcome = run_case(argv, options=(option,))
    assert outcome.code == 2, (outcome.code, outcome.out[-300:])
    assert not outcome.problems, outcome.problems
    assert option in outcome.err


def test_infinite_margins_are_said_in_words(tmp_path: Path) -> None:
    # A zero gain has no crossover: its margins are "none", not "inf" printed as a number.
    outcome = run_case(["analyze", "loop", "--kp", "0", "--ki", "1e-9"])
    assert outcome.code == 0, outcome.err
    assert not outcome.problems, outcome.problems
    assert "none (no" in outcome.out


# ------------------------------------------------------------------ sweep specs and lines

SPEC_CASES = [
    ('sweep = 3\n[axes]\n"dancer.mass" = [1.0]\n', "sweep"),
    ('base = 3\n[sweep]\nmodel = "passive"\n[axes]\n"dancer.mass" = [1.0]\n', "base"),
    ('controller = 3\n[sweep]\nmodel = "active"\n[axes]\n"section.L1" = [1.0]\n',
     "controller"),
    ('axes = [1, 2]\n[sweep]\nmodel = "passive"\n', "axes"),
    ('[sweep]\nmodel = "passive"\nx_terms = "no"\n[axes]\n"dancer.mass" = [1.0]\n',
     "sweep.x_terms"),
    ('[sweep]\nmodel = "passive"\n[axes]\n"dancer.mass" = {start = 1, stop = 2, '
     'num = 1000000000000}\n', "axes.dancer.mass.num"),
    ('[sweep]\nmodel = "active"\nsample_period = 1.5\n[controller]\nname = "pi"\n'
     'kp = 1e-3\nki = 1e-2\n[axes]\n"section.L1" = [1.0]\n', "sweep.sample_period"),
    ('[sweep]\nmodel = "passive"\n[axes]\n"dancer.mass" = [1e300]\n', "dancer.mass"),
    # Found by the sweep-spec fuzzer (tests/test_fuzz_sweeps.py):
    # an unknown controller was refused after the warm-up run, without the file or the key;
    ('[sweep]\nmodel = "active"\n[controller]\nname = "nowhere"\n[axes]\n'
     '"controller.kp" = [1e-3]\n', "controller.name"),
    ('[sweep]\nmodel = "active"\n[controller]\nname = "pi"\n[axes]\n'
     '"controller.name" = ["pi", "nowhere"]\n', "axes.controller.name"),
    # a {start, stop, num} axis of a controller option given as a string: DTypePromotionError.
    ('[sweep]\nmodel = "active"\n[controller]\nname = "pi"\n[axes]\n'
     '"controller.ki" = {start = "no", stop = 0.05, num = 3}\n', "axes.controller.ki.start"),
]


@pytest.mark.parametrize(("text", "field"), SPEC_CASES, ids=[c[1] for c in SPEC_CASES])
def test_bad_sweep_specs_name_the_key(text: str, field: str) -> None:
    import tomllib

    from webtension.errors import ParameterError
    from webtension.sweep.spec import parse_spec

    with pytest.raises(ParameterError) as excinfo:
        parse_spec(tomllib.loads(text), source="spec.toml")
    assert excinfo.value.field == field, str(excinfo.value)
    assert "spec.toml" in str(excinfo.value)


def test_unknown_controller_option_is_one_line(tmp_path: Path) -> None:
    spec = tmp_path / "s.toml"
    spec.write_text('[sweep]\nmodel = "active"\nduration = 2\nsettle_time = 1\n'
                    '[controller]\nname = "pi"\nkp = 1e-3\nki = 1e-2\nbogus = 1\n'
                    '[axes]\n"section.L1" = [1.0]\n')
    outcome = run_case(["sweep", str(spec), "--no-progress", "--csv", str(tmp_path / "o.csv")])
    assert outcome.code == 2 and not outcome.problems, (outcome.err, outcome.problems)
    assert "controller" in outcome.err and "bogus" in outcome.err


def test_duplicate_element_name_blames_the_name_not_a_span() -> None:
    from webtension.errors import ParameterError
    from webtension.sim import builtin_line_path
    from webtension.sim.schema import parse_line

    text = builtin_line_path("osu").read_text().replace('name = "idler1"', 'name = "ecc"')
    with pytest.raises(ParameterError) as excinfo:
        parse_line(text, filename="dup.toml")
    assert excinfo.value.field == "name" and "element 'ecc'" in str(excinfo.value)


def test_deleting_tension_blames_tension() -> None:
    import re

    from webtension.errors import ParameterError
    from webtension.sim import builtin_line_path
    from webtension.sim.schema import parse_line

    text = re.sub(r"(?m)^tension = .*$", "", builtin_line_path("osu").read_text(), count=1)
    with pytest.raises(ParameterError) as excinfo:
        parse_line(text, filename="t.toml")
    assert excinfo.value.field == "tension", str(excinfo.value)


def test_huge_frequency_is_refused_not_printed_as_inf() -> None:
    # Found by the fuzzer: the response at 1e300 Hz printed as inf / -inf with exit 0.
    outcome = run_case(["analyze", "passive", "--freq", "1e300"])
    assert outcome.code == 2 and "--freq" in outcome.err and not outcome.problems


# Found by the sweep-spec fuzzer: refused only when a point was evaluated, with no file (a
# line model's bad path or missing line, a controller option's value), blaming a key the
# spec does not have (``fundamental_hz``, ``--metric``), or not refused at all: a line value
# outside the range a line file allows ran and reported a result (EA = -5 N: "reduction
# -437 %"), a negative span length was blamed on the line file's ``dt``.
EVALUATION_CASES = [
    ('[sweep]\nmodel = "line"\nline = "nowhere"\n[axes]\n"line.web.ea" = [4e5]\n',
     "sweep.line"),
    ('[sweep]\nmodel = "line"\n[axes]\n"line.element.nowhere.dancer.mass" = [1.0]\n',
     "parameter"),
    ('[sweep]\nmodel = "line"\n[axes]\n"line.element.active.nowhere" = [1.0]\n',
     "line.element.active.nowhere"),
    ('[sweep]\nmodel = "line"\nduration = 2.0\nsettle_time = 1.0\n[axes]\n'
     '"line.web.ea" = [-5.0]\n', "line.web.ea"),
    ('[sweep]\nmodel = "line"\nduration = 2.0\nsettle_time = 1.0\n[axes]\n'
     '"line.span.span4.length" = [-1.0]\n', "line.span.span4.length"),
    ('[sweep]\nmodel = "line"\nduration = 2.0\nsettle_time = 1.0\n[axes]\n'
     '"line.element.passive.dancer.mass" = [1e300]\n', "line.element.passive.dancer.mass"),
    ('[sweep]\nmodel = "line"\nduration = 2.0\nsettle_time = 1.0\n[axes]\n'
     '"line.settings.max_tension" = [1.0]\n', "line.settings.max_tension"),
    ('[sweep]\nmodel = "line"\nduration = 2.0\nsettle_time = 1.0\n'
     '[axes]\n"line.web.ea" = [4e5]\n', "sweep.settle_time"),
    ('[sweep]\nmodel = "active"\nduration = 0.1\nsettle_time = 0.05\n[controller]\n'
     'name = "imc"\nkimc = 1e-3\nfrequency = "-5 N"\n[axes]\n"controller.kp" = [0.0]\n',
     "controller.frequency"),
    ('[sweep]\nmodel = "passive"\nmetric = "nowhere"\n[axes]\n"dancer.mass" = [1.0]\n',
     "sweep.metric"),
    # Found by the CI run of the sweep fuzz: a 1 MHz actuator makes the OSU line too stiff for
    # its 1 ms step; the step check blamed the line file's [line] dt, not this point.
    ('[sweep]\nmodel = "line"\nduration = 2.0\nsettle_time = 1.0\n[axes]\n'
     '"line.element.active.dancer.actuator.bandwidth" = [1e6]\n', "line.settings.dt"),
]


@pytest.mark.parametrize(("text", "field"), EVALUATION_CASES,
                         ids=[c[1] for c in EVALUATION_CASES])
def test_sweep_points_name_the_key_and_the_file(text: str, field: str, tmp_path: Path) -> None:
    from webtension.errors import ParameterError
    from webtension.sweep import load_spec, run_sweep

    path = tmp_path / "spec.toml"
    path.write_text(text)
    with pytest.raises(ParameterError) as excinfo:
        run_sweep(load_spec(path))
    assert excinfo.value.field == field, str(excinfo.value)
    assert "spec.toml" in str(excinfo.value) and "\n" not in str(excinfo.value)
