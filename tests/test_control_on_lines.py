"""The controllers on the built-in lines' nonlinear simulator (webtension.sim.simulate)."""

from __future__ import annotations

import numpy as np
import pytest

from webtension.control.base import FLAG_UNSTABLE
from webtension.control.harmonic_imc import HarmonicIMC
from webtension.control.registry import make_controller
from webtension.model.paper_active import active_transfer_functions
from webtension.model.presets import osu_section
from webtension.sim import load_line, simulate
from webtension.sim.engine import SimOptions

TS = 0.001
SPEED = 0.284  # the osu line's speed, m/s
CIRCUMFERENCE = 0.38
F1 = SPEED / CIRCUMFERENCE  # 0.75 Hz


def fundamental(result, after: float = 12.0) -> float:  # type: ignore[no-untyped-def]
    """Amplitude of the load-cell tension at the out-of-round roller's frequency, t > after."""
    t = result.time
    y = result["control.measurement_N"]
    late = t > after
    basis = np.column_stack([np.sin(2 * np.pi * F1 * t[late]), np.cos(2 * np.pi * F1 * t[late]),
                             np.ones(late.sum())])
    coef, *_ = np.linalg.lstsq(basis, y[late], rcond=None)
    return float(np.hypot(coef[0], coef[1]))


def controller(name: str):  # type: ignore[no-untyped-def]
    if name == "harmonic-imc":
        plant = active_transfer_functions(osu_section(speed=SPEED))["U_to_T2"]
        return HarmonicIMC.from_plant(plant, kp=0.002, circumference=CIRCUMFERENCE,
                                      harmonics=(1, 2), gains=(0.002, 0.002), sample_period=TS,
                                      freq_range=(0.2, 3.0))
    options = {
        "pi": {"kp": 0.002, "ki": 0.02},
        "pi-industrial": {"kp": 0.002, "ki": 0.02},
        "imc": {"kp": 0.002, "kimc": 0.002, "frequency": F1},
    }[name]
    return make_controller(name, sample_period=TS, **options)


@pytest.fixture(scope="module")
def osu_open_loop() -> float:
    return fundamental(simulate(load_line("osu"), None, duration=16.0))


@pytest.mark.parametrize(("name", "at_most"), [("pi", 1.1), ("pi-industrial", 1.1),
                                              ("imc", 0.01), ("harmonic-imc", 0.1)])
def test_controllers_run_on_the_osu_line(name: str, at_most: float,
                                         osu_open_loop: float) -> None:
    """Switched on at 4 s: the internal-model controllers remove the 0.75 Hz tension
    disturbance at load cell B; the PI (no internal model) leaves it (as in the paper)."""
    result = simulate(load_line("osu"), controller(name), duration=16.0,
                      options=SimOptions(switch_on_time=4.0))
    assert result.diverged is None
    assert not np.any(result["control.flags"].astype(int) & FLAG_UNSTABLE)
    assert osu_open_loop > 0.01  # the runout really disturbs the tension
    assert fundamental(result) < at_most * osu_open_loop


def test_self_tuner_with_internal_model_on_the_osu_line(osu_open_loop: float) -> None:
    """Direct STR at 20 ms (the 1 ms sampling puts the 7 Hz actuator's sampling zero next to
    −1, which the direct STR would cancel), model order 5 (plant + actuator), X = integral
    action and a resonator at the roller frequency; b0 from the linear model."""
    import control

    from webtension.control.stc import disturbance_factor

    ts = 0.02
    plant = control.series(control.tf([2 * np.pi * 7], [1, 2 * np.pi * 7]),
                           active_transfer_functions(osu_section(speed=SPEED))["U_to_T2"])
    b0 = float(np.ravel(control.tfdata(control.sample_system(plant, ts, "zoh"))[0])[0])
    am = np.poly([0.95])
    stc = make_controller("stc", am=am, bm=[am.sum()], sample_period=ts, na=5, nb=4, b0=b0,
                          forgetting=0.999, warmup=50, startup_limit=0.005,
                          fixed_factor=disturbance_factor(frequencies_hz=[F1], sample_period=ts,
                                                          integral=True))
    result = simulate(load_line("osu"), stc, duration=16.0, options=SimOptions(switch_on_time=4.0))
    assert result.diverged is None
    late = result.time > 12.0
    assert not np.any(result["control.flags"][late].astype(int) & FLAG_UNSTABLE)
    assert fundamental(result) < 0.05 * osu_open_loop
    assert abs(result["control.measurement_N"][late].mean() - 36.5) < 0.05


def test_repetitive_designed_on_the_linearized_line(osu_open_loop: float) -> None:
    """The osu line's U -> load cell B is not eq. (9) (its master speed loop and endless web
    make it integrator-like below 1 Hz: about 34 N/(m/s) at -38 deg at 0.75 Hz, against
    4.5 at +82 deg for eq. 9). Designed on the line's own linearization, with a DC-blocking
    learning filter and a 5 Hz zero-phase Q, the repetitive controller converges on the
    nonlinear line."""
    from webtension.control.repetitive import RepetitiveController, lowpass_q
    from webtension.sim.linearization import linearize_line

    line = load_line("osu")
    span = next(c.span for c in line.load_cells if c.name == line.control.sensor)
    lin = linearize_line(line, outputs=[f"{span}.tension_N"])
    plant = lin[0, lin.input_labels.index(f"{line.control.actuator}_velocity_cmd_m_s")]
    rc = RepetitiveController.from_roller(kp=0.002, ki=0.0, gain=0.01, sample_period=TS,
                                          circumference=CIRCUMFERENCE, line_speed=SPEED, lead=1,
                                          q_taps=lowpass_q(5.0, TS, half_width=150),
                                          learning_filter=((1.0, -1.0), (1.0, -0.995)))
    assert rc.contraction(plant) < 0.9
    result = simulate(line, rc, duration=28.0, options=SimOptions(switch_on_time=4.0))
    assert result.diverged is None and not result.events
    assert fundamental(result, after=12.0) < 0.3 * osu_open_loop  # still learning
    assert fundamental(result, after=24.0) < 0.1 * osu_open_loop
