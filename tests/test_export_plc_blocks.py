"""Every exported block: parses with blark, runs like its kernel on the test vectors to 1e-9."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from plc_cases import CASES, TOL
from webtension.errors import ParameterError
from webtension.export.plc import PLC_BLOCKS, make_exported, st_source
from webtension.export.plc.verify import compare, run_kernel, signal_vectors


def _obj(name: str, **extra: Any) -> Any:
    return make_exported(name, CASES[name] | extra, sample_period=0.001)


@pytest.mark.parametrize("name", list(CASES))
def test_block_runs_like_its_kernel(name: str) -> None:
    obj = _obj(name)
    vectors = signal_vectors(n=2000, seed=7)
    report = compare(obj, vectors)
    print(f"{report.block}: max |ST - kernel| = {report.max_difference:.3g} over "
          f"{report.samples} samples, {report.status_mismatches} status mismatches")
    assert report.max_difference <= TOL
    assert report.status_mismatches == 0


@pytest.mark.parametrize("name", ["pi", "pi-industrial", "imc", "harmonic-imc", "repetitive",
                                  "dancer-trim", "load-cell-pi"])
def test_block_runs_like_the_compiled_kernel(name: str) -> None:
    """The simulator's compiled kernel (numba when installed) gives the same run."""
    from webtension.export.plc.verify import run_block

    obj = _obj(name)
    vectors = signal_vectors(n=2000, seed=7)
    ours, our_flags = run_block(st_source(obj), block_name(obj), vectors)
    ref, ref_flags = run_kernel(obj, vectors, compiled=True)
    assert np.max(np.abs(ours - ref)) <= TOL
    assert np.array_equal(our_flags, ref_flags)


def block_name(obj: Any) -> str:
    from webtension.export.plc import block_for

    return block_for(obj).name


@pytest.mark.parametrize("name", ["pi-industrial", "imc", "harmonic-imc", "repetitive",
                                  "dancer-trim", "load-cell-pi"])
def test_vectors_exercise_limits_dropout_and_tracking(name: str) -> None:
    obj = _obj(name)
    vectors = signal_vectors(n=2000, seed=7)
    out, flags = run_kernel(obj, vectors)
    bits = np.asarray(flags, dtype=int)
    assert np.any(bits & 1), "no dropout in the vectors"
    assert np.any(bits & 2), "no saturation in the vectors"
    off = vectors["enabled"] < 0.5
    usable = off & np.isfinite(vectors["measurement"]) & np.isfinite(vectors["dancer_position"])
    assert np.array_equal(out[usable], vectors["feedforward"][usable])


def test_every_exported_name_has_a_case() -> None:
    assert set(PLC_BLOCKS) == set(CASES)


def test_linear_taper_and_unwinder_diameter() -> None:
    taper = make_exported("taper", {"kind": "linear", "reference": 60.0, "core_diameter": 0.1,
                                    "max_diameter": 0.18, "taper": 0.3})
    assert compare(taper, signal_vectors(n=500, seed=2)).max_difference <= TOL
    unwind = make_exported("diameter", {"core_diameter": 0.08, "max_diameter": 0.2,
                                        "thickness": 1e-4, "winding": "false"},
                           sample_period=0.001)
    report = compare(unwind, signal_vectors(n=800, seed=2))
    assert report.max_difference <= TOL


def test_profile_taper_interpolates_like_numpy() -> None:
    taper = make_exported("taper", {"kind": "profile",
                                    "profile": "0.1:50,0.12:48,0.14:45,0.3:40,0.6:40"})
    text = st_source(taper)
    assert "ProfileDiameter : ARRAY[0..4] OF LREAL := [0.1, 0.12, 0.14, 0.3, 0.6];" in text
    report = compare(taper, signal_vectors(n=500, seed=2))
    assert report.max_difference <= TOL
    with pytest.raises(ParameterError, match="DIAMETER:TENSION"):
        make_exported("taper", {"kind": "profile", "profile": "0.1-50,0.3-40"})


