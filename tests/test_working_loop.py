"""The one working-loop definition: each criterion can fail, on traces and on simulator runs."""

from __future__ import annotations

import numpy as np
import pytest

from webtension.analysis.working_loop import (
    DEFAULT_THRESHOLDS,
    WorkingLoopThresholds,
    actuator_limits,
    assess_loop,
)
from webtension.errors import ParameterError

T = np.arange(0.0, 20.0, 0.01)


def _traces(tension: np.ndarray, **more: np.ndarray) -> dict[str, np.ndarray]:
    return {"time_s": T, "span1.tension_N": tension, **more}


def test_a_quiet_loop_works() -> None:
    verdict = assess_loop(_traces(50.0 + 2.0 * np.sin(5 * T)), reference_N=50.0)
    assert verdict.working and verdict.events == [] and bool(verdict)
    assert verdict.as_dict() == {"working": True, "events": []}


def test_each_criterion_fails_on_its_own() -> None:
    band = assess_loop(_traces(50.0 + 30.0 * np.sin(5 * T)), reference_N=50.0)
    assert not band.working and "span1 tension outside 25-75 N" in band.events[0]
    growing = assess_loop(_traces(50.0 + 0.01 * np.exp(0.4 * T) * np.sin(5 * T)),
                          reference_N=50.0)
    assert not growing.working and "oscillation growing" in growing.summary()
    force = np.clip(400.0 * np.sin(T), -300.0, 300.0)
    pinned = assess_loop(_traces(np.full_like(T, 50.0), **{"d.actuator_force_N": force}),
                         limits={"d.actuator_force_N": 300.0})
    assert not pinned.working and "pinned at its limit 300" in pinned.events[0]
    light = np.clip(100.0 * np.sin(T), -300.0, 300.0)
    assert assess_loop(_traces(np.full_like(T, 50.0), **{"d.actuator_force_N": light}),
                       limits={"d.actuator_force_N": 300.0}).working
    slack = assess_loop(_traces(np.full_like(T, 50.0)), events=[("span3", "slack", 11.78)])
    assert slack.events == ["span3 slack at 11.78 s"]


def test_events_before_the_switch_on_are_not_the_loops() -> None:
    tension = np.where(T < 10.0, 50.0 + 40.0 * np.sin(5 * T), 50.0)
    verdict = assess_loop(_traces(tension), reference_N=50.0, switch_on_s=10.0,
                          events=[("span1", "slack", 3.0)])
    assert verdict.working, verdict.events
    late = assess_loop(_traces(tension), reference_N=50.0, switch_on_s=10.0,
                       events=[("span1", "slack", 12.5), ("dancer", "end_stop", 11.0)])
    assert late.events == ["dancer on its end stop at 11.00 s", "span1 slack at 12.50 s"]


def test_thresholds_are_validated_and_described() -> None:
    with pytest.raises(ParameterError):
        WorkingLoopThresholds(band_fraction=1.5)
    with pytest.raises(ParameterError):
        assess_loop({"time_s": T})
    assert "±50 %" in DEFAULT_THRESHOLDS.describe()
    loose = WorkingLoopThresholds(band_fraction=0.9)
    assert assess_loop(_traces(50.0 + 30.0 * np.sin(5 * T)), reference_N=50.0,
                       thresholds=loose).working


def test_simulator_runs_are_judged_by_the_same_definition() -> None:
    from webtension.control.pi import PaperPI
    from webtension.sim import SimOptions, load_line, simulate

    line = load_line("osu").with_locked("passive")
    assert actuator_limits(line) == {"active.actuator_force_N": 300.0}
    quiet = simulate(line, PaperPI(kp=1e-3, ki=1e-2, sample_period=1e-3), duration=4.0,
                     options=SimOptions(seed=0))
    assert assess_loop(quiet, limits=actuator_limits(line)).working
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        wild = simulate(line, PaperPI(kp=0.2, ki=2.0, sample_period=1e-3), duration=4.0,
                        options=SimOptions(seed=0, on_divergence="warn"))
    verdict = assess_loop(wild, limits=actuator_limits(line))
    assert not verdict.working and verdict.events


