"""Physics of the nonlinear line: closed forms, invariants, scipy's solve_ivp, numba vs Python."""

from __future__ import annotations

import json
import math
import os
import re
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from webtension._jit import python_function
from webtension.sim import SimOptions, load_line, parse_line, simulate
from webtension.sim import physics as ph
from webtension.sim.line import CompiledLine

OPEN_SPAN = """
[line]
name = "one-span"
topology = "open"
speed = "{v} m/s"
tension = "{t} N"
[web]
ea = "{ea} N"
thickness = "1e-7 m"
width = "0.1 m"
[[element]]
name = "unwind"
type = "unwind"
[element.roll]
core_radius = "0.1 m"
core_inertia = "0.5 kg*m^2"
radius = "0.1 m"
[element.drive]
mode = "speed"
kp = 300.0
ki = 2e4
[[element]]
name = "rewind"
type = "rewind"
[element.roll]
core_radius = "0.1 m"
core_inertia = "0.5 kg*m^2"
radius = "0.1 m"
[element.drive]
mode = "speed"
master = true
kp = 300.0
ki = 2e4
[[span]]
name = "s"
length = "{L} m"
"""

DANCER_LOOP = """
[line]
name = "loop"
topology = "endless"
speed = "1 m/s"
tension = "50 N"
[web]
ea = "30000 N"
[[element]]
name = "master"
type = "driven"
radius = "0.05 m"
inertia = "2e-3 kg*m^2"
[element.drive]
mode = "speed"
master = true
bandwidth = "5 Hz"
[[element]]
name = "idler"
type = "idler"
radius = "0.05 m"
inertia = "2e-3 kg*m^2"
{runout}
[[element]]
name = "dancer"
type = "dancer"
radius = "0.05 m"
inertia = "2e-3 kg*m^2"
[element.dancer]
mass = "2 kg"
damping = "40 N*s/m"
stroke = "{stroke}"
bore = "5 cm"
pressure = "{pressure} Pa"
[[span]]
name = "a"
length = "1 m"
[[span]]
name = "b"
length = "0.8 m"
[[span]]
name = "c"
length = "1.5 m"
"""

BORE_AREA = math.pi * 0.05 ** 2 / 4


def dancer_loop(pressure: float = 2 * 50.0 / BORE_AREA, stroke: str = "20 cm",
                runout: str = "") -> str:
    return DANCER_LOOP.format(pressure=pressure, stroke=stroke, runout=runout)


def integrate(plant: CompiledLine, t_end: float, u: np.ndarray | None = None,
              t_eval: np.ndarray | None = None) -> object:
    f = plant.derivative()
    uu = plant.u0 if u is None else u
    return solve_ivp(lambda t, x: f(t, x, uu), (0.0, t_end), plant.x0, method="DOP853",
                     rtol=1e-11, atol=1e-12, t_eval=t_eval)


def test_operating_point_is_a_steady_state() -> None:
    for text in (dancer_loop(), OPEN_SPAN.format(v=1, t=40, ea=2e4, L=1.0)):
        plant = parse_line(text).compile()
        dx, aux = plant.rhs(0.0, plant.x0, plant.u0)
        # rolls change radius (web leaves/arrives): every other derivative is zero
        others = [d for d, n in zip(dx, plant.state_names, strict=True)
                  if not n.endswith("radius_m")]
        assert np.max(np.abs(others)) < 1e-9


def test_single_span_speed_step_is_first_order_with_tau_L_over_v() -> None:
    """Validation ladder 1: tau = L/v and dT = EA dv / v (linearized, small strain)."""
    v, t0, ea, length = 1.0, 40.0, 2.0e4, 1.5
    plant = parse_line(OPEN_SPAN.format(v=v, t=t0, ea=ea, L=length)).compile()
    dv = 1e-4
    u = np.zeros(plant.u0.shape)
    u[plant.input_index("rewind.speed_trim_m_s")] = dv
    tau = length / v
    t_eval = np.array([tau, 2 * tau, 12 * tau])
    sol = integrate(plant, 12 * tau, u, t_eval)
    tension = sol.y[0]  # type: ignore[attr-defined]
    # exact steady state of the nonlinear mass balance: (1 + e) = (1 + e0) (v + dv) / v
    final = ea * ((1 + t0 / ea) * (v + dv) / v - 1.0)
    assert tension[-1] == pytest.approx(final, abs=1e-4)  # rolls change radius slowly
    assert final - t0 == pytest.approx(ea * dv / v, rel=5e-3)
    # first order: 1 - exp(-1) and 1 - exp(-2) of the step after one and two tau
    step = final - t0
    tau_eff = length / (v + dv)  # the downstream speed after the step
    # (to 0.5 %: the speed loops take a few ms and (1 + e) factors shift tau by ~2 e)
    assert (tension[0] - t0) / step == pytest.approx(1 - math.exp(-tau / tau_eff), abs=5e-3)
    assert (tension[1] - t0) / step == pytest.approx(1 - math.exp(-2 * tau / tau_eff),
                                                     abs=5e-3)