def test_taper_holds_on_a_bad_diameter() -> None:
    from webtension.export.plc.evaluate import load_st

    text = st_source(_obj("taper"))
    fb = load_st(text)["WT_TaperTension"].instance()
    good = fb(Enable=True, Diameter=0.2)["TensionSetpoint"]
    assert good == pytest.approx(80.0 * (1 - 0.6 * (1 - 0.1 / 0.2)), abs=1e-12)
    bad = fb(Enable=True, Diameter=float("nan"))
    assert bad["TensionSetpoint"] == good and bad["Status"] == 1


# REAL for the blocks with distinct arithmetic (the industrial PI and the trims share the
# safeguard code of the IMC; ``export plc --real`` measures every export anyway). Parsing is
# the slow part of these tests (blark's Earley parser: seconds per block).
@pytest.mark.parametrize("name", ["pi", "imc", "harmonic-imc", "taper", "diameter"])
def test_real_blocks_differ_by_a_bounded_amount(name: str) -> None:
    report = compare(_obj(name), signal_vectors(n=600, seed=7), "REAL")
    print(f"{report.block} in REAL: max |ST - kernel| = {report.max_difference:.3g}, "
          f"{report.status_mismatches} status mismatches")
    assert report.max_difference > 0.0  # single precision is emulated, not skipped
    if name == "imc":
        # Eq. (27) sampled 370 times per period: 2 cos(wT_s) = 1.99971, and REAL keeps
        # only 3-4 digits of its distance from 2 (the pole's angle); the REAL run leaves
        # the kernel's by a visible fraction of the limits (docs/plc-export.md: use LREAL).
        # The harmonic IMC's oscillator form has no such cancellation (checked below).
        assert report.max_difference > 1e-4
    else:
        assert report.max_relative < 1e-4
    assert "LREAL" not in st_source(_obj(name), "REAL")


_TEXT = {name: st_source(_obj(name))
         for name in ("pi-industrial", "imc", "dancer-trim", "harmonic-imc")}


@settings(max_examples=12, deadline=None)
@given(kp=st.floats(-0.05, 0.05), ki=st.floats(-1.0, 1.0), limit=st.floats(1e-3, 0.1),
       rate=st.floats(0.5, 100.0), stale=st.integers(0, 5), tol=st.floats(0.0, 1.0),
       seed=st.integers(0, 10_000))
def test_industrial_pi_random(kp: float, ki: float, limit: float, rate: float, stale: int,
                              tol: float, seed: int) -> None:
    # tol up to 1 N against the vectors' 0.5 N noise: stale runs within the band are common
    obj = make_exported("pi-industrial", {"kp": kp, "ki": ki, "output_min": -limit,
                                          "output_max": limit, "rate_limit": rate,
                                          "stale_samples": stale, "stale_tolerance": tol},
                        sample_period=0.001)
    report = compare(obj, signal_vectors(n=300, seed=seed), source=_TEXT["pi-industrial"])
    assert report.max_difference <= TOL and report.status_mismatches == 0


@settings(max_examples=12, deadline=None)
@given(kp=st.floats(-0.02, 0.02), kimc=st.floats(-0.05, 0.05), freq=st.floats(0.2, 40.0),
       limit=st.floats(1e-3, 0.1), seed=st.integers(0, 10_000))
def test_imc_random(kp: float, kimc: float, freq: float, limit: float, seed: int) -> None:
    obj = make_exported("imc", {"kp": kp, "kimc": kimc, "frequency": freq,
                                "output_min": -limit, "output_max": limit},
                        sample_period=0.001)
    report = compare(obj, signal_vectors(n=300, seed=seed), source=_TEXT["imc"])
    assert report.max_difference <= TOL and report.status_mismatches == 0


@settings(max_examples=12, deadline=None)
@given(kp=st.floats(-5.0, 5.0), ki=st.floats(-5.0, 5.0), kd=st.floats(0.0, 0.2),
       tf=st.floats(0.0, 0.05), prop=st.booleans(), direction=st.sampled_from([-1, 1]),
       seed=st.integers(0, 10_000))
