"""The active dancer model: state space (1)-(6), G1-G6 (A.1), closed forms (9)-(13)."""

from __future__ import annotations

import control
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from webtension.model.paper_active import (
    ACTIVE_INPUTS,
    ACTIVE_OUTPUTS,
    ACTIVE_STATES,
    active_g_functions,
    active_io_polynomials,
    active_state_space,
    active_transfer_functions,
    active_transfer_polynomials,
    polynomial_response,
)
from webtension.model.params import DancerSection, Roller, Web
from webtension.model.presets import fife_section, osu_section

FREQ_HZ = np.logspace(-2, 2, 41)


def ss_response(sys: control.StateSpace, freq_hz: np.ndarray, inp: str, out: str) -> np.ndarray:
    """C (jωI − A)⁻¹ B + D of one input/output pair, by direct linear solves."""
    i = sys.input_labels.index(inp)
    o = sys.output_labels.index(out)
    A, B, C, D = (np.asarray(m) for m in (sys.A, sys.B, sys.C, sys.D))
    out_vals = []
    for f in freq_hz:
        x = np.linalg.solve(2j * np.pi * f * np.eye(A.shape[0]) - A, B[:, i])
        out_vals.append(C[o] @ x + D[o, i])
    return np.asarray(out_vals)


sections = st.builds(
    lambda ea, l1, l2, v, r, j, bf: DancerSection(
        web=Web(ea=ea), roller=Roller(radius=r, inertia=j, bearing_friction=bf),
        L1=l1, L2=l2, speed=v),
    ea=st.floats(1e3, 1e6), l1=st.floats(0.2, 5.0), l2=st.floats(0.2, 5.0),
    v=st.floats(0.1, 10.0), r=st.floats(0.02, 0.2), j=st.floats(1e-4, 0.5),
    bf=st.just(0.0))

sections_friction = st.builds(
    lambda s, bf: s.replace(roller=Roller(radius=s.roller.radius, inertia=s.roller.inertia,
                                          bearing_friction=bf)),
    sections, st.floats(1e-4, 1.0))


def test_names_and_shapes() -> None:
    sys = active_state_space(osu_section())
    assert tuple(sys.state_labels) == ACTIVE_STATES == ("V0", "T1", "V1", "T2", "V2", "X")
    assert tuple(sys.input_labels) == ACTIVE_INPUTS == ("T0", "T3", "U")
    assert tuple(sys.output_labels) == ACTIVE_OUTPUTS == ("T1", "T2", "X")
    tfs = active_transfer_functions(osu_section())
    assert set(tfs) == {"U_to_T2", "T0_to_T2", "T3_to_T2"}
    for key, tf in tfs.items():
        assert tf.input_labels == [key.split("_to_")[0]]
        assert tf.output_labels == ["T2"]


def test_matrix_entries_match_equations() -> None:
    s = osu_section(bearing_friction=0.01)
    A = np.asarray(active_state_space(s).A)
    B = np.asarray(active_state_space(s).B)
    # eq (2): dT1/dt = (-T1 + T0 + a(V1 - V0) + (a/τ1) X + a U)/τ1
    assert A[1, 5] == pytest.approx(s.a / s.tau1 / s.tau1)
    assert B[1, 2] == pytest.approx(s.a / s.tau1)
    # eq (4): X coefficient a(1/τ2 − 1/τ1)/τ2, positive when L2 < L1
    assert A[3, 5] == pytest.approx(s.a * s.delta / s.tau2)
    # eq (1) with γ
    assert A[0, 0] == pytest.approx(-s.gamma / s.beta)
    Ap = np.asarray(active_state_space(s, x_terms=False).A)
    assert Ap[1, 5] == 0.0 and Ap[3, 5] == 0.0
    assert np.array_equal(np.delete(A, 5, axis=1), np.delete(Ap, 5, axis=1))


@given(sections, st.booleans())
def test_closed_forms_equal_state_space(section: DancerSection, x_terms: bool) -> None:
    sys = active_state_space(section, x_terms=x_terms)
    p = active_io_polynomials(section, x_terms=x_terms)
    for num, inp in ((p.D_ad, "U"), (p.A_ad, "T0"), (p.B_ad, "T3")):
        closed = polynomial_response(num, p.C_ad, FREQ_HZ)
        direct = ss_response(sys, FREQ_HZ, inp, "T2")
        np.testing.assert_allclose(closed, direct, rtol=1e-6, atol=1e-9 * np.abs(direct).max())


@given(sections_friction, st.booleans())
def test_friction_closed_forms_equal_state_space(section: DancerSection, x_terms: bool) -> None:
    sys = active_state_space(section, x_terms=x_terms)
    polys = active_transfer_polynomials(section, x_terms=x_terms)
    for key, (num, den) in polys.items():
        inp = key.split("_to_")[0]
        closed = polynomial_response(num, den, FREQ_HZ)
        direct = ss_response(sys, FREQ_HZ, inp, "T2")
        np.testing.assert_allclose(closed, direct, rtol=1e-6, atol=1e-9 * np.abs(direct).max())


