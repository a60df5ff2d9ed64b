"""Splices and roll changes: a web-property step at the unwind that travels with the web.

A splice at time ``t_s`` starts a new web (thickness, modulus, width, density) at the unwind.
Its front is tracked by one state, ``S``: the unstretched length of new web paid out since
``t_s`` (``dS/dt = q_unwind``, the unwind's mass flow). Transport is first in, first out and
every span's content in unstretched length is ``m_i = L_i / (1 + e_i)``, so the new web inside
span ``i`` is, exactly,

    n_i = clip(S - (m_0 + ... + m_{i-1}), 0, m_i)

(the new web that has left a full span is what entered it minus what it holds). The span's
tension is uniform (a massless free span), so its two webs are springs in series: with
``phi = n_i / m_i`` the fraction of new web, ``e_i`` the span's mean strain,

    L_i = m_i (1 + T (phi / EA_new + (1 - phi) / EA_old)),   T = EA_eff e_i,
    1 / EA_eff = phi / EA_new + (1 - phi) / EA_old

(derivation in ``docs/physics.md``, "Splices"; checked with sympy in
``tests/test_sim_splice.py``). The span state stays ``s = EA_old e`` (N), so a line without a
splice runs bit for bit as before; the span kernel multiplies ``s`` by
``f = EA_eff / EA_old = 1 / (1 + phi (EA_old / EA_new - 1))`` and lets the web leave the span
with the strain of the web at its exit (new once the span is full).

A *flying* splice also replaces the unwind roll at ``t_s``: the radius state jumps to the new
roll's radius and the roll's speed to the web speed times ``1 + speed_mismatch`` (the paster's
speed matching), the core radius and inertia become the new roll's; the tension pulse and the
speed transient that follow are the line's response (:func:`flying_splice_kernel`).

The whole-line table ``g`` carries the splice from :data:`G_BASE` on (``G_SPL_*`` below); the
kernels here are plain arithmetic in numba's subset, inlined into the physics and the loop.
"""

from __future__ import annotations

import math

from webtension._jit import inline_always
from webtension.core.types import FloatArray

__all__ = ["G_BASE", "G_SPLICE", "G_SPL_CORE_J", "G_SPL_CORE_R", "G_SPL_EPS_W",
           "G_SPL_INV_EA", "G_SPL_KR", "G_SPL_KW", "G_SPL_MISMATCH", "G_SPL_RADIUS",
           "G_SPL_RATIO", "G_SPL_RHOW", "G_SPL_STATE", "G_SPL_FLYING", "G_SPL_T", "G_SPL_THICK",
           "N_G_SPLICE", "arrival_kernel", "flying_splice_kernel", "series_factor"]

#: First slot of the splice in the whole-line table ``g`` (``physics.G_*`` come before it).
G_BASE = 7
G_SPLICE = G_BASE  #: 1 when the line has a splice
G_SPL_T = G_BASE + 1  #: time of the splice, s
G_SPL_STATE = G_BASE + 2  #: state index of S, the new web paid out (m, unstretched)
G_SPL_RATIO = G_BASE + 3  #: EA_old / EA_new - 1
G_SPL_INV_EA = G_BASE + 4  #: 1 / EA_new
G_SPL_EPS_W = G_BASE + 5  #: wound-in strain of the new web on the unwind
G_SPL_THICK = G_BASE + 6  #: thickness of the new web, m
G_SPL_RHOW = G_BASE + 7  #: density times width of the new web, kg/m^2
G_SPL_CORE_R = G_BASE + 8  #: core radius of the unwind roll after the splice, m
G_SPL_CORE_J = G_BASE + 9  #: core inertia of the unwind roll after the splice, kg m^2
G_SPL_FLYING = G_BASE + 10  #: 1 for a flying splice (the roll changes at the first step >= t_s)
G_SPL_RADIUS = G_BASE + 11  #: radius of the new roll of a flying splice, m
G_SPL_MISMATCH = G_BASE + 12  #: relative surface-speed mismatch of the new roll
G_SPL_KR = G_BASE + 13  #: state index of the unwind's radius
G_SPL_KW = G_BASE + 14  #: state index of the unwind's angular speed
#: Number of slots of ``g`` up to the splice's last one.
N_G_SPLICE = G_BASE + 15


@inline_always
def series_factor(new: float, m: float, ratio: float) -> float:
    """``EA_eff / EA_old`` of a span holding ``new`` of its ``m`` metres (unstretched) of new
    web: ``1 / (1 + phi ratio)``, ``phi = new / m``, ``ratio = EA_old / EA_new - 1``
    (springs in series; exactly 1 without new web).

    Parameters
    ----------
    new : float
        Unstretched length of new web in the span, m.
    m : float
        The span's unstretched content, m.
    ratio : float
        ``EA_old / EA_new - 1``.

    Returns
    -------
    float
        The factor ``f``: tension ``= f s`` for the span state ``s = EA_old e``.

    Examples
    --------
    >>> series_factor(0.0, 1.0, 1.0), series_factor(1.0, 1.0, -0.5)
    (1.0, 2.0)
    """
    return 1.0 / (1.0 + new / m * ratio)


@inline_always
def flying_splice_kernel(x: FloatArray, g: FloatArray) -> None:
    """The roll change of a flying splice, at its step: the unwind's radius becomes the new
    roll's, its angular speed the one that gives the old roll's surface speed times
    ``1 + speed_mismatch``."""
    kr = int(g[G_SPL_KR])
    kw = int(g[G_SPL_KW])
    r_new = g[G_SPL_RADIUS]
    x[kw] = x[kw] * x[kr] * (1.0 + g[G_SPL_MISMATCH]) / r_new
    x[kr] = r_new


@inline_always
def arrival_kernel(t: float, x: FloatArray, aux: FloatArray, n_sp: int, n_el: int,
                   g: FloatArray, inv_ea: float, first_event: FloatArray, o: int) -> None:
    """The first time the splice's front is inside each span into ``first_event[o + i]``:
    when ``S`` passes the unstretched content of the spans before it (``aux``: the outputs at
    ``(t, x)``, whose span lengths it reads; ``inv_ea`` is ``1 / EA_old``)."""
    paid = x[int(g[G_SPL_STATE])]
    if paid <= 0.0:
        return
    before = 0.0
    o_len = n_sp + n_el
    for i in range(n_sp):
        if paid <= before:
            return
        if math.isnan(first_event[o + i]):
            first_event[o + i] = t
        before += aux[o_len + i] / (1.0 + x[i] * inv_ea)