def test_dancer_trim_random(kp: float, ki: float, kd: float, tf: float, prop: bool,
                            direction: int, seed: int) -> None:
    obj = make_exported("dancer-trim", {"kp": kp, "ki": ki, "kd": kd, "derivative_filter": tf,
                                        "speed_proportional": prop, "direction": direction,
                                        "trim_limit": 0.05}, sample_period=0.001)
    report = compare(obj, signal_vectors(n=300, seed=seed), source=_TEXT["dancer-trim"])
    assert report.max_difference <= TOL and report.status_mismatches == 0


@settings(max_examples=6, deadline=None)
@given(kp=st.floats(-0.01, 0.01), g1=st.floats(0.0, 0.05), g2=st.floats(0.0, 0.05),
       circ=st.floats(0.1, 1.0), leak=st.floats(0.0, 0.01), seed=st.integers(0, 10_000))
def test_harmonic_imc_random(kp: float, g1: float, g2: float, circ: float, leak: float,
                             seed: int) -> None:
    opts = CASES["harmonic-imc"] | {"kp": kp, "gains": f"{g1!r},{g2!r}", "circumference": circ,
                                    "leakage": leak}
    obj = make_exported("harmonic-imc", opts, sample_period=0.001)
    report = compare(obj, signal_vectors(n=200, seed=seed), source=_TEXT["harmonic-imc"])
    assert report.max_difference <= TOL and report.status_mismatches == 0


_DIAMETER_TEXT = st_source(_obj("diameter"))


@settings(max_examples=10, deadline=None)
@given(core=st.floats(0.05, 0.1), extra=st.floats(0.01, 0.3), h=st.floats(1e-5, 5e-4),
       winding=st.booleans(), margin=st.floats(1.0, 3.0), tf=st.floats(0.0, 0.1),
       seed=st.integers(0, 10_000))
def test_diameter_random(core: float, extra: float, h: float, winding: bool, margin: float,
                         tf: float, seed: int) -> None:
    obj = make_exported("diameter", {"core_diameter": core, "max_diameter": core + extra,
                                     "thickness": h, "winding": winding, "filter_time": tf,
                                     "layers_per_rev_margin": margin}, sample_period=0.001)
    report = compare(obj, signal_vectors(n=300, seed=seed), source=_DIAMETER_TEXT)
    assert report.max_difference <= TOL


_TEXT["load-cell-pi"] = st_source(_obj("load-cell-pi"))
_TEXT["taper"] = st_source(_obj("taper"))


@settings(max_examples=8, deadline=None)
@given(kp=st.floats(-0.05, 0.05), ki=st.floats(-0.5, 0.5), prop=st.booleans(),
       direction=st.sampled_from([-1, 1]), trim=st.floats(0.001, 0.2),
       rate=st.floats(0.1, 50.0), seed=st.integers(0, 10_000))
def test_load_cell_pi_random(kp: float, ki: float, prop: bool, direction: int, trim: float,
                             rate: float, seed: int) -> None:
    obj = make_exported("load-cell-pi", {"kp": kp, "ki": ki, "speed_proportional": prop,
                                         "direction": direction, "trim_limit": trim,
                                         "rate_limit": rate}, sample_period=0.001)
    report = compare(obj, signal_vectors(n=300, seed=seed), source=_TEXT["load-cell-pi"])
    assert report.max_difference <= TOL and report.status_mismatches == 0


@settings(max_examples=10, deadline=None)
@given(t0=st.floats(1.0, 500.0), core=st.floats(0.02, 0.2), k=st.floats(0.0, 1.0),
       seed=st.integers(0, 10_000))
def test_hyperbolic_taper_random(t0: float, core: float, k: float, seed: int) -> None:
    obj = make_exported("taper", {"kind": "hyperbolic", "reference": t0,
                                  "core_diameter": core, "taper": k})
    report = compare(obj, signal_vectors(n=200, seed=seed), source=_TEXT["taper"])
    assert report.max_difference <= TOL


