"""LineStepper (the line advanced in chunks, for the OPC UA server) against simulate()."""

from __future__ import annotations

import numpy as np
import pytest

from webtension.control.pi import PaperPI
from webtension.errors import ParameterError, SimulationDivergedError
from webtension.sim import SimOptions, load_line, simulate
from webtension.sim.stepper import LineStepper, StepperOptions


def _trace(stepper: LineStepper, chunks: int, chunk: float, names: list[str]) -> np.ndarray:
    rows = []
    for _ in range(chunks):
        stepper.advance(chunk)
        rows.append([stepper.value(n) for n in names])
    return np.array(rows)


@pytest.mark.parametrize("chunk", [0.01, 0.037])
def test_chunked_fife_with_pi_reproduces_simulate(chunk: float) -> None:
    line = load_line("fife")
    names = ["span11.tension_N", "dancer.position_m", "lc_dancer.filtered_N", "r11.speed_m_s"]
    pi = PaperPI(kp=3e-3, ki=3e-2, sample_period=1e-3)
    n = 20
    stepper = LineStepper(line, pi, options=StepperOptions(seed=4))
    got = _trace(stepper, n, chunk, names)
    assert stepper.time == pytest.approx(n * round(chunk / 1e-3) * 1e-3)
    result = simulate(line, PaperPI(kp=3e-3, ki=3e-2, sample_period=1e-3),
                      duration=stepper.time + 1e-3, options=SimOptions(seed=4, record_every=1))
    steps = round(chunk / 1e-3)
    idx = [(k + 1) * steps for k in range(n)]
    want = np.column_stack([result[c][idx] for c in names])
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
    # the controller acted: the dancer moved away from its start
    assert np.ptp(got[:, 1]) > 1e-6


def test_speed_ramp_matches_speed_profile() -> None:
    line = load_line("fife").with_locked()
    v0 = line.settings.speed
    v1 = v0 * 1.2
    stepper = LineStepper(line)
    stepper.set_line_speed(v1, at=0.1, acceleration=(v1 - v0) / 0.2)
    got = _trace(stepper, 40, 0.01, ["r11.speed_m_s", "span11.tension_N"])
    result = simulate(line, duration=0.401, options=SimOptions(
        record_every=1, speed_profile=((0.1, v0), (0.3, v1))))
    idx = [(k + 1) * 10 for k in range(40)]
    want = np.column_stack([result[c][idx] for c in ["r11.speed_m_s", "span11.tension_N"]])
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9)
    assert got[-1, 0] > v0 * 1.1  # the line followed the new setpoint


def test_disable_holds_and_external_command_moves_dancer() -> None:
    line = load_line("fife")
    held = LineStepper(line, PaperPI(kp=3e-3, ki=3e-2, sample_period=1e-3),
                       options=StepperOptions(enabled=False))
    held.reference = 80.0
    held.advance(0.2)
    assert held.command == 0.0  # disabled: the PI tracks and outputs its feedforward (0)
    held.enabled = True
    held.advance(0.05)
    assert held.command != 0.0
    ext = LineStepper(line, options=StepperOptions(external=True))
    x0 = ext.value("dancer.position_m")
    ext.external_command = 0.01  # m/s
    ext.advance(0.2)
    assert ext.command == pytest.approx(0.01)
    assert ext.value("dancer.position_m") - x0 > 1e-3


def test_bad_values_are_refused() -> None:
    stepper = LineStepper(load_line("osu"))
    with pytest.raises(ParameterError, match="line speed"):
        stepper.set_line_speed(-1.0)
    with pytest.raises(ParameterError, match="duration"):
        stepper.advance(float("nan"))
    with pytest.raises(ParameterError, match="acceleration"):
        StepperOptions(acceleration=0.0)


def test_divergence_is_reported_and_sticky() -> None:
    line = load_line("fife")
    stepper = LineStepper(line, PaperPI(kp=-50.0, ki=0.0, sample_period=1e-3))
    with pytest.raises(SimulationDivergedError):
        for _ in range(200):
            stepper.advance(0.05)
    assert stepper.diverged
    with pytest.raises(SimulationDivergedError):
        stepper.advance(0.01)