def test_passive_dancer_air_load_sets_the_tension() -> None:
    """Validation ladder 2: cylinder force p A = 2 T for a 180 degree wrap and no spring."""
    pressure = 2 * 42.0 / BORE_AREA  # asks for 42 N while the line starts at 50 N
    plant = parse_line(dancer_loop(pressure=pressure)).compile()
    sol = integrate(plant, 20.0, t_eval=np.array([20.0]))
    _, aux = plant.rhs(20.0, sol.y[:, -1], plant.u0)  # type: ignore[attr-defined]
    for span in ("a", "b", "c"):
        assert aux[plant.aux_index(f"{span}.tension_N")] == pytest.approx(42.0, abs=1e-3)
    # less tension, less stretch: the dancer gave web back, each adjacent span is shorter by x
    x = sol.y[plant.index("dancer.position_m"), -1]  # type: ignore[attr-defined]
    assert x < -1e-4
    assert aux[plant.aux_index("c.length_m")] == pytest.approx(1.5 + x)


def total_unstretched_length(plant: CompiledLine, x: np.ndarray) -> float:
    _, aux = plant.rhs(0.0, x, plant.u0)
    ea = plant.tables[6][ph.G_EA]
    total = 0.0
    for i, name in enumerate(plant.span_names):
        total += aux[plant.aux_index(f"{name}.length_m")] / (1.0 + x[i] / ea)
    return total


def test_endless_loop_conserves_web_mass_with_moving_dancer_and_runout() -> None:
    runout = '[element.runout]\neccentricity = "0.5 mm"\nlength_factor = 1.0'
    plant = parse_line(dancer_loop(pressure=2 * 45 / BORE_AREA, runout=runout)).compile()
    sol = integrate(plant, 5.0, t_eval=np.linspace(0, 5, 11))
    m0 = total_unstretched_length(plant, plant.x0)
    for k in range(sol.y.shape[1]):  # type: ignore[attr-defined]
        # the dancer moves by cm and the runout by 0.5 mm; the web's mass stays
        assert total_unstretched_length(plant, sol.y[:, k]) == pytest.approx(  # type: ignore[attr-defined]
            m0, rel=1e-9)
    assert np.ptp(sol.y[plant.index("dancer.position_m")]) > 2e-4  # type: ignore[attr-defined]


def test_out_of_round_roller_frequency_follows_line_speed() -> None:
    """f = v / circumference: 0.284 m/s / 0.38 m = 0.747 Hz on the OSU platform."""
    line = load_line("osu").with_locked()
    result = simulate(line, duration=40.0, options=SimOptions(record_every=10))
    t = result.time
    y = result["span6.tension_N"][t > 8.0]
    y = y - y.mean()
    fs = 1.0 / (t[1] - t[0])
    spectrum = np.abs(np.fft.rfft(y * np.hanning(y.size), n=8 * y.size))
    freq = np.fft.rfftfreq(8 * y.size, 1 / fs)
    peak = freq[np.argmax(spectrum)]
    assert peak == pytest.approx(0.284 / 0.38, rel=0.02)


def test_engine_rk4_agrees_with_solve_ivp_on_the_nonlinear_osu_line() -> None:
    line = load_line("osu")
    plant = line.compile()
    result = simulate(line, duration=2.0, options=SimOptions(dt=2.5e-4, record_every=400))
    sol = integrate(plant, float(result.time[-1]), t_eval=result.time)
    for name in ("span3", "span6"):
        ref = np.array([plant.rhs(0, sol.y[:, k], plant.u0)[1][plant.aux_index(  # type: ignore[attr-defined]
            f"{name}.tension_N")] for k in range(sol.y.shape[1])])  # type: ignore[attr-defined]
        assert np.max(np.abs(result[f"{name}.tension_N"] - ref)) < 1e-6
    for state in ("passive.position_m", "active.carriage_m", "ecc.angle_rad"):
        ref = sol.y[plant.index(state)]  # type: ignore[attr-defined]
        assert np.max(np.abs(result[state] - ref)) < 1e-8 * max(1.0, np.max(np.abs(ref)))


def test_rk4_converges_at_fourth_order() -> None:
    line = load_line("osu")
    plant = line.compile()
    sol = integrate(plant, 0.5, t_eval=np.array([0.5]))
    errors = []
    for dt in (1e-3, 5e-4):
        r = simulate(line, duration=0.5 + dt, options=SimOptions(dt=dt, record_every=1))
        k = int(round(0.5 / dt))
        x_end = np.array([r[n][k] for n in ("passive.position_m", "active.position_m")])
        ref = sol.y[[plant.index("passive.position_m"), plant.index("active.position_m")], -1]  # type: ignore[attr-defined]
        errors.append(np.max(np.abs(x_end - ref)))
    assert errors[0] / errors[1] == pytest.approx(16.0, rel=0.35)