def test_real_never_writes_a_literal_beyond_the_real_range() -> None:
    """The trim kernel stores an infinite trim limit as 1e300: REAL writes its maximum."""
    text = st_source(make_exported("load-cell-pi", {"kp": 0.01, "ki": 0.1},
                                   sample_period=0.001), "REAL")
    assert "TrimLimit : REAL := 3.4028234E38;" in text
    assert "E300" not in text and "E308" not in text


#: Block inputs whose name is not the CamelCase of the Python argument, and why.
RENAMED = {
    "DivergenceSamples": "divergence_window",  # the window in samples (window / T_s)
    "TableFrequency": "table_freq",
    "CoreTension": "reference",  # REFERENCE is an IEC 61131-3 keyword
    "InitialDiameter": "initial",
    "LearningB": "learning_filter",  # L = b/a, one argument in Python
    "LearningA": "learning_filter",
}
#: Arguments fixed at export (array sizes) or folded into another input.
FIXED = {"repetitive": {"period_samples", "q_side"}}  # N sizes the rings; q_side -> QTaps


def _snake(name: str) -> str:
    import re

    return re.sub(r"(?<!^)(?=[A-Z])", "_", name).lower()


@pytest.mark.parametrize("name", list(CASES))
def test_parameters_are_named_after_the_python_arguments(name: str) -> None:
    """Every parameter input maps to an argument, and no argument is dropped (kwargs meta-test)."""
    import inspect

    from webtension.export.plc import SAFEGUARD_KEYS, block_for

    obj = _obj(name)
    block = block_for(obj)
    params = [v.name for v in block.inputs if v.init is not None]
    target = getattr(obj, "spec", obj)
    arguments = set(inspect.signature(type(target)).parameters) - {"safeguards",
                                                                   "output_limits"}
    if name in ("taper", "diameter"):
        arguments |= {"sample_period", "initial"} if name == "diameter" else set()
        arguments -= {"profile"}  # only the profile law has a table (its own test)
    else:
        arguments |= set(SAFEGUARD_KEYS) if name != "pi" else {"output_min", "output_max"}
    mapped = {RENAMED.get(p, _snake(p)) for p in params}
    assert mapped <= arguments, sorted(mapped - arguments)
    if name == "taper":
        # The law (kind) is chosen at export; the hyperbolic law has no full-roll diameter.
        arguments -= {"kind", "max_diameter"}
    arguments -= FIXED.get(name, set())
    assert arguments <= mapped, sorted(arguments - mapped)


def test_repetitive_vectors_exercise_the_learning_path() -> None:
    vectors = signal_vectors(n=2000, seed=7)
    learning, _ = run_kernel(_obj("repetitive"), vectors)
    plain, _ = run_kernel(_obj("repetitive", gain=0.0), vectors)
    assert np.max(np.abs(learning - plain)) > 1e-3  # the rings are read back and matter


_TEXT["repetitive"] = st_source(_obj("repetitive"))


@settings(max_examples=6, deadline=None)
@given(kp=st.floats(-0.02, 0.02), ki=st.floats(-0.2, 0.2), gain=st.floats(0.0, 1.0),
       lead=st.integers(0, 57), q1=st.floats(0.0, 0.25), pole=st.floats(0.0, 0.999),
       seed=st.integers(0, 10_000))
def test_repetitive_random(kp: float, ki: float, gain: float, lead: int, q1: float,
                           pole: float, seed: int) -> None:
    q2 = (1.0 - 2.0 * q1) / 3.0  # five symmetric taps summing to 1
    taps = f"{q1 / 2!r},{q2 + q1 / 2!r},{q2!r},{q2 + q1 / 2!r},{q1 / 2!r}"
    opts = CASES["repetitive"] | {"kp": kp, "ki": ki, "gain": gain, "lead": lead,
                                  "q_taps": taps, "learning_b": f"{1.0 - pole!r}",
                                  "learning_a": f"1,{-pole!r}"}
    obj = make_exported("repetitive", opts, sample_period=0.001)
    report = compare(obj, signal_vectors(n=300, seed=seed), source=_TEXT["repetitive"])
    assert report.max_difference <= TOL and report.status_mismatches == 0
