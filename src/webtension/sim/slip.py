"""Roller slip: the web slides on a roller when the capstan limit is reached.

A roller of wrap angle θ and friction coefficient μ can hold the web only while
``T_high / T_low <= kappa = exp(mu_eff θ)`` (the capstan, or Euler-Eytelwein, equation). The
free web is massless, so while it slides the two tensions stay on that limit and the web's
mass flow over the roller, ``q_w``, is what keeps them there: the span entering the roller
loses web at ``q_w`` and the span leaving it gains ``q_w``. Both spans' elastic tensions are
linear in ``q_w`` (``ds_in/dt = a_in + b_in q_w``, ``ds_out/dt = a_out - b_out q_w``, the
exact mass balances of ``docs/physics.md``), so ``d/dt (s_high - kappa s_low) = 0`` gives
``q_w`` in closed form (:func:`slip_pass_kernel`). The roller itself still feels
``R (t_out - t_in)``: a massless web passes the tension difference to it whether it slides
or not. The roller's surface speed and the web's then differ by the slip velocity, which the
state ``<roller>.slip_m`` integrates.

Mode, at every evaluation, from the state (continuous, so the Runge-Kutta stages need no
held mode): the web slides in direction ``d`` (+1: faster than the roller, ``T_out`` the high
side) when the tension ratio is at or beyond ``kappa`` and the constrained ``q_w`` is on that
side of the roller's own flow ``q_r = v_r / (1 + e_in)``; otherwise it sticks
(``q_w = q_r``, the no-slip model exactly). At the switch both give ``q_w = q_r``.

Optional air film (``roughness`` given): the air entrained between web and roller lifts the
web by ``h = 0.643 R (12 eta_air v / (T / W))^(2/3)`` (the foil-bearing film thickness of
Knox and Sweeney), and contact, with it the friction, is lost linearly up to ``h = 3 sigma``
(``sigma`` the combined roughness): ``mu_eff = mu max(0, 1 - h / (3 sigma))``.

A ratio beyond the limit (the operating point of a draw the roller cannot hold, or the one
step a switch from sticking to sliding takes) is relieved after the step by
:func:`slip_relief_kernel`: the web slides over the roller until the two spans are on the
limit, their total web (unstretched) conserved, an exact solution of a quadratic
(:func:`high_side_content`); a massless web does this at once.

Assumptions: the constraint holds the elastic tensions (the web's viscous part is left out of
the limit); the slip rollers are round idlers or driven rollers, not next to one another (so
the spans around one have non-slipping far ends), whose two spans have fixed lengths (no
dancer or out-of-round roller at their ends), in a line without a splice.
"""

from __future__ import annotations

import math

import numpy as np

from webtension._jit import inline_always
from webtension.core.types import FloatArray
from webtension.sim import splice

__all__ = ["G_SLIP", "IE_SLIP", "N_G_SLIP", "N_IE_SLIP", "N_PE_SLIP", "PE_BASE", "PE_SLIP_AIR",
           "PE_SLIP_MU", "PE_SLIP_ROUGH", "PE_SLIP_WRAP", "capstan_ratio", "high_side_content",
           "slip_events_kernel", "slip_pass_kernel", "slip_relief_kernel"]

#: Integer column of a roller: state index of its slip distance, or -1 (no slip modelled).
IE_SLIP = 21
N_IE_SLIP = IE_SLIP + 1
#: First float column of the slip (``physics.PE_*`` come before it).
PE_BASE = 74
PE_SLIP_MU = PE_BASE  #: friction coefficient mu between web and roller
PE_SLIP_WRAP = PE_BASE + 1  #: wrap angle, rad
PE_SLIP_ROUGH = PE_BASE + 2  #: combined roughness sigma (m), 0: no air film
PE_SLIP_AIR = PE_BASE + 3  #: 12 eta_air W (N s/m): the air film's speed coefficient
N_PE_SLIP = PE_BASE + 4
#: Slot of ``g``: 1 when some roller may slip (after the splice's slots).
G_SLIP = splice.N_G_SPLICE
N_G_SLIP = G_SLIP + 1


