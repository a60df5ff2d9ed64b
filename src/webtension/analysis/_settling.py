"""The settling rule: a stable tension loop forgets a disturbance on the line's time scale.

Private; the public names are re-exported by :mod:`webtension.analysis.closed_loop`. The rule
is stated in ``docs/closed-loop.md`` ("The settling rule"); it was written down before it was
applied to any design.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import control
import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike

from webtension.analysis._common import LTI, as_ss
from webtension.analysis._modes import (
    DRIFT_RATE,
    closed_loop_matrix,
    hidden_plant_modes,
    slow_drift_modes,
    split_hidden_modes,
)
from webtension.core.types import ComplexArray, FloatArray

#: The horizon in transport times of the longest span: a moved closed-loop pole must decay
#: faster than ``1 / (SETTLE_SPANS τ_line)`` (1/s) unless it carries almost nothing.
SETTLE_SPANS = 100.0

#: The share of a unit step disturbance at the load cell that the slower modes may carry
#: together (the band of the classical 2 % settling time).
SETTLE_BAND = 0.02

#: A moved pole must lie inside ``|z| < 1 − UNIT_CIRCLE_MARGIN`` in any case (round-off of the
#: eigenvalues of a 30-state loop is far below it).
UNIT_CIRCLE_MARGIN = 1e-9


@dataclass(frozen=True)
class Settling:
    """How :func:`settling` judged the moved closed-loop poles.

    Attributes
    ----------
    stable : bool
        Every moved pole inside the unit circle, and the loop settles within the horizon.
    radius : float
        Spectral radius of the moved poles (the tolerated slow ones included).
    slow : ndarray of complex
        Poles slower than the horizon that were tolerated (their share is below the band).
    share : float
        The largest part of a unit step disturbance the slow poles carry (0 when none).
    horizon_s : float or None
        ``SETTLE_SPANS · τ_line``, s; None when no time scale was given.
    reason : str
        Empty when stable; otherwise why not, in words.
    """

    stable: bool
    radius: float
    slow: ComplexArray = field(default_factory=lambda: np.zeros(0, dtype=complex))
    share: float = 0.0
    horizon_s: float | None = None
    reason: str = ""


def disturbance_channel(plant: tuple[FloatArray, ...], ctrl: tuple[FloatArray, ...]
                        ) -> tuple[FloatArray, FloatArray]:
    """Input and output vectors of ``S`` over the state of :func:`closed_loop_matrix`.

    A disturbance ``d`` added to the measured tension, ``y_m = C_p x_p + D_p u + d`` and
    ``e = −y_m``, enters the plant through ``u`` and the controller through ``e``; ``S(z) =
    c (zI − A_cl)^{-1} b + 1/(1 + D_c D_p)``.

    Parameters
    ----------
    plant, ctrl : tuple of ndarray
        ``(A, B, C, D)`` of the (discrete) plant and of the controller, each SISO.

    Returns
    -------
    (ndarray, ndarray)
        ``b`` (column, length n) and ``c`` (row, length n).
    """
    ap, bp, cp, dp = plant
    ac, bc, cc, dc = ctrl
    d_c = float(dc.reshape(-1)[0]) if dc.size else 0.0
    d_p = float(dp.reshape(-1)[0]) if dp.size else 0.0
    denom = 1.0 + d_c * d_p
    np_, nc = ap.shape[0], ac.shape[0]
    b = np.zeros(np_ + nc)
    c = np.zeros(np_ + nc)
    # u = kx x − (D_c/denom) d and y_m = ky x + d/denom (closed_loop_matrix's kx, ky).
    if np_:
        b[:np_] = -bp.reshape(-1) * d_c / denom
        c[:np_] = cp.reshape(-1) * (1.0 - d_p * d_c / denom)
    if nc:
        b[np_:] = -bc.reshape(-1) / denom
        c[np_:] = d_p * cc.reshape(-1) / denom
    return b, c


def slow_share(acl: FloatArray, b: FloatArray, c: FloatArray, slow: ArrayLike) -> float:
    """The largest part of a unit step disturbance that the ``slow`` poles carry.

    ``max_k |Re Σ r_i p_i^k / (1 − p_i)|`` over the slow poles ``p_i`` with their modal
    residues ``r_i = (c v_i)(w_i b) / (w_i v_i)`` (right and left eigenvectors), evaluated on
    a geometric grid of ``k`` up to ten of the slowest time constants. Summing before taking
    the magnitude keeps two nearly equal poles with large opposite residues (a near
    pole-zero cancellation) at what they carry together.

    Parameters
    ----------
    acl : ndarray
        Closed-loop state matrix.
    b, c : ndarray
        The disturbance channel (:func:`disturbance_channel`).
    slow : array_like of complex
        The poles to account for (each matched once to an eigenvalue of ``acl``).

    Returns
    -------
    float
        The share (``inf`` when the eigenvectors cannot be computed).
    """
    poles = np.asarray(slow, dtype=complex).ravel()
    if poles.size == 0:
        return 0.0
    try:
        lams, vl, vr = scipy.linalg.eig(acl, left=True, right=True)
    except (np.linalg.LinAlgError, ValueError):
        return math.inf
    free = np.ones(lams.size, dtype=bool)
    amplitudes, chosen = [], []
    for p in poles:
        dist = np.where(free, np.abs(lams - p), np.inf)
        i = int(np.argmin(dist))
        free[i] = False
        w, v = vl[:, i].conj(), vr[:, i]
        wv = complex(w @ v)
        if wv == 0 or not np.isfinite(wv):
            return math.inf
        residue = complex(c @ v) * complex(w @ b) / wv
        amplitudes.append(residue / (1.0 - lams[i]))
        chosen.append(lams[i])
    amp = np.asarray(amplitudes)
    z = np.asarray(chosen)
    slowest = float(np.max(np.abs(z)))
    tau_samples = 1.0 / max(-math.log(max(slowest, 1e-300)), 1e-12)
    k = np.unique(np.concatenate([[0.0], np.geomspace(1.0, 10.0 * tau_samples, 400)]).round())
    with np.errstate(over="ignore", invalid="ignore", under="ignore"):
        tail = np.real(np.exp(np.outer(k, np.log(z.astype(complex)))) @ amp)
    if not np.all(np.isfinite(tail)):
        return math.inf
    return float(np.max(np.abs(tail)))


def settling(acl: FloatArray, moved: ArrayLike, b: FloatArray, c: FloatArray,
             sample_period: float, time_scale_s: float | None) -> Settling:
    """Apply the settling rule to the moved closed-loop poles.

    Parameters
    ----------
    acl : ndarray
        Closed-loop state matrix.
    moved : array_like of complex
        Its eigenvalues that the loop moves (hidden modes and plant drifts already set aside).
    b, c : ndarray
        The disturbance channel (:func:`disturbance_channel`).
    sample_period : float
        T_s, s.
    time_scale_s : float or None
        The line's transport time through its longest span, s; None: only the unit circle.

    Returns
    -------
    Settling

    Examples
    --------
    A first-order loop ``x+ = 0.99999 x``: a time constant of 100 s at T_s = 1 ms. With a
    line time scale of 0.1 s (a 10 s horizon) it does not settle:

    >>> import numpy as np
    >>> a = np.array([[0.99999]]); b = np.array([1.0]); c = np.array([1.0])
    >>> settling(a, [0.99999], b, c, 1e-3, 0.1).stable
    False
    >>> settling(a, [0.99999], b, c, 1e-3, None).stable
    True
    """
    poles = np.asarray(moved, dtype=complex).ravel()
    radius = float(np.max(np.abs(poles))) if poles.size else 0.0
    if not math.isfinite(radius):
        return Settling(False, radius, reason="closed-loop poles are not finite")
    if radius >= 1.0 - UNIT_CIRCLE_MARGIN:
        return Settling(False, radius, reason=f"a closed-loop pole at |z| = {radius:.9g} "
                        "(on or outside the unit circle)")
    if time_scale_s is None or poles.size == 0:
        return Settling(True, radius)
    horizon = SETTLE_SPANS * float(time_scale_s)
    with np.errstate(divide="ignore"):
        rates = np.log(np.maximum(np.abs(poles), 1e-300)) / sample_period
    slow = poles[rates >= -1.0 / horizon]
    if slow.size == 0:
        return Settling(True, radius, horizon_s=horizon)
    share = slow_share(acl, b, c, slow)
    if share < SETTLE_BAND:
        return Settling(True, radius, slow=slow, share=share, horizon_s=horizon)
    tau = -sample_period / math.log(float(np.max(np.abs(slow))))
    return Settling(False, radius, slow=slow, share=share, horizon_s=horizon,
                    reason=f"does not settle within {horizon:.3g} s ({SETTLE_SPANS:g} transport "
                    f"times of the longest span): a mode with a time constant of {tau:.3g} s "
                    f"carries {100 * share:.3g} % of a step disturbance (at most "
                    f"{100 * SETTLE_BAND:g} % allowed)")


def _surely_counted(closed: ArrayLike, plant_hidden: ArrayLike, plant_d: control.StateSpace,
                    open_poles: ArrayLike | None) -> ComplexArray:
    """The closed-loop poles on or outside the unit circle that are certainly counted.

    ``split_hidden_modes`` sets aside a pole within ``1e-7 max(1, |z|)`` of a hidden mode and
    ``slow_drift_modes`` one within ``1e-5 max(1, |z|)`` of an open-loop pole growing slower
    than ``DRIFT_RATE``; a pole farther than twice those from every such mode stays counted.
    """
    poles = np.asarray(closed, dtype=complex).ravel()
    r = np.abs(poles)
    out = r >= 1.0 - UNIT_CIRCLE_MARGIN
    if not np.any(out):
        return np.zeros(0, dtype=complex)
    cand, rc = poles[out], r[out]
    scale = np.maximum(1.0, rc)
    aside = np.zeros(cand.size, dtype=bool)
    hidden = np.asarray(plant_hidden, dtype=complex).ravel()
    if hidden.size:
        aside |= np.min(np.abs(cand[:, None] - hidden[None, :]), axis=1) <= 2e-7 * scale
    if open_poles is None:
        a = np.asarray(plant_d.A, dtype=float)
        open_poles = np.linalg.eigvals(a) if a.size else np.zeros(0)
    ol = np.asarray(open_poles, dtype=complex).ravel()
    ts = float(plant_d.dt)
    if ol.size:
        with np.errstate(divide="ignore"):
            slow = np.log(np.maximum(rc, 1e-300)) / ts < DRIFT_RATE
        near = np.min(np.abs(cand[:, None] - ol[None, :]), axis=1) <= 2e-5 * scale
        aside |= slow & near
    return cand[~aside].astype(complex)


def loop_settling(ctf: LTI, plant_d: control.StateSpace, *, time_scale_s: float | None = None,
                  plant_hidden: ArrayLike | None = None) -> tuple[Settling, ComplexArray]:
    """The settling rule on the loop of ``ctf`` around a discrete plant.

    The plant's hidden modes and slow drifts are set aside first
    (:func:`~webtension.analysis.closed_loop.split_hidden_modes`, ``slow_drift_modes``).

    Parameters
    ----------
    ctf : control.TransferFunction or control.StateSpace
        Discrete controller.
    plant_d : control.StateSpace
        Discrete plant (same ``dt``).
    time_scale_s : float, optional
        The line's time scale, s (:func:`webtension.sim.linearization.line_time_scale`); None:
        only the unit circle decides.
    plant_hidden : array_like of complex, optional
        ``hidden_plant_modes(plant_d)``, when the caller has it already (a search).

    Returns
    -------
    (Settling, ndarray of complex)
        The verdict and every pole not counted: hidden, drift and tolerated slow poles.
    """
    ctrl = as_ss(ctf, "controller")
    ctrl_m = tuple(np.asarray(m, dtype=float) for m in (ctrl.A, ctrl.B, ctrl.C, ctrl.D))
    return matrix_settling(plant_d, ctrl_m, time_scale_s=time_scale_s, plant_hidden=plant_hidden)


def matrix_settling(plant_d: control.StateSpace, ctrl: tuple[FloatArray, ...], *,
                    time_scale_s: float | None = None, plant_hidden: ArrayLike | None = None,
                    plant: tuple[FloatArray, ...] | None = None,
                    open_poles: ArrayLike | None = None, verdict_only: bool = False
                    ) -> tuple[Settling, ComplexArray]:
    """:func:`loop_settling` for a controller given as ``(A, B, C, D)`` (a gain search).

    Parameters
    ----------
    plant_d : control.StateSpace
        Discrete plant.
    ctrl : tuple of ndarray
        The controller's ``(A, B, C, D)``, SISO.
    time_scale_s : float, optional
        The line's time scale, s; None: only the unit circle decides.
    plant_hidden : array_like of complex, optional
        ``hidden_plant_modes(plant_d)``, when the caller has it already.
    plant : tuple of ndarray, optional
        ``plant_d``'s matrices as float arrays, when the caller has them already.
    open_poles : array_like of complex, optional
        The eigenvalues of ``plant_d.A``, when the caller has them already.
    verdict_only : bool
        The caller needs the verdict alone (a gain search): a loop with a pole outside the
        unit circle that no hidden mode or drift can account for is refused at once; the
        verdict's ``radius`` is then that of such poles (the moved poles' radius is at least
        that), and the poles not counted come back empty.

    Returns
    -------
    (Settling, ndarray of complex)
    """
    plant_m = plant if plant is not None else tuple(
        np.asarray(m, dtype=float) for m in (plant_d.A, plant_d.B, plant_d.C, plant_d.D))
    acl = closed_loop_matrix(plant_m, ctrl)
    if not np.all(np.isfinite(acl)):
        return Settling(False, math.inf, reason="the closed-loop matrix is not finite"), \
            np.zeros(0, dtype=complex)
    poles = np.linalg.eigvals(acl) if acl.size else np.zeros(0, dtype=complex)
    if plant_hidden is None:
        plant_hidden = hidden_plant_modes(plant_d)
    if verdict_only:
        counted = _surely_counted(poles, plant_hidden, plant_d, open_poles)
        if counted.size:
            # Poles outside the unit circle that no hidden mode or drift can account for:
            # settling() refuses the loop on them whatever else is set aside.
            empty = np.zeros(0)
            return settling(acl, counted, empty, empty, float(plant_d.dt), time_scale_s), \
                np.zeros(0, dtype=complex)
    moved, hidden = split_hidden_modes(poles, plant_hidden)
    moved, drift = slow_drift_modes(moved, plant_d, open_poles=open_poles)
    b, c = disturbance_channel(plant_m, ctrl)
    verdict = settling(acl, moved, b, c, float(plant_d.dt), time_scale_s)
    return verdict, np.concatenate([hidden, drift, verdict.slow]).astype(complex)
