"""Linearization of the nonlinear line, compared term by term with the paper's eqs (1)–(6)."""

from __future__ import annotations

import dataclasses
import math
import warnings

import control
import numpy as np
import pytest
import sympy as sp
from hypothesis import given
from hypothesis import strategies as st

from webtension._jit import njit
from webtension.control.base import TIME, ControllerKernel
from webtension.errors import ParameterError
from webtension.model.paper_active import active_matrices, active_state_space
from webtension.model.params import DancerSection, Roller, Web
from webtension.sim import SimOptions, load_line, simulate
from webtension.sim.linearization import (
    compare_with_paper,
    dancer_subsystem,
    linearize,
    linearize_line,
    signal_label,
)
from webtension.sim.lti import LoopOptions, simulate_loop

# Columns of the paper's (A | B) that multiply a web speed or the dancer velocity: the terms the
# exact mass balance scales by (1 + e_r). Rows: dT1/dt (1) and dT2/dt (3).
SPEED_COLUMNS = {1: (0, 2), 3: (2, 4)}
U_COLUMN = 2


@pytest.fixture(scope="module")
def osu():
    return load_line("osu")


@pytest.fixture(scope="module")
def osu_sub(osu):
    return dancer_subsystem(osu, "active")


def test_linearize_closed_form() -> None:
    def rhs(t, x, u):
        return np.array([x[1], -4.0 * np.sin(x[0]) - 0.5 * x[1] + u[0] * x[0]])

    def out(t, x, u):
        return np.array([x[0] ** 2 + 3.0 * u[0]])

    x0, u0 = np.array([0.3, 0.0]), np.array([2.0])
    sys = linearize(rhs, x0, u0, output=out, state_names=["q", "w"], input_names=["u"],
                    output_names=["y"])
    np.testing.assert_allclose(sys.A, [[0.0, 1.0], [-4.0 * np.cos(0.3) + 2.0, -0.5]], atol=1e-9)
    np.testing.assert_allclose(sys.B, [[0.0], [0.3]], atol=1e-9)
    np.testing.assert_allclose(sys.C, [[0.6, 0.0]], atol=1e-9)
    np.testing.assert_allclose(sys.D, [[3.0]], atol=1e-9)
    assert sys.state_labels == ["q", "w"] and sys.output_labels == ["y"]


def test_linearize_line_names_and_equilibrium(osu) -> None:
    sys = linearize_line(osu, outputs=["span6.tension_N", "span5.tension_N"])
    plant = osu.compile()
    assert sys.nstates == plant.n_states
    assert sys.output_labels == ["span6_tension_N", "span5_tension_N"]
    assert "active_velocity_cmd_m_s" in sys.input_labels
    with pytest.raises(ParameterError, match="outputs"):
        linearize_line(osu, outputs=["nonsense"])