@inline_always
def capstan_ratio(pe: np.ndarray, e: int, radius: float, speed: float,
                  tension: float) -> float:
    """``kappa = exp(mu_eff theta)`` of roller ``e`` at its web ``speed`` and mean ``tension``.

    Parameters
    ----------
    pe : ndarray
        Float element table.
    e : int
        The roller.
    radius : float
        Its radius, m.
    speed : float
        Its surface speed, m/s.
    tension : float
        Mean of the two tensions, N.

    Returns
    -------
    float
        The largest ratio of the high to the low tension the roller holds.

    Examples
    --------
    >>> table = np.zeros((1, N_PE_SLIP))
    >>> table[0, PE_SLIP_MU], table[0, PE_SLIP_WRAP] = 0.2, math.pi
    >>> round(capstan_ratio(table, 0, 0.05, 5.0, 50.0), 6) == round(math.exp(0.2 * math.pi), 6)
    True
    """
    mu = pe[e, PE_SLIP_MU]
    rough = pe[e, PE_SLIP_ROUGH]
    if rough > 0.0:
        if tension > 0.0:
            film = 0.643 * radius * (pe[e, PE_SLIP_AIR] * abs(speed) / tension) ** (2.0 / 3.0)
            mu *= max(0.0, 1.0 - film / (3.0 * rough))
        else:
            mu = 0.0
    return math.exp(mu * pe[e, PE_SLIP_WRAP])


@inline_always
def slip_pass_kernel(x: FloatArray, ie: np.ndarray, pe: np.ndarray, isp: np.ndarray,
                     ea: float, inv_ea: float, aux: FloatArray, work: FloatArray,
                     dx: FloatArray, ie_in: int, ie_out: int, is_dn: int, o_speed: int,
                     o_len: int, o_rate: int, o_fl: int, o_q: int) -> None:
    """The web's mass flow over every slip roller into ``work[o_q + e]`` and
    ``work[o_fl + e]`` (the flow leaving it), its slip velocity into ``dx`` (the ``slip_m``
    state), from the spans' lengths ``aux[o_len + i]`` and rates ``work[o_rate + i]``
    (after the geometry pass of ``physics.span_kernel``, before its strains). A roller
    that sticks gets ``work[o_q + e] = work[o_fl + e]``, its no-slip flow."""
    n_el = ie.shape[0]
    for e in range(n_el):
        k = ie[e, IE_SLIP]
        if k < 0:
            continue
        i_in = ie[e, ie_in]
        i_out = ie[e, ie_out]
        q_r = work[o_fl + e]
        q_w = q_r
        s_in = x[i_in]
        s_out = x[i_out]
        one_in = 1.0 + s_in * inv_ea
        one_out = 1.0 + s_out * inv_ea
        if s_in > 0.0 and s_out > 0.0:
            v_r = aux[o_speed + e]
            kappa = capstan_ratio(pe, e, work[e], v_r, 0.5 * (s_in + s_out))
            d = 0.0
            if s_out >= kappa * s_in:
                d = 1.0
            elif s_in >= kappa * s_out:
                d = -1.0
            if d != 0.0:
                # exact span balances, linear in q_w (span in loses it, span out gains it)
                up_in = i_in  # span in runs from element i_in (its upstream roller) to e
                len_in = aux[o_len + i_in]
                len_out = aux[o_len + i_out]
                a_in = ea * one_in * (work[o_rate + i_in] - one_in * work[o_fl + up_in]) / len_in
                b_in = ea * one_in * one_in / len_in
                v_dn = aux[o_speed + isp[i_out, is_dn]]
                a_out = ea * one_out * (work[o_rate + i_out] + v_dn) / len_out
                b_out = ea * one_out * one_out / len_out
                if d > 0.0:  # s_out = kappa s_in
                    q = (a_out - kappa * a_in) / (b_out + kappa * b_in)
                else:  # s_in = kappa s_out
                    q = (kappa * a_out - a_in) / (b_in + kappa * b_out)
                if (q - q_r) * d > 0.0:
                    q_w = q
        work[o_q + e] = q_w
        work[o_fl + e] = q_w
        # the slip velocity: the web's speed over the roller minus the roller's
        dx[k] = (q_w - q_r) * one_in


