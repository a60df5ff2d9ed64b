"""Sampled-data engine: ZOH controller in the compiled loop, seeds, divergence, results."""

from __future__ import annotations

import math
import time
import warnings

import numpy as np
import pytest

from test_sim_physics import OPEN_SPAN, dancer_loop
from webtension._jit import njit
from webtension.control.base import ENABLED, MEASUREMENT, TIME, ControllerKernel
from webtension.control.pi import PaperPI
from webtension.errors import ParameterError, SimulationDivergedError
from webtension.sim import SimOptions, SimulationWarning, load_line, parse_line, simulate
from webtension.sim.engine import amplification


@njit
def constant_step(state: np.ndarray, params: np.ndarray, signals: np.ndarray) -> float:
    state[0] = 0.0
    return params[0]


@njit
def time_step(state: np.ndarray, params: np.ndarray, signals: np.ndarray) -> float:
    state[1] += 1.0
    return signals[TIME]


@njit
def enabled_step(state: np.ndarray, params: np.ndarray, signals: np.ndarray) -> float:
    return 1e-3 * signals[ENABLED]


@njit
def echo_step(state: np.ndarray, params: np.ndarray, signals: np.ndarray) -> float:
    state[1] = signals[MEASUREMENT]
    return 0.0


def kernel(step: object, period: float = 1e-3, value: float = 0.0) -> ControllerKernel:
    return ControllerKernel(step=step, params=np.array([value]),  # type: ignore[arg-type]
                            initial_state=np.zeros(2), sample_period=period)


def test_constant_velocity_command_integrates_into_the_position_reference() -> None:
    u = 2e-3
    result = simulate(load_line("osu"), kernel(constant_step, value=u), duration=0.5)
    assert np.allclose(result["active.position_ref_m"],
                       result["active.position_ref_m"][0] + u * result.time, atol=1e-12)
    assert np.all(result["control.command_m_s"] == u)
    # the 7 Hz servo and the dancer follow the ramp with a lag of about 1 / (2 pi 7 Hz)
    lag = (result["active.position_ref_m"][-1] - result["active.carriage_m"][-1]) / u
    assert lag == pytest.approx(1 / (2 * math.pi * 7), rel=0.05)


def test_controller_runs_at_its_own_period_with_zero_order_hold() -> None:
    result = simulate(load_line("osu"), kernel(time_step, period=5e-3), duration=0.1,
                      options=SimOptions(dt=1e-3, record_every=1))
    expected = 5e-3 * np.floor(result.time / 5e-3 + 1e-9)
    assert np.allclose(result["control.command_m_s"], expected, atol=1e-15)


def test_sample_period_must_be_a_multiple_of_dt() -> None:
    with pytest.raises(ParameterError, match="sample_period"):
        simulate(load_line("osu"), kernel(time_step, period=1.5e-3), duration=0.1)


def test_switch_on_time_drives_the_enabled_signal() -> None:
    result = simulate(load_line("osu"), kernel(enabled_step), duration=0.2,
                      options=SimOptions(switch_on_time=0.1))
    before = result.time < 0.1 - 1e-9
    assert np.all(result["control.command_m_s"][before] == 0.0)
    assert np.all(result["control.command_m_s"][~before] == 1e-3)


def test_runs_are_deterministic_for_a_seed() -> None:
    line = load_line("osu")
    a = simulate(line, kernel(echo_step), duration=0.2, options=SimOptions(seed=7))
    b = simulate(line, kernel(echo_step), duration=0.2, options=SimOptions(seed=7))
    c = simulate(line, kernel(echo_step), duration=0.2, options=SimOptions(seed=8))
    assert np.array_equal(a.data, b.data, equal_nan=True)
    m_a, m_c = a["control.measurement_N"], c["control.measurement_N"]
    assert not np.array_equal(m_a, m_c)
    # load cell B: 0.05 N noise, 0.01 N resolution, around the filtered tension
    residual = m_a - a["lcB.filtered_N"]
    assert np.std(residual) == pytest.approx(0.05, rel=0.2)
    assert np.allclose(m_a / 0.01, np.round(m_a / 0.01), atol=1e-6)


def test_pi_on_the_active_dancer_reduces_the_tension_variation() -> None:
    line = load_line("osu").with_locked("passive")
    opts = SimOptions(record_every=10, seed=1)
    free = simulate(line, duration=12.0, options=opts)
    pi = PaperPI(kp=2e-3, ki=6e-3, sample_period=1e-3)
    controlled = simulate(line, pi, duration=12.0, options=opts)
    late = free.time > 6.0
    p2p_free = np.ptp(free["span6.tension_N"][late])
    p2p_ctrl = np.ptp(controlled["span6.tension_N"][late])
    assert p2p_ctrl < 0.5 * p2p_free
    assert np.ptp(controlled["active.position_m"][late]) > 1e-5


