"""Physical guards: spans stay positive over the dancer stroke (issue 11 item 6)."""

from __future__ import annotations

import dataclasses
import json
import os
import re
import subprocess
import sys

import numpy as np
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


# --------------------------------------------------------------- WEBTENSION_NO_NUMBA
def _python(code: str, value: str | None, timeout: float = 600.0):
    env = dict(os.environ)
    env.pop("WEBTENSION_NO_NUMBA", None)
    if value is not None:
        env["WEBTENSION_NO_NUMBA"] = value
    return subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                          timeout=timeout)


@pytest.mark.parametrize(("value", "fallback"), [(None, False), ("", False), ("0", False),
                                                 ("1", True)])
def test_no_numba_documented_values(value, fallback):
    out = _python("import webtension._jit as j; print(j.NO_NUMBA, j.HAVE_NUMBA)", value)
    assert out.returncode == 0, out.stderr
    no_numba, have = out.stdout.split()
    assert no_numba == str(fallback)
    if fallback:
        assert have == "False"


@pytest.mark.parametrize("value", ["yes", "true", "2", "no", " off"])
def test_no_numba_other_values_are_one_line_errors(value):
    out = _python("import webtension._jit", value)
    assert out.returncode != 0
    last = out.stderr.strip().splitlines()[-1]
    assert "WEBTENSION_NO_NUMBA" in last and repr(value) in last and "'1'" in last


def test_no_numba_bad_value_cli_exit_2():
    code = "import sys; from webtension.cli.main import run; sys.exit(run(['lines']))"
    out = _python(code, "yes")
    assert out.returncode == 2, (out.stdout, out.stderr)
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "WEBTENSION_NO_NUMBA = 'yes'" in lines[0], out.stderr


# --------------------------------------------------- numba == Python fallback on Fife
_FIFE_2S = """
import json
import numpy as np
import webtension._jit as j
from webtension.control.registry import make_controller
from webtension.sim import SimOptions, load_line, simulate
line = load_line("fife")
ctrl = make_controller("pi", kp=3e-3, ki=3e-2, sample_period=line.control.sample_period)
r = simulate(line, ctrl, duration=2.0, options=SimOptions(seed=3))
print(json.dumps({"numba": j.HAVE_NUMBA, "columns": list(r.columns),
                  "data": np.asarray(r.data).tolist()}))
"""

#: Agreement required between the numba and the Python runs (relative, per signal; absolute
#: floor 1e-9 of the signal's largest magnitude): both run the same source in IEEE double, so
#: only the order of floating-point operations (fused by LLVM or not) may differ.
FALLBACK_RTOL = 1e-9


def test_numba_and_python_fallback_agree_on_fife_with_pi_for_2_s():
    pytest.importorskip("numba")
    runs = {}
    for value in ("0", "1"):
        out = _python(_FIFE_2S, value)
        assert out.returncode == 0, out.stderr[-2000:]
        runs[value] = json.loads(out.stdout)
    assert runs["0"]["numba"] is True and runs["1"]["numba"] is False
    assert runs["0"]["columns"] == runs["1"]["columns"]
    columns = runs["0"]["columns"]
    fast = np.array(runs["0"]["data"], dtype=float)
    slow = np.array(runs["1"]["data"], dtype=float)
    assert fast.shape == slow.shape and fast.shape[0] > 1000
    assert np.all(np.isfinite(fast))
    # the controller acts: the dancer's command moves during the 2 s
    cmd = [i for i, c in enumerate(columns) if "velocity_cmd" in c or "command" in c]
    assert cmd, columns
    assert np.ptp(fast[:, cmd[0]]) > 0.0
    scale = np.max(np.abs(fast), axis=0)
    err = np.abs(fast - slow) / np.maximum(np.abs(fast), np.maximum(scale, 1e-300))
    worst = int(np.argmax(np.max(err, axis=0)))
    assert np.max(err) <= FALLBACK_RTOL, (columns[worst], float(np.max(err)))