def test_an_envelope_growing_by_less_than_two_per_quarter_is_still_growing() -> None:
    # 1.6x per quarter (5 s here): the last quarter is 1.6x the previous one, 2.6x the one
    # before. Under a "previous quarter only" rule this unstable loop passed (the Fife STC at
    # 700 fpm in the quick run's Fig. 14 did, titled "reduction 68 %" while it grew).
    rate = np.log(1.6) / 5.0
    growing = assess_loop(_traces(50.0 + 0.5 * np.exp(rate * T) * np.sin(40 * T)),
                          reference_N=50.0)
    assert not growing.working and "oscillation growing" in growing.summary()
    # A steady and a decaying oscillation of the same size are not growing.
    steady = assess_loop(_traces(50.0 + 2.0 * np.sin(40 * T)), reference_N=50.0)
    decaying = assess_loop(_traces(50.0 + 2.0 * np.exp(-rate * T) * np.sin(40 * T)),
                           reference_N=50.0)
    assert steady.working and decaying.working


def test_a_bounded_limit_cycle_after_the_switch_on_is_not_a_working_loop() -> None:
    # Open loop: a 1 N tone at 5.5 Hz. After the switch-on at 10 s the tone is cancelled, but
    # a bounded 3 N oscillation at 40 Hz appears and saturates: no growth in the last three
    # quarters, well inside the +-50 % band -- only criterion 7 can see it.
    tone = np.sin(2 * np.pi * 5.5 * T)
    cycle = 3.0 * np.sin(2 * np.pi * 40.0 * T) * np.clip((T - 10.5) / 0.5, 0.0, 1.0)
    measured = np.where(T < 10.0, 50.0 + tone, 50.0 + cycle)
    traces = _traces(measured, **{"lc1.filtered_N": measured})
    excited = assess_loop(traces, reference_N=50.0, switch_on_s=10.0, measured="lc1.filtered_N")
    assert not excited.working
    assert excited.events[0].startswith("lc1 self-excited oscillation")
    assert "3.00 x > 1.76 x" in excited.events[0]  # 3/sqrt(2) N over 1/sqrt(2) N
    # Not named: criteria 1-6 pass it (the gap this criterion closes).
    assert assess_loop(traces, reference_N=50.0, switch_on_s=10.0).working


def test_a_linear_amplification_within_the_design_bound_works() -> None:
    # |S| = 1.57 at the tone (an Ms <= 1.6 loop amplifying): what linear theory allows.
    tone = np.sin(2 * np.pi * 2.7 * T)
    measured = 50.0 + np.where(T < 10.0, tone, 1.57 * tone)
    traces = _traces(measured, **{"lc1.filtered_N": measured})
    assert assess_loop(traces, reference_N=50.0, switch_on_s=10.0,
                       measured="lc1.filtered_N").working
    louder = 50.0 + np.where(T < 10.0, tone, 1.9 * tone)
    verdict = assess_loop(_traces(louder, **{"lc1.filtered_N": louder}), reference_N=50.0,
                          switch_on_s=10.0, measured="lc1.filtered_N")
    assert not verdict.working and "1.90 x" in verdict.events[0]


def test_the_excitation_test_needs_an_open_loop_part_and_a_real_column() -> None:
    measured = 50.0 + 3.0 * np.sin(2 * np.pi * 40.0 * T)
    traces = _traces(measured, **{"lc1.filtered_N": measured})
    # On from the start: no open-loop reference, the criterion is skipped.
    assert assess_loop(traces, reference_N=50.0, measured="lc1.filtered_N").working
    with pytest.raises(ParameterError, match="measured"):
        assess_loop(traces, reference_N=50.0, switch_on_s=10.0, measured="lc9.filtered_N")
    with pytest.raises(ParameterError, match="excitation_ratio"):
        WorkingLoopThresholds(excitation_ratio=0.5)
