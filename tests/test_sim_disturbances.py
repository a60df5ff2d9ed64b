"""Disturbances as real lines have them (issue 19, step 2): runout phase from the roller's
angle, drive speed ripple and drift, several out-of-round rollers, broadband tension noise."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from line_errors import assert_refused
from webtension._jit import python_function
from webtension.errors import ParameterError
from webtension.sim import SimOptions, builtin_line_path, parse_line, simulate
from webtension.sim import disturbances as dist
from webtension.sim.linearization import linearize_line

OSU = builtin_line_path("osu").read_text()
MASTER_DRIVE = 'torque_limit = "20 N*m"'
C_ECC = 2 * math.pi * 0.06048  # circumference of the out-of-round roller, m


def _run(text: str, duration: float, **opts: object) -> object:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return simulate(parse_line(text).with_locked(), duration=duration,
                        options=SimOptions(**opts))  # type: ignore[arg-type]


def _with_master(keys: str, text: str = OSU) -> str:
    assert MASTER_DRIVE in text
    return text.replace(MASTER_DRIVE, MASTER_DRIVE + "\n" + keys)


def _amplitude(t: np.ndarray, y: np.ndarray, freq: float) -> float:
    """Amplitude of the tone ``freq`` over a whole number of its periods (exact DFT bin)."""
    n_per = math.floor((t[-1] - t[0]) * freq)
    keep = t < t[0] + n_per / freq
    tt, yy = t[keep], y[keep] - np.mean(y[keep])
    return float(2 * abs(np.mean(yy * np.exp(-2j * math.pi * freq * tt))))


def test_runout_tone_follows_the_rollers_angle_through_a_speed_ramp() -> None:
    # 0.284 -> 0.8 m/s between 2 s and 10 s: the tone's instantaneous frequency is v(t) / C
    r = _run(OSU, 14.0, speed_profile=((2.0, 0.284), (10.0, 0.8)))
    t, y = r.time, r["span2.tension_N"]
    v = r["master.speed_m_s"]
    # the tension's tone about its slow trend (a moving average over one local period)
    period = C_ECC / v
    trend = np.array([np.mean(y[(t > ti - p / 2) & (t < ti + p / 2)])
                      for ti, p in zip(t, period, strict=True)])
    z = y - trend
    ups = np.flatnonzero((z[:-1] < 0) & (z[1:] >= 0))
    ups = ups[(t[ups] > 1.5) & (t[ups] < 13.0)]
    t_up = t[ups] - z[ups] * (t[ups + 1] - t[ups]) / (z[ups + 1] - z[ups])  # interpolated
    f_meas = 1.0 / np.diff(t_up)
    t_mid = 0.5 * (t_up[1:] + t_up[:-1])
    f_closed = np.interp(t_mid, t, v) / C_ECC
    assert len(f_meas) > 10
    assert np.max(np.abs(f_meas / f_closed - 1)) < 0.01  # the tone rises with the speed
    assert f_meas[-1] > 2.5 * 0.284 / C_ECC
    # phase continuity: the number of cycles is the integral of v / C
    cycles = np.trapezoid(np.interp(np.linspace(t_up[0], t_up[-1], 5000), t, v),
                          np.linspace(t_up[0], t_up[-1], 5000)) / C_ECC
    assert len(t_up) - 1 == pytest.approx(cycles, abs=0.3)


def test_speed_ripple_appears_at_its_frequency_with_the_loops_amplitude() -> None:
    text = OSU.replace('eccentricity = "0.15 mm"', 'eccentricity = "0 mm"')
    keys = ('[[element.drive.ripple]]\nfrequency = "3 Hz"\namplitude = "1 mm/s"\n'
            '[[element.drive.ripple]]\nfrequency = "11 Hz"\namplitude = "0.5 mm/s"\n'
            'phase = "30 deg"')
    import control

    line_text = _with_master(keys, text)
    r = _run(line_text, 12.0)
    # the ripple enters the speed reference as the speed trim does: the linear model of the
    # line from that trim, driven by the ripple (python-control's lsim), gives the speed
    quiet = parse_line(text).with_locked()
    sys = linearize_line(quiet, outputs=["master.speed_m_s"])
    iu = list(quiet.compile().input_names).index("master.speed_trim_m_s")
    ripple = (1e-3 * np.sin(2 * math.pi * 3.0 * r.time)
              + 0.5e-3 * np.sin(2 * math.pi * 11.0 * r.time + math.radians(30)))
    lin = np.asarray(control.forced_response(sys[0, iu], T=r.time, U=ripple).outputs)
    got = r["master.speed_m_s"] - 0.284
    keep = r.time >= 2.0
    for freq in (3.0, 11.0):
        amp = _amplitude(r.time[keep], got[keep], freq)
        assert amp > 1e-6
        assert amp == pytest.approx(_amplitude(r.time[keep], lin[keep], freq), rel=0.01)
    assert np.max(np.abs(got - lin)) < 0.01 * np.max(np.abs(lin))


def test_speed_drift_is_the_seeded_piecewise_linear_walk() -> None:
    import control

    text = OSU.replace('eccentricity = "0.15 mm"', 'eccentricity = "0 mm"')
    line_text = _with_master('drift = "5 mm/s"\ndrift_time = "2 s"', text) + (
        "\n[disturbance]\nseed = 11\n")
    r = _run(line_text, 20.0, record_every=1)
    drift = python_function(dist.drift_value)
    ref = np.array([drift(ti, 5e-3, 2.0, 11, 0) for ti in r.time])
    assert np.std(ref) > 2e-3  # it does wander
    # the drift enters the speed reference as the speed trim does: the linear model of the
    # line driven by it (an independent solver: python-control's lsim) gives the speed
    quiet = parse_line(text).with_locked()
    sys = linearize_line(quiet, outputs=["master.speed_m_s"])
    iu = list(quiet.compile().input_names).index("master.speed_trim_m_s")
    resp = control.forced_response(sys[0, iu], T=r.time, U=ref)
    got = r["master.speed_m_s"] - 0.284
    assert np.max(np.abs(got - np.asarray(resp.outputs))) < 0.01 * np.std(ref)
    other = _run(line_text.replace("seed = 11", "seed = 12"), 20.0, record_every=1)
    assert not np.allclose(other["master.speed_m_s"], r["master.speed_m_s"])


def test_drift_and_noise_helpers() -> None:
    drift = python_function(dist.drift_value)
    assert drift(0.0, 1.0, 2.0, 3, 0) == 0.0
    # linear between knots, continuous at them
    a, b = drift(4.0, 1.0, 2.0, 3, 0), drift(6.0, 1.0, 2.0, 3, 0)
    assert drift(5.0, 1.0, 2.0, 3, 0) == pytest.approx(0.5 * (a + b))
    assert drift(4.0 - 1e-12, 1.0, 2.0, 3, 0) == pytest.approx(a, abs=1e-9)
    held = python_function(dist.held_noise)
    vals = np.array([held(0.001 * k + 5e-4, 2.0, 0.01, 5, 1000) for k in range(200000)])
    assert np.all(vals.reshape(-1, 10) == vals.reshape(-1, 10)[:, :1])  # held 10 ms
    assert np.std(vals[::10]) == pytest.approx(2.0, rel=0.03)
    # its spectrum: sigma^2 hold sinc^2(f hold) (two-sided), averaged over segments
    seg = vals.reshape(50, -1)
    psd = np.mean(np.abs(np.fft.rfft(seg, axis=1)) ** 2, axis=0) * 1e-3 / seg.shape[1]
    f = np.fft.rfftfreq(seg.shape[1], 1e-3)
    closed = 4.0 * 0.01 * np.sinc(f * 0.01) ** 2
    for lo, hi in ((1.0, 20.0), (30.0, 60.0)):
        band = (f >= lo) & (f < hi)
        assert np.mean(psd[band]) == pytest.approx(np.mean(closed[band]), rel=0.1)


def test_two_out_of_round_rollers_give_two_tones() -> None:
    text = OSU.replace('name = "idler1"\ntype = "idler"\nradius = "0.0508 m"\n'
                       'inertia = "2.5e-3 kg*m^2"',
                       'name = "idler1"\ntype = "idler"\nradius = "0.0508 m"\n'
                       'inertia = "2.5e-3 kg*m^2"\n[element.runout]\n'
                       'eccentricity = "0.1 mm"\nphase = "1 rad"')
    assert text != OSU
    r = _run(text, 30.0)
    keep = r.time >= 3.0
    t, y = r.time[keep], r["span7.tension_N"][keep]
    f1, f2 = 0.284 / C_ECC, 0.284 / (2 * math.pi * 0.0508)
    a1, a2 = _amplitude(t, y, f1), _amplitude(t, y, f2)
    off = _amplitude(t, y, 0.5 * (f1 + f2))
    assert a1 > 5 * off and a2 > 5 * off
    quiet = _run(OSU, 30.0)
    assert _amplitude(quiet.time[keep], quiet["span7.tension_N"][keep], f2) < 0.1 * a2


def test_tension_noise_is_seeded_broadband_and_only_on_its_spans() -> None:
    text = OSU.replace('eccentricity = "0.15 mm"', 'eccentricity = "0 mm"')
    noisy = text + ('\n[disturbance]\nseed = 3\ntension_noise = "0.4 N"\n'
                    'noise_bandwidth = "100 Hz"\nspans = ["span3"]\n')
    # the kernel adds exactly sigma * hash_normal(seed, 1000 + span, floor(t / hold))
    plant = parse_line(noisy).compile()
    normal = python_function(dist.hash_normal)
    k3, k6 = plant.aux_index("span3.tension_N"), plant.aux_index("span6.tension_N")
    for t in (0.0, 0.0049, 0.0051, 1.2345):
        aux = plant.rhs(t, plant.x0, plant.u0)[1]
        assert aux[k3] - 36.5 == pytest.approx(0.4 * normal(3, 1002, int(t // 0.005)),
                                               abs=1e-9)
        assert aux[k6] == pytest.approx(36.5, abs=1e-9)  # not on the spans left out
    r, again, quiet = _run(noisy, 4.0), _run(noisy, 4.0), _run(text, 4.0)
    assert np.array_equal(r.data, again.data)
    diff = r["span3.tension_N"] - quiet["span3.tension_N"]
    assert 0.2 < np.std(diff) < 2.0  # the noise and the idler's response to it
    other = _run(noisy.replace("seed = 3", "seed = 4"), 4.0)
    assert not np.array_equal(other["span3.tension_N"], r["span3.tension_N"])


@pytest.mark.parametrize(("extra", "key", "allowed"), [
    ('[[element.drive.ripple]]\nfrequency = "150 Hz"\namplitude = "1 mm/s"', "frequency",
     "<= 100 Hz"),
    ('[[element.drive.ripple]]\nfrequency = "0 Hz"\namplitude = "1 mm/s"', "frequency", "> 0"),
    ('drift = "0.1 m/s"', "drift", "< the line speed"),
    ('drift = "1 mm/s"\ndrift_time = "1 ms"', "drift_time", ">= 0.01 s"),
])
def test_bad_drive_disturbances_are_refused_with_file_line_and_key(extra: str, key: str,
                                                                   allowed: str) -> None:
    assert_refused(_with_master(extra), key, allowed)


@pytest.mark.parametrize(("extra", "key", "allowed"), [
    ("seed = -1", "seed", "a whole number"),
    ('noise_bandwidth = "1 kHz"', "noise_bandwidth", "<= 500 Hz"),
    ('spans = ["nope"]', "spans", "names of spans"),
    ('tension_noise = "-1 N"', "tension_noise", ">= 0"),
])
def test_bad_disturbance_table_is_refused_with_file_line_and_key(extra: str, key: str,
                                                                 allowed: str) -> None:
    text = OSU + "\n[disturbance]\n" + extra + "\n"
    msg = assert_refused(text, key, allowed, line_no=len(text.splitlines()))
    assert "[disturbance]" in msg


def test_ripple_needs_a_speed_drive() -> None:
    fife = builtin_line_path("fife").read_text()
    assert 'mode = "torque"' in fife
    text = fife.replace('mode = "torque"', 'mode = "torque"\ndrift = "1 mm/s"', 1)
    with pytest.raises(ParameterError, match="drift.*mode = 'speed'"):
        parse_line(text, filename="fife.toml")
