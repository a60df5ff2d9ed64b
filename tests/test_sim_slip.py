"""Roller slip (issue 19, item 2): the capstan limit T_high / T_low <= exp(mu theta)."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from open_lines import driven, head, key_line, roll, spans
from webtension.errors import ParameterError
from webtension.sim import SimOptions, load_line, simulate
from webtension.sim import slip as sl
from webtension.sim.result import SimulationWarning
from webtension.sim.schema import parse_line

MU = 0.2
WRAP_DEG = 180.0
KAPPA = math.exp(MU * math.radians(WRAP_DEG))


def draw_line(slip: str = "", pull: float = 200.0) -> str:
    """unwind (clutch 50 N) -> master -> s2 -> pull (speed, asks for ``pull`` N in s2)
    -> s3 -> rewind (clutch 50 N)."""
    return (head("draw", "open", 3.0) + roll("unwind", "unwind", 0.2)
            + driven("master", master=True) + driven("pull", extra=slip)
            + roll("rewind", "rewind", 0.06)
            + spans(("s1", 1.0, None), ("s2", 1.5, pull), ("s3", 1.0, None)))


SLIP = f'''[element.slip]
mu = {MU}
wrap_angle = "{WRAP_DEG} deg"'''


def _run(text: str, duration: float, **kw: object) -> object:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SimulationWarning)
        return simulate(parse_line(text, filename="draw.toml"), duration=duration,
                        **kw)  # type: ignore[arg-type]


def test_a_draw_above_the_capstan_limit_slips_at_the_predicted_ratio() -> None:
    res = _run(draw_line(SLIP), 2.0)
    s2, s3 = res["s2.tension_N"], res["s3.tension_N"]
    late = res.time > 1.0
    # held at the limit exp(mu theta), not at the 200 N the speeds ask for
    assert np.allclose(s2[late] / s3[late], KAPPA, rtol=2e-3)
    assert s2[-1] < 0.6 * 200.0
    slips = [e for e in res.events if e.kind == "slip"]
    assert [(e.element, e.time) for e in slips] == [("pull", 0.0)]
    # the roller runs ahead of the web: the slip distance grows at the speed difference
    slip_m = res["pull.slip_m"]
    assert slip_m[-1] < -1e-3
    without = _run(draw_line(), 2.0)
    assert without["s2.tension_N"][-1] == pytest.approx(200.0, rel=2e-3)
    assert not [e for e in without.events if e.kind == "slip"]


def test_a_draw_inside_the_limit_does_not_slip_and_runs_as_without_slip() -> None:
    ratio = 0.9 * KAPPA
    a = _run(draw_line(SLIP, pull=50.0 * ratio), 1.0)
    b = _run(draw_line("", pull=50.0 * ratio), 1.0)
    assert not [e for e in a.events if e.kind == "slip"]
    assert np.all(a["pull.slip_m"] == 0.0)
    np.testing.assert_allclose(a["s2.tension_N"], b["s2.tension_N"], rtol=1e-12)


def test_the_limit_does_not_depend_on_the_step() -> None:
    fine = _run(draw_line(SLIP), 3.0, options=SimOptions(dt=1e-4, record_every=10))
    coarse = _run(draw_line(SLIP), 3.0)
    for res in (fine, coarse):
        assert res["s2.tension_N"][-1] / res["s3.tension_N"][-1] == pytest.approx(KAPPA,
                                                                                  rel=1e-9)
    assert fine["s2.tension_N"][-1] == pytest.approx(coarse["s2.tension_N"][-1], rel=2e-3)


def idler_line(slip: str) -> str:
    """An endless loop: master -> s1 -> heavy idler (low wrap, may slip) -> s2 -> back."""
    return (head("idler", "endless", 1.0) + driven("master", master=True) + f'''
[[element]]
name = "heavy"
type = "idler"
radius = "0.1 m"
inertia = "0.5 kg*m^2"
{slip}

[[element]]
name = "other"
type = "idler"
radius = "0.05 m"
inertia = "0.001 kg*m^2"
''' + spans(("s1", 1.0, None), ("s2", 1.0, None), ("s3", 1.0, None)))


IDLER_SLIP = '''[element.slip]
mu = 0.25
wrap_angle = "20 deg"'''


def _ramp_threshold() -> float:
    # closed form: the idler needs J a / R^2 of tension difference to follow a ramp a,
    # and holds at most (kappa - 1) T_low, T_low ~ 50 N less half of that difference
    kappa = math.exp(0.25 * math.radians(20.0))
    j, r, t = 0.5, 0.1, 50.0
    return (kappa - 1.0) * t * r * r / j


@pytest.mark.parametrize(("factor", "slips"), [(0.5, False), (2.0, True)])
def test_a_heavy_idler_slips_in_a_fast_speed_ramp_and_not_in_a_slow_one(
        factor: float, slips: bool) -> None:
    accel = factor * _ramp_threshold()
    ramp = ((0.2, 1.0), (0.2 + 1.0 / accel, 2.0))
    res = _run(idler_line(IDLER_SLIP), ramp[1][0] + 0.3,
               options=SimOptions(speed_profile=ramp))
    kinds = [(e.element, e.kind) for e in res.events]
    assert (("heavy", "slip") in kinds) is slips
    assert bool(np.abs(res["heavy.slip_m"]).max() > 1e-4) is slips


@pytest.mark.parametrize(("body", "key", "allowed"), [
    ('mu = 0\nwrap_angle = "180 deg"', "mu", "> 0"),
    ('mu = -0.1\nwrap_angle = "180 deg"', "mu", "> 0"),
    ('mu = 0.2\nwrap_angle = "0 deg"', "wrap_angle", "> 0"),
    ('mu = 0.2\nwrap_angle = "400 deg"', "wrap_angle", "<= 360 deg"),
    ('mu = 0.2', "wrap_angle", "required"),
])
def test_bad_slip_values_are_refused_with_file_line_and_key(body: str, key: str,
                                                            allowed: str) -> None:
    text = draw_line("[element.slip]\n" + body)
    with pytest.raises(ParameterError) as info:
        parse_line(text, filename="draw.toml")
    number = key_line(text, "[element.slip]", key)
    where = f"draw.toml:{number} [element 'pull'.slip] {key}:" if number else "draw.toml:"
    assert str(info.value).startswith(where), str(info.value)
    assert allowed in str(info.value)


def test_slip_next_to_a_dancer_or_on_a_roll_is_refused() -> None:
    with pytest.raises(ParameterError, match="only on an element of type"):
        parse_line(draw_line().replace('[element.roll]\ncore_radius = "0.04 m"',
                                       '[element.slip]\nmu = 0.2\nwrap_angle = 3\n'
                                       '[element.roll]\ncore_radius = "0.04 m"', 1),
                   filename="draw.toml")


def test_lines_without_slip_have_no_slip_state() -> None:
    for name in ("osu", "fife"):
        plant = load_line(name).compile()
        assert plant.tables.g[sl.G_SLIP] == 0.0
        assert not any(n.endswith(".slip_m") for n in plant.state_names)


def test_the_air_film_lowers_the_limit_with_speed() -> None:
    table = np.zeros((1, sl.N_PE_SLIP))
    table[0, sl.PE_SLIP_MU] = 0.3
    table[0, sl.PE_SLIP_WRAP] = math.pi
    table[0, sl.PE_SLIP_ROUGH] = 1e-6
    table[0, sl.PE_SLIP_AIR] = 12 * 1.8e-5 * 0.15
    slow = sl.capstan_ratio(table, 0, 0.05, 0.1, 50.0)
    fast = sl.capstan_ratio(table, 0, 0.05, 10.0, 50.0)
    # Knox-Sweeney film: h = 0.643 R (12 eta v W / T)^(2/3)
    h = 0.643 * 0.05 * (12 * 1.8e-5 * 0.15 * 10.0 / 50.0) ** (2 / 3)
    assert fast == pytest.approx(math.exp(0.3 * max(0.0, 1 - h / 3e-6) * math.pi))
    assert 1.0 <= fast < slow < math.exp(0.3 * math.pi)


def test_the_fmu_export_refuses_a_line_with_a_slip_roller(tmp_path: object) -> None:
    from webtension.export.fmu.package import export_fmu

    with pytest.raises(ParameterError, match="FMU does not report slip"):
        export_fmu(parse_line(draw_line(SLIP), filename="draw.toml"),
                   f"{tmp_path}/x.fmu")


@settings(max_examples=200, deadline=None)
@given(l_hi=st.floats(0.05, 5.0), l_lo=st.floats(0.05, 5.0), strain=st.floats(-0.01, 0.05),
       kappa=st.floats(1.0, 20.0))
def test_the_relief_puts_two_spans_on_the_limit_and_keeps_their_web(
        l_hi: float, l_lo: float, strain: float, kappa: float) -> None:
    """Two spans holding ``total`` of web (unstretched) between them: the root splits it so
    that the strains satisfy e_hi = kappa e_lo, the web conserved by construction."""
    total = (l_hi + l_lo) / (1.0 + strain)
    u = sl.high_side_content(l_hi, l_lo, total, kappa)
    assert 0.0 < u < total
    e_hi, e_lo = l_hi / u - 1.0, l_lo / (total - u) - 1.0
    assert e_hi == pytest.approx(kappa * e_lo, rel=1e-7, abs=1e-12)
