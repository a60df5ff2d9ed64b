"""PLC blocks that survive an HMI: Reset, inf as dropout, unlimited outputs refused, --verify.

Each block is executed (blark parse, webtension's ST interpreter) against the Python kernel it
transcribes, as in tests/test_export_plc_blocks.py, with the signals an HMI or a broken
sensor can produce.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("blark")

from plc_cases import CASES as ALL_CASES  # noqa: E402
from plc_cases import TOL  # noqa: E402
from webtension.cli.main import run  # noqa: E402
from webtension.errors import ParameterError  # noqa: E402
from webtension.export.plc import block_for, make_exported, render_st  # noqa: E402
from webtension.export.plc.lines import Exported, check_limited  # noqa: E402
from webtension.export.plc.verify import (  # noqa: E402
    compare,
    parameter_values,
    run_block,
    run_kernel,
    signal_vectors,
)

CASES = {name: ALL_CASES[name] for name in ("pi", "pi-industrial", "imc", "repetitive",
                                            "dancer-trim", "harmonic-imc")}


def _obj(name: str) -> Any:
    return make_exported(name, CASES[name], sample_period=0.001)


def _infinite_vectors() -> dict[str, np.ndarray]:
    v = signal_vectors(n=600, seed=3)
    for k, value in ((100, math.inf), (101, -math.inf), (250, math.inf)):
        v["measurement"][k] = value
    v["dancer_position"][180] = math.inf
    v["dancer_position"][181] = -math.inf
    return v


@pytest.mark.parametrize("name", list(CASES))
def test_infinite_measurements_are_a_dropout_in_block_and_kernel_alike(name: str) -> None:
    obj = _obj(name)
    vectors = _infinite_vectors()
    report = compare(obj, vectors)
    assert report.max_difference <= TOL and report.status_mismatches == 0
    out, flags = run_kernel(obj, vectors)
    assert np.all(np.isfinite(out))  # +inf does not reach the command, in either
    a = 180 if name == "dancer-trim" else 100  # the trim measures the dancer position
    assert int(flags[a]) & 1 and int(flags[a + 1]) & 1  # FLAG_DROPOUT, command held
    assert out[a] == out[a - 1] == out[a + 1]


@pytest.mark.parametrize("name", ["pi", "pi-industrial", "repetitive", "harmonic-imc"])
def test_reset_makes_the_block_a_new_instance(name: str) -> None:
    """A Reset pulse at sample k: the block runs as the kernel restarted at k."""
    obj = _obj(name)
    vectors = signal_vectors(n=600, seed=5)
    k = 120  # enabled, before the reference step (240) saturates the pi
    reset = np.zeros(600)
    reset[k] = 1.0
    block = block_for(obj)
    ours, our_flags = run_block(render_st(block), block.name, {**vectors, "reset": reset})
    head, head_flags = run_kernel(obj, {key: val[:k] for key, val in vectors.items()})
    tail, tail_flags = run_kernel(obj, {key: val[k:] for key, val in vectors.items()})
    ref, ref_flags = np.concatenate([head, tail]), np.concatenate([head_flags, tail_flags])
    assert np.max(np.abs(ours - ref)) <= TOL
    assert np.array_equal(our_flags, ref_flags)
    # and the reset changed something: without it the block continues its memory
    plain, _ = run_block(render_st(block), block.name, vectors)
    assert np.max(np.abs(plain[k:] - ours[k:])) > 1e-6


def test_unlimited_outputs_are_refused_unless_allowed() -> None:
    unlimited = make_exported("pi", {"kp": 0.01, "ki": 0.1}, sample_period=0.001)
    item = Exported(unlimited, block_for(unlimited), "test")
    with pytest.raises(ParameterError, match="--allow-unlimited"):
        check_limited([item])
    check_limited([item], allow_unlimited=True)
    limited = _obj("pi")
    check_limited([Exported(limited, block_for(limited), "test")])
    trim = _obj("dancer-trim")  # bounded by its trim limit without OutputMin
    check_limited([Exported(trim, block_for(trim), "test")])


def test_cli_refuses_unlimited_and_verifies(tmp_path: Path,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    code = run(["export", "plc", "--from-line", "osu", "--controller", "pi", "--param",
                "kp=0.002", "--param", "ki=0.02", "--out", str(tmp_path / "a")])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1 and "--allow-unlimited" in err
    assert not (tmp_path / "a").exists() or not any((tmp_path / "a").iterdir())
    code = run(["export", "plc", "--from-line", "osu", "--controller", "pi", "--param",
                "kp=0.002", "--param", "ki=0.02", "--param", "output_min=-0.05", "--param",
                "output_max=0.05", "--out", str(tmp_path / "b"), "--verify"])
    out = capsys.readouterr().out
    assert code == 0
    line = next(x for x in out.splitlines() if x.startswith("verified WT_PaperPI"))
    assert "blark parses it" in line and "largest difference is 0 m/s" in line
    code = run(["export", "plc", "--from-line", "osu", "--controller", "pi", "--param",
                "kp=0.002", "--param", "ki=0.02", "--out", str(tmp_path / "c"),
                "--allow-unlimited"])
    assert code == 0
    assert "1.7976931348623157E308" in (tmp_path / "c" / "WT_PaperPI.st").read_text()


@pytest.mark.parametrize(("name", "bad"), [("repetitive", {"Lead": -3}),
                                           ("harmonic-imc", {"Circumference": 0.0}),
                                           ("pi", {"Ki": math.inf}),
                                           ("pi-industrial", {"SamplePeriod": 0.0}),
                                           ("imc", {"OutputMin": 1.0, "OutputMax": -1.0})])
def test_a_bad_retuned_input_holds_the_block_and_sets_its_bit(name: str,
                                                              bad: dict[str, Any]) -> None:
    from webtension.export.plc._hmi import FLAG_BAD_PARAMETER
    from webtension.export.plc.evaluate import load_st

    block = block_for(_obj(name))
    inst = load_st(render_st(block))[block.name].instance()
    signals = {"Enable": True, "Measurement": 36.0, "TensionReference": 36.5,
               "Feedforward": 0.0}
    if "LineSpeed" in {v.name for v in block.inputs}:
        signals["LineSpeed"] = 1.5
    good = [inst(**signals) for _ in range(20)]
    held = [inst(**signals, **bad) for _ in range(5)]
    assert all(h["Status"] & FLAG_BAD_PARAMETER for h in held)
    assert all(h["Command"] == good[-1]["Command"] for h in held)  # the last good output
    exported = parameter_values(block)  # inputs keep their last value: write them back
    again = [inst(**signals, **{k: exported[k] for k in bad}) for _ in range(3)]
    assert not any(a["Status"] & FLAG_BAD_PARAMETER for a in again)
    assert math.isfinite(again[-1]["Command"])
