"""The reproduction's one standard: Ms-bounded retuning checked independently, estimated
frequencies, the retry rule."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from webtension.analysis.closed_loop import (
    analyze_loop,
    imc_transfer_function,
    pi_transfer_function,
)
from webtension.experiments import standard


@pytest.mark.parametrize("plant", [control.tf([50.0], [0.05, 1.0]),
                                   control.tf([20.0], [0.01, 0.3, 1.0, 0.0]),
                                   control.tf([-5.0, 3.0], [0.2, 1.0, 4.0])])
def test_designs_meet_the_bound_by_an_independent_check(plant: control.TransferFunction) -> None:
    design = standard.LinearDesign(plant)
    pi = design.tune_pi()
    assert pi.feasible, pi.reason
    check = analyze_loop(pi_transfer_function(pi.kp, pi.ki, standard.SAMPLE_PERIOD), plant)
    assert check.stable and check.peak_sensitivity <= standard.MS_MAX * 1.02
    # The bound is active: 30 % more gain breaks it (the design is not needlessly timid).
    louder = analyze_loop(pi_transfer_function(1.3 * pi.kp, 1.3 * pi.ki,
                                               standard.SAMPLE_PERIOD), plant)
    assert not louder.stable or louder.peak_sensitivity > standard.MS_MAX
    imc = design.tune_imc(3.0)
    assert imc.feasible, imc.reason
    check = analyze_loop(imc_transfer_function(imc.kp, imc.kimc, 3.0, standard.SAMPLE_PERIOD),
                         plant, freq_hz=[3.0])
    assert check.stable and check.peak_sensitivity <= standard.MS_MAX * 1.02
    assert check.reduction_percent[0] > 99.0  # the internal model cancels its own tone
    assert design.reduction_percent(imc, 3.0) > 99.0
    stc = design.tune_stc(pi)
    assert stc.feasible and stc.frequency_hz == pytest.approx(pi.crossover_hz)


def test_an_impossible_plant_is_infeasible_not_an_error() -> None:
    unstable = control.tf([1.0], [1.0, -50.0])  # a fast unstable pole: no PI within Ms 1.6
    pi = standard.LinearDesign(unstable).tune_pi()
    assert not pi.feasible and pi.reason and "no design" in pi.describe()


def test_the_frequency_is_estimated_from_the_log_not_given() -> None:
    fs = 250.0
    t = np.arange(0.0, 3.0, 1.0 / fs)
    rng = np.random.default_rng(0)
    x = 36.5 + 1.2 * np.sin(2 * math.pi * 2.6736 * t) + 0.05 * rng.normal(size=t.size)
    estimate = standard.estimate_frequency(x, fs, seconds=2.5, start_s=0.5)
    assert estimate == pytest.approx(2.6736, rel=0.01) and estimate != 2.6736


def test_a_failed_run_is_retried_with_smaller_gains_then_counted() -> None:
    from webtension.sim import load_line

    line = load_line("osu").with_settings(speed=0.284).with_locked("passive")
    wild = standard.Design("pi", kp=0.3, ki=3.0)
    run, used = standard.run_designed(line, wild, duration=3.0, seed=0)
    assert run is not None and not run.ok and used.scale == standard.RETRY_SCALES[-1]
    none, same = standard.run_designed(line, standard.Design("pi", feasible=False,
                                                             reason="x"), duration=1.0, seed=0)
    assert none is None and not same.feasible
