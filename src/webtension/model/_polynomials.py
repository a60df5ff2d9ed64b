"""Polynomial helpers and the (A.1) numerators shared by the active and passive models.

Private to :mod:`webtension.model`: :mod:`webtension.model.paper_active` and
:mod:`webtension.model.paper_passive` both build on it. Polynomials are numpy arrays of
coefficients, highest power of s first (``numpy.polyval``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from webtension.model.params import DancerSection

Poly = NDArray[np.float64]


def poly_of(*coefficients: float) -> Poly:
    return np.asarray(coefficients, dtype=float)


def poly_mul(*polys: Poly) -> Poly:
    result = poly_of(1.0)
    for p in polys:
        result = np.asarray(np.polymul(result, p), dtype=np.float64)
    return result


def poly_add(*polys: Poly) -> Poly:
    result = poly_of(0.0)
    for p in polys:
        result = np.asarray(np.polyadd(result, p), dtype=np.float64)
    return result


def poly_scale(p: Poly, factor: float) -> Poly:
    return np.asarray(p * factor, dtype=float)


@dataclass(frozen=True)
class ANumerators:
    """Polynomials of (A.1): βs+γ, the denominators d1, d2, the G3 and G6 numerators."""

    roller: Poly  # βs + γ
    c: Poly  # βs + γ + a
    d1: Poly  # (βs+γ)(τ1 s+1) + 2a
    d2: Poly  # (βs+γ)(τ2 s+1) + 2a
    n3: Poly  # a(βs+γ)(s+λ1)
    n6: Poly  # a(βs+γ)(s+δ)


def a1_polynomials(section: DancerSection, x_terms: bool, gamma: float | None = None
                    ) -> ANumerators:
    beta = section.beta
    g = section.gamma if gamma is None else gamma
    a, tau1, tau2 = section.a, section.tau1, section.tau2
    lam1 = section.lambda1 if x_terms else 0.0
    delta = section.delta if x_terms else 0.0
    roller = poly_of(beta, g)
    return ANumerators(
        roller=roller,
        c=poly_of(beta, g + a),
        d1=poly_add(poly_mul(roller, poly_of(tau1, 1.0)), poly_of(2.0 * a)),
        d2=poly_add(poly_mul(roller, poly_of(tau2, 1.0)), poly_of(2.0 * a)),
        n3=poly_scale(poly_mul(roller, poly_of(1.0, lam1)), a),
        n6=poly_scale(poly_mul(roller, poly_of(1.0, delta)), a),
    )
