"""Stale-sample detection with a tolerance, in the kernels and the exported PLC blocks alike.

A run starts at a sample farther than ``stale_tolerance`` from the run's first value; the
samples within the band are repeats, and ``stale_samples`` repeats are a dropout. The cases:
a live quantised steady signal (±1 LSB flicker) never trips; a truly frozen one trips after
exactly ``stale_samples`` repeats; a dead amplifier whose held output jitters on the analog
input by less than the tolerance (peak to peak: the run's anchor is a jittered sample too)
trips with the tolerance and not without it. Each case runs
through the ST block (blark parse, webtension's evaluator) and the kernel, which must agree
bit for bit, and through the compiled kernel the simulator uses.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from webtension.control.base import FLAG_DROPOUT
from webtension.control.robust import N_COMMON_PARAMS, P_STALE_TOL, Safeguards
from webtension.errors import ParameterError
from webtension.export.plc import block_for, make_exported, render_st
from webtension.export.plc.verify import compare, run_kernel, signal_vectors

LSB = 0.05  # N: resolution of the load-cell input (a 12-bit card on 0-200 N)
STALE = 10
TENSION = 66.7  # N


def _vectors(measurement: np.ndarray) -> dict[str, np.ndarray]:
    n = measurement.size
    v = signal_vectors(n=n, seed=1, reference=TENSION)
    v["measurement"] = measurement
    v["enabled"] = np.ones(n)
    v["reference"] = np.full(n, TENSION)
    return v


def _longest_run(codes: np.ndarray) -> int:
    """Longest stretch of consecutive equal values."""
    longest = run = 1
    for a, b in zip(codes[:-1], codes[1:], strict=True):
        run = run + 1 if a == b else 1
        longest = max(longest, run)
    return longest


def quantised_steady(n: int = 1500, seed: int = 4) -> np.ndarray:
    """A live steady tension read through an ADC: its code flickers by ±1 LSB at random."""
    rng = np.random.default_rng(seed)
    return (round(TENSION / LSB) + rng.integers(-1, 2, n)) * LSB


def _pi(tolerance: float, stale: int = STALE) -> object:
    return make_exported("pi-industrial", {"kp": 0.01, "ki": 0.5, "output_min": -0.03,
                                           "output_max": 0.03, "stale_samples": stale,
                                           "stale_tolerance": tolerance},
                         sample_period=0.001)


def _dropouts(tolerance: float, measurement: np.ndarray) -> np.ndarray:
    obj = _pi(tolerance)
    vectors = _vectors(measurement)
    report = compare(obj, vectors)  # ST block vs kernel, the same samples
    assert report.max_difference == 0.0 and report.status_mismatches == 0
    _, flags = run_kernel(obj, vectors)
    _, compiled_flags = run_kernel(obj, vectors, compiled=True)
    assert np.array_equal(flags, compiled_flags)
    return (flags.astype(int) & FLAG_DROPOUT) != 0


def test_default_tolerance_is_zero_and_keeps_the_exact_comparison() -> None:
    params = Safeguards(stale_samples=3).common_params(0.001)
    assert params.size == N_COMMON_PARAMS and params[P_STALE_TOL] == 0.0
    block = block_for(make_exported("pi-industrial", {"kp": 0.01, "ki": 0.5},
                                    sample_period=0.001))
    assert next(v.init for v in block.inputs if v.name == "StaleTolerance") == "0.0"


@pytest.mark.parametrize("tolerance", [0.0, 0.4 * LSB])
def test_quantised_steady_signal_with_one_lsb_flicker_does_not_trip(tolerance: float) -> None:
    meas = quantised_steady()
    steps = np.abs(np.diff(meas))
    assert steps.max() <= 2.5 * LSB and np.count_nonzero(steps) > 500  # ±1 LSB flicker
    assert _longest_run(meas) < STALE  # the signal is alive at this stale count
    assert not np.any(_dropouts(tolerance, meas))


@pytest.mark.parametrize("tolerance", [0.0, 0.4 * LSB])
def test_truly_frozen_signal_trips_after_the_stated_count(tolerance: float) -> None:
    meas = quantised_steady()
    frozen_at = 700
    meas[frozen_at:] = meas[frozen_at]
    meas[frozen_at - 1] = meas[frozen_at] + LSB  # the run starts at frozen_at
    dropout = _dropouts(tolerance, meas)
    # repeats 1..STALE-1 are still usable, the STALE-th repeat is the first dropout
    assert not np.any(dropout[:frozen_at + STALE])
    assert np.all(dropout[frozen_at + STALE:])


def test_dead_amplifier_jittering_within_the_tolerance_trips_only_with_it() -> None:
    # a frozen amplifier output read by a finer ADC: ±0.25 LSB of jitter around a held value.
    # The run's anchor is itself a jittered sample, so the band must cover the peak-to-peak
    # jitter (0.5 LSB): 0.6 LSB does (and stays below the live signal's 1 LSB steps).
    rng = np.random.default_rng(9)
    meas = quantised_steady()
    dead_at = 700
    held = meas[dead_at]
    meas[dead_at:] = held + rng.uniform(-0.25, 0.25, meas.size - dead_at) * LSB
    meas[dead_at - 1] = held + 2 * LSB
    assert not np.any(_dropouts(0.0, meas)[dead_at:])  # exact comparison: never caught
    caught = _dropouts(0.6 * LSB, meas)
    assert not np.any(caught[:dead_at + STALE]) and np.all(caught[dead_at + STALE:])
    # a band of only the jitter's amplitude misses part of the run (anchor off-centre)
    assert not np.all(_dropouts(0.3 * LSB, meas)[dead_at + STALE:])


def test_the_band_is_anchored_so_a_slow_drift_is_alive() -> None:
    # 0.1 LSB per sample: each step is within a 0.3 LSB band, the drift leaves it in 4 samples
    meas = TENSION + 0.1 * LSB * np.arange(1200.0)
    assert not np.any(_dropouts(0.3 * LSB, meas))


@pytest.mark.parametrize("bad", [-0.01, math.nan, math.inf, "0.1"])
def test_a_bad_tolerance_is_refused(bad: object) -> None:
    with pytest.raises(ParameterError, match="stale_tolerance"):
        Safeguards(stale_samples=3, stale_tolerance=bad)  # type: ignore[arg-type]


@pytest.mark.parametrize("bad", [-0.01, math.nan, math.inf])
def test_a_bad_retuned_tolerance_holds_the_block(bad: float) -> None:
    from webtension.export.plc._hmi import FLAG_BAD_PARAMETER
    from webtension.export.plc.evaluate import load_st

    block = block_for(_pi(0.4 * LSB))
    inst = load_st(render_st(block))[block.name].instance()
    signals = {"Enable": True, "Measurement": 66.0, "TensionReference": TENSION,
               "Feedforward": 0.0}
    good = [inst(**signals) for _ in range(3)]
    held = [inst(**signals, StaleTolerance=bad) for _ in range(3)]
    assert all(h["Status"] & FLAG_BAD_PARAMETER for h in held)
    assert all(h["Command"] == good[-1]["Command"] for h in held)
    again = inst(**signals, StaleTolerance=0.0)
    assert not again["Status"] & FLAG_BAD_PARAMETER
