"""``webtension export plc``: generated Structured Text parses, runs, and equals its kernel."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from webtension.cli.main import main
from webtension.control.pi import PaperPI
from webtension.export.plc import make_exported, st_source
from webtension.export.plc.evaluate import UnsupportedST, load_st, parse_st
from webtension.export.plc.verify import compare, run_block, run_kernel, signal_vectors

TOL = 1e-9


def run(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    code = 0
    try:
        main(args)
    except SystemExit as exc:
        code = int(exc.code or 0)
    out, err = capsys.readouterr()
    return code, out, err


def _pi(**kw: float) -> PaperPI:
    opts = {"kp": 0.01, "ki": 0.5, "output_min": -0.02, "output_max": 0.02} | kw
    return make_exported("pi", opts, sample_period=0.001)


def test_pi_block_parses_with_blark_and_names_its_interface() -> None:
    text = st_source(_pi())
    tree = parse_st(text)
    fb = tree.items[0]
    assert str(fb.name) == "WT_PaperPI"
    block = load_st(text)["WT_PaperPI"]
    assert block.inputs[:4] == ["Enable", "Measurement", "TensionReference", "Feedforward"]
    assert {"Kp", "Ki", "SamplePeriod", "OutputMin", "OutputMax"} <= set(block.inputs)
    assert block.outputs == ["Command", "Status"]
    assert "eq. (24)" in text and "Kp : LREAL := 0.01;" in text


def test_pi_block_runs_like_its_kernel_on_the_signal_vectors() -> None:
    pi = _pi()
    vectors = signal_vectors(n=2000, seed=3)
    ours, our_flags = run_block(st_source(pi), "WT_PaperPI", vectors)
    ref, ref_flags = run_kernel(pi, vectors)
    # The vectors exercise what they claim: saturation, dropouts, tracking.
    assert np.any(ref_flags == 2) and np.any(ref_flags == 1)
    assert np.any(ref == 0.02) and np.any(ref == -0.02)
    off = vectors["enabled"] < 0.5
    assert np.array_equal(ref[off & ~np.isnan(vectors["measurement"])],
                          vectors["feedforward"][off & ~np.isnan(vectors["measurement"])])
    assert np.max(np.abs(ours - ref)) <= TOL
    assert np.array_equal(our_flags, ref_flags)


def test_a_changed_block_fails_the_comparison() -> None:
    """The comparison can fail: integrating while clipped (wind-up) is caught."""
    pi = _pi()
    text = st_source(pi).replace("        NewIntegral := Integral;\n", "", 1)
    vectors = signal_vectors(n=2000, seed=3)
    ours, _ = run_block(text, "WT_PaperPI", vectors)
    ref, _ = run_kernel(pi, vectors)
    assert np.max(np.abs(ours - ref)) > 1e-3


_PI_TEXT = st_source(_pi())  # the same text as the fixed tests: parsed once


@settings(max_examples=25, deadline=None)
@given(kp=st.floats(-0.05, 0.05), ki=st.floats(-2.0, 2.0), limit=st.floats(1e-3, 0.2),
       ts=st.sampled_from([1e-4, 1e-3, 2e-3, 0.02]), seed=st.integers(0, 10_000))
def test_pi_block_equals_kernel_for_random_parameters(kp: float, ki: float, limit: float,
                                                     ts: float, seed: int) -> None:
    pi = make_exported("pi", {"kp": kp, "ki": ki, "output_min": -limit, "output_max": limit},
                       sample_period=ts)
    # One parse; the random parameters are set through the block's parameter inputs.
    report = compare(pi, signal_vectors(n=300, seed=seed), source=_PI_TEXT)
    assert report.max_difference <= TOL
    assert report.status_mismatches == 0


def test_real_type_states_its_precision_loss() -> None:
    pi = _pi()
    text = st_source(pi, "REAL")
    assert "LREAL" not in text and "Kp : REAL := 0.01;" in text
    assert load_st(text)["WT_PaperPI"].single_precision
    report = compare(pi, signal_vectors(n=2000, seed=3), "REAL")
    # Single precision: visibly worse than LREAL, but bounded (24-bit mantissa).
    assert 1e-9 < report.max_difference < 1e-4


def test_evaluator_rejects_constructs_outside_the_subset() -> None:
    text = """FUNCTION_BLOCK FB_X
VAR_INPUT
    A : LREAL;
END_VAR
VAR
    N : DINT;
