"""Analysis of the dancer models: frequency responses, attenuation, the L2 < 2 L1 check."""

from __future__ import annotations

import control
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from webtension.analysis.attenuation import passive_attenuation, required_mass, required_spring
from webtension.analysis.constraint import check_active_constraint, dancer_velocity_zeros
from webtension.analysis.frequency import (
    active_responses,
    bode_data,
    check_frequencies,
    passive_responses,
    responses_to_pandas,
    state_space_response,
)
from webtension.errors import ParameterError
from webtension.model.paper_active import active_state_space, active_transfer_functions
from webtension.model.paper_passive import passive_state_space, passive_transfer_functions
from webtension.model.params import DancerSection, PassiveDancer, Roller, Web
from webtension.model.presets import osu_section
from webtension.model.simplified_passive import equilibrium_tension_sum, g_passive

F = np.logspace(-1, 1.5, 17)


def test_active_responses_are_the_closed_forms() -> None:
    s = osu_section()
    resp = active_responses(s, F)
    tfs = active_transfer_functions(s)
    for key, tf in tfs.items():
        np.testing.assert_allclose(resp[key].response, np.ravel(tf(2j * np.pi * F)), rtol=1e-10)
    phys = active_responses(s, F, model="physical")
    tfp = active_transfer_functions(s, x_terms=False)["U_to_T2"]
    np.testing.assert_allclose(phys["U_to_T2"].response, np.ravel(tfp(2j * np.pi * F)),
                               rtol=1e-10)


@pytest.mark.parametrize("model", ["paper", "physical"])
def test_friction_uses_state_space_and_matches_closed_form(model: str) -> None:
    s = osu_section(bearing_friction=0.005)
    x_terms = model == "paper"
    resp = active_responses(s, F, model=model)
    tfs = active_transfer_functions(s, x_terms=x_terms)
    for key, tf in tfs.items():
        np.testing.assert_allclose(resp[key].response, np.ravel(tf(2j * np.pi * F)), rtol=1e-7)
    presp = passive_responses(s, F, model=model)
    ptfs = passive_transfer_functions(s, x_terms=x_terms)
    for key, tf in ptfs.items():
        np.testing.assert_allclose(presp[key].response, np.ravel(tf(2j * np.pi * F)), rtol=1e-7)


def test_friction_changes_the_response() -> None:
    """With γ > 0 a held dancer displacement keeps a tension change: U→T2 gains an integrator."""
    f = np.array([1e-5, 1e-4])
    a = active_responses(osu_section(), f)["U_to_T2"].magnitude
    b = active_responses(osu_section(bearing_friction=0.05), f)["U_to_T2"].magnitude
    assert a[0] == pytest.approx(a[1], rel=1e-3)  # finite static gain without friction
    assert b[0] / b[1] == pytest.approx(10.0, rel=0.05)  # 1/s below the friction corner


def test_state_space_response_matches_python_control() -> None:
    sys = passive_state_space(osu_section())
    ours = state_space_response(sys, F, input="F", output="T2")
    ref = control.frequency_response(sys[1, 2], 2 * np.pi * F)
    np.testing.assert_allclose(ours.magnitude, np.ravel(ref.magnitude), rtol=1e-8)
    np.testing.assert_allclose(np.radians(ours.phase_deg) % (2 * np.pi),
                               np.ravel(ref.phase) % (2 * np.pi), atol=1e-6)


def test_bode_data_in_hz() -> None:
    g = g_passive(osu_section())
    df = bode_data(g, F).to_pandas()
    ref = control.frequency_response(g, 2 * np.pi * F)
    np.testing.assert_allclose(df["magnitude"], np.ravel(ref.magnitude), rtol=1e-10)
    np.testing.assert_allclose(df["magnitude_db"], 20 * np.log10(np.ravel(ref.magnitude)))
    sys = active_state_space(osu_section())
    assert bode_data(sys, F, input="U", output="T2").name == "U_to_T2"
    with pytest.raises(ParameterError):
        bode_data(sys, F)
    table = responses_to_pandas(active_responses(osu_section(), F))
    assert table.shape == (F.size, 7)


def test_bad_frequencies_and_model() -> None:
    with pytest.raises(ParameterError, match="freq"):
        check_frequencies([1.0, -2.0])
    with pytest.raises(ParameterError, match="freq"):
        check_frequencies([])
    with pytest.raises(ParameterError, match="model"):
        active_responses(osu_section(), F, model="exact")


spans = st.tuples(st.floats(0.1, 5.0), st.floats(0.1, 10.0), st.floats(0.1, 5.0),
                  st.floats(1e3, 1e6))


@given(spans)
def test_constraint_verdict(params: tuple[float, float, float, float]) -> None:
    l1, l2, v, ea = params
    if abs(l2 / l1 - 2.0) < 1e-6:
        return
    s = DancerSection(web=Web(ea=ea), roller=Roller(radius=0.05, inertia=0.01), L1=l1, L2=l2,
                      speed=v)
    c = check_active_constraint(s)
    assert c.satisfied == (l2 < 2 * l1)
    assert c.non_minimum_phase == (l2 > 2 * l1)
    assert len(c.zeros_as_pairs()) == 3
    assert (len(c.rhp_zeros) == 1) == c.non_minimum_phase
    assert f"{l2:.3g} m" in c.explanation and f"{l1:.3g} m" in c.explanation
    assert ("wrong way" in c.explanation) == c.non_minimum_phase
    p = check_active_constraint(s, model="physical")
    assert not p.non_minimum_phase


def test_constraint_with_friction_still_flags_long_downstream_span() -> None:
    s = osu_section(bearing_friction=0.001).replace(L1=0.4, L2=1.0)
    c = check_active_constraint(s)
    assert c.non_minimum_phase and not c.satisfied
    assert len(dancer_velocity_zeros(s)) == 4  # the extra zero near −γ/β
    df = c.to_pandas()
    assert df["rhp"].sum() == 1


def test_passive_attenuation_and_eq_21() -> None:
    s = osu_section()
    res = passive_attenuation(s, F)
    assert res.ratio.shape == F.shape
    np.testing.assert_allclose(res.reduction_percent, 100 * (1 - res.ratio))
    m = required_mass(s)
    heavy = s.replace(dancer=PassiveDancer(mass=m, spring=400.0, damping=60.0))
    assert equilibrium_tension_sum(heavy) == pytest.approx(2 * s.tension)
    assert required_spring(heavy) == pytest.approx(400.0)
    with pytest.raises(ParameterError, match="mass"):
        required_spring(s)  # 3 kg cannot hold 2 x 36.5 N by gravity alone
    frame = res.to_pandas()  # the protocol: frequency index, the signals' names as columns
    assert frame.shape == (F.size, 2) and frame.index.name == "frequency"
    assert list(frame.columns) == list(res.outputs.signal_names)