@given(sections_friction, st.booleans())
def test_g_functions_satisfy_eqs_7_and_8(section: DancerSection, x_terms: bool) -> None:
    """T1 = G1 T0 + G2 T2 + G3 X and T2 = G4 T1 + G5 T3 + G6 X on the state-space responses."""
    sys = active_state_space(section, x_terms=x_terms)
    g = {k: tf(2j * np.pi * FREQ_HZ) for k, tf in active_g_functions(section, x_terms=x_terms).items()}
    for inp in ("T0", "T3", "U"):
        t1, t2, x = (ss_response(sys, FREQ_HZ, inp, o) for o in ("T1", "T2", "X"))
        t0 = 1.0 if inp == "T0" else 0.0
        t3 = 1.0 if inp == "T3" else 0.0
        scale = np.abs(t1) + np.abs(t2) + 1e-12
        np.testing.assert_allclose((g["G1"] * t0 + g["G2"] * t2 + g["G3"] * x - t1) / scale, 0,
                                   atol=1e-7)
        np.testing.assert_allclose((g["G4"] * t1 + g["G5"] * t3 + g["G6"] * x - t2) / scale, 0,
                                   atol=1e-7)


@given(sections)
def test_transfer_functions_agree_with_python_control(section: DancerSection) -> None:
    """Our TransferFunction and python-control's own evaluation of the state space agree."""
    tfs = active_transfer_functions(section)
    sys = active_state_space(section)
    omega = 2 * np.pi * FREQ_HZ
    for key, tf in tfs.items():
        inp = key.split("_to_")[0]
        sub = sys[sys.output_labels.index("T2"), sys.input_labels.index(inp)]
        ours = np.asarray(tf(1j * omega)).ravel()
        theirs = np.asarray(sub(1j * omega)).ravel()
        np.testing.assert_allclose(ours, theirs, rtol=1e-6, atol=1e-9 * np.abs(theirs).max())


def test_python_control_frequency_response_of_preset() -> None:
    section = osu_section()
    omega = 2 * np.pi * FREQ_HZ
    tf = active_transfer_functions(section)["U_to_T2"]
    sys = active_state_space(section)
    resp_tf = control.frequency_response(tf, omega)
    resp_ss = control.frequency_response(sys[1, 2], omega)
    np.testing.assert_allclose(np.ravel(resp_tf.magnitude), np.ravel(resp_ss.magnitude),
                               rtol=1e-6)


def test_io_polynomials_are_paper_eqs_10_to_13() -> None:
    s = fife_section()
    p = active_io_polynomials(s)
    eta, t1, t2, beta = s.eta, s.tau1, s.tau2, s.beta
    np.testing.assert_allclose(p.A_ad, [eta**2, 2 * eta, 1])
    np.testing.assert_allclose(p.B_ad, [eta * t1, eta, 2])
    np.testing.assert_allclose(
        p.C_ad, [eta**2 * t1 * t2, eta**2 * (t1 + t2), eta * (eta + 2 * t1 + 2 * t2), 3 * eta, 3])
    np.testing.assert_allclose(
        p.D_ad, beta * np.array([eta * t1, eta * (1 + t1 / t2), 3 + eta / t2, 2 / t2 - 1 / t1]))
    # transfer polynomials with γ = 0 reduce to the same closed forms
    polys = active_transfer_polynomials(s)
    np.testing.assert_allclose(polys["U_to_T2"][0], p.D_ad)
    np.testing.assert_allclose(polys["U_to_T2"][1], p.C_ad)


@given(sections)
def test_rhp_zero_exactly_when_l2_exceeds_twice_l1(section: DancerSection) -> None:
    ratio = section.L2 / section.L1
    if abs(ratio - 2.0) < 1e-6:
        return
    zeros = active_io_polynomials(section).zeros()
    assert bool(np.any(zeros.real > 0)) == (ratio > 2.0)
    # the first-principles model has no right-half-plane zero for any geometry
    physical = active_io_polynomials(section, x_terms=False).zeros()
    assert not np.any(physical.real > 1e-9 * np.abs(physical).max())


def test_constraint_boundary_moves_the_zero_through_the_origin() -> None:
    base = osu_section()
    below = active_io_polynomials(base.replace(L2=2 * base.L1 * 0.99)).zeros()
    above = active_io_polynomials(base.replace(L2=2 * base.L1 * 1.01)).zeros()
    assert np.all(below.real < 0)
    rhp = above[above.real > 0]
    assert len(rhp) == 1 and abs(rhp[0].imag) < 1e-12


def test_x_terms_matter_only_at_low_frequency() -> None:
    s = osu_section(speed=1.016)
    paper = active_transfer_functions(s)["U_to_T2"]
    physical = active_transfer_functions(s, x_terms=False)["U_to_T2"]
    f_low = 0.001 / s.tau1
    f_high = 20.0 / s.tau1
    low = [abs(complex(tf(2j * np.pi * f_low))) for tf in (paper, physical)]
    high = [abs(complex(tf(2j * np.pi * f_high))) for tf in (paper, physical)]
    assert low[0] > 10 * low[1]  # the paper's X terms give a static gain, physics does not
    assert high[0] == pytest.approx(high[1], rel=0.05)


def test_friction_adds_integrator_to_velocity_input() -> None:
    s = osu_section(bearing_friction=0.02)
    num, den = active_transfer_polynomials(s)["U_to_T2"]
    assert den[-1] == 0.0  # pole at s = 0: X = U/s no longer cancels
    assert len(den) == 6 and len(num) == 5
    # without the X terms the factor s still cancels: no pole at the origin
    num_p, den_p = active_transfer_polynomials(s, x_terms=False)["U_to_T2"]
    assert len(den_p) == 5 and den_p[-1] != 0.0 and num_p[-1] > 0.0
