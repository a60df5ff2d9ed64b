"""The passive dancer model: state space (1)-(6)+(14), H1-H4, A_pd/B_pd/C_pd (16)-(18)."""

from __future__ import annotations

import control
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from webtension.errors import ParameterError
from webtension.model.paper_active import polynomial_response
from webtension.model.paper_passive import (
    PASSIVE_INPUTS,
    PASSIVE_OUTPUTS,
    PASSIVE_STATES,
    passive_h_functions,
    passive_io_polynomials,
    passive_state_space,
    passive_transfer_functions,
    passive_transfer_polynomials,
)
from webtension.model.params import DancerSection, PassiveDancer, Roller, Web
from webtension.model.presets import fife_section, osu_section

FREQ_HZ = np.logspace(-2, 2, 41)


def ss_response(sys: control.StateSpace, freq_hz: np.ndarray, inp: str, out: str) -> np.ndarray:
    i = sys.input_labels.index(inp)
    o = sys.output_labels.index(out)
    A, B, C, D = (np.asarray(m) for m in (sys.A, sys.B, sys.C, sys.D))
    vals = [C[o] @ np.linalg.solve(2j * np.pi * f * np.eye(A.shape[0]) - A, B[:, i]) + D[o, i]
            for f in freq_hz]
    return np.asarray(vals)


sections = st.builds(
    lambda ea, l1, l2, v, r, j, m, k, b, bf: DancerSection(
        web=Web(ea=ea), roller=Roller(radius=r, inertia=j, bearing_friction=bf),
        L1=l1, L2=l2, speed=v, dancer=PassiveDancer(mass=m, spring=k, damping=b)),
    ea=st.floats(1e3, 1e6), l1=st.floats(0.2, 5.0), l2=st.floats(0.2, 5.0),
    v=st.floats(0.1, 10.0), r=st.floats(0.02, 0.2), j=st.floats(1e-4, 0.5),
    m=st.floats(0.1, 50.0), k=st.floats(0.0, 1e4), b=st.floats(0.0, 500.0), bf=st.just(0.0))


def with_friction(section: DancerSection, bf: float) -> DancerSection:
    r = section.roller
    return section.replace(roller=Roller(radius=r.radius, inertia=r.inertia, bearing_friction=bf))


def test_names() -> None:
    sys = passive_state_space(osu_section())
    assert tuple(sys.state_labels) == PASSIVE_STATES
    assert tuple(sys.input_labels) == PASSIVE_INPUTS == ("T0", "T3", "F")
    assert tuple(sys.output_labels) == PASSIVE_OUTPUTS == ("T1", "T2", "X")
    assert set(passive_transfer_functions(osu_section())) == {"T0_to_T2", "T3_to_T2"}


def test_dancer_row_is_eq_14_with_restoring_sign() -> None:
    s = osu_section()
    A = np.asarray(passive_state_space(s).A)
    d = s.dancer
    assert d is not None
    # M dU/dt = −bU − kX − (T1 + T2)
    np.testing.assert_allclose(A[6], [0, -1 / d.mass, 0, -1 / d.mass, 0, -d.spring / d.mass,
                                      -d.damping / d.mass])
    # a static push F moves the dancer by F/(k + (paper's span stiffness)) > 0: restoring
    x_dc = ss_response(passive_state_space(s), np.array([1e-6]), "F", "X")[0]
    assert x_dc.real > 0


def test_no_dancer_is_a_parameter_error() -> None:
    with pytest.raises(ParameterError, match="dancer"):
        passive_state_space(fife_section())


@given(sections, st.booleans(), st.booleans())
def test_closed_forms_equal_state_space(section: DancerSection, x_terms: bool,
                                        reduced: bool) -> None:
    sys = passive_state_space(section, x_terms=x_terms)
    p = passive_io_polynomials(section, x_terms=x_terms, reduced=reduced)
    for num, inp in ((p.A_pd, "T0"), (p.B_pd, "T3")):
        closed = polynomial_response(num, p.C_pd, FREQ_HZ)
        direct = ss_response(sys, FREQ_HZ, inp, "T2")
        np.testing.assert_allclose(closed, direct, rtol=1e-6, atol=1e-9 * np.abs(direct).max())


@given(sections, st.floats(1e-4, 1.0), st.booleans())
def test_friction_forms_equal_state_space(section: DancerSection, bf: float,
                                          x_terms: bool) -> None:
    section = with_friction(section, bf)
    sys = passive_state_space(section, x_terms=x_terms)
    for key, (num, den) in passive_transfer_polynomials(section, x_terms=x_terms).items():
        closed = polynomial_response(num, den, FREQ_HZ)
        direct = ss_response(sys, FREQ_HZ, key.split("_to_")[0], "T2")
        np.testing.assert_allclose(closed, direct, rtol=1e-6, atol=1e-9 * np.abs(direct).max())