def test_first_principles_matches_paper_without_x_terms_times_strain(osu_sub) -> None:
    """Exact mass balance = eqs (1)-(6) without X terms, speed and U terms times (1 + e_r)."""
    a_nox, b_nox, _, _ = active_matrices(osu_sub.section, x_terms=False)
    factor = 1.0 + osu_sub.strain
    for row, cols in SPEED_COLUMNS.items():
        for col in cols:
            a_nox[row, col] *= factor
        b_nox[row, U_COLUMN] *= factor
    np.testing.assert_allclose(osu_sub.A, a_nox, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(osu_sub.B, b_nox, rtol=1e-6, atol=1e-9)


def test_no_x_terms_in_first_principles_but_in_paper(osu_sub) -> None:
    a_paper, _, _, _ = active_matrices(osu_sub.section, x_terms=True)
    assert abs(osu_sub.A[1, 5]) < 1e-6 * abs(a_paper[1, 5])
    assert abs(osu_sub.A[3, 5]) < 1e-6 * abs(a_paper[3, 5])
    rows = {(r["equation"], r["term"]): r for r in compare_with_paper(osu_sub)}
    assert rows[("dT1/dt", "X")]["paper"] == pytest.approx(osu_sub.section.a
                                                           / osu_sub.section.tau1**2)
    assert rows[("dT1/dt", "X")]["first_principles"] == 0.0
    assert rows[("dT2/dt", "X")]["paper_no_x"] == 0.0


def test_difference_to_paper_is_the_operating_strain(osu) -> None:
    """Halving the tension halves the (1 + e_r) deviation: the models agree as e_r -> 0."""
    deviations = []
    for tension in (36.5, 18.25):
        sub = dancer_subsystem(osu.with_settings(tension=tension), "active")
        a_nox, _, _, _ = active_matrices(sub.section, x_terms=False)
        deviations.append(sub.A[1, 2] / a_nox[1, 2] - 1.0)
        assert deviations[-1] == pytest.approx(tension / osu.web.ea, rel=1e-5)
    assert deviations[1] == pytest.approx(deviations[0] / 2, rel=1e-5)


def test_agrees_with_paper_model_well_above_one_over_tau(osu_sub) -> None:
    first = osu_sub.state_space()
    paper = active_state_space(osu_sub.section, x_terms=True)
    tau = max(osu_sub.section.tau1, osu_sub.section.tau2)
    for multiple in (30.0, 100.0, 300.0, 3000.0):
        w = multiple / tau
        g1, g2 = first(1j * w)[1, 2], paper(1j * w)[1, 2]   # U -> T2
        assert abs(g1 - g2) / abs(g2) < 2.0 / multiple + 10 * osu_sub.strain
        h1, h2 = first(1j * w)[1, 0], paper(1j * w)[1, 0]   # T0 -> T2: no X involved
        assert abs(h1 - h2) / abs(h2) < 10 * osu_sub.strain
    for multiple in (0.01, 0.1, 0.3):
        w = multiple / tau
        g1, g2 = first(1j * w)[1, 2], paper(1j * w)[1, 2]
        assert abs(g1 - g2) / abs(g2) > 0.5  # they differ near and below 1/τ


def _with_spans(line, l1: float, l2: float):
    spans = list(line.spans)
    spans[4] = dataclasses.replace(spans[4], length=l1)  # span5: L1 of the active dancer
    spans[5] = dataclasses.replace(spans[5], length=l2)  # span6: L2
    return dataclasses.replace(line, spans=tuple(spans))


def _u_to_t2_zeros(sys: control.StateSpace) -> np.ndarray:
    siso = control.ss(sys.A, sys.B[:, 2:3], sys.C[1:2, :], 0)
    return np.asarray(control.zeros(siso))


@pytest.mark.parametrize("ratio", [0.25, 1.0, 1.9, 2.1, 3.0, 5.0])
def test_u_to_t2_zeros(osu, ratio: float) -> None:
    """First principles: zeros in the closed LHP for every L2/L1; paper: RHP zero iff L2 > 2 L1."""
    l1 = 1.0
    sub = dancer_subsystem(_with_spans(osu, l1, ratio * l1), "active")
    zeros = _u_to_t2_zeros(sub.state_space())
    scale = max(1.0, float(np.max(np.abs(zeros))))
    assert np.all(zeros.real <= 1e-6 * scale), zeros
    paper_zeros = _u_to_t2_zeros(active_state_space(sub.section, x_terms=True))
    has_rhp = bool(np.any(paper_zeros.real > 1e-9))
    assert has_rhp == (ratio > 2.0), paper_zeros


def test_symbolic_zero_polynomial() -> None:
    """Rosenbrock: the U->T2 zero polynomial of eqs (1)-(6), with γ = 0, by sympy.

    With the X terms its constant term (after the common factor s²) is a²k(2τ1 − τ2): it
    changes sign at L2 = 2 L1. Without them it is s³(βτ1 s² + 2βs + 3ak): positive
    coefficients, no RHP zero, and no dependence on τ2 at all.
    """
    s, beta, a, t1, t2, k = sp.symbols("s beta a tau1 tau2 k", positive=True)
    polys = {}
    for xt in (1, 0):
        amat = sp.zeros(6, 6)
        b = sp.zeros(6, 1)
        amat[0, 1] = 1 / beta
        amat[1, 1], amat[1, 2], amat[1, 0], amat[1, 5] = -1 / t1, k * a / t1, -k * a / t1, \
            xt * a / t1**2
        amat[2, 3], amat[2, 1] = 1 / beta, -1 / beta
        amat[3, 3], amat[3, 1], amat[3, 4], amat[3, 2] = -1 / t2, 1 / t2, k * a / t2, -k * a / t2
        amat[3, 5] = xt * a * (1 / t2 - 1 / t1) / t2
        amat[4, 3] = -1 / beta
        b[1], b[3], b[5] = k * a / t1, k * a / t2, 1
        m = sp.zeros(7, 7)
        m[:6, :6] = s * sp.eye(6) - amat
        m[:6, 6] = -b
        m[6, 3] = 1
        polys[xt] = sp.Poly(sp.expand(m.det() * beta * t1**2 * t2**2), s)
    with_x = polys[1]
    assert with_x.coeff_monomial(s**0) == 0 and with_x.coeff_monomial(s) == 0
    assert sp.simplify(with_x.coeff_monomial(s**2) - a**2 * k * (2 * t1 - t2)) == 0
    without = sp.factor(polys[0].as_expr())
    expected = a * k * t1 * t2 * s**3 * (beta * t1 * s**2 + 2 * beta * s + 3 * a * k)
    assert sp.simplify(without - expected) == 0


@given(l1=st.floats(0.1, 5.0), ratio=st.floats(0.05, 20.0), gamma=st.floats(0.0, 50.0),
       ea=st.floats(1e3, 1e6), speed=st.floats(0.05, 10.0))
def test_first_principles_zeros_stay_left_with_friction(l1: float, ratio: float, gamma: float,
                                                        ea: float, speed: float) -> None:
    """Bearing friction γ > 0 included: the x_terms=False model still has no RHP zero."""
    section = DancerSection(web=Web(ea=ea), roller=Roller(radius=0.05, inertia=2.5e-3,
                                                          bearing_friction=gamma * 0.05**2),
                            L1=l1, L2=ratio * l1, speed=speed)
    zeros = _u_to_t2_zeros(active_state_space(section, x_terms=False))
    scale = max(1.0, float(np.max(np.abs(zeros))))
    assert np.all(zeros.real <= 1e-7 * scale), zeros


def test_bad_dancer_name(osu) -> None:
    with pytest.raises(ParameterError, match="dancer"):
        dancer_subsystem(osu, "idlerA")


@njit
def _sine_velocity_step(state: np.ndarray, params: np.ndarray, signals: np.ndarray) -> float:
    state[0] = 0.0
    return params[0] * math.sin(params[1] * signals[TIME])


def test_linearized_line_reproduces_the_nonlinear_simulator(osu) -> None:
    """A small dancer motion: H2's nonlinear engine vs the LTI loop on the linearization."""
    elements = tuple(dataclasses.replace(e, runout=None) for e in osu.elements)
    line = dataclasses.replace(osu, elements=elements)  # no runout: x0 is an equilibrium
    plant = line.compile()
    kernel = ControllerKernel(step=_sine_velocity_step, params=np.array([2e-3, 2 * np.pi * 3.0]),
                              initial_state=np.zeros(1), sample_period=1e-3)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        nonlinear = simulate(line, kernel, duration=2.0, options=SimOptions(seed=1))
    t2 = nonlinear.to_pandas(columns="csv")["span6.tension_N"].to_numpy()
    lin = linearize_line(line, outputs=["span6.tension_N"])
    result = simulate_loop(lin, kernel, duration=2.0, options=LoopOptions(
        control_input=signal_label("active.velocity_cmd_m_s")))
    t2_lin = plant.rhs(0.0, plant.x0, plant.u0)[1][plant.aux_index("span6.tension_N")] \
        + result.measurement
    assert t2.shape == t2_lin.shape
    assert np.ptp(t2) > 0.1
    assert np.max(np.abs(t2 - t2_lin)) < 1e-3 * np.ptp(t2)
