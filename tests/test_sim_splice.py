"""Splices and roll changes (issue 19, item 3): the front travels with the web, the spans mix
old and new web as springs in series, mass is conserved, and bad events are refused."""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

from open_lines import driven, head, key_line, roll, spans
from test_sim_cli import run as _cli
from webtension.errors import ParameterError
from webtension.sim import load_line, simulate
from webtension.sim import splice as spl
from webtension.sim.engine import SimOptions
from webtension.sim.schema import parse_line
from webtension.sim.schema_event import parse_event_option

SPEED = 5.0
LENGTHS = (1.0, 0.8, 1.2, 0.6)
TENSIONS = (50.0, 100.0, 150.0, 50.0)


def splice_line(event: str = "", speed: float = SPEED) -> str:
    """unwind (clutch) -> master speed roller -> speed roller (0.1 % draw) -> speed roller
    -> rewind (clutch): the two middle spans' strains are set by the draws."""
    return (head("splice", "open", speed) + roll("unwind", "unwind", 0.2)
            + driven("master", master=True) + driven("pull1") + driven("pull2")
            + roll("rewind", "rewind", 0.06)
            + spans(("s1", LENGTHS[0], None), ("s2", LENGTHS[1], TENSIONS[1]),
                    ("s3", LENGTHS[2], TENSIONS[2]), ("s4", LENGTHS[3], None)) + event)


def _run(event: str, duration: float, **kw: object) -> object:
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a splice is reported, never warned about
        return simulate(parse_line(splice_line(event), filename="splice.toml"),
                        duration=duration, **kw)  # type: ignore[arg-type]


SPLICE = '''
[[event]]
type = "splice"
time = "0.5 s"
modulus = "8 GPa"
'''


def test_the_series_spring_mixing_is_what_sympy_derives() -> None:
    m, phi, t, ea_o, ea_n, length = sp.symbols("m phi T EA_o EA_n L", positive=True)
    # the span's two webs carry the same tension; each stretches by T / EA
    tension = sp.solve(sp.Eq(length, m * (1 - phi) * (1 + t / ea_o) + m * phi * (1 + t / ea_n)),
                       t)[0]
    mean_strain = length / m - 1
    ea_eff = sp.simplify(tension / mean_strain)
    assert sp.simplify(1 / ea_eff - (phi / ea_n + (1 - phi) / ea_o)) == 0
    factor = sp.simplify(ea_eff / ea_o)
    for p, r in ((0.0, 3.0), (0.3, 2.0), (1.0, 0.5), (0.75, 1.25)):
        want = float(factor.subs({phi: p, ea_o: 1.0, ea_n: r}))
        assert spl.series_factor(p, 1.0, 1.0 / r - 1.0) == pytest.approx(want, rel=1e-14)


def test_the_front_reaches_each_span_after_the_transport_delay_of_those_before() -> None:
    line = parse_line(splice_line(SPLICE), filename="splice.toml")
    plant = line.compile()
    _, aux = plant.rhs(0.0, plant.x0, plant.u0)
    speeds = [float(aux[plant.aux_index(f"{n}.speed_m_s")]) for n in plant.element_names]
    res = _run(SPLICE, 1.5)
    arrivals = {e.element: e.time for e in res.events if e.kind == "splice_arrival"}
    assert [e.kind for e in res.events][0] == "splice"
    assert list(arrivals) == list(plant.span_names)
    t = 0.5
    strain = max(TENSIONS) / line.web.ea
    for i, name in enumerate(plant.span_names):
        # closed form: the web in span i moves at the speed of the roller it runs onto; the
        # new web's lower strain moves the material by that share (and one step to see it)
        assert arrivals[name] == pytest.approx(t, abs=1e-3 + strain * (t - 0.5)), name
        # and the span's tension steps there: the largest jump of its rate within 50 ms
        rate = np.diff(res[f"{name}.tension_N"]) / np.diff(res.time)
        near = np.flatnonzero(np.abs(res.time[1:-1] - arrivals[name]) < 0.05)
        jump = near[np.argmax(np.abs(np.diff(rate)[near]))]
        assert res.time[jump + 1] == pytest.approx(arrivals[name], abs=1.5e-3), name
        t += LENGTHS[i] / speeds[i + 1]
    assert t < 1.5