@inline_always
def slip_events_kernel(t: float, ie: np.ndarray, rates: FloatArray, first_event: FloatArray,
                       o: int) -> None:
    """The first time each slip roller slid into ``first_event[o + e]``: when its slip
    state's derivative summed over the step's stages (``rates``) is not zero."""
    for e in range(ie.shape[0]):
        k = ie[e, IE_SLIP]
        if k >= 0 and rates[k] != 0.0 and math.isnan(first_event[o + e]):
            first_event[o + e] = t


@inline_always
def high_side_content(l_hi: float, l_lo: float, total: float, kappa: float) -> float:
    """Unstretched web in the high-tension span once two spans of lengths ``l_hi`` and
    ``l_lo`` holding ``total`` of web between them are on the capstan limit
    ``s_hi = kappa s_lo`` (``s = EA (L / m - 1)``): the positive root of
    ``(kappa - 1) u^2 + ((1 - kappa) M + L_hi + kappa L_lo) u - L_hi M = 0``, in the form
    that stays exact as ``kappa -> 1``.

    Parameters
    ----------
    l_hi, l_lo : float
        Lengths of the high- and low-tension spans, m.
    total : float
        Their web, m (unstretched).
    kappa : float
        The capstan ratio, >= 1.

    Returns
    -------
    float
        The high side's web, m.

    Examples
    --------
    >>> u = high_side_content(1.0, 1.0, 1.99, 2.0)
    >>> round((1.0 / u - 1.0) / (1.0 / (1.99 - u) - 1.0), 9)
    2.0
    """
    b = (1.0 - kappa) * total + l_hi + kappa * l_lo
    root = math.sqrt(b * b + 4.0 * (kappa - 1.0) * l_hi * total)
    return 2.0 * l_hi * total / (b + root)


@inline_always
def slip_relief_kernel(x: FloatArray, ie: np.ndarray, pe: np.ndarray, psp: np.ndarray,
                       ea: float, inv_ea: float, ie_in: int, ie_out: int, ie_omega: int,
                       pe_r: int, ps_l: int) -> None:
    """After a step: the two spans of a slip roller whose tension ratio is beyond its
    capstan limit are put on it, the web sliding between them (their web conserved)."""
    for e in range(ie.shape[0]):
        if ie[e, IE_SLIP] < 0:
            continue
        i_in = ie[e, ie_in]
        i_out = ie[e, ie_out]
        s_in = x[i_in]
        s_out = x[i_out]
        if s_in <= 0.0 or s_out <= 0.0:
            continue
        radius = pe[e, pe_r]
        kappa = capstan_ratio(pe, e, radius, radius * x[ie[e, ie_omega]],
                              0.5 * (s_in + s_out))
        if s_out > kappa * s_in:
            hi, lo = i_out, i_in
        elif s_in > kappa * s_out:
            hi, lo = i_in, i_out
        else:
            continue
        l_hi = psp[hi, ps_l]
        l_lo = psp[lo, ps_l]
        total = l_hi / (1.0 + x[hi] * inv_ea) + l_lo / (1.0 + x[lo] * inv_ea)
        u = high_side_content(l_hi, l_lo, total, kappa)
        x[hi] = ea * (l_hi / u - 1.0)
        x[lo] = ea * (l_lo / (total - u) - 1.0)