def test_locked_dancers_do_not_move() -> None:
    result = simulate(load_line("osu").with_locked(), kernel(constant_step, value=1e-2),
                      duration=0.5)
    assert np.all(result["passive.position_m"] == result["passive.position_m"][0])
    assert np.all(result["active.position_m"] == result["active.position_m"][0])
    with pytest.raises(ParameterError):
        load_line("osu").with_locked("master")


def slack_line() -> str:
    text = OPEN_SPAN.format(v=1.0, t=40.0, ea=2e4, L=1.0)
    return text + ('\n[[load_cell]]\nname = "lc"\nspan = "s"\nbandwidth = "50 Hz"\n'
                   '\n[control]\nsensor = "lc"\nactuator = "unwind"\nreference = "40 N"\n')


def test_slack_web_is_reported_with_time_and_span() -> None:
    line = parse_line(slack_line())
    # the unwind's speed trim feeds 1 cm/s more web than the rewind takes: the span's strain
    # falls first-order (tau = L / v = 1 s) by 0.01 (1 + e) from 40 N / EA = 0.002 and
    # crosses zero at t = -ln(1 - 0.002 / 0.01002) = 0.22 s
    with pytest.warns(SimulationWarning, match="slack"):
        result = simulate(line, kernel(constant_step, value=0.01), duration=0.5)
    event = next(e for e in result.events if e.kind == "slack")
    e0, shift = 0.002, 0.01 * 1.002
    assert event.element == "s"
    assert event.time == pytest.approx(-math.log(1 - e0 / shift), abs=0.01)
    assert np.all(result["s.tension_N"][result.time > 0.25] == 0.0)
    assert result["s.slack"][-1] == 1.0 and result["s.slack"][0] == 0.0
    with pytest.raises(SimulationDivergedError) as info:
        simulate(line, kernel(constant_step, value=0.01), duration=0.5,
                 options=SimOptions(strict=True))
    assert info.value.element == "s"


def test_end_stop_contact_is_reported() -> None:
    text = dancer_loop(pressure=2 * 80.0 / (math.pi * 0.05 ** 2 / 4), stroke="1 mm")
    with pytest.warns(SimulationWarning, match="end stop"):
        result = simulate(parse_line(text), duration=2.0)
    event = next(e for e in result.events if e.kind == "end_stop")
    assert event.element == "dancer"
    assert result["dancer.end_stop"][-1] == 1.0
    # at rest on the stop (0.5 mm, 1e5 N/m): air load = web load + stop force
    x = result["dancer.position_m"][-1]
    web = result["b.tension_N"][-1] + result["c.tension_N"][-1]
    assert 0.5e-3 < x < 0.5e-3 + 60.0 / 1e5
    assert 160.0 == pytest.approx(web + 1e5 * (x - 0.5e-3), abs=0.05)


def test_runaway_tension_and_nan_raise_with_time_and_element() -> None:
    line = parse_line(slack_line().replace('tension = "40.0 N"', 'tension = "40.0 N"\n'
                                           'max_tension = "45 N"'))
    with pytest.raises(SimulationDivergedError) as info:
        simulate(line, kernel(constant_step, value=-0.01), duration=1.0)
    assert info.value.element == "s"
    assert info.value.time == pytest.approx(0.025, abs=0.01)  # 5 N / (EA 1 cm/s / 1 m)
    with pytest.warns(SimulationWarning, match="runaway"):
        result = simulate(line, kernel(constant_step, value=-0.01), duration=1.0,
                          options=SimOptions(on_divergence="warn"))
    assert result.diverged is not None and result.diverged.kind == "runaway_tension"
    assert result.time[-1] < info.value.time
    with pytest.raises(SimulationDivergedError) as nan_info:
        simulate(load_line("osu"), kernel(constant_step, value=math.nan), duration=0.1)
    assert nan_info.value.element == "active"
    assert not math.isnan(nan_info.value.time)


def test_step_outside_the_stability_region_is_rejected() -> None:
    with pytest.raises(ParameterError, match="dt") as info:
        simulate(load_line("fife"), duration=1.0, options=SimOptions(dt=0.01))
    assert "Hz" in str(info.value)
    assert float(amplification(-1.5, "rk4")) < 1.0
    assert float(amplification(-3.0, "rk4")) > 1.0


@pytest.mark.parametrize(("kwargs", "field"), [
    ({"dt": -1.0}, "dt"), ({"method": "rk45"}, "method"), ({"record_every": 0}, "record_every"),
    ({"switch_on_time": -1.0}, "switch_on_time"), ({"on_divergence": "ignore"}, "on_divergence"),
])
def test_options_are_validated(kwargs: dict[str, object], field: str) -> None:
    with pytest.raises(ParameterError) as info:
        SimOptions(**kwargs)  # type: ignore[arg-type]
    assert info.value.field == field