def test_the_tension_steps_with_the_stiffness_as_the_front_passes() -> None:
    res = _run(SPLICE, 8.0)  # the speed loops settle in ~5 s
    arrivals = {e.element: e.time for e in res.events if e.kind == "splice_arrival"}
    time = res.time
    ea_o, ea_n = 3.0e4, 6.0e4
    assert ea_o == pytest.approx(parse_line(splice_line(), filename="x.toml").web.ea)
    # closed form of the draws: (1 + e_k) / (1 + e_1) is held by the speed loops, the web
    # in s1 is held at 50 N by the unwind's clutch, so e_1 halves with the stiffer web
    scale = (1.0 + TENSIONS[0] / ea_n) / (1.0 + TENSIONS[0] / ea_o)
    for i, name in ((1, "s2"), (2, "s3")):
        tension = res[f"{name}.tension_N"]
        # the span upstream changes the strain of the old web entering it a little earlier
        before = tension[time < arrivals[name] - 2e-3]
        assert np.abs(before - TENSIONS[i]).max() < 0.03 * TENSIONS[i], name
        want = ea_n * ((1.0 + TENSIONS[i] / ea_o) * scale - 1.0)
        assert want < 1.8 * TENSIONS[i]  # not simply doubled: the draws hold strains
        assert tension[-1] == pytest.approx(want, rel=2e-3), name
    for name in ("s1", "s4"):  # held by the clutches' torques: unchanged
        assert res[f"{name}.tension_N"][-1] == pytest.approx(50.0, rel=1e-2), name


def test_the_span_mass_balance_holds_with_mixed_web() -> None:
    """Each span's unstretched content changes by what enters minus what leaves, the web on
    every roller carrying the strain of the web at the exit of the span before it (closed
    form: the springs' strains T / EA)."""
    event = SPLICE.replace('modulus = "8 GPa"', 'modulus = "6 GPa"\nthickness = "60 um"')
    line = parse_line(splice_line(event), filename="splice.toml")
    plant = line.compile()
    ea_o = line.web.ea
    ea_n = line.events[0].ea
    assert ea_n == pytest.approx(ea_o * 1.5 * 1.2)
    x = plant.x0.copy()
    k_front = plant.index("unwind.splice_front_m")
    contents = [LENGTHS[i] / (1 + x[i] / ea_o) for i in range(4)]
    x[k_front] = contents[0] + 0.4 * contents[1]  # the front 40 % into s2
    dx, aux = plant.rhs(1.0, x, plant.u0)
    tension = aux[:4]
    speed = [aux[plant.aux_index(f"{n}.speed_m_s")] for n in plant.element_names]
    strain_exit = [tension[0] / ea_n, tension[1] / ea_o, tension[2] / ea_o, tension[3] / ea_o]
    flows = [speed[0]] + [speed[i + 1] / (1 + strain_exit[i]) for i in range(4)]
    for i in range(4):
        e = x[i] / ea_o
        dm = -LENGTHS[i] * dx[i] / ea_o / (1 + e) ** 2  # d/dt L / (1 + e), L fixed
        assert dm == pytest.approx(flows[i] - flows[i + 1], rel=1e-9, abs=1e-12), i
    assert dx[k_front] == pytest.approx(flows[0], rel=1e-15)
    # s1 all new: its tension is EA_new e; s2 mixes 40 % new in series
    assert tension[0] == pytest.approx(ea_n * x[0] / ea_o, rel=1e-12)
    want = x[1] / ea_o / (0.4 / ea_n + 0.6 / ea_o)
    assert tension[1] == pytest.approx(want, rel=1e-12)


