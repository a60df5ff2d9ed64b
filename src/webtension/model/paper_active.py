"""The paper's active dancer subsystem: eqs (1)–(13) and (A.1) of Dwivedula, Zhu & Pagilla (2006).

Three equal rollers carry the web: roller 0, the dancer roller 1 and roller 2. The span tensions
T1 (between rollers 0 and 1) and T2 (between rollers 1 and 2) and the roller speeds V0, V1, V2
are deviations from the operating point (t_r, v_r). The upstream tension T0 and the downstream
tension T3 are disturbance inputs; the dancer's translational velocity U (m/s, +U lengthens both
spans) is the control input, X its displacement. Linearized (eqs 1–6)::

    β dV0/dt = −γ V0 + (T1 − T0)
    τ1 dT1/dt = −T1 + T0 + a (V1 − V0) + (a/τ1) X + a U
    β dV1/dt = −γ V1 + (T2 − T1)
    τ2 dT2/dt = −T2 + T1 + a (V2 − V1) + a (1/τ2 − 1/τ1) X + a U
    β dV2/dt = −γ V2 + (T3 − T2)
    dX/dt = U

``x_terms=True`` (the default) is the model exactly as published. ``x_terms=False`` drops the
two X terms: that is the model a derivation from conservation of mass in a span of length
L + X gives (``docs/paper-models.md``, "The X terms"). The two differ only below about 1/τ.

Polynomials are numpy arrays of coefficients, highest power of s first (``numpy.polyval``).

Examples
--------
>>> from webtension.model.presets import osu_section
>>> section = osu_section()
>>> sys = active_state_space(section)
>>> sys.state_labels
['V0', 'T1', 'V1', 'T2', 'V2', 'X']
>>> polys = active_io_polynomials(section)
>>> polys.D_ad.shape, polys.C_ad.shape
((4,), (5,))
>>> tfs = active_transfer_functions(section)
>>> sorted(tfs)
['T0_to_T2', 'T3_to_T2', 'U_to_T2']
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import control
import numpy as np
from numpy.typing import NDArray

from webtension.model._polynomials import (
    Poly,
    a1_polynomials,
    poly_add,
    poly_mul,
    poly_of,
    poly_scale,
)
from webtension.model.params import DancerSection

__all__ = [
    "ACTIVE_STATES",
    "ACTIVE_INPUTS",
    "ACTIVE_OUTPUTS",
    "ActivePolynomials",
    "active_matrices",
    "active_state_space",
    "active_g_functions",
    "active_io_polynomials",
    "active_transfer_polynomials",
    "active_transfer_functions",
    "polynomial_response",
]

#: State names of :func:`active_state_space`, in order.
ACTIVE_STATES: tuple[str, ...] = ("V0", "T1", "V1", "T2", "V2", "X")
#: Input names of :func:`active_state_space`, in order.
ACTIVE_INPUTS: tuple[str, ...] = ("T0", "T3", "U")
#: Output names of :func:`active_state_space`, in order.
ACTIVE_OUTPUTS: tuple[str, ...] = ("T1", "T2", "X")

def polynomial_response(num: Poly | Sequence[float], den: Poly | Sequence[float],
                        freq_hz: NDArray[np.float64] | Sequence[float] | float
                        ) -> NDArray[np.complex128]:
    """Evaluate num(jω)/den(jω) at frequencies given in Hz (ω = 2π f).

    Parameters
    ----------
    num, den : array_like
        Polynomial coefficients, highest power of s first.
    freq_hz : array_like
        Frequencies, Hz.

    Examples
    --------
    >>> complex(polynomial_response([1.0], [1.0, 1.0], 1 / (2 * np.pi)))
    (0.5-0.5j)
    """
    s = 2j * np.pi * np.asarray(freq_hz, dtype=float)
    return np.asarray(np.polyval(num, s) / np.polyval(den, s), dtype=complex)


def active_matrices(section: DancerSection, *, x_terms: bool = True
                    ) -> tuple[NDArray[np.float64], NDArray[np.float64],
                               NDArray[np.float64], NDArray[np.float64]]:
    """The matrices A, B, C, D of eqs (1)–(6), with bearing friction γ kept.

    States (V0, T1, V1, T2, V2, X), inputs (T0, T3, U), outputs (T1, T2, X).

    Parameters
    ----------
    section : DancerSection
        Web, rollers, spans and speed.
    x_terms : bool
        Keep the paper's (a/τ1)X and a(1/τ2 − 1/τ1)X terms (default) or drop them
        (the first-principles model).

    Examples
    --------
    >>> from webtension.model.presets import osu_section
    >>> A, B, C, D = active_matrices(osu_section())
    >>> A.shape, B.shape, C.shape, D.shape
    ((6, 6), (6, 3), (3, 6), (3, 3))
    """
    beta, gamma, a = section.beta, section.gamma, section.a
    tau1, tau2 = section.tau1, section.tau2
    xt = 1.0 if x_terms else 0.0
    A = np.zeros((6, 6))
    B = np.zeros((6, 3))
    # (1) β dV0/dt = −γ V0 + T1 − T0
    A[0, 0], A[0, 1], B[0, 0] = -gamma / beta, 1.0 / beta, -1.0 / beta
    # (2) τ1 dT1/dt = −T1 + T0 + a(V1 − V0) + (a/τ1) X + a U
    A[1, 1], A[1, 2], A[1, 0] = -1.0 / tau1, a / tau1, -a / tau1
    A[1, 5] = xt * a / tau1**2
    B[1, 0], B[1, 2] = 1.0 / tau1, a / tau1
    # (3) β dV1/dt = −γ V1 + T2 − T1
    A[2, 2], A[2, 3], A[2, 1] = -gamma / beta, 1.0 / beta, -1.0 / beta
    # (4) τ2 dT2/dt = −T2 + T1 + a(V2 − V1) + a(1/τ2 − 1/τ1) X + a U
    A[3, 3], A[3, 1], A[3, 4], A[3, 2] = -1.0 / tau2, 1.0 / tau2, a / tau2, -a / tau2
    A[3, 5] = xt * a * (1.0 / tau2 - 1.0 / tau1) / tau2
    B[3, 2] = a / tau2
    # (5) β dV2/dt = −γ V2 + T3 − T2
    A[4, 4], A[4, 3], B[4, 1] = -gamma / beta, -1.0 / beta, 1.0 / beta
    # (6) dX/dt = U
    B[5, 2] = 1.0
    C = np.zeros((3, 6))
    C[0, 1] = C[1, 3] = C[2, 5] = 1.0
    return A, B, C, np.zeros((3, 3))


def active_state_space(section: DancerSection, *, x_terms: bool = True) -> control.StateSpace:
    """The active dancer subsystem, eqs (1)–(6), as a named ``control.StateSpace``.

    Parameters
    ----------
    section : DancerSection
        Web, rollers (γ = B_f/R² is kept), spans and speed.
    x_terms : bool
        ``True``: the paper's model as published. ``False``: without the X terms of (2) and (4).

    Returns
    -------
    control.StateSpace
        States V0, T1, V1, T2, V2, X; inputs T0, T3 (N), U (m/s); outputs T1, T2 (N), X (m).

    Examples
    --------
    >>> from webtension.model.presets import osu_section
    >>> sys = active_state_space(osu_section(), x_terms=False)
    >>> sys.input_labels, sys.output_labels
    (['T0', 'T3', 'U'], ['T1', 'T2', 'X'])
    """
    A, B, C, D = active_matrices(section, x_terms=x_terms)
    return control.StateSpace(A, B, C, D, states=list(ACTIVE_STATES), inputs=list(ACTIVE_INPUTS),
                              outputs=list(ACTIVE_OUTPUTS),
                              name="active_dancer" if x_terms else "active_dancer_physical")


def active_g_functions(section: DancerSection, *, x_terms: bool = True
                       ) -> dict[str, control.TransferFunction]:
    """G1–G6 of (A.1), with bearing friction γ kept: T1 = G1 T0 + G2 T2 + G3 X (7), T2 = G4 T1
    + G5 T3 + G6 X (8).

    With ``x_terms=False``, λ1 and δ are zero in G3 and G6 (only the a·U = a·sX terms remain).

    Parameters
    ----------
    section : DancerSection
        The dancer section (web, rollers, spans, speed).
    x_terms : bool
        Keep the paper's X terms of (2) and (4) (default) or drop them (first-principles model).

    Examples
    --------
    >>> from webtension.model.presets import osu_section
    >>> g = active_g_functions(osu_section())
    >>> g["G3"].input_labels, g["G3"].output_labels
    (['X'], ['T1'])
    >>> round(float(np.real(g["G1"](0))), 6)  # γ = 0: G1(0) = a / 2a
    0.5
    """
    p = a1_polynomials(section, x_terms)
    a = section.a
    spec = {
        "G1": (p.c, p.d1, "T0", "T1"),
        "G2": (poly_of(a), p.d1, "T2", "T1"),
        "G3": (p.n3, p.d1, "X", "T1"),
        "G4": (p.c, p.d2, "T1", "T2"),
        "G5": (poly_of(a), p.d2, "T3", "T2"),
        "G6": (p.n6, p.d2, "X", "T2"),
    }
    return {name: control.TransferFunction(num, den, inputs=inp, outputs=out, name=name)
            for name, (num, den, inp, out) in spec.items()}


@dataclass(frozen=True)
class ActivePolynomials:
    """The polynomials of eq (9): T2 = D_ad/C_ad · U + A_ad/C_ad · T0 + B_ad/C_ad · T3.

    Coefficients highest power of s first. A_ad, B_ad, C_ad are dimensionless (normalized as in
    the paper, C_ad(0) = 3); D_ad is in N·s/m (kg/s), so D_ad/C_ad is N per m/s.

    Parameters
    ----------
    A_ad, B_ad, C_ad : ndarray
        Eqs (10), (11), (12).
    D_ad : ndarray
        Eq (13), or its first-principles counterpart.
    """

    A_ad: Poly
    B_ad: Poly
    C_ad: Poly
    D_ad: Poly

    def zeros(self) -> NDArray[np.complex128]:
        """Roots of D_ad (rad/s): the zeros of the transfer function from U to T2."""
        return np.asarray(np.roots(self.D_ad), dtype=complex)


def active_io_polynomials(section: DancerSection, *, x_terms: bool = True) -> ActivePolynomials:
    """The input/output model (9) with the polynomials (10)–(13) (bearing friction neglected).

    The closed forms assume γ = 0, as the paper does; the section's bearing friction is
    ignored here (use :func:`active_transfer_functions`, which keeps γ).

    Parameters
    ----------
    section : DancerSection
        Web, rollers, spans and speed.
    x_terms : bool
        ``True`` gives (13) as published: D_ad = β[ητ1 s³ + η(1 + τ1/τ2) s² + (3 + η/τ2) s
        + (2/τ2 − 1/τ1)]. ``False`` gives the first-principles D = β s (ητ1 s² + 2η s + 3);
        A_ad, B_ad, C_ad do not depend on the X terms.

    Examples
    --------
    >>> from webtension.model.presets import osu_section
    >>> section = osu_section()
    >>> p = active_io_polynomials(section)
    >>> float(p.C_ad[-1]), float(p.A_ad[-1]), float(p.B_ad[-1])
    (3.0, 1.0, 2.0)
    >>> bool(p.D_ad[-1] > 0)  # L2 = 1.0 m < 2 L1 = 2.4 m: no right-half-plane zero
    True
    """
    beta, eta = section.beta, section.eta
    tau1, tau2 = section.tau1, section.tau2
    A_ad = poly_mul(poly_of(eta, 1.0), poly_of(eta, 1.0))
    B_ad = poly_add(poly_mul(poly_of(eta, 0.0), poly_of(tau1, 1.0)), poly_of(2.0))
    C_ad = poly_of(eta**2 * tau1 * tau2, eta**2 * (tau1 + tau2), eta * (eta + 2 * tau1 + 2 * tau2),
                 3 * eta, 3.0)
    if x_terms:
        D_ad = poly_scale(poly_of(eta * tau1, eta * (1 + tau1 / tau2), 3 + eta / tau2,
                            2 / tau2 - 1 / tau1), beta)
    else:
        D_ad = poly_scale(poly_of(eta * tau1, 2 * eta, 3.0, 0.0), beta)
    return ActivePolynomials(A_ad=A_ad, B_ad=B_ad, C_ad=C_ad, D_ad=D_ad)


def active_transfer_polynomials(section: DancerSection, *, x_terms: bool = True
                                ) -> dict[str, tuple[Poly, Poly]]:
    """(numerator, denominator) of U→T2, T0→T2, T3→T2, with bearing friction γ kept.

    From (7), (8) and (A.1) with X = U/s:
    T2 · [d1 d2 − a(βs+γ+a)] = (βs+γ+a)² T0 + a d1 T3 + (βs+γ)[(βs+γ+a)(s+λ1) + d1(s+δ)] a X,
    with d_i = (βs+γ)(τ_i s+1) + 2a. Everything is divided by a² so that for γ = 0 the result is
    exactly (9)–(13) (and U→T2 loses its factor s; so does the model without X terms, for
    any γ). With γ > 0 and the X terms, U→T2 keeps a pole at s = 0.

    Parameters
    ----------
    section : DancerSection
        The dancer section (web, rollers, spans, speed).
    x_terms : bool
        Keep the paper's X terms of (2) and (4) (default) or drop them (first-principles model).

    Examples
    --------
    >>> from webtension.model.presets import osu_section
    >>> section = osu_section()
    >>> num, den = active_transfer_polynomials(section)["U_to_T2"]
    >>> p = active_io_polynomials(section)
    >>> bool(np.allclose(num, p.D_ad) and np.allclose(den, p.C_ad))
    True
    """
    p = a1_polynomials(section, x_terms)
    a = section.a
    den = poly_scale(poly_add(poly_mul(p.d1, p.d2), poly_scale(p.c, -a)), 1.0 / a**2)
    t0 = poly_scale(poly_mul(p.c, p.c), 1.0 / a**2)
    t3 = poly_scale(p.d1, 1.0 / a)
    # a X (βs+γ)[...] / a² with X = U / s
    u_num = poly_scale(poly_add(poly_mul(p.c, p.n3), poly_mul(p.d1, p.n6)), 1.0 / a**2)
    if section.gamma == 0.0 or not x_terms:
        # With γ = 0, n3 and n6 carry the factor βs; without the X terms they carry (s + 0).
        # Either way the numerator's constant term is exactly zero: cancel s against X = U/s.
        u_num = np.asarray(u_num[:-1], dtype=float)
        u_den = den
    else:
        u_den = poly_mul(den, poly_of(1.0, 0.0))
    return {"U_to_T2": (u_num, u_den), "T0_to_T2": (t0, den), "T3_to_T2": (t3, den)}


def active_transfer_functions(section: DancerSection, *, x_terms: bool = True
                              ) -> dict[str, control.TransferFunction]:
    """The transfer functions of eq (9) to T2 as named ``control.TransferFunction`` objects.

    Keys ``"U_to_T2"`` (N per m/s), ``"T0_to_T2"`` and ``"T3_to_T2"`` (N/N). For γ = 0 these are
    D_ad/C_ad, A_ad/C_ad and B_ad/C_ad exactly; for γ > 0 they keep the bearing friction (see
    :func:`active_transfer_polynomials`).

    Parameters
    ----------
    section : DancerSection
        The dancer section (web, rollers, spans, speed).
    x_terms : bool
        Keep the paper's X terms of (2) and (4) (default) or drop them (first-principles model).

    Examples
    --------
    >>> from webtension.model.presets import osu_section
    >>> tf = active_transfer_functions(osu_section())["T0_to_T2"]
    >>> tf.input_labels, tf.output_labels
    (['T0'], ['T2'])
    >>> round(float(np.real(tf(0))), 6)  # A_ad(0)/C_ad(0) = 1/3 (and B_ad(0)/C_ad(0) = 2/3)
    0.333333
    """
    polys = active_transfer_polynomials(section, x_terms=x_terms)
    inputs = {"U_to_T2": "U", "T0_to_T2": "T0", "T3_to_T2": "T3"}
    return {key: control.TransferFunction(num, den, inputs=inputs[key], outputs="T2", name=key)
            for key, (num, den) in polys.items()}