def test_result_frame_files_and_plot(tmp_path: object) -> None:
    from pathlib import Path

    import pandas as pd

    result = simulate(load_line("osu"), duration=0.2, options=SimOptions(record_every=10))
    signals = result.to_pandas()  # the protocol's names, as outputs and units
    first = result.outputs.signal_names[0]
    np.testing.assert_array_equal(signals[first].to_numpy(), result.outputs[first])
    assert signals.attrs["units"]["span3.tension"] == result.units["span3.tension"] == "N"
    frame = result.to_pandas(columns="csv")  # the result files' names, unit suffixes
    assert frame.index.name == "time_s"
    for column in ("span3.tension_N", "passive.position_m", "active.actuator_force_N",
                   "master.torque_Nm", "ecc.speed_m_s", "lcB.filtered_N", "span3.length_m"):
        assert column in frame.columns
    assert "idler1.torque_Nm" not in frame.columns  # an idler has no drive
    assert not frame.isna().any().any() or frame["control.measurement_N"].notna().all()
    folder = Path(str(tmp_path))
    csv = result.save(folder / "r.csv")
    back = pd.read_csv(csv, index_col="time_s")
    assert np.allclose(back["span6.tension_N"], frame["span6.tension_N"], rtol=1e-9)
    pq = result.save(folder / "r.parquet")
    assert np.array_equal(pd.read_parquet(pq).to_numpy(), frame.to_numpy())
    assert sorted(p.name for p in folder.iterdir()) == ["r.csv", "r.parquet"]
    with pytest.raises(ParameterError):
        result.save(folder / "r.xlsx")
    ax = result.plot()
    assert len(ax.lines) == 7
    summary = result.summary()
    assert summary["span6.tension_N mean"] == pytest.approx(36.5, abs=0.1)


def test_fife_pi_on_the_dancer_takes_out_the_variation() -> None:
    line = load_line("fife")
    opts = SimOptions(record_every=10, switch_on_time=2.0)
    free = simulate(line, duration=10.0, options=opts)  # (also compiles or loads the cache)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        start = time.perf_counter()
        result = simulate(line, PaperPI(kp=3e-3, ki=3e-2, sample_period=1e-3), duration=10.0,
                          options=opts)
        elapsed = time.perf_counter() - start
    # its speed is a benchmark figure (benchmarks/bench_line.py, bench_user_edge.py), not a
    # test: only that the loop was timed
    assert 0 < result.wall_time < elapsed and result.simulated_time == pytest.approx(10.0)
    late = result.time > 5.0
    assert result["span11.tension_N"][late].mean() == pytest.approx(66.7, abs=0.05)
    # the dancer, switched on at 2 s, takes out more than a third of the 5.5 Hz variation
    assert np.std(result["span11.tension_N"][late]) < 0.65 * np.std(free["span11.tension_N"][late])


def test_speed_profile_ramps_the_line_and_the_disturbance_frequency_follows() -> None:
    line = load_line("osu").with_locked()
    result = simulate(line, duration=24.0, options=SimOptions(
        record_every=10, speed_profile=((1.0, 0.284), (3.0, 1.016))))
    speed = result["master.speed_m_s"]
    assert speed[result.time < 1.0] == pytest.approx(0.284, abs=2e-3)
    assert np.mean(speed[result.time > 8.0]) == pytest.approx(1.016, abs=2e-3)
    mid = (result.time > 1.9) & (result.time < 2.1)
    assert np.mean(speed[mid]) == pytest.approx(0.65, abs=0.02)  # halfway up the ramp
    t = result.time[result.time > 8.0]
    y = result["span6.tension_N"][result.time > 8.0]
    y = y - y.mean()
    spectrum = np.abs(np.fft.rfft(y * np.hanning(y.size), n=8 * y.size))
    freq = np.fft.rfftfreq(8 * y.size, t[1] - t[0])
    assert freq[np.argmax(spectrum)] == pytest.approx(1.016 / 0.38, rel=0.02)
    with pytest.raises(ParameterError, match="speed_profile"):
        SimOptions(speed_profile=((2.0, 1.0), (1.0, 1.0)))


def test_speed_profile_scales_every_speed_drive() -> None:
    line = load_line("fife")
    result = simulate(line, duration=6.0, options=SimOptions(
        record_every=10, speed_profile=((1.0, 1.52), (3.0, 1.2))))
    late = result.time > 5.0
    for roller in ("infeed", "pull"):
        assert np.mean(result[f"{roller}.speed_m_s"][late]) == pytest.approx(1.2, rel=2e-3)
    assert not result.events  # the draw between the nips is kept: no slack