@given(sections, st.floats(0.0, 1.0), st.booleans())
def test_h_functions_satisfy_eqs_16_17(section: DancerSection, bf: float, x_terms: bool) -> None:
    section = with_friction(section, bf)
    sys = passive_state_space(section, x_terms=x_terms)
    h = {k: tf(2j * np.pi * FREQ_HZ) for k, tf in passive_h_functions(section, x_terms=x_terms).items()}
    for inp in ("T0", "T3"):
        t1, t2 = (ss_response(sys, FREQ_HZ, inp, o) for o in ("T1", "T2"))
        t0 = 1.0 if inp == "T0" else 0.0
        t3 = 1.0 if inp == "T3" else 0.0
        scale = np.abs(t1) + np.abs(t2) + 1e-12
        np.testing.assert_allclose((h["H1"] * t0 + h["H2"] * t2 - t1) / scale, 0, atol=1e-7)
        np.testing.assert_allclose((h["H3"] * t1 + h["H4"] * t3 - t2) / scale, 0, atol=1e-7)


def test_paper_notes_forms_and_q_factor() -> None:
    """A_pd, B_pd, C_pd as in paper-notes (eta, beta-bar, Q) and the factor Q cancels."""
    s = osu_section()
    d = s.dancer
    assert d is not None
    eta, t1, t2, lam1, delta = s.eta, s.tau1, s.tau2, s.lambda1, s.delta
    bb = s.beta / d.mass
    Q = np.array([1.0, d.damping / d.mass, d.spring / d.mass])
    e1 = np.array([eta, 1.0])
    B1 = np.polyadd(np.polymul([eta, 0.0], [t1, 1.0]), [2.0])
    B2 = np.polyadd(np.polymul([eta, 0.0], [t2, 1.0]), [2.0])
    p_ = bb * np.polymul([1.0, 0.0], [1.0, lam1])
    q_ = bb * np.polymul([1.0, 0.0], [1.0, delta])
    D1 = np.polyadd(np.polymul(B1, Q), p_)
    D2 = np.polyadd(np.polymul(B2, Q), q_)
    h3 = np.polysub(np.polymul(e1, Q), q_)
    A_pd = np.polymul(np.polymul(h3, e1), Q)
    B_pd = np.polymul(D1, Q)
    C_pd = np.polysub(np.polymul(D1, D2), np.polymul(h3, np.polysub(Q, p_)))
    full = passive_io_polynomials(s)
    np.testing.assert_allclose(full.A_pd, A_pd, rtol=1e-10)
    np.testing.assert_allclose(full.B_pd, B_pd, rtol=1e-10)
    np.testing.assert_allclose(full.C_pd, C_pd, rtol=1e-10)
    red = passive_io_polynomials(s, reduced=True)
    for f, r in ((full.A_pd, red.A_pd), (full.B_pd, red.B_pd), (full.C_pd, red.C_pd)):
        np.testing.assert_allclose(np.polymul(r, Q), f, rtol=1e-10, atol=1e-12 * np.abs(f).max())


def test_python_control_agrees() -> None:
    s = osu_section()
    sys = passive_state_space(s)
    omega = 2 * np.pi * FREQ_HZ
    for key, tf in passive_transfer_functions(s).items():
        sub = sys[1, sys.input_labels.index(key.split("_to_")[0])]
        np.testing.assert_allclose(np.ravel(control.frequency_response(tf, omega).magnitude),
                                   np.ravel(control.frequency_response(sub, omega).magnitude),
                                   rtol=1e-6)


def test_stiff_spring_makes_a_fixed_roller() -> None:
    """k → ∞: the passive dancer's T0→T2 tends to the active dancer's with U = 0 (an idler)."""
    from webtension.model.paper_active import active_io_polynomials

    s = osu_section()
    stiff = s.replace(dancer=PassiveDancer(mass=3.0, spring=1e12, damping=60.0))
    p = passive_transfer_functions(stiff)["T0_to_T2"]
    a = active_io_polynomials(s)
    f = np.array([0.1, 1.0, 10.0])
    np.testing.assert_allclose(np.ravel(p(2j * np.pi * f)),
                               polynomial_response(a.A_ad, a.C_ad, f), rtol=1e-4)