@settings(max_examples=25)
@given(st.integers(min_value=0, max_value=2**31 - 1))
def test_compiled_and_python_kernels_agree(seed: int) -> None:
    plant = load_line("fife").compile()
    rng = np.random.default_rng(seed)
    x = plant.x0 * (1 + 0.01 * rng.standard_normal(plant.n_states))
    u = 1e-3 * rng.standard_normal(plant.u0.shape)
    tables = plant.tables
    dx_c, aux_c = ph.line_rhs_python(0.3, x, u, tables)
    dx_p = np.zeros_like(x)
    aux_p = np.zeros_like(aux_c)
    # The Python body of the kernel with the Python bodies of its five parts (and theirs of
    # the actuators): nothing compiled on this side.
    compiled = [name for name in dir(ph) if name.endswith("_kernel")
                and hasattr(getattr(ph, name), "py_func")]
    with pytest.MonkeyPatch.context() as patch:
        for name in compiled:
            patch.setattr(ph, name, python_function(getattr(ph, name)))
        python_function(ph.line_rhs_kernel)(0.3, x, u, *tables, dx_p, aux_p,
                                            np.zeros(ph.N_WORK * tables[0].shape[0]))
    assert dx_c == pytest.approx(dx_p, rel=1e-12, abs=1e-12)
    assert aux_c == pytest.approx(aux_p, rel=1e-12, abs=1e-12)


def test_numpy_fallback_gives_the_same_simulation() -> None:
    code = ("import json; from webtension.sim import load_line, simulate, SimOptions;"
            "r = simulate(load_line('osu'), duration=0.05, options=SimOptions(seed=3));"
            "print(json.dumps([list(r.columns), r.data[-1].tolist()]))")
    env = dict(os.environ, WEBTENSION_NO_NUMBA="1")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                         text=True, timeout=300, check=True)
    columns, last = json.loads(out.stdout)
    r = simulate(load_line("osu"), duration=0.05, options=SimOptions(seed=3))
    assert columns == list(r.columns)
    assert np.allclose(np.array(last, dtype=float), r.data[-1], rtol=1e-11, atol=1e-12,
                       equal_nan=True)


def test_steady_state_with_bearing_friction_is_an_equilibrium() -> None:
    from webtension.sim import builtin_line_path

    text = builtin_line_path("fife").read_text()
    round_text = re.sub(r"\[element\.runout\][^\[]*", "", text)
    round_text = round_text.replace('type = "idler"\n', 'type = "idler"\nfriction = "2e-5 N*m*s"\n')
    assert round_text.count("friction") > 15
    plant = parse_line(round_text).compile()
    moving = [i for i, n in enumerate(plant.state_names)
              if not n.endswith(("angle_rad", "radius_m"))]
    dx0, _ = plant.rhs(0.0, plant.x0, plant.u0)
    assert np.max(np.abs(dx0[moving])) > 0.1  # friction: x0 is not at rest
    x = plant.steady_state()
    dx, aux = plant.rhs(0.0, x, plant.u0)
    assert np.max(np.abs(dx[moving])) < 1e-6
    # each idler's bearing friction needs a tension rise of B w / R across it
    i = plant.element_names.index("r5")
    w = x[plant.index("r5.omega_rad_s")]
    rise = aux[plant.aux_index("span6.tension_N")] - aux[plant.aux_index("span5.tension_N")]
    assert rise == pytest.approx(2e-5 * w / 0.0381, rel=1e-3)
    assert plant.element_names[i] == "r5"


@settings(max_examples=30)
@given(st.floats(0.1, 5.0), st.floats(5.0, 500.0), st.floats(5e3, 5e5), st.floats(0.2, 5.0))
def test_operating_point_is_steady_for_random_open_spans(v: float, t: float, ea: float,
                                                         length: float) -> None:
    plant = parse_line(OPEN_SPAN.format(v=v, t=t, ea=ea, L=length)).compile()
    dx, aux = plant.rhs(0.0, plant.x0, plant.u0)
    moving = [i for i, n in enumerate(plant.state_names) if not n.endswith("radius_m")]
    assert np.max(np.abs(dx[moving])) < 1e-9 * max(1.0, t)
    assert aux[plant.aux_index("s.tension_N")] == pytest.approx(t)
    assert aux[plant.aux_index("rewind.speed_m_s")] == pytest.approx(v)
    # mass flow: the unwind pays out v / (1 + e) of unstretched web
    assert aux[plant.aux_index("unwind.speed_m_s")] == pytest.approx(v / (1 + t / ea))