def test_the_new_web_paid_out_is_the_unwinds_mass_flow() -> None:
    """S = q (t - t_s) at the unwind's speed (wound-in strain 0): the web material that
    entered the line since the splice, and the unwind's radius pays out that much area."""
    res = _run(SPLICE, 1.0)
    time = res.time
    front = res["unwind.splice_front_m"]
    speed = res["unwind.speed_m_s"]
    assert np.all(front[time < 0.5 - 1e-9] == 0.0)
    after = time >= 0.6
    paid = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(time))])
    paid -= np.interp(0.5, time, paid)
    assert np.abs(front[after] - paid[after]).max() < 2e-3 * SPEED
    # mass: the roll's cross-section paid out, rho W pi (R0^2 - R^2) = rho W h S
    radius = res["unwind.radius_m"]
    area = math.pi * (np.interp(0.5, time, radius) ** 2 - radius[-1] ** 2)
    assert area == pytest.approx(50e-6 * front[-1], rel=1e-3)


def test_a_flying_splice_changes_the_roll_and_pulses_the_tension() -> None:
    event = '''
[[event]]
type = "flying_splice"
time = "0.5 s"
radius = "0.4 m"
speed_mismatch = -0.002
'''
    res = _run(event, 3.0)
    time = res.time
    radius = res["unwind.radius_m"]
    assert radius[time < 0.5 - 1e-9].max() < 0.2 + 1e-9
    assert radius[time >= 0.5][0] == pytest.approx(0.4, abs=1e-5)
    speed = res["unwind.speed_m_s"]
    k = int(np.searchsorted(time, 0.5))
    # the new roll pasted 0.2 % slow: the first span stretches by the mismatch
    assert speed[k] == pytest.approx(speed[k - 1] * 0.998, rel=2e-4)
    s1 = res["s1.tension_N"]
    pulse = s1[(time > 0.5) & (time < 0.6)].max() - 50.0
    # closed form of the first instants: L dT/dt = EA (v_dn - v_up) at the mismatch
    ea = 4e9 * 0.15 * 50e-6
    rise = (s1[k + 2] - s1[k]) / (time[k + 2] - time[k])
    assert rise == pytest.approx(ea * 0.002 * speed[k - 1] / LENGTHS[0], rel=0.1)
    assert pulse > 1.0
    # the clutch holds 50 N on the new roll once the transient has passed
    assert s1[time > 2.5].mean() == pytest.approx(50.0, abs=0.5)


def test_a_line_without_a_splice_has_no_front_state() -> None:
    plant = load_line("fife").compile()
    assert not any(n.endswith("splice_front_m") for n in plant.state_names)
    assert plant.tables.g[spl.G_SPLICE] == 0.0


@pytest.mark.parametrize(("event", "key", "allowed"), [
    ('type = "splice"\ntime = "0.5 s"\nthickness = "-1 um"', "thickness", "> 0"),
    ('type = "splice"\ntime = "0.5 s"\nmodulus = "0 GPa"', "modulus", "> 0"),
    ('type = "splice"\ntime = "0 s"', "time", "> 0"),
    ('type = "splice"\ntime = "1 s"\nradius = "0.3 m"', "radius", "flying_splice"),
    ('type = "flying_splice"\ntime = "1 s"\nradius = "0.01 m"', "radius", ">"),
    ('type = "flying_splice"\ntime = "1 s"\nradius = "0.3 m"\nspeed_mismatch = 0.5',
     "speed_mismatch", "within"),
    ('type = "glue"\ntime = "1 s"', "type", "one of"),
])
def test_bad_events_are_refused_with_file_line_and_key(event: str, key: str,
                                                       allowed: str) -> None:
    text = splice_line("[[event]]\n" + event)
    with pytest.raises(ParameterError) as info:
        parse_line(text, filename="splice.toml")
    number = key_line(text, "[[event]]", key)
    assert str(info.value).startswith(f"splice.toml:{number} [event 1] {key}:")
    assert allowed in str(info.value)


