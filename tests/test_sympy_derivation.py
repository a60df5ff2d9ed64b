"""Symbolic derivations of the paper's closed forms from its ODEs, checked against the code.

- (10)–(13) from (1)–(6) with γ = 0;
- (16)–(18), in the forms of paper-notes, from (1)–(6) and (14); Q divides A_pd, B_pd, C_pd;
- the span equation from conservation of mass in a span of length L + X: eq (2) without its
  X term; and the first-principles D = β s (ητ1 s² + 2ηs + 3).
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from webtension.model.paper_active import active_io_polynomials, active_transfer_polynomials
from webtension.model.paper_passive import passive_io_polynomials, passive_transfer_polynomials
from webtension.model.params import DancerSection, PassiveDancer, Roller, Web

s, beta, a, tau1, tau2, gamma = sp.symbols("s beta a tau1 tau2 gamma", positive=True)
M, b, k = sp.symbols("M b k", positive=True)
T0, T3, U, T1, T2, V0, V1, V2, X = sp.symbols("T0 T3 U T1 T2 V0 V1 V2 X")
eta = beta / a


def laplace_equations(x_terms: bool, passive: bool, g: sp.Expr = sp.Integer(0)) -> list[sp.Eq]:
    xt = 1 if x_terms else 0
    u = s * X if passive else U
    eqs = [sp.Eq(beta * s * V0, -g * V0 + T1 - T0),
           sp.Eq(tau1 * s * T1, -T1 + T0 + a * (V1 - V0) + xt * a / tau1 * X + a * u),
           sp.Eq(beta * s * V1, -g * V1 + T2 - T1),
           sp.Eq(tau2 * s * T2, -T2 + T1 + a * (V2 - V1) + xt * a * (1 / tau2 - 1 / tau1) * X
                 + a * u),
           sp.Eq(beta * s * V2, -g * V2 + T3 - T2)]
    if passive:
        eqs.append(sp.Eq((M * s**2 + b * s + k) * X, -(T1 + T2)))  # (14), restoring
    else:
        eqs.append(sp.Eq(s * X, U))  # (6)
    return eqs


def solve_t2(x_terms: bool, passive: bool, g: sp.Expr = sp.Integer(0)) -> sp.Expr:
    sol = sp.solve(laplace_equations(x_terms, passive, g), [V0, T1, V1, T2, V2, X], dict=True)
    assert len(sol) == 1
    return sp.together(sol[0][T2])


A_AD = (eta * s + 1) ** 2
B_AD = eta * s * (tau1 * s + 1) + 2
C_AD = (eta**2 * tau1 * tau2 * s**4 + eta**2 * (tau1 + tau2) * s**3
        + eta * (eta + 2 * tau1 + 2 * tau2) * s**2 + 3 * eta * s + 3)
D_AD = beta * (eta * tau1 * s**3 + eta * (1 + tau1 / tau2) * s**2 + (3 + eta / tau2) * s
               + (2 / tau2 - 1 / tau1))

NUMBERS = {beta: sp.Rational(97, 100), a: sp.Integer(30968) / sp.Rational(284, 1000),
           tau1: sp.Rational(12, 10) / sp.Rational(284, 1000),
           tau2: sp.Rational(1, 1) / sp.Rational(284, 1000)}


def numeric_section() -> DancerSection:
    """A section whose β, a, τ1, τ2 equal NUMBERS (R = 1 so that β = J)."""
    return DancerSection(web=Web(ea=30968.0), roller=Roller(radius=1.0, inertia=0.97),
                         L1=1.2, L2=1.0, speed=0.284,
                         dancer=PassiveDancer(mass=3.0, spring=400.0, damping=60.0))


def coefficients(expr: sp.Expr, subs: dict[sp.Symbol, sp.Expr]) -> np.ndarray:
    return np.array([float(c) for c in sp.Poly(sp.expand(expr.subs(subs)), s).all_coeffs()])


@pytest.fixture(scope="module")
def active_t2() -> sp.Expr:
    return solve_t2(True, False)


def test_eqs_10_to_13_follow_from_1_to_6(active_t2: sp.Expr) -> None:
    assert sp.simplify(sp.diff(active_t2, U) - D_AD / C_AD) == 0
    assert sp.simplify(sp.diff(active_t2, T0) - A_AD / C_AD) == 0
    assert sp.simplify(sp.diff(active_t2, T3) - B_AD / C_AD) == 0


def test_code_matches_symbolic_polynomials() -> None:
    p = active_io_polynomials(numeric_section())
    for poly, expr in ((p.A_ad, A_AD), (p.B_ad, B_AD), (p.C_ad, C_AD), (p.D_ad, D_AD)):
        np.testing.assert_allclose(poly, coefficients(expr, NUMBERS), rtol=1e-12)


def test_constant_term_of_d_ad_is_the_constraint() -> None:
    c0 = sp.Poly(sp.expand(D_AD), s).all_coeffs()[-1]
    # β(2/τ2 − 1/τ1) < 0  ⇔  τ2 > 2 τ1  ⇔  L2 > 2 L1
    assert sp.simplify(c0 - beta * (2 * tau1 - tau2) / (tau1 * tau2)) == 0


def test_first_principles_d_without_x_terms() -> None:
    t2 = solve_t2(False, False)
    d_phys = beta * s * (eta * tau1 * s**2 + 2 * eta * s + 3)
    assert sp.simplify(sp.diff(t2, U) - d_phys / C_AD) == 0
    # A and B do not depend on the X terms
    assert sp.simplify(sp.diff(t2, T0) - A_AD / C_AD) == 0
    p = active_io_polynomials(numeric_section(), x_terms=False)
    np.testing.assert_allclose(p.D_ad, coefficients(d_phys, NUMBERS), rtol=1e-12,
                               atol=1e-15)


def test_bearing_friction_form_matches_symbolic() -> None:
    """With γ kept, the code's transfer polynomials equal the symbolic solution of (1)-(6)."""
    t2 = solve_t2(True, False, gamma)
    section = numeric_section().replace(roller=Roller(radius=1.0, inertia=0.97,
                                                      bearing_friction=0.3))
    subs = {**NUMBERS, gamma: sp.Rational(3, 10)}
    polys = active_transfer_polynomials(section)
    for key, sym in (("U_to_T2", U), ("T0_to_T2", T0), ("T3_to_T2", T3)):
        expr = sp.together(sp.diff(t2, sym).subs(subs))
        num, den = sp.fraction(sp.cancel(expr))
        for sval in (0.3 + 1.1j, 2.0j, 15.0 + 40.0j):
            sym_val = complex(num.subs(s, sval)) / complex(den.subs(s, sval))
            code_val = np.polyval(polys[key][0], sval) / np.polyval(polys[key][1], sval)
            assert code_val == pytest.approx(sym_val, rel=1e-9)


