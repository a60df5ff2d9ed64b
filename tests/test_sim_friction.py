"""Stick-slip (Karnopp) friction: closed forms, convergence, schema checks (issue 19, step 1)."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from line_errors import assert_refused
from webtension._jit import python_function
from webtension.experiments import simtools
from webtension.sim import SimOptions, builtin_line_path, load_line, parse_line, simulate
from webtension.sim import friction as fr
from webtension.sim import physics as ph
from webtension.sim.stability import jacobian

KARNOPP = python_function(fr.karnopp_friction)
START = python_function(fr.stick_start_kernel)
CAPTURE = python_function(fr.stick_capture_kernel)
CHANNELS = python_function(fr.stick_channels_kernel)


def _spring_mass(m: float, k: float, b: float, f_k: float, f_s: float, f0: float,
                 omega: float, dt: float, t_end: float, band: float = 1e-6
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """M x'' = F0 sin(w t) - k x - b x' + friction, by RK4 with the loop's protocol: the
    friction direction held through the step (stick_start_kernel), the velocity captured
    after it (stick_capture_kernel)."""
    ie = np.full((1, ph.N_IE), -1, dtype=np.int64)
    ie[0, ph.IE_STICK_V] = 1
    pe = np.zeros((1, ph.N_PE))
    pe[0, ph.PE_VSTICK] = band
    ch = np.zeros(6)
    n_ch = CHANNELS(ie, pe, ph.IE_STICK_V, ph.PE_VSTICK, ph.PE_WSTICK, ch)
    assert n_ch == 1
    work = np.zeros(ph.N_WORK)
    before = np.zeros(2)
    x = np.zeros(2)

    def rhs(t: float, z: np.ndarray) -> np.ndarray:
        f_o = f0 * math.sin(omega * t) - k * z[0] - b * z[1]
        f_o += KARNOPP(f_o, z[1], work[4], f_k, f_s, 0.0, band)
        return np.array([z[1], f_o / m])

    n = int(round(t_end / dt))
    ts, xs, vs = np.empty(n), np.empty(n), np.empty(n)
    for j in range(n):
        t = j * dt
        ts[j], xs[j], vs[j] = t, x[0], x[1]
        START(x, ch, n_ch, before, work, 4)
        k1 = rhs(t, x)
        k2 = rhs(t + dt / 2, x + dt / 2 * k1)
        k3 = rhs(t + dt / 2, x + dt / 2 * k2)
        k4 = rhs(t + dt, x + dt * k3)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        CAPTURE(x, ch, n_ch, before)
    return ts, xs, vs


@pytest.mark.parametrize("dt", [1e-3, 1e-4])
def test_spring_mass_sticks_and_slips_where_the_closed_form_says(dt: float) -> None:
    # quasi-static closed form (w << w_n = 100 rad/s, critically damped): stuck at x = 0
    # until F0 sin(wt) = F_s; slides to (F0 - F_k)/k at the force's peak and sticks there
    # until F0 sin(wt) - k x_m = -F_s
    m, k, w = 0.1, 1000.0, 0.5
    b = 2 * math.sqrt(k * m)
    f_k, f_s, f0 = 1.0, 2.0, 5.0
    t, x, v = _spring_mass(m, k, b, f_k, f_s, f0, w, dt, 2 * math.pi / w)
    moving = v != 0.0
    t_break = t[np.argmax(moving)]
    assert t_break == pytest.approx(math.asin(f_s / f0) / w, abs=2 * dt + 1e-9)
    assert np.all(x[t < t_break] == 0.0)  # exactly at rest until the breakaway
    # the stick at the top: from the first stop after the breakaway to the next slip
    i_stop = np.argmax((~moving) & (t > t_break + 0.1))
    i_go = i_stop + np.argmax(moving[i_stop:])
    x_m = (f0 - f_k) / k
    assert x[i_stop] == pytest.approx(x_m, rel=0.02)
    t_stop_cf = math.pi / 2 / w
    t_go_cf = (math.pi - math.asin((k * x[i_stop] - f_s) / f0)) / w
    assert t[i_stop] == pytest.approx(t_stop_cf, abs=0.05)  # lag ~ 2/w_n = 0.02 s
    assert t[i_go] == pytest.approx(t_go_cf, abs=2 * dt + 1e-9)  # breakaway: exact balance
    assert np.ptp(x[i_stop:i_go]) == 0.0  # no creep while stuck


def test_a_force_below_the_static_level_never_moves_it() -> None:
    _, x, v = _spring_mass(0.1, 1000.0, 20.0, 1.0, 2.0, 1.99, 3.0, 1e-3, 5.0)
    assert np.all(x == 0.0) and np.all(v == 0.0)


def _osu_passive(dt: float = 1e-3, band: float = 1e-6, static: float | None = None,
                 stribeck: float = 0.0) -> float:
    """Peak-to-peak tension of span4 (load cell A's span) over the last 8 periods of 0.74 Hz
    with the passive dancer alone under 2 N of guide friction."""
    line = load_line("osu").with_locked("active")
    line = simtools.with_dancer(line, "passive", coulomb=2.0, coulomb_static=static,
                                stick_band=band, stribeck_velocity=stribeck)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = simulate(line, duration=16.0, options=SimOptions(
            dt=dt, record_every=max(1, int(round(1e-3 / dt)))))
    keep = r.time >= 16.0 - 8 / 0.74
    moving = np.mean(r["passive.velocity_m_s"][keep] != 0.0)
    assert 0.1 < moving < 0.9  # it sticks and slips in every period
    return float(np.ptp(r["span4.tension_N"][keep]))


def test_osu_passive_dancer_response_converges_in_dt_and_the_stick_band() -> None:
    base = _osu_passive()
    assert base > 1.0  # 2 N of friction lets the 0.74 Hz disturbance through (0.07 N without)
    for changed in (_osu_passive(dt=1e-4), _osu_passive(band=1e-5), _osu_passive(band=1e-7)):
        assert changed == pytest.approx(base, rel=0.01)


def test_osu_stribeck_converges_too() -> None:
    base = _osu_passive(static=2.2, stribeck=1e-4)
    for changed in (_osu_passive(static=2.2, stribeck=1e-4, dt=1e-4),
                    _osu_passive(static=2.2, stribeck=1e-4, band=1e-5)):
        assert changed == pytest.approx(base, rel=0.01)


def test_bearing_coulomb_torque_raises_the_tension_by_tau_over_r() -> None:
    # steady running: the idler's kinetic Coulomb torque is balanced by R (t_out - t_in)
    text = builtin_line_path("osu").read_text().replace(
        'name = "idler1"\ntype = "idler"\nradius = "0.0508 m"\ninertia = "2.5e-3 kg*m^2"',
        'name = "idler1"\ntype = "idler"\nradius = "0.0508 m"\ninertia = "2.5e-3 kg*m^2"\n'
        'coulomb_torque = "0.01 N*m"\ncoulomb_torque_static = "0.02 N*m"')
    line = parse_line(text).with_locked()
    plant = line.compile()
    x = plant.steady_state()
    _, aux = plant.rhs(0.0, x, plant.u0)
    rise = aux[plant.aux_index("span3.tension_N")] - aux[plant.aux_index("span2.tension_N")]
    assert rise == pytest.approx(0.01 / 0.0508, rel=1e-6)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = simulate(line, duration=2.0)
    assert np.all(r["idler1.omega_rad_s"] > 5.0)  # it turns on: never near the stick band
    # the bearing starts from the uniform tension of x0 and takes up its torque
    diff = r["span3.tension_N"] - r["span2.tension_N"]
    assert float(np.mean(diff[len(diff) // 2:])) > 0.5 * 0.01 / 0.0508


def test_linear_models_use_the_describing_function_damper() -> None:
    # a dancer oscillating at velocity amplitude V under Coulomb friction F dissipates what a
    # damper 4 F / (pi V) does; at the default V = 4/pi mm/s that is F / (1 mm/s)
    fife = load_line("fife")
    d = fife.element("dancer").dancer
    assert d is not None and d.coulomb == 2.0
    damped = simtools.with_dancer(fife, "dancer", coulomb=0.0,
                                  damping=d.damping + 2.0 / 1e-3).compile()
    assert jacobian(fife.compile()) == pytest.approx(jacobian(damped), rel=1e-9, abs=1e-9)
    slower = simtools.with_dancer(fife, "dancer", linear_velocity=1e-4).compile()
    plain = simtools.with_dancer(fife, "dancer", coulomb=0.0,
                                 damping=d.damping + 4 * 2.0 / (math.pi * 1e-4)).compile()
    assert jacobian(slower) == pytest.approx(jacobian(plain), rel=1e-9, abs=1e-9)


def _osu_with(dancer_keys: str) -> str:
    return builtin_line_path("osu").read_text().replace(
        'damping = "60 N*s/m"', 'damping = "60 N*s/m"\n' + dancer_keys)


@pytest.mark.parametrize(("keys", "key", "allowed"), [
    ('coulomb = "2 N"\ncoulomb_static = "1 N"', "coulomb_static", ">= coulomb = 2 N"),
    ('coulomb = "2 N"\nstick_band = "2 mm/s"', "stick_band", "<= 1 mm/s"),
    ('coulomb = "2 N"\nstick_band = 0', "stick_band", "> 0"),
    ('coulomb = "2 N"\nstribeck_velocity = "1 mm/s"', "stribeck_velocity", "coulomb_static >"),
    ('coulomb = "-2 N"', "coulomb", ">= 0"),
])
def test_bad_friction_keys_are_refused_with_file_line_and_key(keys: str, key: str,
                                                              allowed: str) -> None:
    msg = assert_refused(_osu_with(keys), key, allowed)
    assert "[element 'passive'.dancer]" in msg


def test_static_and_stribeck_reach_the_tables() -> None:
    line = parse_line(_osu_with('coulomb = "2 N"\ncoulomb_static = "3 N"\n'
                                'stribeck_velocity = "0.2 mm/s"'))
    d = line.element("passive").dancer
    assert d is not None and (d.coulomb, d.coulomb_static, d.stribeck_velocity) == (
        2.0, 3.0, pytest.approx(2e-4))
    plant = line.compile()
    e = plant.element_names.index("passive")
    pe = plant.tables.pe[e]
    assert (pe[ph.PE_FCOUL], pe[ph.PE_FSTAT], pe[ph.PE_VSTICK]) == (2.0, 3.0, 1e-6)
    assert plant.tables.ie[e, ph.IE_STICK_V] == plant.index("passive.velocity_m_s")
    # the actuator's seals add to the guide's levels
    text = builtin_line_path("osu").read_text().replace(
        'backlash = "0 mm"', 'backlash = "0 mm"\ncoulomb = "1 N"\ncoulomb_static = "1.5 N"')
    active = parse_line(text).element("active").dancer
    assert active is not None and (active.coulomb, active.coulomb_static) == (1.0, 1.5)