END_VAR
N := A;
END_FUNCTION_BLOCK
"""
    with pytest.raises(UnsupportedST, match="DINT assigned a float"):
        load_st(text)["FB_X"].instance()(A=1.0)
    with pytest.raises(UnsupportedST, match="parse"):
        load_st("FUNCTION_BLOCK FB_Y\nVAR_INPUT\n Reference : LREAL;\nEND_VAR\n"
                "END_FUNCTION_BLOCK\n")
    with pytest.raises(UnsupportedST, match="function"):
        load_st("FUNCTION_BLOCK FB_Z\nVAR\n X : LREAL;\nEND_VAR\nX := TAN(1.0);\n"
                "END_FUNCTION_BLOCK\n")["FB_Z"]


def test_cli_writes_the_block_atomically(tmp_path, capsys) -> None:
    code, out, err = run(["export", "plc", "--controller", "pi", "--param", "kp=0.002",
                          "--param", "ki=0.02", "--param", "output_min=-0.05", "--param",
                          "output_max=0.05", "--sample-period", "1 ms",
                          "--out", str(tmp_path)], capsys)
    assert code == 0, err
    path = tmp_path / "WT_PaperPI.st"
    assert f"wrote {path}" in out
    text = path.read_text()
    assert "Ki : LREAL := 0.02;" in text and "SamplePeriod : LREAL := 0.001;" in text
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_cli_real_states_the_measured_loss(tmp_path, capsys) -> None:
    code, out, _ = run(["export", "plc", "--controller", "pi", "--param", "kp=0.01",
                        "--param", "ki=0.5", "--param", "output_min=-0.02",
                        "--param", "output_max=0.02", "--sample-period", "0.001", "--real",
                        "--out", str(tmp_path)], capsys)
    assert code == 0
    line = [x for x in out.splitlines() if x.startswith("REAL precision")][0]
    loss = float(line.split("by up to ")[1].split()[0])
    assert 0 < loss < 1e-4
    assert "REAL" in (tmp_path / "WT_PaperPI.st").read_text()


@pytest.mark.parametrize("args, needle", [
    (["--controller", "pid"], "--controller"),
    (["--controller", "pi", "--param", "kp=1"], "parameters of pi"),
    (["--controller", "pi", "--param", "kp"], "KEY=VALUE"),
    (["--controller", "pi", "--param", "kp=1", "--param", "ki=1", "--sample-period", "-1"],
     "--sample-period"),
    (["--controller", "pi", "--param", "kp=1", "--param", "ki=1", "--sample-period", "1",
      "--type", "DOUBLE"], "--type"),
    (["--controller", "pi", "--param", "kp=1", "--param", "ki=1", "--sample-period", "1",
      "--param", "rate_limit=3"], "output_min and output_max"),
    (["--controller", "imc", "--param", "kp=1", "--param", "kimc=1",
      "--param", "frequency=900", "--sample-period", "1 ms"], "frequency"),
    (["--controller", "pi", "--param", "kp=nan", "--param", "ki=1", "--sample-period", "1"],
     "kp"),
    (["--controller", "pi-industrial", "--param", "kp=1", "--param", "ki=1",
      "--param", "stale_samples=1.5", "--sample-period", "1"], "stale_samples"),
    (["--controller", "diameter", "--param", "core_diameter=0.08",
      "--param", "max_diameter=0.2", "--param", "thickness=1e-4"], "--sample-period"),
    (["--controller", "taper", "--param", "kind=profile"], "profile"),
    (["--controller", "taper", "--param", "kind=linear", "--param", "reference=50",
      "--param", "core_diameter=0.1", "--param", "max_diameter=0.3", "--param", "taper=0.2",
      "--param", "rate_limit=1"], "safeguards"),
    (["--controller", "harmonic-imc", "--param", "kp=0", "--param", "circumference=0.4",
      "--param", "harmonics=1.5", "--param", "gains=0.01", "--param", "table_freq=1,2",
      "--param", "table_phase=0,0", "--param", "table_gain=1,1", "--sample-period", "1 ms"],
     "harmonics"),
])
def test_cli_bad_options_exit_2_with_one_line(tmp_path, capsys, args, needle) -> None:
    code, out, err = run(["export", "plc", *args, "--out", str(tmp_path)], capsys)
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and needle in err
    assert not list(tmp_path.iterdir())


def test_out_that_is_a_file_is_refused(tmp_path, capsys) -> None:
    target = tmp_path / "file"
    target.write_text("keep")
    code, _, err = run(["export", "plc", "--controller", "pi", "--param", "kp=1",
                        "--param", "ki=1", "--param", "output_min=-1", "--param", "output_max=1",
                        "--sample-period", "1", "--out", str(target)], capsys)
    assert code == 2 and "--out" in err and target.read_text() == "keep"


def test_infinite_limits_become_the_largest_value() -> None:
    text = st_source(make_exported("pi", {"kp": 1.0, "ki": 1.0}, sample_period=0.01))
    assert "OutputMax : LREAL := 1.7976931348623157E308;" in text
    assert math.isinf(PaperPI(kp=1.0, ki=1.0, sample_period=0.01).output_limits[1])
