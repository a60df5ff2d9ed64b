"""The paper's passive dancer subsystem: eqs (14)–(18), (A.2), (A.3).

The dancer roller of :mod:`webtension.model.paper_active` is no longer driven: it moves under
the two span tensions, its spring k and damper b (eq 14, with the restoring minus sign)::

    M d²X/dt² + b dX/dt + k X = −(T1 + T2) + F

F is an external force on the dancer (zero for a passive dancer; kept as an input so that the
force path can be analysed). States V0, T1, V1, T2, V2, X, U (U = dX/dt); inputs T0, T3, F;
outputs T1, T2, X. ``x_terms`` has the same meaning as for the active dancer.

With Q(s) = s² + (b/M)s + k/M, β̄ = β/M and γ = 0 (the paper)::

    T1 = H1 T0 + H2 T2,  T2 = H3 T1 + H4 T3                       (16), (17)
    T2 = A_pd/C_pd · T0 + B_pd/C_pd · T3                          (18)

A_pd, B_pd are of order 6 and C_pd of order 8; all three share the factor Q, and the reduced
forms (order 4, 4, 6) are what :func:`passive_transfer_functions` returns.

Examples
--------
>>> from webtension.model.presets import osu_section
>>> sys = passive_state_space(osu_section())
>>> sys.state_labels
['V0', 'T1', 'V1', 'T2', 'V2', 'X', 'U']
>>> p = passive_io_polynomials(osu_section())
>>> len(p.A_pd) - 1, len(p.B_pd) - 1, len(p.C_pd) - 1
(6, 6, 8)
>>> r = passive_io_polynomials(osu_section(), reduced=True)
>>> len(r.A_pd) - 1, len(r.B_pd) - 1, len(r.C_pd) - 1
(4, 4, 6)
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np
from numpy.typing import NDArray

from webtension.errors import ParameterError
from webtension.model._polynomials import (
    Poly,
    a1_polynomials,
    poly_add,
    poly_mul,
    poly_of,
    poly_scale,
)
from webtension.model.paper_active import active_matrices
from webtension.model.params import DancerSection, PassiveDancer

__all__ = [
    "PASSIVE_STATES",
    "PASSIVE_INPUTS",
    "PASSIVE_OUTPUTS",
    "PassivePolynomials",
    "require_dancer",
    "passive_matrices",
    "passive_state_space",
    "passive_h_functions",
    "passive_io_polynomials",
    "passive_transfer_polynomials",
    "passive_transfer_functions",
]

#: State names of :func:`passive_state_space`, in order.
PASSIVE_STATES: tuple[str, ...] = ("V0", "T1", "V1", "T2", "V2", "X", "U")
#: Input names of :func:`passive_state_space`, in order.
PASSIVE_INPUTS: tuple[str, ...] = ("T0", "T3", "F")
#: Output names of :func:`passive_state_space`, in order.
PASSIVE_OUTPUTS: tuple[str, ...] = ("T1", "T2", "X")



def require_dancer(section: DancerSection) -> PassiveDancer:
    """The section's passive dancer, or a :class:`ParameterError` when it has none.

    Parameters
    ----------
    section : DancerSection
        The dancer section (web, rollers, spans, speed).

    Examples
    --------
    >>> from webtension.model.presets import fife_section
    >>> try:
    ...     require_dancer(fife_section())
    ... except ParameterError as exc:
    ...     print(exc.field)
    dancer
    """
    if section.dancer is None:
        raise ParameterError("dancer", None, "a PassiveDancer(mass, spring, damping) on the "
                             "section for a passive dancer model")
    return section.dancer


def passive_matrices(section: DancerSection, *, x_terms: bool = True
                     ) -> tuple[NDArray[np.float64], NDArray[np.float64],
                                NDArray[np.float64], NDArray[np.float64]]:
    """A, B, C, D of eqs (1)–(6) with (14): U becomes the state dX/dt, F a force input.

    Parameters
    ----------
    section : DancerSection
        The dancer section (web, rollers, spans, speed, with its passive dancer).
    x_terms : bool
        Keep the paper's X terms of (2) and (4) (default) or drop them (first-principles model).

    Examples
    --------
    >>> from webtension.model.presets import osu_section
    >>> A, B, C, D = passive_matrices(osu_section())
    >>> A.shape, B.shape, C.shape
    ((7, 7), (7, 3), (3, 7))
    >>> float(A[6, 1]), float(A[6, 5])  # -1/M on T1, -k/M on X
    (-0.333..., -133.3...)
    """
    dancer = require_dancer(section)
    Aa, Ba, Ca, _ = active_matrices(section, x_terms=x_terms)
    A = np.zeros((7, 7))
    B = np.zeros((7, 3))
    A[:6, :6] = Aa
    A[:6, 6] = Ba[:, 2]  # the former input U is now the dancer velocity state
    B[:6, :2] = Ba[:, :2]
    M = dancer.mass
    # (14): M dU/dt = −b U − k X − (T1 + T2) + F
    A[6, 1] = A[6, 3] = -1.0 / M
    A[6, 5] = -dancer.spring / M
    A[6, 6] = -dancer.damping / M
    B[6, 2] = 1.0 / M
    C = np.zeros((3, 7))
    C[:, :6] = Ca
    return A, B, C, np.zeros((3, 3))


def passive_state_space(section: DancerSection, *, x_terms: bool = True) -> control.StateSpace:
    """The passive dancer subsystem, eqs (1)–(6) and (14), as a named ``control.StateSpace``.

    Parameters
    ----------
    section : DancerSection
        Must have ``dancer`` (M, k, b). Bearing friction γ is kept.
    x_terms : bool
        Keep the paper's X terms of (2) and (4) (default) or drop them.

    Returns
    -------
    control.StateSpace
        States V0, T1, V1, T2, V2, X, U; inputs T0, T3 (N), F (N); outputs T1, T2 (N), X (m).

    Examples
    --------
    >>> from webtension.model.presets import osu_section
    >>> sys = passive_state_space(osu_section())
    >>> sys.input_labels, sys.output_labels
    (['T0', 'T3', 'F'], ['T1', 'T2', 'X'])
    >>> len(sys.poles())
    7
    """
    A, B, C, D = passive_matrices(section, x_terms=x_terms)
    return control.StateSpace(A, B, C, D, states=list(PASSIVE_STATES),
                              inputs=list(PASSIVE_INPUTS), outputs=list(PASSIVE_OUTPUTS),
                              name="passive_dancer" if x_terms else "passive_dancer_physical")


@dataclass(frozen=True)
class _Passive:
    c: Poly   # βs + γ + a
    a: Poly   # a (constant)
    P: Poly   # M s² + b s + k
    E1: Poly  # d1 P + n3
    E2: Poly  # d2 P + n6
    n3: Poly
    n6: Poly
    d1: Poly
    d2: Poly


def _passive(section: DancerSection, x_terms: bool, gamma: float | None) -> _Passive:
    dancer = require_dancer(section)
    p = a1_polynomials(section, x_terms, gamma)
    P = poly_of(dancer.mass, dancer.damping, dancer.spring)
    return _Passive(c=p.c, a=poly_of(section.a), P=P, E1=poly_add(poly_mul(p.d1, P), p.n3),
                    E2=poly_add(poly_mul(p.d2, P), p.n6), n3=p.n3, n6=p.n6, d1=p.d1, d2=p.d2)


def passive_h_functions(section: DancerSection, *, x_terms: bool = True
                        ) -> dict[str, control.TransferFunction]:
    """H1–H4 of (16), (17), (A.2), with bearing friction γ kept.

    With P = Ms² + bs + k and the polynomials of (A.1):
    H1 = (βs+γ+a)P / (d1P + n3), H2 = (aP − n3)/(d1P + n3),
    H3 = ((βs+γ+a)P − n6)/(d2P + n6), H4 = aP/(d2P + n6); divided by aM, so that for γ = 0
    they are the paper's (ηs+1)Q/D1, (Q − β̄s(s+λ1))/D1, ((ηs+1)Q − β̄s(s+δ))/D2, Q/D2.

    Parameters
    ----------
    section : DancerSection
        The dancer section (web, rollers, spans, speed, with its passive dancer).
    x_terms : bool
        Keep the paper's X terms of (2) and (4) (default) or drop them (first-principles model).

    Examples
    --------
    >>> from webtension.model.presets import osu_section
    >>> h = passive_h_functions(osu_section())
    >>> h["H3"].input_labels, h["H3"].output_labels
    (['T1'], ['T2'])
    """
    q = _passive(section, x_terms, None)
    scale = 1.0 / (section.a * require_dancer(section).mass)
    spec = {
        "H1": (poly_mul(q.c, q.P), q.E1, "T0", "T1"),
        "H2": (poly_add(poly_mul(q.a, q.P), -q.n3), q.E1, "T2", "T1"),
        "H3": (poly_add(poly_mul(q.c, q.P), -q.n6), q.E2, "T1", "T2"),
        "H4": (poly_mul(q.a, q.P), q.E2, "T3", "T2"),
    }
    return {name: control.TransferFunction(poly_scale(num, scale), poly_scale(den, scale),
                                           inputs=inp, outputs=out, name=name)
            for name, (num, den, inp, out) in spec.items()}


@dataclass(frozen=True)
class PassivePolynomials:
    """The polynomials of eq (18): T2 = A_pd/C_pd · T0 + B_pd/C_pd · T3 (highest power first).

    Parameters
    ----------
    A_pd, B_pd, C_pd : ndarray
        Numerators of T0→T2 and T3→T2, and their common denominator.
    reduced : bool
        Whether the common factor Q(s) = s² + (b/M)s + k/M was divided out.
    """

    A_pd: Poly
    B_pd: Poly
    C_pd: Poly
    reduced: bool = False

    def poles(self) -> NDArray[np.complex128]:
        """Roots of C_pd, rad/s."""
        return np.asarray(np.roots(self.C_pd), dtype=complex)


def _passive_polynomials(section: DancerSection, x_terms: bool, reduced: bool,
                         gamma: float | None) -> PassivePolynomials:
    q = _passive(section, x_terms, gamma)
    a, M = section.a, require_dancer(section).mass
    h3_num = poly_add(poly_mul(q.c, q.P), -q.n6)  # (βs+γ+a)P − n6
    if not reduced:
        scale = 1.0 / (a * M) ** 2
        A_pd = poly_mul(h3_num, q.c, q.P)
        B_pd = poly_mul(q.a, q.P, q.E1)
        C_pd = poly_add(poly_mul(q.E1, q.E2),
                        -poly_mul(h3_num, poly_add(poly_mul(q.a, q.P), -q.n3)))
    else:
        # C_pd / P = (d1 d2 − a(βs+γ+a)) P + (d1 + a) n6 + (d2 + βs+γ+a) n3: no division needed.
        scale = 1.0 / (a**2 * M)
        A_pd = poly_mul(h3_num, q.c)
        B_pd = poly_mul(q.a, q.E1)
        C_pd = poly_add(poly_mul(poly_add(poly_mul(q.d1, q.d2), -poly_mul(q.a, q.c)), q.P),
                    poly_mul(poly_add(q.d1, q.a), q.n6), poly_mul(poly_add(q.d2, q.c), q.n3))
    return PassivePolynomials(A_pd=poly_scale(A_pd, scale), B_pd=poly_scale(B_pd, scale),
                              C_pd=poly_scale(C_pd, scale), reduced=reduced)


def passive_io_polynomials(section: DancerSection, *, x_terms: bool = True,
                           reduced: bool = False) -> PassivePolynomials:
    """A_pd, B_pd, C_pd of (18) and (A.3), bearing friction neglected as in the paper.

    Parameters
    ----------
    section : DancerSection
        Must have ``dancer``. Its bearing friction is ignored (γ = 0, as in the paper).
    x_terms : bool
        The paper's model (default) or the model without the X terms.
    reduced : bool
        ``False``: the printed orders 6, 6, 8. ``True``: with the common factor Q divided out
        (orders 4, 4, 6); both give the same transfer functions.

    Examples
    --------
    >>> from webtension.model.presets import osu_section
    >>> s = osu_section()
    >>> full, red = passive_io_polynomials(s), passive_io_polynomials(s, reduced=True)
    >>> bool(np.isclose(full.A_pd[-1] / full.C_pd[-1], red.A_pd[-1] / red.C_pd[-1]))
    True
    """
    return _passive_polynomials(section, x_terms, reduced, 0.0)


def passive_transfer_polynomials(section: DancerSection, *, x_terms: bool = True
                                 ) -> dict[str, tuple[Poly, Poly]]:
    """Reduced (numerator, denominator) of T0→T2 and T3→T2, bearing friction γ kept.

    Parameters
    ----------
    section : DancerSection
        The dancer section (web, rollers, spans, speed, with its passive dancer).
    x_terms : bool
        Keep the paper's X terms of (2) and (4) (default) or drop them (first-principles model).

    Examples
    --------
    >>> from webtension.model.presets import osu_section
    >>> sorted(passive_transfer_polynomials(osu_section()))
    ['T0_to_T2', 'T3_to_T2']
    """
    p = _passive_polynomials(section, x_terms, True, None)
    return {"T0_to_T2": (p.A_pd, p.C_pd), "T3_to_T2": (p.B_pd, p.C_pd)}


def passive_transfer_functions(section: DancerSection, *, x_terms: bool = True
                               ) -> dict[str, control.TransferFunction]:
    """Eq (18) as named transfer functions ``"T0_to_T2"`` and ``"T3_to_T2"`` (N/N), reduced form.

    Bearing friction γ of the section is kept (γ = 0 gives the paper's (18) exactly).

    Parameters
    ----------
    section : DancerSection
        The dancer section (web, rollers, spans, speed, with its passive dancer).
    x_terms : bool
        Keep the paper's X terms of (2) and (4) (default) or drop them (first-principles model).

    Examples
    --------
    >>> from webtension.model.presets import osu_section
    >>> tf = passive_transfer_functions(osu_section())["T0_to_T2"]
    >>> tf.input_labels, tf.output_labels
    (['T0'], ['T2'])
    """
    inputs = {"T0_to_T2": "T0", "T3_to_T2": "T3"}
    return {key: control.TransferFunction(num, den, inputs=inputs[key], outputs="T2", name=key)
            for key, (num, den) in passive_transfer_polynomials(section, x_terms=x_terms).items()}