def test_passive_eqs_16_to_18_follow_from_1_to_6_and_14() -> None:
    t2 = solve_t2(True, True)
    bb, Q = beta / M, s**2 + b / M * s + k / M
    lam1, delta = 1 / tau1, 1 / tau2 - 1 / tau1
    D1 = (eta * s * (tau1 * s + 1) + 2) * Q + bb * s * (s + lam1)
    D2 = (eta * s * (tau2 * s + 1) + 2) * Q + bb * s * (s + delta)
    h3 = (eta * s + 1) * Q - bb * s * (s + delta)
    A_pd = h3 * (eta * s + 1) * Q
    B_pd = D1 * Q
    C_pd = D1 * D2 - h3 * (Q - bb * s * (s + lam1))
    assert sp.simplify(sp.diff(t2, T0) - A_pd / C_pd) == 0
    assert sp.simplify(sp.diff(t2, T3) - B_pd / C_pd) == 0
    # printed orders 6, 6, 8; Q divides all three
    for poly, order in ((A_pd, 6), (B_pd, 6), (C_pd, 8)):
        assert sp.degree(sp.expand(poly * M**2 * a**2), s) == order
        assert sp.rem(sp.expand(poly * M**2 * a**2), sp.expand(Q * M), s) == 0
    subs = {**NUMBERS, M: 3, b: 60, k: 400}
    code = passive_io_polynomials(numeric_section())
    for poly, expr in ((code.A_pd, A_pd), (code.B_pd, B_pd), (code.C_pd, C_pd)):
        np.testing.assert_allclose(poly, coefficients(expr, subs), rtol=1e-10)


def test_passive_without_x_terms_matches_symbolic() -> None:
    t2 = solve_t2(False, True)
    subs = {**NUMBERS, M: 3, b: 60, k: 400}
    polys = passive_transfer_polynomials(numeric_section(), x_terms=False)
    for key, sym in (("T0_to_T2", T0), ("T3_to_T2", T3)):
        num, den = sp.fraction(sp.cancel(sp.together(sp.diff(t2, sym).subs(subs))))
        for sval in (0.2 + 0.5j, 3.0j, 50.0j):
            sym_val = complex(num.subs(s, sval)) / complex(den.subs(s, sval))
            code_val = np.polyval(polys[key][0], sval) / np.polyval(polys[key][1], sval)
            assert code_val == pytest.approx(sym_val, rel=1e-9)


def test_span_equation_from_conservation_of_mass() -> None:
    """d/dt[(L+x)/(1+ε1)] = v0/(1+ε0) − v1/(1+ε1), linearized, is (2) without its X term."""
    L, EA, vr, tr = sp.symbols("L EA v_r t_r", positive=True)
    dT1, eps = sp.symbols("dT1 epsilon")
    t0, t1, v0, v1 = tr + eps * T0, tr + eps * T1, vr + eps * V0, vr + eps * V1
    x, xdot, t1dot = eps * X, eps * U, eps * dT1
    e0, e1 = t0 / EA, t1 / EA
    # d/dt[(L + x)/(1 + e1)] with de1/dt = t1dot/EA
    lhs = xdot / (1 + e1) - (L + x) * (t1dot / EA) / (1 + e1) ** 2
    rhs = v0 / (1 + e0) - v1 / (1 + e1)
    linear = sp.diff(lhs - rhs, eps).subs(eps, 0)
    dT1_exact = sp.solve(sp.Eq(linear, 0), dT1)[0]
    # the displacement X never appears: a held dancer position changes no tension at steady state
    assert sp.diff(dT1_exact, X) == 0
    # exactly, to first order: L de1/dt = v_r (e0 − e1) + (1 + ε_r)(V1 − V0 + U)
    exact = (vr * (T0 - T1) / EA + (1 + tr / EA) * (V1 - V0 + U)) * EA / L
    assert sp.simplify(dT1_exact - exact) == 0
    # for small strain (t_r << EA) it is τ1 dT1/dt = −T1 + T0 + a (V1 − V0) + a U
    small = sp.limit(dT1_exact, tr, 0)
    a_, tau = EA / vr, L / vr
    assert sp.simplify(small - (-T1 + T0 + a_ * (V1 - V0) + a_ * U) / tau) == 0
