"""The paper's simplified passive dancer: spans as springs, eqs (19)–(23).

The spans next to the dancer act as springs K1 = EA/L1 and K2 = EA/L2 (a visco-elastic web adds
a damper B_v); the air cylinder is a spring k and a damper b. With E = T1 + T2 the tension
variation on the dancer and W = d1 + d2 the disturbance entering the spans (eq 20)::

    E(s) = G_passive(s) W(s) + G_mass(s) M g
    G_passive = (Ms² + bs + k) / (Ms² + (b + B_v)s + k + K1 + K2)
    G_mass = (K1 + K2 + B_v s) / (Ms² + (b + B_v)s + k + K1 + K2)

r(ω) = |G_passive(jω)| is the attenuation ratio (22); small is good.

Examples
--------
>>> from webtension.model.presets import osu_section
>>> s = osu_section()
>>> round(low_frequency_ratio(s), 5)
0.007
>>> round(resonance_hz(s), 2)
21.97
>>> r = attenuation_ratio([0.01, 100.0], s)
>>> bool(r[0] < 0.01 and r[1] > 0.9)
True
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray

from webtension.errors import ParameterError
from webtension.model.paper_passive import require_dancer
from webtension.model.params import DancerSection

__all__ = [
    "GRAVITY",
    "span_stiffness",
    "web_damping",
    "g_passive",
    "g_mass",
    "inertia_compensated",
    "attenuation_ratio",
    "attenuation_ratio_of",
    "low_frequency_ratio",
    "resonance_hz",
    "equilibrium_tension_sum",
]

#: Standard gravity, m/s².
GRAVITY: float = 9.80665


def span_stiffness(section: DancerSection) -> float:
    """K1 + K2 = EA/L1 + EA/L2, N/m: the spans seen as springs on the dancer.

    Parameters
    ----------
    section : DancerSection
        The dancer section (web, rollers, spans, speed).

    Examples
    --------
    >>> from webtension.model.presets import osu_section
    >>> round(span_stiffness(osu_section()))
    56774
    """
    return section.K1 + section.K2


def web_damping(section: DancerSection) -> float:
    """B_v of the visco-elastic web on the dancer, N·s/m: η_v·A·(1/L1 + 1/L2).

    Zero for an elastic web (``Web.viscous_damping = 0``). A visco-elastic web needs its
    cross-section (width and thickness) to turn the material coefficient into a span damper.

    Parameters
    ----------
    section : DancerSection
        The dancer section (web, rollers, spans, speed).

    Examples
    --------
    >>> from webtension.model.presets import osu_section
    >>> web_damping(osu_section())
    0.0
    """
    web = section.web
    if web.viscous_damping == 0.0:
        return 0.0
    if web.area is None:
        raise ParameterError("viscous_damping", web.viscous_damping,
                             "0 unless the web's width and thickness are given")
    return web.viscous_damping * web.area * (1.0 / section.L1 + 1.0 / section.L2)


def _coefficients(section: DancerSection) -> tuple[float, float, float, float, float]:
    dancer = require_dancer(section)
    return (dancer.mass, dancer.damping, dancer.spring, span_stiffness(section),
            web_damping(section))


def g_passive(section: DancerSection) -> control.TransferFunction:
    """G_passive of eq (20): disturbance W (N) to dancer tension variation E = T1 + T2 (N).

    Parameters
    ----------
    section : DancerSection
        The dancer section (web, rollers, spans, speed, with its passive dancer).

    Examples
    --------
    >>> from webtension.model.presets import osu_section
    >>> g = g_passive(osu_section())
    >>> g.input_labels, g.output_labels
    (['W'], ['E'])
    >>> round(float(np.real(g(0))), 5) == round(low_frequency_ratio(osu_section()), 5)
    True
    """
    M, b, k, K, bv = _coefficients(section)
    return control.TransferFunction([M, b, k], [M, b + bv, k + K], inputs="W", outputs="E",
                                    name="G_passive")


def g_mass(section: DancerSection) -> control.TransferFunction:
    """G_mass of eq (20): the dancer weight M g (N) to E (N).

    Parameters
    ----------
    section : DancerSection
        The dancer section (web, rollers, spans, speed, with its passive dancer).

    Examples
    --------
    >>> from webtension.model.presets import osu_section
    >>> s = osu_section()
    >>> g = g_mass(s)
    >>> bool(np.isclose(float(np.real(g(0))) * s.dancer.mass * GRAVITY,
    ...                 equilibrium_tension_sum(s)))
    True
    """
    M, b, k, K, bv = _coefficients(section)
    num = [bv, K] if bv else [K]
    return control.TransferFunction(num, [M, b + bv, k + K], inputs="Mg", outputs="E",
                                    name="G_mass")


def inertia_compensated(section: DancerSection) -> control.TransferFunction:
    """Eq (23): G_passive of an inertia-compensated dancer (k, b → 0): Ms²/(Ms² + K1 + K2).

    Undamped: it rings at √((K1 + K2)/M) after any disturbance. The section's k and b are
    ignored (that is the point of the limit); its web damping is ignored too, as in the paper.

    Parameters
    ----------
    section : DancerSection
        The dancer section (web, rollers, spans, speed, with its passive dancer).

    Examples
    --------
    >>> from webtension.model.presets import osu_section
    >>> g = inertia_compensated(osu_section())
    >>> [round(float(c), 1) for c in np.ravel(g.den[0][0])]
    [3.0, 0.0, 56774.1]
    """
    M, _, _, K, _ = _coefficients(section)
    return control.TransferFunction([M, 0.0, 0.0], [M, 0.0, K], inputs="W", outputs="E",
                                    name="G_inertia_compensated")


def attenuation_ratio_of(freq_hz: ArrayLike, *, mass: ArrayLike, spring: ArrayLike,
                         damping: ArrayLike, stiffness: ArrayLike, web_damping: ArrayLike = 0.0
                         ) -> NDArray[np.float64]:
    """r(ω) of eq (22) for arrays of parameters (numpy broadcasting), frequencies in Hz.

    Parameters
    ----------
    freq_hz : array_like
        Frequencies, Hz.
    mass, spring, damping : array_like
        Dancer M (kg), k (N/m), b (N·s/m).
    stiffness : array_like
        K1 + K2, N/m.
    web_damping : array_like
        B_v, N·s/m (default 0).

    Examples
    --------
    >>> r = attenuation_ratio_of([0.0, 1.0], mass=3.0, spring=400.0, damping=60.0,
    ...                          stiffness=56775.0)
    >>> round(float(r[0]), 5)
    0.0070
    """
    w = 2.0 * np.pi * np.asarray(freq_hz, dtype=float)
    s = 1j * w
    M, k, b = (np.asarray(v, dtype=float) for v in (mass, spring, damping))
    K, bv = np.asarray(stiffness, dtype=float), np.asarray(web_damping, dtype=float)
    num = M * s**2 + b * s + k
    den = M * s**2 + (b + bv) * s + k + K
    with np.errstate(divide="ignore"):  # an undamped dancer exactly at resonance: r = inf
        return np.asarray(np.abs(num) / np.abs(den), dtype=float)


def attenuation_ratio(freq_hz: ArrayLike | Sequence[float] | float,
                      section: DancerSection) -> NDArray[np.float64]:
    """r(ω) = |G_passive(jω)| of eq (22) at frequencies in Hz.

    Parameters
    ----------
    freq_hz : array_like
        Frequencies, Hz.
    section : DancerSection
        The dancer section (web, rollers, spans, speed, with its passive dancer).

    Examples
    --------
    >>> from webtension.model.presets import osu_section
    >>> attenuation_ratio([0.74, 2.7], osu_section()).round(3)
    array([0.008, 0.02 ])
    """
    M, b, k, K, bv = _coefficients(section)
    return attenuation_ratio_of(freq_hz, mass=M, spring=k, damping=b, stiffness=K,
                                web_damping=bv)


def low_frequency_ratio(section: DancerSection) -> float:
    """lim r(ω) as ω → 0: k/(k + K1 + K2) (0 for the inertia-compensated dancer).

    Parameters
    ----------
    section : DancerSection
        The dancer section (web, rollers, spans, speed, with its passive dancer).

    Examples
    --------
    >>> from webtension.model.presets import osu_section
    >>> round(low_frequency_ratio(osu_section()), 4)
    0.007
    """
    _, _, k, K, _ = _coefficients(section)
    return k / (k + K)


def resonance_hz(section: DancerSection) -> float:
    """The dancer's natural frequency √((k + K1 + K2)/M) / 2π, Hz.

    Parameters
    ----------
    section : DancerSection
        The dancer section (web, rollers, spans, speed, with its passive dancer).

    Examples
    --------
    >>> from webtension.model.presets import osu_section
    >>> round(resonance_hz(osu_section()), 3)
    21.971
    """
    M, _, k, K, _ = _coefficients(section)
    return math.sqrt((k + K) / M) / (2.0 * math.pi)


def equilibrium_tension_sum(section: DancerSection) -> float:
    """Eq (21): t1 + t2 at equilibrium, (K1 + K2) M g / (k + K1 + K2), N (should be 2 t_r).

    Parameters
    ----------
    section : DancerSection
        The dancer section (web, rollers, spans, speed, with its passive dancer).

    Examples
    --------
    >>> from webtension.model.presets import osu_section
    >>> round(equilibrium_tension_sum(osu_section()), 2)
    29.21
    """
    M, _, k, K, _ = _coefficients(section)
    return K * M * GRAVITY / (k + K)