def test_a_splice_after_the_runs_end_is_refused_naming_its_time() -> None:
    text = splice_line(SPLICE)
    line = parse_line(text, filename="splice.toml")
    with pytest.raises(ParameterError) as info:
        simulate(line, duration=0.4)
    number = next(i for i, ln in enumerate(text.splitlines(), 1) if ln.startswith("time ="))
    assert str(info.value).startswith(f"splice.toml:{number} [event 1] time:")
    assert "before the run's end" in str(info.value)


def test_two_splices_and_a_splice_on_an_endless_line_are_refused() -> None:
    with pytest.raises(ParameterError, match="at most one splice"):
        parse_line(splice_line(SPLICE + SPLICE), filename="splice.toml")
    osu = load_line("osu")
    with pytest.raises(ParameterError, match="open line"):
        parse_event_option("type = splice; time = 1 s", osu.web, osu.elements, "endless")


def test_the_event_option_is_parsed_like_the_file() -> None:
    line = parse_line(splice_line(), filename="splice.toml")
    option = parse_event_option("type = splice; time = 0.5 s; modulus = 8 GPa", line.web,
                                line.elements, "open")
    from_file = parse_line(splice_line(SPLICE), filename="splice.toml").events[0]
    assert option.ea == from_file.ea and option.time == from_file.time
    with pytest.raises(ParameterError, match=r"--event \[event 1\] modulus"):
        parse_event_option("type = splice; time = 1 s; modulus = 9**9**9", line.web,
                           line.elements, "open")
    with pytest.raises(ParameterError, match="key = value"):
        parse_event_option("type splice", line.web, line.elements, "open")


def test_the_results_of_a_run_before_its_splice_are_those_of_the_line_without_one() -> None:
    a = _run(SPLICE, 0.6, options=SimOptions())
    b = _run("", 0.6, options=SimOptions())
    before = a.time < 0.5 - 1e-9
    for name in ("s1.tension_N", "s2.tension_N", "s3.tension_N", "pull2.speed_m_s"):
        assert np.array_equal(a[name][before], b[name][before]), name
        assert not np.array_equal(a[name], b[name]), name


def test_the_simulate_command_takes_events_and_reports_them(tmp_path: Path,
                                                          capsys: pytest.CaptureFixture[str]
                                                          ) -> None:
    path = tmp_path / "splice.toml"
    path.write_text(splice_line())
    code, out, _ = _cli(["simulate", str(path), "--duration", "1", "--no-progress", "--event",
                         "type = flying_splice; time = 0.5 s; radius = 0.3 m"], capsys)
    assert code == 0
    assert "event: t = 0.5 s, unwind: flying splice" in out
    assert "event: t = 0.7 s, s2: the splice enters the span" in out
    # the line.toml of --out carries the event: simulated again, the same splice
    code, _, _ = _cli(["simulate", str(path), "--duration", "1", "--no-progress", "--out",
                       str(tmp_path / "run"), "--event",
                       "type = flying_splice; time = 0.5 s; radius = \"0.3 m\""], capsys)
    assert code == 0
    again = parse_line((tmp_path / "run" / "line.toml").read_text(), filename="line.toml")
    (splice,) = again.events
    assert (splice.flying, splice.time, splice.radius) == (True, 0.5, 0.3)
    assert splice.ea == pytest.approx(again.web.ea)
    code, _, err = _cli(["simulate", str(path), "--duration", "1", "--no-progress",
                         "--event", "type = splice; time = 2 s"], capsys)
    assert code == 2 and err.strip() == ("error: --event [event 1] time: time = 2.0 is not "
                                         "allowed: must be a time before the run's end (1 s)")


def test_the_fmu_export_and_the_stepper_refuse_a_line_with_a_splice(tmp_path: Path) -> None:
    from webtension.export.fmu.package import export_fmu
    from webtension.sim.stepper import LineStepper

    line = parse_line(splice_line(SPLICE), filename="splice.toml")
    with pytest.raises(ParameterError, match=r"splice.toml:\d+ \[event 1\] time.*FMU"):
        export_fmu(line, tmp_path / "x.fmu")
    with pytest.raises(ParameterError, match="stepper does not model them"):
        LineStepper(line)
