"""The paper's X terms as an option of the simulator's spans (``[line] x_terms = true``).

Dwivedula, Zhu & Pagilla's span equations (2) and (4) carry, beside the length-rate term
``a U``, a term in the dancer's displacement itself::

    τ1 dT1/dt = ... + (a/τ1) X + a U          (span entering the dancer)
    τ2 dT2/dt = ... + a (1/τ2 − 1/τ1) X + a U  (span leaving it)

with ``a = EA/v_r`` and ``τ_i = L_i/v_r``. A derivation from conservation of mass in a span
whose length is ``L + w x`` gives only the ``a U`` terms (docs/physics.md; ``../shared``'s
paper notes), and that is what the simulator integrates by default. With ``x_terms`` on, each
span at a dancer also gets the paper's term, in strain per second::

    de/dt += v_r w (x − x_op) / L_i²                    at the dancer's entry span
    de/dt += v_r w (x − x_op) (1/L_i − 1/L_in) / L_i    at its exit span (L_in: entry span)

``w`` the dancer's wrap factor (the span lengthens by ``w x``), ``x_op`` its position at the
operating point, ``v_r`` the line speed and the lengths the nominal ones, so the linearised
simulator has exactly the paper's ``A[1, 5] = a/τ1²`` and ``A[3, 5] = a (1/τ2 − 1/τ1)/τ2``
(tests/test_xterms.py). It exists to tell a modelling choice from a result: a verdict that
changes when the X terms are switched on is a model disagreement, not a refutation.

The coefficients live in the span table (``physics.PS_X_*``); without the option they are 0
and the kernel skips them.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from webtension.sim import physics as ph

__all__ = ["fill_x_terms"]


def fill_x_terms(ie: np.ndarray, pe: np.ndarray, isp: np.ndarray, psp: np.ndarray,
                 x0: Sequence[float], speed: float) -> None:
    """Write the X-term coefficients of every span at a dancer into ``psp``, in place.

    Parameters
    ----------
    ie, pe, isp : ndarray
        The compiled element and span tables (dancer states already assigned).
    psp : ndarray
        The span float table; its ``PS_X_*`` columns are set.
    x0 : sequence of float
        The operating point, by state index.
    speed : float
        The line speed v_r, m/s.
    """
    for i in range(isp.shape[0]):
        up, dn = int(isp[i, ph.IS_UP]), int(isp[i, ph.IS_DN])
        length = float(psp[i, ph.PS_L])
        if ie[dn, ph.IE_X] >= 0:  # the span enters a dancer: the paper's span 1
            psp[i, ph.PS_X_DN] = speed * pe[dn, ph.PE_WRAP] / length**2
            psp[i, ph.PS_X0_DN] = x0[int(ie[dn, ph.IE_X])]
        if ie[up, ph.IE_X] >= 0:  # the span leaves a dancer: the paper's span 2
            entry = int(ie[up, ph.IE_SPAN_IN])
            if entry < 0:
                continue
            l_in = float(psp[entry, ph.PS_L])
            psp[i, ph.PS_X_UP] = speed * pe[up, ph.PE_WRAP] * (1.0 / length - 1.0 / l_in) / length
            psp[i, ph.PS_X0_UP] = x0[int(ie[up, ph.IE_X])]
